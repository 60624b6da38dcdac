"""The paper's equations worked by hand: the control cost (Eq. 3), the weights and update
(Eq. 4), the navigation cost (Eq. 12) and the cartpole cost (Eq. 10). Every expected number is
derived here from the formula as the paper writes it, never taken from the code's output."""

import math

import numpy as np
import pytest
import torch

from logmppi_gym.agents import MPPIConfig, MPPIController, fused
from logmppi_gym.agents.fused.sample_kernels import perturb_lanes
from logmppi_gym.envs.cartpole import CartPoleProblem, CartPoleSwingUpEnv
from logmppi_gym.envs.navigation import NavigationProblem
from logmppi_gym.planning import Rollouts

DT = 0.02
U = np.array([[1.0, -2.0], [0.5, 3.0]])  # (N = 2, m = 2)
R = np.array([2.0, 3.0])  # diagonal
NU = 4.0


def _eq3_by_hand(u: np.ndarray, du: np.ndarray) -> float:
    """Eq. 3 for one sample, summed over the horizon with dt: ``(1 - 1/nu)/2 du^T R du +
    u^T R du + 1/2 u^T R u``."""
    a = (1.0 - 1.0 / NU) / 2.0
    total = 0.0
    for k in range(u.shape[0]):
        quad = sum(R[j] * du[k, j] ** 2 for j in range(2))
        cross = sum(u[k, j] * R[j] * du[k, j] for j in range(2))
        own = 0.5 * sum(R[j] * u[k, j] ** 2 for j in range(2))
        total += a * quad + cross + own
    return total * DT


def test_eq3_worked_example():
    du = np.array([[0.1, 0.2], [-0.3, 0.4]])
    # Step 0: 0.375 * 0.14 + (0.2 - 1.2) + 7 = 6.0525; step 1: 0.375 * 0.66 + 3.3 + 13.75 =
    # 17.2975; times dt: 0.467.
    assert _eq3_by_hand(U, du) == pytest.approx(0.467, abs=1e-12)


class _FixedCosts:
    """A problem whose state costs are given: the controller's own arithmetic is what is
    tested."""

    name, state_dim, control_dim, dt = "toy", 1, 2, DT
    control_low, control_high = np.array([-10.0, -10.0]), np.array([10.0, 10.0])

    def __init__(self, costs):
        self.costs = torch.tensor(costs, dtype=torch.float64)

    def bind(self, device, dtype):
        pass

    def update(self, obs):
        return torch.zeros(1, dtype=torch.float64)

    def evaluate(self, x0, controls):
        return Rollouts(cost=self.costs.clone(), states=torch.zeros(controls.shape[0], 3, 1))


def _controller(fused: bool) -> MPPIController:
    cfg = MPPIConfig(num_samples=3, horizon=2, lambda_=0.5, noise_sigma=(0.04, 0.09), nu=NU,
                     control_cost_R=tuple(R), sg_window=None, noise_free_sample=False,
                     num_plot_rollouts=3, fused_kernels=fused, dtype="float64")  # fmt: skip
    c = MPPIController(_FixedCosts([1.0, 2.0, 4.0]), cfg, seed=3)
    c.U.copy_(torch.as_tensor(U))
    return c


def _toy(costs=(1.0, 2.0, 4.0), seed=0, **settings) -> MPPIController:
    """A controller of three samples over two steps on given state costs, no smoothing."""
    cfg = {"num_samples": 3, "horizon": 2, "sg_window": None, "num_plot_rollouts": 3} | settings
    return MPPIController(_FixedCosts(list(costs)), MPPIConfig(**cfg), seed=seed)


