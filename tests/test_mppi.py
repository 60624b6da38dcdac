import dataclasses

import numpy as np
import pytest
import torch
from conftest import DEVICES, point_mass_problem
from hypothesis import example, given, settings
from hypothesis import strategies as st

from logmppi_gym.agents import MPPIConfig, MPPIController, importance_weights
from logmppi_gym.planning import DynamicsProblem, Rollouts


def small_config(**kw) -> MPPIConfig:
    base = {
        "num_samples": 256,
        "horizon": 20,
        "lambda_": 0.1,
        "noise_sigma": 0.3,
        "sg_window": None,
        "nu": 1000.0,
    }
    return MPPIConfig(**{**base, **kw})


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("sampler", ["gaussian", "nln"])
def test_drives_point_mass_to_goal(device, sampler):
    problem = point_mass_problem(goal=(1.0, -0.5))
    noise = 0.3 if sampler == "gaussian" else 0.05
    ctrl = MPPIController(
        problem, small_config(sampler=sampler, noise_sigma=noise, device=device), seed=0
    )
    x = np.zeros(2)
    for _ in range(80):
        u = ctrl.command(x)
        assert np.all(np.abs(u) <= 1.0 + 1e-6)
        x = x + problem.dt * u
    assert np.linalg.norm(x - [1.0, -0.5]) < 0.05


class FixedCosts:
    """A problem whose rollout costs are given, to test the weighting alone."""

    name, state_dim, control_dim, dt = "fixed", 1, 1, 1.0
    control_low, control_high = np.array([-1.0]), np.array([1.0])

    def __init__(self, costs):
        self.costs = torch.as_tensor(costs, dtype=torch.float32)

    def bind(self, device, dtype):
        self.costs = self.costs.to(device)

    def update(self, obs):
        return torch.zeros(1, device=self.costs.device)

    def evaluate(self, x0, controls):
        states = torch.zeros(controls.shape[0], controls.shape[1] + 1, 1, device=controls.device)
        return Rollouts(cost=self.costs.clone(), states=states)


def test_tiny_lambda_picks_the_best_sample():
    m = 64
    costs = torch.arange(m, 0, -1, dtype=torch.float32) * 10.0  # best: the last sample
    ctrl = MPPIController(
        FixedCosts(costs),
        small_config(
            num_samples=m,
            horizon=5,
            lambda_=1e-6,
            nu=1.0,
            control_cost_R=0.0,
            noise_sigma=0.1,
            noise_free_sample=False,
            fused_kernels=False,
        ),
        seed=1,
    )
    ctrl.optimize(torch.zeros(1))
    best_noise = ctrl.backend.noise[m - 1].clamp(-1, 1)
    torch.testing.assert_close(ctrl.U, best_noise)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize(
    "costs",
    [
        np.full(32, 1e38),
        np.full(32, np.inf),
        np.full(32, np.nan),
        np.r_[np.full(31, np.nan), 5.0],
        np.r_[-1e38, np.full(31, 1e38)],
    ],
)
def test_all_colliding_or_broken_costs_give_finite_in_bound_controls(costs, device):
    cfg = small_config(num_samples=32, horizon=5, noise_sigma=4.0, device=device)
    ctrl = MPPIController(FixedCosts(costs), cfg, seed=2)
    u = ctrl.optimize(torch.zeros(1, device=device))
    assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= 1.0)
    assert np.isfinite(ctrl.plan.ess) and 1.0 <= ctrl.plan.ess <= 32.0


ANY_COSTS = st.lists(
    st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=1, max_size=50
)


@settings(max_examples=50, deadline=None)
@given(costs=ANY_COSTS, lam=st.floats(1e-30, 1e30))
def test_weights_never_overflow_or_nan(costs, lam):
    w = importance_weights(torch.tensor(costs, dtype=torch.float32), lam)
    assert torch.all(torch.isfinite(w)) and torch.all(w >= 0)
    assert float(w.sum()) == pytest.approx(1.0)


@settings(max_examples=60, deadline=None)
@given(costs=ANY_COSTS, lam=st.floats(1e-6, 1e6))
@example(costs=[0.0, 650.0], lam=1.0)  # a weight of e^-650: under the kernels' floor
def test_numba_weights_match_the_torch_weights(costs, lam):
    from logmppi_gym.agents.fused.sample_kernels import WEIGHT_FLOOR
    from logmppi_gym.agents.kernels import importance_weights_into

    c = np.array(costs, np.float32)
    out = np.empty(c.size)
    ess, best = importance_weights_into(c, lam, out)
    ref = importance_weights(torch.from_numpy(c), lam).numpy()
    # The kernels set weights under exp(WEIGHT_FLOOR) to 0; torch keeps them.
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=np.exp(WEIGHT_FLOOR))
    assert ref[best] == ref.max()  # the best sample (one of them, on ties)
    assert ess == pytest.approx(1.0 / np.sum(ref**2), rel=1e-12)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("sampler", ["gaussian", "nln"])
