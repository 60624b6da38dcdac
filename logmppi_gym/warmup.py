"""Compile the package's numba kernels ahead of use, into numba's on-disk cache.

A kernel compiles on its first call in each process that has no cached copy of it; several
processes started together (evaluation workers, pytest-xdist workers) would each compile the same
kernels. :func:`warm_up` compiles them once, split over ``jobs`` processes, so that later
processes load them from the cache. From the shell: ``python -m logmppi_gym.warmup [--jobs J]
[GROUP ...]``.

Each group runs the public code paths that reach its kernels at small sizes (the compiled code
depends on the argument types, not on the sizes): both schemes, float32 and float64, the fused
one-pass driver (on the kernel team and on OpenMP), the two-pass kernels and the lane rollout of
the torch backend.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Callable

import numpy as np

_DTYPES = ("float32", "float64")
_SCHEMES = ("mppi", "log-mppi")
_SMALL = {"num_samples": 40, "horizon": 6, "sg_window": 5, "sg_order": 3, "num_plot_rollouts": 2}


def _controllers(problem, preset_name: str, state: object, two_pass: bool = False) -> None:
    """One command of each scheme x dtype on ``problem`` from ``state``: on the fused driver and
    on the torch backend's lane rollout, or with ``two_pass`` on the two-pass kernels (a problem
    without a lane task)."""
    from logmppi_gym.agents import MPPIConfig, MPPIController
    from logmppi_gym.agents.presets import preset

    # The fused driver both ways: on the kernel team (two threads) and on OpenMP.
    paths = [(True, False)] if two_pass else [(True, True), (True, False), (False, False)]
    for scheme in _SCHEMES:
        for dtype in _DTYPES:
            for fused, team in paths:
                config = MPPIConfig(**{**preset(preset_name, scheme), **_SMALL, "dtype": dtype,
                                       "fused_kernels": fused, "kernel_team": team})  # fmt: skip
                MPPIController(problem, config, seed=0).command(state)


def _navigation_problem():
    import gymnasium as gym

    env = gym.make("logmppi_gym/ClutteredNav-v0")
    obs, _ = env.reset(seed=0)
    problem = env.unwrapped.planning_problem()
    problem.update(obs)
    return problem, obs


def _navigation() -> None:
    problem, obs = _navigation_problem()
    _controllers(problem, "navigation", obs)


def _user_task() -> None:
    from logmppi_gym.bench.user_task import user_problem

    problem, obs = _navigation_problem()
    _controllers(user_problem(problem), "navigation", obs)


def _cartpole() -> None:
    import gymnasium as gym

    problem = gym.make("logmppi_gym/CartPoleSwingUp-v0").unwrapped.planning_problem()
    _controllers(problem, "cartpole-swingup", np.array([0.0, 0.0, 0.3, -0.1]))


def _double_integrator(lanes: bool) -> None:
    from logmppi_gym.agents.fused import double_integrator

    problem = double_integrator.torch_problem(lanes=lanes)
    _controllers(problem, "navigation", np.array([1.0, -0.5, 0.0, 0.0]), two_pass=not lanes)


def _sensing() -> None:
    import gymnasium as gym

    from logmppi_gym.envs import ENV_IDS
    from logmppi_gym.envs.rl import make_rl_env

    # Every registered id, so that a new env is covered; the known-map world with a lidar too.
    settings = [(env_id, {}) for env_id in ENV_IDS]
    for env_id, kwargs in [*settings, ("logmppi_gym/ClutteredNav-v0", {"costmap": "lidar"})]:
        env = gym.make(env_id, **kwargs)
        env.reset(seed=0)
        for _ in range(2):
            env.step(env.action_space.sample())
        env.close()
    env = make_rl_env("logmppi_gym/ClutteredNav-v0")  # its ranges are cast on the known map
    env.reset(seed=0)
    env.close()


GROUPS: dict[str, Callable[[], None]] = {
    "navigation": _navigation,
    "cartpole": _cartpole,
    "two-pass": lambda: _double_integrator(lanes=False),
    "user-task": _user_task,
    "sensing": _sensing,
    "lane-example": lambda: _double_integrator(lanes=True),
}
"""What each group compiles, by name: the fused driver and lane rollout of each built-in task,
of the benchmark's user task and of the documented example task; the two-pass kernels; the
lidar, costmap and crowd kernels of the envs. The groups are independent of each other."""

DEFAULT_GROUPS = ("navigation", "cartpole", "two-pass", "sensing")
"""What :func:`warm_up` compiles unless told: the package's own tasks and envs."""


def _check(names: list[str]) -> None:
    unknown = sorted(set(names) - set(GROUPS))
    if unknown:
        raise ValueError(f"groups must be among {sorted(GROUPS)}, got {unknown}")


def compile_groups(names: list[str]) -> None:
    """Run the named groups in this process.

    Raises:
        ValueError: a name that is not in :data:`GROUPS`.
    """
    _check(names)
    for name in names:
        GROUPS[name]()


def warm_up(jobs: int = 2, names: list[str] | None = None) -> None:
    """Compile the named groups (default :data:`DEFAULT_GROUPS`) in ``jobs`` processes at once.

    Raises:
        ValueError: ``jobs`` below 1 or an unknown group.
        RuntimeError: a process failed (its output is in the message).
    """
    if jobs < 1:
        raise ValueError(f"jobs must be at least 1, got {jobs}")
    names = list(DEFAULT_GROUPS) if names is None else names
    _check(names)
    shares = [names[i::jobs] for i in range(jobs)]
    command = [sys.executable, "-m", "logmppi_gym.warmup"]
    procs = [
        subprocess.Popen(
            [*command, *share], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        for share in shares
        if share
    ]
    failed = []
    for proc in procs:
        out, _ = proc.communicate()
        if proc.returncode != 0:
            failed.append(out[-4000:])
    if failed:
        raise RuntimeError("kernel warm-up failed:\n" + "\n".join(failed))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    default = list(DEFAULT_GROUPS)
    parser.add_argument("groups", nargs="*", help=f"among {sorted(GROUPS)}; default {default}")
    parser.add_argument("--jobs", type=int, default=0, help="processes; 0 runs them here")
    args = parser.parse_args(argv)
    if args.jobs < 0:
        parser.error(f"--jobs must be at least 0, got {args.jobs}")
    if args.jobs == 0:
        compile_groups(args.groups or default)
    else:
        warm_up(args.jobs, args.groups or None)


if __name__ == "__main__":
    main()
