"""The package's kernels, compiled once per test run when the tests run in several processes.

A clean checkout has no numba cache, and compiling is most of a cold run's time. Without
coordination each pytest-xdist worker compiles every kernel its tests reach, so most kernels
compile twice. Here each worker first compiles its share of the jobs below (each runs a public
path at the dtypes and array layouts the tests use), writing numba's on-disk cache, and then
waits for the other workers, so that every later use loads from the cache.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import logmppi_gym  # noqa: F401  (registers the env ids)

SMALL_NAV = {"world_size": 10.0, "obstacle_spacing": 3.0, "time_limit": 0.2}
FEW = {"num_samples": 64, "horizon": 25, "sg_window": 11}


def _act(env_id: str, dtype: str, env_kwargs: dict | None = None, rollout: bool = True) -> None:
    """Both schemes' fused iteration (Eq. 3, 4, the sampler) and, with ``rollout``, a
    rollout's cost."""
    from logmppi_gym.agents import fused, make_agent

    env = gym.make(env_id, **(env_kwargs or {}))
    obs, _ = env.reset(seed=0)
    for scheme in ("mppi", "log-mppi"):
        agent = make_agent(scheme, env, seed=0, dtype=dtype, **FEW)
        agent.act(obs)
    controller = agent.controller
    if not rollout:
        env.close()
        return
    x0 = controller.problem.update(obs)
    controls = torch.zeros(8, 25, controller.problem.control_dim, dtype=getattr(torch, dtype))
    fused.evaluate(controller.problem, x0, controls)
    env.close()


def _lanes_example(dtype: torch.dtype, rollout: bool = True) -> None:
    """The template's own task (the double integrator) through the controller and evaluate."""
    from logmppi_gym.agents import MPPIConfig, MPPIController, fused
    from logmppi_gym.agents.fused import double_integrator

    name = str(dtype).removeprefix("torch.")
    for sampler in ("gaussian", "nln"):
        cfg = MPPIConfig(num_samples=16, horizon=8, noise_sigma=[1.0, 1.0], sampler=sampler,
                         sg_window=None, dtype=name)  # fmt: skip
        MPPIController(double_integrator.torch_problem(), cfg, seed=0).command(np.zeros(4))
    if not rollout:
        return
    problem = double_integrator.torch_problem()
    problem.bind(torch.device("cpu"), dtype)
    x0 = problem.update(np.zeros(4))
    fused.evaluate(problem, x0, torch.zeros(4, 8, 2, dtype=dtype))


def _torch_path(dtype: str) -> None:
    """The two-pass path's noise and weights (a problem without lane kernels)."""
    from logmppi_gym.agents import MPPIConfig, MPPIController
    from logmppi_gym.agents.fused import double_integrator

    for sampler in ("gaussian", "nln"):
        cfg = MPPIConfig(num_samples=16, horizon=8, noise_sigma=[1.0, 1.0], sampler=sampler,
                         sg_window=None, dtype=dtype)  # fmt: skip
        problem = double_integrator.torch_problem(lanes=False)
        MPPIController(problem, cfg, seed=0).command(np.zeros(4))


def _lidar_worlds() -> None:
    """Scans, the rolling costmap, its inflation and the walking people."""
    for env_id in ("logmppi_gym/ForestNav-v0", "logmppi_gym/PedestrianCorridor-v0"):
        env = gym.make(env_id)
        env.reset(seed=0)
        env.step(np.zeros(2, dtype=np.float32))
        env.close()


# The slowest first, so that taking every n-th job shares the time about evenly.
JOBS: list[Callable[[], None]] = [
    lambda: _act("logmppi_gym/ClutteredNav-v0", "float32", SMALL_NAV),
    lambda: _act("logmppi_gym/CartPoleSwingUp-v0", "float32", rollout=False),
    lambda: _act("logmppi_gym/ClutteredNav-v0", "float64", SMALL_NAV),
    lambda: _act("logmppi_gym/CartPoleSwingUp-v0", "float64"),
    lambda: _lanes_example(torch.float64),
    _lidar_worlds,
    lambda: _torch_path("float64"),
    lambda: _torch_path("float32"),
    lambda: _lanes_example(torch.float32, rollout=False),
]


def compile_share(worker: int, workers: int, shared: Path, timeout: float = 600.0) -> None:
    """Run jobs ``worker``, ``worker + workers``, ... then wait (at most ``timeout`` seconds)
    until every worker has marked its share done in the folder ``shared``."""
    for job in JOBS[worker::workers]:
        job()
    (shared / f"kernels-compiled-{worker}").touch()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if len(list(shared.glob("kernels-compiled-*"))) >= workers:
            return
        time.sleep(0.2)
