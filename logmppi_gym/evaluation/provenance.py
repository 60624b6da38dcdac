"""Which code made a result: the package version and the git commit, written into every
record."""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

from logmppi_gym import __version__


@functools.cache
def code_version() -> str:
    """The package version and, in a git checkout, the commit (``+dirty`` with local changes),
    so that every record says which code made it."""
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "describe", "--always", "--dirty"],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return __version__
    return f"{__version__}+{commit}"