def test_same_seed_same_actions(sampler, device):
    def run(seed):
        cfg = small_config(sampler=sampler, noise_sigma=0.05, device=device)
        ctrl = MPPIController(point_mass_problem(), cfg, seed=seed)
        return np.array([ctrl.command(np.array([0.1 * k, 0.0])) for k in range(5)])

    np.testing.assert_array_equal(run(7), run(7))
    assert not np.array_equal(run(7), run(8))


@pytest.mark.parametrize("sampler", ["gaussian", "nln"])
@pytest.mark.parametrize("clip", [False, True])
def test_fused_kernel_matches_reference(sampler, clip):
    """Same noise, same controls: the numba pass and the torch reference agree."""

    def run(fused):
        cfg = small_config(
            sampler=sampler,
            noise_sigma=0.2,
            clip_perturbation=clip,
            fused_kernels=fused,
            dtype="float64",
            sg_window=11,
            sg_order=3,
        )
        ctrl = MPPIController(point_mass_problem(bound=0.3), cfg, seed=11)
        out = [ctrl.command(np.array([0.05 * k, -0.02 * k])) for k in range(6)]
        return np.array(out), ctrl.plan.sample_costs

    (u_fast, c_fast), (u_ref, c_ref) = run(True), run(False)
    np.testing.assert_allclose(u_fast, u_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(c_fast, c_ref, rtol=1e-9)


def test_noise_free_sample_is_the_nominal_sequence():
    problem = point_mass_problem()
    ctrl = MPPIController(problem, small_config(num_plot_rollouts=0), seed=0)
    ctrl.U.fill_(0.25)
    du, v, _ = ctrl.backend.perturb(ctrl.U, ctrl.noise)
    assert torch.all(du[0] == 0) and torch.all(v[0] == 0.25)
    assert torch.any(du[1] != 0)


def test_plan_exposes_diagnostics(point_mass):
    ctrl = MPPIController(point_mass, small_config(num_plot_rollouts=16), seed=0)
    ctrl.command(np.zeros(2))
    plan = ctrl.plan
    assert plan.sample_states.shape == (16, 21, 2)
    assert plan.sample_costs.shape == plan.sample_weights.shape == (16,)
    assert plan.sample_weights[0] == plan.sample_weights.max()  # the best goes first
    assert plan.nominal_states.shape == (21, 2) and plan.nominal_controls.shape == (20, 2)
    assert 1.0 <= plan.ess <= 256 and plan.iteration_ms > 0


def test_shift_warm_starts():
    ctrl = MPPIController(point_mass_problem(), small_config(), seed=0)
    ctrl.U.copy_(torch.arange(40, dtype=torch.float32).view(20, 2) / 100)
    ctrl.shift()
    assert ctrl.U[0].tolist() == pytest.approx([0.02, 0.03])
    assert ctrl.U[-1].tolist() == [0.0, 0.0]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("lambda_", 0.0),
        ("lambda_", -1.0),
        ("lambda_", float("nan")),
        ("num_samples", 0),
        ("horizon", 2.5),
        ("sampler", "cauchy"),
        ("nu", 0.5),
        ("sg_window", 50),
        ("sg_window", 51),
        ("sg_order", 11),
        ("dtype", "float16"),
        ("device", "tpu:7"),
        ("kernel_team", 1),
        ("fused_kernels", "yes"),
        ("noise_free_sample", None),
    ],
)
def test_bad_config_names_the_parameter(field, value):
    with pytest.raises(ValueError, match=field):
        small_config(**{"sg_window": 11, "sg_order": 3, field: value})


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"noise_sigma": [[0.1, 0.0, 0.0]]}, "noise_sigma"),
        ({"noise_sigma": [0.1, 0.2, 0.3]}, "noise_sigma"),
        ({"control_cost_R": [1.0, 2.0, 3.0]}, "control_cost_R"),
        ({"control_cost_R": [[1, 2], [3, 4]]}, "control_cost_R"),
        ({"sampler": "nln", "noise_sigma": [[0.1, 0.05], [0.05, 0.1]]}, "noise_sigma"),
        ({"sampler": "nln", "noise_sigma": -0.1}, "noise_sigma"),
        ({"nln_mu_ln": [1.0, 1.0]}, "nln_"),
        ({"sampler": "nln", "nln_mu_ln": [1.0, 1.0]}, "nln_"),
    ],
)
def test_bad_shapes_name_the_parameter(kw, match):
    with pytest.raises(ValueError, match=match):
        MPPIController(point_mass_problem(), small_config(**kw))


