import os

import numpy as np
import pytest
import torch

import logmppi_gym  # noqa: F401  (registers the env ids)
from logmppi_gym.planning import DynamicsProblem

DEVICES = [
    "cpu",
    pytest.param(
        "cuda", marks=pytest.mark.skipif(not torch.cuda.is_available(), reason="CUDA not available")
    ),
]


def point_mass_problem(goal=(1.0, -0.5), bound=1.0) -> DynamicsProblem:
    """A 2D single integrator: state (x, y), control (vx, vy) in [-bound, bound]."""
    g = torch.tensor(goal)
    dt = 0.05

    def dynamics(x, u):
        return x + dt * u

    def running_cost(x, u):
        return ((x - g.to(x)) ** 2).sum(dim=1) * 10.0

    return DynamicsProblem(
        "point-mass", 2, 2, dt, -bound * np.ones(2), bound * np.ones(2), dynamics, running_cost
    )


@pytest.fixture
def point_mass():
    return point_mass_problem()


@pytest.fixture(scope="session", autouse=True)
def _kernels_compiled_once(tmp_path_factory):
    """Under pytest-xdist, the workers share the kernels' compilation (tests/kernel_warm_up.py);
    in one process nothing is done ahead: each kernel compiles when a test first uses it."""
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if worker is None or workers < 2:
        return
    from kernel_warm_up import compile_share

    # The session's base folder is per worker; its parent is the run's, shared by all.
    compile_share(int(worker.removeprefix("gw")), workers, tmp_path_factory.getbasetemp().parent)
