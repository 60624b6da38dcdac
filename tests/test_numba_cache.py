"""numba's cache follows every source a module's kernels reach: after an edit of a callee in
another file, the caller's kernel compiles afresh instead of loading stale machine code."""

import subprocess
import sys
import textwrap

import logmppi_gym.envs.cartpole.kernels as cartpole_kernels
from logmppi_gym.numba_cache import kernel_sources

CALLEE = """
import numba

@numba.njit(cache=True)
def value():
    return {value}
"""

CALLER = """
import numba

from pkg.callee import value
from logmppi_gym.numba_cache import follow_sources

@numba.njit(cache=True)
def doubled():
    return 2 * value()

follow_sources(__name__)
"""


def _run(root):
    code = "from pkg.caller import doubled; print(doubled())"
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True,
                         check=True, timeout=120)  # fmt: skip
    return int(out.stdout)


def test_an_edit_in_another_file_reaches_the_cached_caller(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "callee.py").write_text(textwrap.dedent(CALLEE.format(value=1)))
    (pkg / "caller.py").write_text(textwrap.dedent(CALLER))
    assert _run(tmp_path) == 2
    assert list((pkg / "__pycache__").glob("caller.doubled-*.nbi"))  # it did cache
    assert _run(tmp_path) == 2
    (pkg / "callee.py").write_text(textwrap.dedent(CALLEE.format(value=5)))
    assert _run(tmp_path) == 10  # numba alone gives 2 here: it keys on caller.py only


def test_the_cartpole_kernels_reach_the_model_the_cost_and_the_lanes():
    names = [p.name for p in kernel_sources(cartpole_kernels)]
    assert names == ["kernels.py", "cost.py", "cartpole.py", "sample_kernels.py"]