@pytest.mark.parametrize("fused", [False, True])
def test_eq3_and_eq4_in_the_controller(fused):
    """Three samples: S = state cost + Eq. 3; w = exp(-(S - min S) / lambda) / sum;
    U <- U + sum_m w_m du_m (no smoothing; the bounds are far)."""
    c = _controller(fused)
    c.optimize(torch.zeros(1, dtype=torch.float64))
    noise = c.backend.noise.numpy()
    du = noise if not fused else noise.reshape(2, 2, 3).transpose(2, 0, 1)  # (M, N, m)
    assert np.abs(du).max() > 0.01  # real draws
    state = np.array([1.0, 2.0, 4.0])
    total = state + np.array([_eq3_by_hand(U, du[i]) for i in range(3)])
    e = np.array([math.exp(-(s - total.min()) / 0.5) for s in total])
    w = e / e.sum()
    assert c.plan.min_cost == pytest.approx(total.min(), rel=1e-12)
    expected = U + sum(w[i] * du[i] for i in range(3))
    np.testing.assert_allclose(c.U.numpy(), expected, rtol=1e-9, atol=1e-12)
    assert c.plan.ess == pytest.approx(1.0 / np.sum(w**2), rel=1e-9)


def test_eq3_in_the_kernels_lane_arithmetic():
    """The fused path's per-lane cost ``(r_quad e + R u) e`` plus the constant
    ``1/2 u^T R u``, with the controller's own r_quad, is Eq. 3."""
    c = _controller(True)
    *_, r_diag, r_quad = c.backend.constants
    du = np.array([[0.1, 0.2], [-0.3, 0.4]])
    nominal = U.reshape(-1)
    acc = np.zeros(1)
    big = np.full(2, 1e9)
    for row in range(4):
        z = np.array([du.reshape(-1)[row]])
        perturb_lanes(z, row, 1, 1, nominal, np.ones(2), -big, big, -big, big, r_diag, r_quad,
                      False, False, np.empty(1), np.empty(1), acc)  # fmt: skip
    constant = 0.5 * float(np.sum(U * U * R))
    assert (acc[0] + constant) * DT == pytest.approx(0.467, rel=1e-12)


def _nav_obs(pose, goal, data=None):
    data = np.zeros((40, 40), np.uint8) if data is None else data
    return {"pose": np.array(pose), "goal": np.array(goal), "costmap": data[None],
            "costmap_origin": np.array([-1.0, -1.0]),
            "costmap_resolution": np.array([0.05])}  # fmt: skip


def _nav_by_hand(pose, controls, goal_xy, target, q_xy, q_th, crashes=0):
    """Eq. 12: Euler poses, ``dt sum_k [q_xy |p_k - g|^2 + q_th (th_k - target)^2] +
    1e7 dt * (colliding steps)``."""
    x, y, th = pose
    total = 0.0
    for v, w in controls:
        x, y, th = x + DT * v * math.cos(th), y + DT * v * math.sin(th), th + DT * w
        err = (th - target + math.pi) % (2 * math.pi) - math.pi
        total += q_xy * ((x - goal_xy[0]) ** 2 + (y - goal_xy[1]) ** 2) + q_th * err**2
    return DT * total + 1e7 * DT * crashes


@pytest.mark.parametrize("use_kernel", [True, False])
@pytest.mark.parametrize(
    ("v_des", "pose", "q"),
    [
        (1.5, (0.0, 0.01, 0.0), (2.5, 2.0)),  # far: heading target = own heading (0)
        (1.5, (0.8, 0.01, 0.0), (2.5, 2.0)),  # within 0.4 m: the goal's yaw (0.5)
        (1.0, (0.0, 0.01, 0.0), (5.0, 2.0)),  # v_des <= 1: Q = Diag(5, 5, 2)
    ],
)
def test_eq12_navigation_cost(use_kernel, v_des, pose, q):
    p = NavigationProblem(v_des, use_kernel=use_kernel)
    goal = (1.0, 0.01, 0.5)
    x0 = p.update(_nav_obs(pose, goal))
    target = 0.5 if math.hypot(goal[0] - pose[0], goal[1] - pose[1]) <= 0.4 else pose[2]
    controls = [(1.0, 0.5), (0.8, -1.0)]
    got = fused.evaluate(p, x0, torch.tensor([controls], dtype=torch.float32)).cost
    expected = _nav_by_hand(pose, controls, goal[:2], target, *q)
    assert float(got[0]) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("use_kernel", [True, False])
