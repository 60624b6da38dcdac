"""Tasks written as lane kernels: the generated driver runs them as the torch functions of the
same task compute them, and bad task modules are named in the error."""

import numpy as np
import pytest
import torch

from logmppi_gym.agents import MPPIConfig, MPPIController, fused
from logmppi_gym.agents.fused import double_integrator
from logmppi_gym.bench import cases as bench
from logmppi_gym.bench.user_task import user_problem
from logmppi_gym.envs.navigation import NavigationProblem
from logmppi_gym.planning import DynamicsProblem


def _controls(low, high, samples=300, horizon=40, seed=0):
    g = torch.Generator().manual_seed(seed)
    unit = torch.rand(samples, horizon, len(low), generator=g, dtype=torch.float64)
    low, high = torch.as_tensor(low), torch.as_tensor(high)
    return low + unit * (high - low)


def test_double_integrator_lanes_compute_the_torch_cost():
    problem = double_integrator.torch_problem(goal=(1.0, -0.5))
    problem.bind(torch.device("cpu"), torch.float64)
    x0 = problem.update(np.array([0.3, 0.2, -0.4, 0.1]))
    controls = _controls(problem.control_low, problem.control_high)
    lanes = fused.evaluate(problem, x0, controls)
    reference = problem.evaluate(x0, controls)
    torch.testing.assert_close(lanes.cost, reference.cost, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(lanes.states, reference.states)
    # Not vacuous: the terminal cost is part of both.
    no_terminal = double_integrator.torch_problem(goal=(1.0, -0.5), weights=(1.0, 0.1, 0.0))
    no_terminal.bind(torch.device("cpu"), torch.float64)
    assert (fused.evaluate(no_terminal, x0, controls).cost < lanes.cost).all()


def test_double_integrator_by_hand():
    """Two steps of 1 m/s^2 in x from rest at the origin, dt 0.5, goal (1, 0), weights (1, 1, 1):
    p1 = (0, 0), v1 = (0.5, 0); p2 = (0.25, 0), v2 = (1, 0); q1 = 1 + 0.25, q2 = 0.5625 + 1,
    phi = 0.5625: S = 0.5 (1.25 + 1.5625) + 0.5625."""
    problem = double_integrator.torch_problem(dt=0.5, goal=(1.0, 0.0), weights=(1.0, 1.0, 1.0))
    problem.bind(torch.device("cpu"), torch.float64)
    x0 = problem.update(np.zeros(4))
    controls = torch.tensor([[[1.0, 0.0], [1.0, 0.0]]], dtype=torch.float64)
    expected = 0.5 * (1.25 + 1.5625) + 0.5625
    assert float(fused.evaluate(problem, x0, controls).cost[0]) == pytest.approx(expected)
    assert float(problem.evaluate(x0, controls).cost[0]) == pytest.approx(expected)


@pytest.mark.parametrize("scheme", ["mppi", "log-mppi"])
def test_controller_on_lanes_agrees_with_the_torch_functions(scheme):
    """Same noise: the fused driver on the lane kernels and the two-pass path on the torch
    functions give the same actions."""
    cfg = MPPIConfig(num_samples=256, horizon=30, lambda_=1.0, noise_sigma=[1.0, 1.0],
                     sampler="nln" if scheme == "log-mppi" else "gaussian", nu=10.0,
                     sg_window=11, dtype="float64")  # fmt: skip
    actions = {}
    for lanes in (True, False):
        problem = double_integrator.torch_problem(goal=(1.0, 1.0), lanes=lanes)
        controller = MPPIController(problem, cfg, seed=2)
        actions[lanes] = [controller.command(np.array([0.0, 0.0, 0.2, -0.1])) for _ in range(4)]
        assert (controller.backend.noise is None) == lanes  # the one pass keeps no arrays
    np.testing.assert_allclose(actions[True], actions[False], rtol=1e-7, atol=1e-9)


def test_the_user_navigation_task_computes_the_built_in_cost():
    nav = NavigationProblem(1.5)
    user = user_problem(nav)
    user.bind(torch.device("cpu"), torch.float64)
    nav.bind(torch.device("cpu"), torch.float64)
    user.update(bench._nav_obs(bench.paper_costmap()))
    x0 = torch.tensor([0.3, -0.2, 0.4], dtype=torch.float64)
    g = torch.Generator().manual_seed(1)
    rows = torch.rand(400, 250, 2, generator=g, dtype=torch.float64)
    # Each sample turns at its own rate, so that the rollouts fan out into the trees.
    turn = ((rows[:, :1, 1] - 0.5) * 2.0).expand(-1, 250)
    controls = torch.stack((rows[..., 0] * 1.5, turn), -1)
    got = fused.evaluate(user, x0, controls).cost
    want = nav.evaluate(x0, controls).cost
    torch.testing.assert_close(got, want, rtol=1e-9, atol=1e-6)
    assert (want > 1e5).any() and (want < 1e5).any()  # some rollouts hit trees, some do not


@pytest.mark.parametrize(
    ("module", "message"),
    [("no_such_module_xyz", "cannot be imported"), ("logmppi_gym.planning", "lacks"), ("", "")],
)
def test_a_bad_task_module_is_named(module, message):
    with pytest.raises(ValueError, match="module") as info:
        fused.lane_driver(module)
    assert message in str(info.value)


def test_lane_context_needs_lane_kernels():
    with pytest.raises(ValueError, match="lane_context needs lane_kernels"):
        DynamicsProblem("t", 1, 1, 0.1, [-1.0], [1.0], lambda x, u: x, lambda x, u: x[:, 0],
                        lane_context=lambda x0, dtype: (x0,))  # fmt: skip
