"""numba's cache follows every source a module's kernels reach: after an edit of a callee in
another file, the caller's kernel compiles afresh instead of loading stale machine code."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import logmppi_gym.envs.cartpole.kernels as cartpole_kernels
from logmppi_gym.agents.fused import lane_driver
from logmppi_gym.bench import user_task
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


def _run(root, env):
    """``doubled()`` in a fresh interpreter, and the folder numba cached it in."""
    code = "from pkg.caller import doubled; print(doubled(), doubled._cache._cache_path)"
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True,
                         check=True, timeout=120, env=env)  # fmt: skip
    value, cache = out.stdout.split()
    return int(value), Path(cache)


@pytest.mark.slow
@pytest.mark.parametrize("cache_dir", [None, "user"], ids=["beside-the-source", "NUMBA_CACHE_DIR"])
def test_an_edit_in_another_file_reaches_the_cached_caller(tmp_path, cache_dir):
    """Whether numba caches beside the sources or under a user's ``NUMBA_CACHE_DIR``."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(tmp_path / cache_dir)
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "callee.py").write_text(textwrap.dedent(CALLEE.format(value=1)))
    (pkg / "caller.py").write_text(textwrap.dedent(CALLER))
    value, cache = _run(tmp_path, env)
    assert value == 2
    expected = pkg / "__pycache__" if cache_dir is None else tmp_path / cache_dir
    assert cache.is_relative_to(expected)
    assert list(cache.glob("caller.doubled-*.nbi"))  # it did cache
    assert _run(tmp_path, env)[0] == 2
    (pkg / "callee.py").write_text(textwrap.dedent(CALLEE.format(value=5)))
    assert _run(tmp_path, env)[0] == 10  # numba alone gives 2 here: it keys on caller.py only


def test_the_cartpole_kernels_reach_the_model_the_cost_and_the_lane_math():
    names = [p.name for p in kernel_sources(cartpole_kernels)]
    assert names == ["kernels.py", "cost.py", "lane_math.py", "cartpole.py"]


def test_the_generated_driver_reaches_the_task_the_lanes_and_the_teams_intrinsics():
    """The team's atomics are numba intrinsics, not jitted functions: their file counts too."""
    driver = lane_driver("logmppi_gym.envs.cartpole.kernels")
    files = kernel_sources(driver)
    assert files[0] == Path(driver.__file__).resolve()
    assert sorted(p.name for p in files[1:]) == ["cartpole.py", "cost.py", "kernels.py",
                                                  "lane_math.py", "sample_kernels.py", "sync.py",
                                                  "team.py"]  # fmt: skip


def test_a_kernel_calling_lane_math_by_name_reaches_it_and_plain_helpers_do_not_count(tmp_path):
    # lane_math's sin and cos are plain functions with numba overloads: reached only through a
    # kernel's globals, and the module's own Python helpers (which call the package) add nothing.
    (tmp_path / "named_cos.py").write_text(
        textwrap.dedent("""
        import numba

        from logmppi_gym.lane_math import cos
        from logmppi_gym.planning import DynamicsProblem

        @numba.njit(cache=True)
        def turned(x):
            return cos(x)

        def helper():
            return DynamicsProblem
    """)
    )
    sys.path.insert(0, str(tmp_path))
    try:
        import named_cos
    finally:
        sys.path.remove(str(tmp_path))
    assert [p.name for p in kernel_sources(named_cos)] == ["named_cos.py", "lane_math.py"]
    assert [p.name for p in kernel_sources(user_task)] == ["user_task.py", "lane_math.py"]


TASK = """
import numba
import numpy as np

@numba.njit(cache=True)
def start(context, count):
    return np.zeros(count)

@numba.njit(cache=True)
def advance(context, lanes, u, count):
    for b in range(count):
        lanes[b] += {weight} * u[0, b]

@numba.njit(cache=True)
def finish(context, lanes, count):
    return lanes[:count].copy()

@numba.njit(cache=True)
def time_step(context):
    return context[0]
"""

RUN_DRIVER = """
import numpy as np
from logmppi_gym.agents.fused import lane_driver
out = np.empty(3)
controls = np.ones((4, 3))  # N = 4 steps of u = 1, m = 1
driver = lane_driver("task")
driver.rollout_cost((0.5,), controls, 1, 16, out)
print(out[0], driver.rollout_cost.stats.cache_hits.total() > 0)
"""


@pytest.mark.slow
def test_a_user_task_edit_reaches_its_cached_driver(tmp_path):
    """The driver generated for a user's module is cached across processes, and an edit of
    that module recompiles it (numba alone keys on the generated file)."""
    (tmp_path / "task.py").write_text(textwrap.dedent(TASK.format(weight=1.0)))
    env = {**os.environ, "LOGMPPI_GYM_DRIVERS": str(tmp_path / "drivers")}
    env.pop("NUMBA_CACHE_DIR", None)

    def run():
        out = subprocess.run([sys.executable, "-c", RUN_DRIVER], cwd=tmp_path, env=env,
                             capture_output=True, text=True, check=True, timeout=120)  # fmt: skip
        value, hit = out.stdout.split()
        return float(value), hit == "True"

    assert run() == (2.0, False)  # 4 steps x 1 x dt 0.5
    assert run() == (2.0, True)
    (tmp_path / "task.py").write_text(textwrap.dedent(TASK.format(weight=3.0)))
    assert run() == (6.0, False)


def test_a_new_driver_removes_the_tasks_older_drivers_and_their_cache(tmp_path, monkeypatch):
    import logmppi_gym.agents.fused as fused

    task = "logmppi_gym.bench.user_task"
    prefix = task.replace(".", "_")
    stale = tmp_path / f"{prefix}_0123456789ab.py"
    other = tmp_path / f"{prefix}_extra_0123456789ab.py"  # another task's driver
    (tmp_path / "__pycache__").mkdir()
    for f in (stale, other):
        f.write_text("# old\n")
        (tmp_path / "__pycache__" / f"{f.stem}.rollout_cost-96.py311.nbi").write_text("")
    monkeypatch.setenv("LOGMPPI_GYM_DRIVERS", str(tmp_path))
    monkeypatch.setattr(fused, "_DRIVERS", {})
    for name in [n for n in sys.modules if n.startswith(f"logmppi_gym_drivers.{prefix}_")]:
        monkeypatch.delitem(sys.modules, name)  # put back after the test
    driver = fused.lane_driver(task)
    assert Path(driver.__file__).parent == tmp_path
    assert sorted(p.name for p in tmp_path.glob("*.py")) == sorted(
        [Path(driver.__file__).name, other.name]
    )
    assert [p.name for p in (tmp_path / "__pycache__").glob("*.nbi")] == [
        f"{other.stem}.rollout_cost-96.py311.nbi"
    ]
