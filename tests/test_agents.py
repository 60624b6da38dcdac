import math

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv

from logmppi_gym import ENV_IDS, make_agent
from logmppi_gym.agents import PRESETS, Agent, MPPIAgent

CARTPOLE = "logmppi_gym/CartPoleSwingUp-v0"
FAST = {"num_samples": 64, "horizon": 25, "sg_window": 11}


def test_every_env_id_is_registered():
    for env_id in ENV_IDS:
        assert env_id in gym.registry


@pytest.mark.parametrize("name", ["mppi", "log-mppi"])
def test_make_agent_uses_the_preset(name):
    agent = make_agent(name, gym.make(CARTPOLE))
    assert isinstance(agent, MPPIAgent) and isinstance(agent, Agent)
    preset = PRESETS[("cartpole-swingup", name)]
    assert agent.config.num_samples == preset["num_samples"] == 1000
    assert agent.config.horizon == 100
    assert agent.controller.noise_covariance[0, 0] == pytest.approx(0.283, abs=5e-4)
    # R = lambda/2 Sigma^(-1/2) with each scheme's own Sigma: Sigma_n = 0.0225 for log-MPPI
    # (0.233, the Fig. 5 footnote's value), Sigma_u = 0.283 for MPPI.
    sigma = {"log-mppi": 0.0225, "mppi": 0.283}[name]
    assert agent.controller.R[0, 0] == pytest.approx(0.07 / 2 / math.sqrt(sigma), rel=1e-6)


def test_make_agent_overrides_and_errors():
    env = gym.make(CARTPOLE)
    agent = make_agent("mppi", env, num_samples=10, lambda_=0.5)
    assert agent.config.num_samples == 10 and agent.config.lambda_ == 0.5
    with pytest.raises(ValueError, match="num_sample"):
        make_agent("mppi", env, num_sample=10)
    with pytest.raises(ValueError, match="agent name"):
        make_agent("ilqr", env)
    with pytest.raises(ValueError, match="planning_problem"):
        make_agent("mppi", gym.make("Pendulum-v1"))


def test_evaluate_policy_runs_with_an_mppi_agent():
    env = gym.make(CARTPOLE, max_episode_steps=20)
    agent = make_agent("log-mppi", env, seed=0, **FAST)
    mean, _ = evaluate_policy(agent, env, n_eval_episodes=2, warn=False)
    assert np.isfinite(mean) and mean < 0


def test_predict_batches_over_vec_envs():
    venv = DummyVecEnv([lambda: gym.make(CARTPOLE) for _ in range(3)])
    obs = venv.reset()
    agent = make_agent("mppi", venv.envs[0], seed=0, **FAST)
    actions, state = agent.predict(obs, episode_start=np.ones(3, dtype=bool))
    assert actions.shape == (3, 1) and state is None
    single, _ = agent.predict(obs[0])
    assert single.shape == (1,)
    with pytest.raises(ValueError, match="observation of shape"):
        agent.predict(np.zeros(7))


NAV = "logmppi_gym/ClutteredNav-v0"
NAV_SMALL = {"world_size": 10.0, "obstacle_spacing": 3.0}


@pytest.mark.parametrize("scheme", ["mppi", "log-mppi"])
def test_batched_predict_matches_seeded_single_env_agents_step_for_step(scheme):
    """Each env of a batch gets its own warm start and noise position, so it acts exactly as a
    single agent with the batch agent's seed would, and ``episode_start`` resets only it."""
    venv = DummyVecEnv([lambda: gym.make(NAV, **NAV_SMALL) for _ in range(2)])
    venv.seed(3)  # env i: world seed 3 + i
    obs = venv.reset()
    batched = make_agent(scheme, venv.envs[0], seed=0, **FAST)
    singles, single_obs = [], []
    for i in range(2):
        env = gym.make(NAV, **NAV_SMALL)
        single_obs.append(env.reset(seed=3 + i)[0])
        singles.append((env, make_agent(scheme, env, seed=0, **FAST)))
    starts = np.ones(2, dtype=bool)
    for step in range(12):
        if step == 8:
            starts = np.array([True, False])  # env 0 forgets its warm start, env 1 keeps it
        actions, _ = batched.predict(obs, episode_start=starts)
        for i, (env, agent) in enumerate(singles):
            action, _ = agent.predict(single_obs[i], episode_start=np.array([starts[i]]))
            np.testing.assert_array_equal(actions[i], action)
            single_obs[i] = env.step(action)[0]
        obs, _, dones, _ = venv.step(actions)
        assert not dones.any()
        starts = np.zeros(2, dtype=bool)
    assert not np.array_equal(actions[0], actions[1])  # two worlds, two plans


