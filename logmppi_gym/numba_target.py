"""What the CPU that numba compiles for can do, for kernels that pick their code by it.

The answer is the compile target's, not the host's: ``NUMBA_CPU_NAME`` and
``NUMBA_CPU_FEATURES`` change it, and numba's on-disk cache is keyed on the same target, so a
kernel compiled with one answer is never loaded where the answer differs.
"""

from __future__ import annotations

from typing import Any


def target_has(feature: str, context: Any = None) -> bool:
    """Whether the LLVM target of numba's CPU ``context`` (the default: numba's CPU target)
    has ``feature`` (an LLVM name without its sign: ``"avx512f"``, ``"avx512dq"``)."""
    if context is None:
        from numba.core.registry import cpu_target

        context = cpu_target.target_context
    return f"+{feature}" in context.codegen().magic_tuple()[2].split(",")
