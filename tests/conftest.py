import os

# The suite runs one process per core (pytest-xdist). OpenMP's idle threads (torch's and numba's
# "omp" layer) spin before they sleep, so a worker's spinning threads would take the core the
# other worker's kernels wait for (docs/testing.md). Read when the OpenMP runtimes load, hence
# set before torch and numba are imported.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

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


def pytest_configure(config: pytest.Config) -> None:
    """With several xdist workers, compile the package's kernels once, in as many processes,
    before the workers start: otherwise the compile time (about a minute of each core on a cold
    cache) lands in whichever tests first call a kernel, and their durations say nothing."""
    workers = getattr(config.option, "numprocesses", None) or 0
    if workers >= 2 and not hasattr(config, "workerinput"):
        from logmppi_gym.warmup import warm_up

        warm_up(jobs=workers)