class _ConstantPolicy:
    """An agent without a plan (as an RL policy is): ``play`` times its ``act``."""

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)
        self.calls = 0

    def reset(self, seed=None):
        pass

    def act(self, obs):
        self.calls += 1
        return self.action

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.action, state


@pytest.mark.parametrize("agent_kind", ["policy", "mppi"])
def test_play_steps_one_episode_to_its_end(agent_kind):
    from logmppi_gym.evaluation.episode import play

    env = gym.make(CARTPOLE, max_episode_steps=30)
    obs, _ = env.reset(seed=3)
    if agent_kind == "policy":
        agent = _ConstantPolicy([1.0])
    else:
        agent = make_agent("mppi", env, seed=3, **FAST)
    steps = list(play(env, agent, obs))
    assert len(steps) == 30
    assert [s.truncated for s in steps] == [False] * 29 + [True]
    assert not any(s.terminated for s in steps)
    assert all(s.controller_ms > 0 for s in steps)
    if agent_kind == "mppi":
        assert steps[-1].controller_ms == agent.plan.iteration_ms
    else:
        assert agent.calls == 30 and np.all(steps[0].action == 1.0)


def test_an_observation_from_another_env_names_both():
    nav = gym.make("logmppi_gym/ClutteredNav-v0", world_size=10.0, obstacle_spacing=3.0)
    cart = gym.make("logmppi_gym/CartPoleSwingUp-v0")
    agent = make_agent("mppi", nav, seed=0, num_samples=16, horizon=20, sg_window=None)
    cart_obs, _ = cart.reset(seed=0)
    with pytest.raises(ValueError, match=r"task 'navigation'.*an array of shape \(4,\)"):
        agent.act(cart_obs)
    nav_obs, _ = nav.reset(seed=0)
    cart_agent = make_agent("mppi", cart, seed=0, num_samples=16, horizon=20, sg_window=None)
    with pytest.raises(ValueError, match=r"cartpole-swingup.*a dict \{pose: \(3,\)"):
        cart_agent.act(nav_obs)


def test_predict_defaults_to_sb3s_deterministic_false():
    import inspect

    from stable_baselines3.common.policies import BasePolicy

    sb3 = inspect.signature(BasePolicy.predict).parameters["deterministic"].default
    ours = inspect.signature(MPPIAgent.predict).parameters["deterministic"].default
    assert ours is sb3 is False


@pytest.mark.parametrize("fused", [True, False])
def test_a_plan_keeps_its_own_iterations_numbers(fused):
    # The plan picks its kept samples on first access: the next iteration must not write into
    # the costs and weights it reads them from.
    env = gym.make("logmppi_gym/ClutteredNav-v0", world_size=10.0, obstacle_spacing=3.0)
    obs, _ = env.reset(seed=0)
    agent = make_agent("log-mppi", env, seed=0, num_samples=64, horizon=20, sg_window=None,
                       num_plot_rollouts=8, fused_kernels=fused)  # fmt: skip
    agent.act(obs)
    plan = agent.plan
    first = (plan.sample_costs.copy(), plan.sample_weights.copy(), plan.min_cost)
    obs, *_ = env.step(agent.act(obs))
    agent.act(obs)
    assert agent.plan is not plan
    np.testing.assert_array_equal(plan.sample_costs, first[0])
    np.testing.assert_array_equal(plan.sample_weights, first[1])
    assert plan.min_cost == first[2] == plan.costs_t.min().item()
    assert plan.sample_costs[0] == first[2]  # the best sample first


def test_play_times_a_policy_without_a_plan_by_its_act_in_milliseconds(monkeypatch):
    import dataclasses
    import types

    from logmppi_gym.evaluation import episode

    clock = iter([10.0, 10.25])  # act starts at 10 s and returns 0.25 s later
    monkeypatch.setattr(episode, "time", types.SimpleNamespace(perf_counter=lambda: next(clock)))
    env = gym.make(CARTPOLE, max_episode_steps=1)
    obs, _ = env.reset(seed=0)
    (step,) = list(episode.play(env, _ConstantPolicy([0.0]), obs))
    assert step.controller_ms == 250.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        step.reward = 0.0