def test_explicit_nln_parameters_are_used():
    cfg = small_config(
        sampler="nln", noise_sigma=0.01, nln_mu_ln=[0.5, 0.5], nln_sigma_ln_sq=[0.1, 0.2]
    )
    ctrl = MPPIController(point_mass_problem(), cfg)
    expected = 0.01 * np.exp(2 * 0.5 + 2 * np.array([0.1, 0.2]))
    assert np.diag(ctrl.noise_covariance) == pytest.approx(expected)


def test_control_cost_rule_follows_lambda():
    ctrl = MPPIController(point_mass_problem(), small_config(lambda_=0.4, noise_sigma=[0.04, 0.09]))
    assert np.diag(ctrl.R) == pytest.approx([0.4 / 0.2, 0.4 / 0.3])


def test_user_problem_plugs_in_without_subclassing():
    problem = DynamicsProblem(
        "scalar",
        1,
        1,
        0.1,
        [-2.0],
        [2.0],
        dynamics=lambda x, u: x + 0.1 * u,
        running_cost=lambda x, u: (x[:, 0] - 1.0) ** 2,
    )
    ctrl = MPPIController(problem, dataclasses.replace(small_config(noise_sigma=0.5)), seed=0)
    x = np.zeros(1)
    for _ in range(60):
        x = x + 0.1 * ctrl.command(x)
    assert abs(x[0] - 1.0) < 0.05


def _scalar_problem(batch_cost, dynamics=None, running_cost=None, terminal_cost=None):
    return DynamicsProblem(
        "scalar", 1, 1, 0.1, [-2.0], [2.0],
        dynamics=dynamics or (lambda x, u: x + 0.1 * u),
        running_cost=running_cost or (lambda x, u: (x[:, 0] - 1.0) ** 2 + u[:, 0] ** 2),
        terminal_cost=terminal_cost, batch_cost=batch_cost,
    )  # fmt: skip


@pytest.mark.parametrize("batch_cost", [True, False])
def test_dynamics_problem_cost_is_the_sum_along_the_rollout(batch_cost):
    problem = _scalar_problem(batch_cost, terminal_cost=lambda x: 5.0 * x[:, 0])
    controls = torch.tensor([[[1.0], [2.0]], [[-1.0], [0.0]]])
    rollouts = problem.evaluate(torch.tensor([0.5]), controls)
    # Sample 0: x = 0.6, 0.8; sample 1: x = 0.4, 0.4 (the cost reads x_{k+1} with u_k).
    expected = [
        0.1 * ((0.6 - 1) ** 2 + 1 + (0.8 - 1) ** 2 + 4) + 5 * 0.8,
        0.1 * ((0.4 - 1) ** 2 + 1 + (0.4 - 1) ** 2 + 0) + 5 * 0.4,
    ]
    assert rollouts.cost.tolist() == pytest.approx(expected, rel=1e-6)
    expected_states = torch.tensor([[0.5, 0.6, 0.8], [0.5, 0.4, 0.4]])
    torch.testing.assert_close(rollouts.states[:, :, 0], expected_states)


@pytest.mark.parametrize("batch_cost", [True, False])
@pytest.mark.parametrize(
    ("function", "kwargs"),
    [
        ("dynamics", {"dynamics": lambda x, u: x[:, 0]}),
        ("running_cost", {"running_cost": lambda x, u: x}),
        ("running_cost", {"running_cost": lambda x, u: x.sum()}),
        ("terminal_cost", {"terminal_cost": lambda x: 3.0}),
    ],
)
def test_dynamics_problem_names_the_user_function_of_the_wrong_shape(batch_cost, function, kwargs):
    problem = _scalar_problem(batch_cost, **kwargs)
    with pytest.raises(ValueError, match=f"{function} must return a tensor of shape"):
        problem.evaluate(torch.tensor([0.0]), torch.zeros(4, 3, 1))


@pytest.mark.parametrize("batch_cost", [True, False])
def test_dynamics_writing_into_its_input_keeps_the_states(batch_cost):
    def in_place(x, u):
        x.add_(0.1 * u)
        return x

    controls = torch.tensor([[[1.0], [2.0]], [[-1.0], [0.0]]])
    x0 = torch.tensor([0.5])
    pure = _scalar_problem(batch_cost).evaluate(x0, controls)
    rollouts = _scalar_problem(batch_cost, dynamics=in_place).evaluate(x0, controls)
    torch.testing.assert_close(rollouts.cost, pure.cost)
    torch.testing.assert_close(rollouts.states, pure.states)
    assert x0.tolist() == [0.5]