def test_eq12_counts_each_colliding_step(use_kernel):
    """Two steps at 1.5 m/s from x = -0.02: the point ahead (0.22 m) is at x = 0.23 after step
    1 (cell 24) and 0.26 after step 2 (cell 25, lethal): one colliding step."""
    data = np.zeros((40, 40), np.uint8)
    data[20, 25] = 254  # y in [0, 0.05), x in [0.25, 0.30)
    p = NavigationProblem(1.5, use_kernel=use_kernel)
    pose, goal = (-0.02, 0.01, 0.0), (5.0, 0.01, 0.0)
    x0 = p.update(_nav_obs(pose, goal, data))
    controls = [(1.5, 0.0), (1.5, 0.0)]
    got = fused.evaluate(p, x0, torch.tensor([controls], dtype=torch.float32)).cost
    expected = _nav_by_hand(pose, controls, goal[:2], 0.0, 2.5, 2.0, crashes=1)
    assert float(got[0]) == pytest.approx(expected, rel=1e-6)


STATE = (0.3, -0.5, 2.0, 1.5)  # x, x_dot, theta, theta_dot: every term of Eq. 10 non-zero


def _eq10_by_hand(x, x_dot, theta, theta_dot):
    """``10 x^2 + 1000 (1 + cos theta)^2 + 2 theta_dot^2 + 2 x_dot^2`` (Sec. IV-A1)."""
    return 10 * x**2 + 1000 * (1 + math.cos(theta)) ** 2 + 2 * theta_dot**2 + 2 * x_dot**2


def test_eq10_worked_example():
    # 0.9 + 1000 (1 + cos 2)^2 + 4.5 + 0.5
    assert _eq10_by_hand(*STATE) == pytest.approx(
        0.9 + 1000 * (1 - 0.4161468365471424) ** 2 + 4.5 + 0.5, rel=1e-12
    )


def test_eq10_reward_of_the_env_and_cost_of_the_kernel():
    env = CartPoleSwingUpEnv()
    env.reset(seed=0, options={"state": STATE})
    _, reward, *_ = env.step(np.array([3.0], dtype=np.float32))
    s = env.unwrapped.state  # the state after the step, float64
    assert reward == pytest.approx(-_eq10_by_hand(*s) * DT, rel=1e-9)
    p = CartPoleProblem()
    controls = torch.tensor([[[3.0], [-2.0]]], dtype=torch.float64)
    x0 = torch.tensor(STATE, dtype=torch.float64)
    states = p.evaluate(x0, controls).states[0]
    expected = DT * sum(_eq10_by_hand(*states[k].tolist()) for k in (1, 2))
    assert float(p.evaluate(x0, controls).cost[0]) == pytest.approx(expected, rel=1e-9)
    assert float(fused.evaluate(p, x0, controls).cost[0]) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("xp", [math, torch])
def test_eq10_with_distinct_weights(xp):
    # The paper's weights repeat 2 for both velocities, which would hide a swapped pair.
    from logmppi_gym.envs.cartpole.cost import SwingUpCost

    x, x_dot, theta, theta_dot = STATE
    cost = SwingUpCost(w_x=1.0, w_theta=3.0, w_theta_dot=5.0, w_x_dot=7.0)
    want = 1 * x**2 + 3 * (1 + math.cos(theta)) ** 2 + 5 * theta_dot**2 + 7 * x_dot**2
    args = [xp.tensor(v, dtype=torch.float64) for v in STATE] if xp is torch else list(STATE)
    assert float(cost(args[0], args[1], args[2], args[3], xp=xp)) == pytest.approx(want, rel=1e-12)


