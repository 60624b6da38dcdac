import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker

from logmppi_gym import make_agent
from logmppi_gym.envs.cartpole import CartPoleSwingUpEnv
from logmppi_gym.models import CARTPOLE, cartpole

ENV_ID = "logmppi_gym/CartPoleSwingUp-v0"


def simulate(state, steps, force=0.0):
    s = tuple(state)
    out = [s]
    for _ in range(steps):
        s = cartpole.step(*s, force, CARTPOLE)
        out.append(s)
    return np.array(out)


def test_small_angle_period_is_pendulum_period():
    # Cart free to move: the small-angle period of the point-mass cartpole is
    # 2 pi sqrt(l m_c / (g (m_c + m_p))); with a heavy cart it tends to 2 pi sqrt(l / g).
    from dataclasses import replace

    heavy = replace(CARTPOLE, cart_mass=1e6)
    s = (0.0, 0.0, 0.05, 0.0)
    thetas = []
    for _ in range(1000):
        s = cartpole.step(*s, 0.0, heavy)
        thetas.append(s[2])
    thetas = np.array(thetas)
    crossings = np.where((thetas[:-1] > 0) & (thetas[1:] <= 0))[0]
    period = np.mean(np.diff(crossings)) * heavy.dt
    assert period == pytest.approx(2 * math.pi * math.sqrt(1.0 / 9.81), rel=0.01)


def test_energy_is_conserved_without_force():
    traj = simulate((0.0, 0.0, 2.0, 0.0), 600)
    e = cartpole.energy(traj[:, 1], traj[:, 2], traj[:, 3], CARTPOLE, np)
    assert np.max(np.abs(e - e[0])) < 0.05 * abs(e[0])


# Unequal constants, so that a swapped mass, length or gravity shows.
ODD = cartpole.CartPoleParams(cart_mass=1.3, pole_mass=0.7, pole_length=0.8, gravity=9.6, dt=0.02)


def _lagrange_accelerations(theta, theta_dot, force, p):
    """The cart and a point mass at the tip, from the Lagrangian: ``M(theta) q_ddot = f`` with
    ``M = [[m_c + m_p, m_p l cos], [m_p l cos, m_p l^2]]`` and ``f = [F + m_p l thd^2 sin,
    -m_p g l sin]`` (tip at ``(x + l sin, -l cos)``), solved as a linear system."""
    m_c, m_p, length, g = p.cart_mass, p.pole_mass, p.pole_length, p.gravity
    s, c = math.sin(theta), math.cos(theta)
    mass = np.array([[m_c + m_p, m_p * length * c], [m_p * length * c, m_p * length**2]])
    rhs = np.array([force + m_p * length * theta_dot**2 * s, -m_p * g * length * s])
    return np.linalg.solve(mass, rhs)


@pytest.mark.parametrize(("theta", "theta_dot", "force"), [(2.0, 1.5, 3.0), (-0.7, -2.5, -8.0)])
def test_accelerations_match_the_lagrangian(theta, theta_dot, force):
    got = cartpole.accelerations(theta, theta_dot, force, ODD)
    want = _lagrange_accelerations(theta, theta_dot, force, ODD)
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_step_is_one_rk4_step_of_the_lagrangian():
    # One classical Runge-Kutta step of the independent dynamics above, force held.
    def f(q):
        x_ddot, th_ddot = _lagrange_accelerations(q[2], q[3], 4.0, ODD)
        return np.array([q[1], x_ddot, q[3], th_ddot])

    q, h = np.array([0.3, -0.5, 2.0, 1.5]), ODD.dt
    k1 = f(q)
    k2 = f(q + h / 2 * k1)
    k3 = f(q + h / 2 * k2)
    k4 = f(q + h * k3)
    want = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(cartpole.step(*q, 4.0, ODD), want, rtol=1e-12, atol=1e-14)


def test_energy_by_hand():
    # Cart 1/2 m_c xd^2; tip speed^2 = xd^2 + 2 xd l thd cos + l^2 thd^2; height -l cos.
    xd, th, thd = -0.5, 2.0, 1.5
    tip_sq = xd**2 + 2 * xd * 0.8 * thd * math.cos(th) + 0.8**2 * thd**2
    want = 0.5 * 1.3 * xd**2 + 0.5 * 0.7 * tip_sq - 0.7 * 9.6 * 0.8 * math.cos(th)
    assert cartpole.energy(xd, th, thd, ODD) == pytest.approx(want, rel=1e-12)


def test_upright_is_unstable():
    traj = simulate((0.0, 0.0, math.pi - 1e-4, 0.0), 300)
    assert abs(traj[-1, 2] - math.pi) > 0.5


