"""The fused CPU path: one driver for every task written as lane kernels.

A problem that can run on lanes offers ``lane_task(x0, dtype)`` (:class:`~logmppi_gym.planning.
LaneTask`): the name of a module with four numba functions, and the constants of the current
observation (the *context*, a flat tuple of arrays and numbers that those functions unpack:
numba's parallel loop takes no nested tuples). The functions see a block of
``count`` samples, one SIMD lane each:

- ``start(context, count) -> lanes``: the block's state at ``x0`` (any numba value: an
  ``(n + 1, count)`` array, a tuple of arrays);
- ``advance(context, lanes, u, count)``: one step of every lane with its controls ``u``
  ``(m, >= count)``, adding the step's running cost ``q(x_{k+1})``;
- ``finish(context, lanes, count) -> (count,)``: each lane's ``sum_k q(x_k) + phi(x_N) / dt``;
- ``time_step(context) -> dt``.

:func:`lane_driver` makes the driver of such a module from :mod:`.template` (the draw, the
perturbation, the rollout, Eq. 3's control cost and Eq. 4's per-block weights, written once) and
numba compiles it for that task alone: no call through a function pointer, and the lanes of the
task's step vectorise with the rest. :mod:`.double_integrator` is a complete example; the
built-in tasks (:mod:`logmppi_gym.envs.navigation.kernels`, :mod:`logmppi_gym.envs.cartpole.
kernels`) are two more.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
import types
from importlib import resources
from pathlib import Path

import numpy as np
import torch

from logmppi_gym.planning import LaneTask, PlanningProblem, Rollouts, numpy_dtype, sample_block_size

# The template's own task: for it the template is its driver.
TEMPLATE_TASK = "logmppi_gym.agents.fused.double_integrator"
_TASK_LINE = f"from {TEMPLATE_TASK} import advance, finish, start, time_step  # TASK"
_DRIVERS: dict[str, types.ModuleType] = {}

__all__ = ["TEMPLATE_TASK", "LaneTask", "drivers_dir", "evaluate", "lane_driver"]


def drivers_dir() -> Path:
    """Where generated drivers (and numba's cache of them) are written:
    ``$LOGMPPI_GYM_DRIVERS``, else beside this package when it is writable, else the user's
    cache folder."""
    given = os.environ.get("LOGMPPI_GYM_DRIVERS")
    if given:
        return Path(given)
    here = Path(__file__).resolve().parent
    if os.access(here, os.W_OK):
        return here / "__pycache__" / "drivers"
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "logmppi_gym" / "drivers"


def lane_driver(module: str) -> types.ModuleType:
    """The driver module of the lane task ``module`` (an importable module name): its
    ``sampled_cost(context, p, out, ahead, ahead_rows)`` (and ``team_run``, ``team_help``, the
    same on a kernel team) and ``rollout_cost(context, controls, m, block, out)``
    (:mod:`.template`). Generated once per template version and task, then cached by numba
    like any other kernel; an edit of the task's module recompiles it
    (:mod:`logmppi_gym.numba_cache`)."""
    if not isinstance(module, str) or not module:
        raise ValueError(f"module must be an importable module name, got {module!r}")
    driver = _DRIVERS.get(module)
    if driver is not None:
        return driver
    try:
        task = importlib.import_module(module)
    except ImportError as exc:
        raise ValueError(f"lane task module {module!r} cannot be imported: {exc}") from exc
    missing = [f for f in ("start", "advance", "finish", "time_step") if not hasattr(task, f)]
    if missing:
        raise ValueError(f"lane task module {module!r} lacks {missing}")
    if module == TEMPLATE_TASK:
        driver = importlib.import_module("logmppi_gym.agents.fused.template")
    else:
        driver = _generated(module)
    _DRIVERS[module] = driver
    return driver


def _remove_other_versions(folder: Path, module: str, keep: str) -> None:
    """Delete the drivers of ``module`` made from other template versions, and numba's cache
    of them, so that the folder holds one driver per task. (Two package versions sharing one
    folder through ``$LOGMPPI_GYM_DRIVERS`` would then recompile in turn.)"""
    prefix = f"{module.replace('.', '_')}_"
    for old in folder.glob(f"{prefix}*.py"):
        digest = old.stem[len(prefix) :]
        other_task = len(digest) != 12 or any(c not in "0123456789abcdef" for c in digest)
        if old.stem == keep or other_task:  # e.g. task "a.b_c" beside task "a.b"
            continue
        for cached in (folder / "__pycache__").glob(f"{old.stem}.*"):
            cached.unlink(missing_ok=True)
        old.unlink(missing_ok=True)


def _generated(module: str) -> types.ModuleType:
    """Write (when absent) and import the template's copy for ``module``."""
    template = (resources.files(__name__) / "template.py").read_text()
    if _TASK_LINE not in template:  # pragma: no cover - a broken template
        raise RuntimeError("the template's task import is missing")
    source = template.replace(_TASK_LINE, f"from {module} import advance, finish, start, "
                              "time_step  # TASK")  # fmt: skip
    source = f"# Generated by logmppi_gym.agents.fused for {module}; do not edit.\n{source}"
    digest = hashlib.sha256(source.encode()).hexdigest()[:12]
    stem = f"{module.replace('.', '_')}_{digest}"
    folder = drivers_dir()
    path = folder / f"{stem}.py"
    # Written only when absent or different: numba keys its cache on the file's time stamp.
    if not path.exists() or path.read_text() != source:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        os.replace(tmp, path)
        _remove_other_versions(folder, module, stem)
    name = f"logmppi_gym_drivers.{stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    driver = importlib.util.module_from_spec(spec)
    sys.modules[name] = driver
    spec.loader.exec_module(driver)
    return driver


def evaluate(problem: PlanningProblem, x0: torch.Tensor, controls: torch.Tensor) -> Rollouts:
    """Costs of ``controls`` ``(M, N, m)`` from ``x0``: by the problem's lane task on the CPU
    when it offers one (the states, when asked for, by its ``rollout``), else by its own
    ``evaluate``."""
    method = getattr(problem, "lane_task", None)
    task = None
    if method is not None and controls.device.type == "cpu":
        task = method(x0, numpy_dtype(controls.dtype))
    if task is None:
        return problem.evaluate(x0, controls)
    samples, horizon, dim = controls.shape
    # Samples last, (N m, M) in C order: a view when the controller's storage is samples last
    # already, else one copy (the lanes read rows, and one layout is one compiled kernel).
    rows = np.ascontiguousarray(controls.permute(1, 2, 0).reshape(horizon * dim, samples).numpy())
    cost = torch.empty(samples, dtype=controls.dtype)
    lane_driver(task.module).rollout_cost(task.context, rows, dim, sample_block_size(samples),
                                          cost.numpy())  # fmt: skip
    return Rollouts(cost=cost, recompute=lambda: problem.rollout(x0, controls))