def test_eq11_unicycle_by_hand():
    # Eq. 11, explicit Euler: the heading of step k moves the robot in step k.
    from logmppi_gym.models import unicycle

    dt, pose = 0.1, (1.0, 2.0, 0.5)
    controls = [(1.0, 0.4), (2.0, -1.0)]
    want = [pose]
    for v, w in controls:
        x, y, th = want[-1]
        want.append((x + dt * v * math.cos(th), y + dt * v * math.sin(th), th + dt * w))
    # The second pose by hand: heading 0.5 + 0.04 = 0.54 for the second step.
    assert want[2][2] == pytest.approx(0.5 + 0.04 - 0.1)
    assert want[2][0] == pytest.approx(1.0 + 0.1 * math.cos(0.5) + 0.2 * math.cos(0.54))
    got = unicycle.rollout(
        torch.tensor(pose, dtype=torch.float64), torch.tensor([controls], dtype=torch.float64), dt
    )[0]
    np.testing.assert_allclose(got.numpy(), np.array(want), rtol=1e-12)
    stepped = [pose]
    for v, w in controls:
        stepped.append(unicycle.step(*stepped[-1], v, w, dt))
    np.testing.assert_allclose(np.array(stepped), np.array(want), rtol=1e-12)


def test_default_constants_are_the_papers_and_the_cited_codes():
    # Each default names its source in the code; a changed default changes every result.
    from logmppi_gym.envs.cartpole.cost import SwingUpCost, SwingUpTolerance
    from logmppi_gym.envs.navigation.problem import NavigationCost
    from logmppi_gym.models.cartpole import CartPoleParams
    from logmppi_gym.models.unicycle import DiffDriveParams

    cart = CartPoleParams()
    assert (cart.cart_mass, cart.pole_mass, cart.pole_length, cart.gravity) == (1, 1, 1, 9.81)
    assert (cart.max_force, cart.dt) == (10.0, 0.02)
    assert cart.constants == (1.0, 1.0, 1.0, 9.81, 0.02)
    assert SwingUpCost().weights == (10.0, 1000.0, 2.0, 2.0)  # Eq. 10
    assert (SwingUpTolerance().x, SwingUpTolerance().theta) == (0.05, 0.05)
    robot = DiffDriveParams()
    assert (robot.v_max, robot.w_max, robot.footprint_radius, robot.dt) == (2.0, 1.5, 0.22, 0.02)
    assert robot.allow_reverse is True
    cost = NavigationCost()
    assert (cost.collision_cost, cost.heading_switch_distance) == (1e7, 0.4)
    assert cost.unknown_is_obstacle is False
    assert NavigationCost.state_weights(1.0) == (5.0, 5.0, 2.0)  # Sec. IV-B1, v_des <= 1
    assert cost.state_weights(0.5) == (5.0, 5.0, 2.0)  # also from an instance
    assert NavigationCost.state_weights(1.01) == (2.5, 2.5, 2.0)


@pytest.mark.parametrize("sigma", [(0.04, 0.09), ((0.04, 0.0), (0.0, 0.09))])
def test_nln_controller_takes_variances_as_a_vector_or_a_diagonal(sigma):
    # Sec. III-C: du_n ~ N(0, Sigma_u) with Sigma_u's diagonal as the normal factor's variances.
    c = _toy(sampler="nln", noise_sigma=sigma)
    np.testing.assert_allclose(c.sampler.std_n, [0.2, 0.3])


@pytest.mark.parametrize("sigma", [(0.04, 0.0), (((0.04,),),)])
def test_nln_controller_rejects_a_zero_or_misshapen_variance(sigma):
    with pytest.raises(ValueError, match=r"noise_sigma for sampler='nln' must be positive"):
        _toy(sampler="nln", noise_sigma=sigma)