def test_checkers_pass():
    gym_check_env(gym.make(ENV_ID).unwrapped, skip_render_check=True)  # render: conformance
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    env_render_passive_checker(env)
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    sb3_check_env(CartPoleSwingUpEnv(), warn=True)


def test_env_and_model_agree_step_for_step():
    env = CartPoleSwingUpEnv()
    env.reset(options={"state": [0.1, -0.2, 0.5, 1.0]})
    problem = env.planning_problem()
    problem.bind(torch.device("cpu"), torch.float64)
    forces = np.random.default_rng(0).uniform(-10, 10, size=50)
    rollout = problem.evaluate(torch.as_tensor(env.state), torch.as_tensor(forces).view(1, 50, 1))
    for k, f in enumerate(forces):
        env.step(np.array([f], dtype=np.float32))
        np.testing.assert_allclose(
            env.state, rollout.states[0, k + 1].numpy(), rtol=1e-6, atol=1e-6
        )


def test_reward_is_minus_cost_times_dt():
    env = CartPoleSwingUpEnv()
    env.reset()
    _, reward, terminated, truncated, _ = env.step(np.zeros(1, dtype=np.float32))
    assert reward == pytest.approx(-1000 * 4 * 0.02, rel=1e-3)
    assert not terminated and not truncated and isinstance(reward, float)


def test_time_limit_and_track_limit():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    steps = 0
    truncated = False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(np.zeros(1, dtype=np.float32))
        assert not terminated
        steps += 1
    assert steps == 600
    limited = CartPoleSwingUpEnv(track_limit=0.1)
    limited.reset(options={"state": [0.0, 10.0, 0.0, 0.0]})
    assert limited.step(np.zeros(1, dtype=np.float32))[2]


def test_same_seed_same_episode():
    def episode(seed):
        env = gym.make(ENV_ID)
        obs, _ = env.reset(seed=seed, options={"low": -0.1, "high": 0.1})
        agent = make_agent("log-mppi", env, seed=seed, num_samples=64, horizon=30, sg_window=21)
        out = []
        for _ in range(10):
            obs, *_ = env.step(agent.act(obs))
            out.append(obs)
        return np.array(out)

    np.testing.assert_array_equal(episode(3), episode(3))
    assert not np.array_equal(episode(3), episode(4))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"track_limit": -1.0}, "track_limit"), ({"render_mode": "ascii"}, "render_mode")],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CartPoleSwingUpEnv(**kwargs)


def test_bad_action_and_reset_option():
    env = CartPoleSwingUpEnv()
    env.reset()
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(ValueError, match="reset option"):
        env.reset(options={"angle": 1.0})


def test_rgb_render_changes_with_state():
    env = CartPoleSwingUpEnv(render_mode="rgb_array")
    env.reset()
    a = env.render()
    env.reset(options={"state": [1.0, 0.0, 2.0, 0.0]})
    b = env.render()
    assert a.shape == (400, 600, 3) and a.dtype == np.uint8
    assert np.any(a != b)


def test_log_mppi_swings_up_and_holds():
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=0)
    agent = make_agent("log-mppi", env, seed=0, num_samples=300)
    thetas = []
    for _ in range(600):
        obs, *_ = env.step(agent.act(obs))
        thetas.append(obs[2])
    upright_error = np.abs(np.angle(np.exp(1j * (np.array(thetas) - np.pi))))
    assert np.all(upright_error[-100:] < 0.1), upright_error[-100:].max()
    assert abs(obs[0]) < 0.1


@pytest.mark.parametrize(
    ("state", "up"),
    [([0, 0, np.pi, 0], True), ([0.04, 1.0, -np.pi + 0.04, 0], True),
     ([0, 0, 0, 0], False), ([0.06, 0, np.pi, 0], False), ([0, 0, 3 * np.pi + 0.06, 0], False),
     ([0.05, 0, np.pi, 0], False)],  # the bounds are strict: |x| < 0.05
)  # fmt: skip
def test_is_success_says_whether_the_pole_is_up_and_the_cart_centred(state, up):
    env = gym.make("logmppi_gym/CartPoleSwingUp-v0")
    _, info = env.reset(seed=0, options={"state": state})
    assert info["is_success"] is up
    _, _, _, _, info = env.step(np.zeros(1, np.float32))
    assert isinstance(info["is_success"], bool)


def test_tolerance_bounds_are_strict_at_the_exact_bound():
    from logmppi_gym.envs.cartpole.cost import SwingUpTolerance, upright_error

    exact = SwingUpTolerance(x=0.25, theta=abs(upright_error(3.0)))
    assert not exact.holds(0.0, 3.0) and not exact.holds(0.25, math.pi)
    assert exact.holds(0.0, math.pi) and exact.holds(0.2499, 3.0001)