def test_eq4_update_then_smoothing_then_the_shift():
    """Algorithm 1 of the paper: U + sum_m w_m du_m, smoothed by Savitzky-Golay (scipy's
    filter, mirror mode, as the oracle), then u0 is applied and U shifted with a 0 at the end."""
    import scipy.signal

    cfg = MPPIConfig(num_samples=3, horizon=5, lambda_=0.5, noise_sigma=(0.04, 0.09), nu=NU,
                     control_cost_R=tuple(R), sg_window=3, sg_order=1, noise_free_sample=False,
                     num_plot_rollouts=3, fused_kernels=False, dtype="float64")  # fmt: skip
    c = MPPIController(_FixedCosts([1.0, 2.0, 4.0]), cfg, seed=3)
    assert c.config is cfg and c.plan is None
    u0 = np.linspace(-1.0, 1.0, 10).reshape(5, 2)
    c.U.copy_(torch.as_tensor(u0))
    first = c.command({})
    du = c.backend.noise.numpy()  # (M, N, m)
    total = np.array([1.0, 2.0, 4.0]) + [_eq3_by_hand(u0, du[i]) for i in range(3)]
    w = np.exp(-(total - total.min()) / 0.5)
    w /= w.sum()
    updated = u0 + np.einsum("m,mnk->nk", w, du)
    smoothed = scipy.signal.savgol_filter(updated, 3, 1, axis=0, mode="mirror")
    np.testing.assert_allclose(first, smoothed[0], rtol=1e-9)
    np.testing.assert_allclose(c.U.numpy(), np.vstack([smoothed[1:], [0.0, 0.0]]), rtol=1e-9)
    c.reset()
    assert c.plan is None and not c.U.any()


def test_eq3_with_a_full_control_cost_matrix():
    # A non-diagonal R takes the torch backend's matrix products: Eq. 3 with e^T R e, u^T R e.
    full = np.array([[2.0, 0.5], [0.5, 3.0]])
    c = _toy(seed=3, lambda_=0.5, noise_sigma=(0.04, 0.09), nu=NU, noise_free_sample=False,
             control_cost_R=tuple(map(tuple, full)), dtype="float64")  # fmt: skip
    np.testing.assert_array_equal(c.R, full)
    c.U.copy_(torch.as_tensor(U))
    c.optimize(torch.zeros(1, dtype=torch.float64))
    du = c.backend.noise.numpy()
    a = (1.0 - 1.0 / NU) / 2.0
    control = [DT * sum(a * e @ full @ e + u @ full @ e + 0.5 * u @ full @ u
                        for u, e in zip(U, du[i], strict=True)) for i in range(3)]  # fmt: skip
    assert c.plan.min_cost == pytest.approx(min(np.add([1.0, 2.0, 4.0], control)), rel=1e-12)


@pytest.mark.parametrize(
    ("r", "message"),
    [
        (((1.0, 0.5), (0.0, 1.0)), r"^control_cost_R must be symmetric positive semi-definite"),
        (((1.0, 0.0), (0.0, -1.0)), r"^control_cost_R must be symmetric positive semi-definite"),
        ((np.nan, 1.0), r"^control_cost_R must be finite"),
    ],
)
def test_control_cost_matrix_rejections(r, message):
    with pytest.raises(ValueError, match=message):
        _toy(control_cost_R=r)


def test_plan_times_the_iteration_and_shows_the_best_sample(monkeypatch):
    import logmppi_gym.agents.controller as controller_module

    clock = iter([10.0, 10.25])  # the iteration's start and the plan's time stamp [s]

    class _Clock:
        @staticmethod
        def perf_counter():
            return next(clock)

    monkeypatch.setattr(controller_module, "time", _Clock)
    c = _toy((4.0, 1.0, 2.0), num_plot_rollouts=1)
    c.optimize(torch.zeros(1))
    assert c.plan.iteration_ms == pytest.approx(250.0)
    # One plotted rollout: the best sample's.
    assert float(c.plan.sample_costs_t[0]) == pytest.approx(c.plan.min_cost)


def test_plan_without_plotted_rollouts():
    c = _toy((4.0, 1.0, 2.0), num_plot_rollouts=0)
    c.optimize(torch.zeros(1))
    assert c.plan.sample_costs_t.numel() == 0
