"""The agents' SB3 side under real use: batches whose size changes between calls,
``episode_start`` masks, ``deterministic`` both ways; and the RL wrapper's episode flags.

Each batched action is checked against a single agent that saw that lane's observations alone
(replayed from the lane's history), never against the batched agent's own internals.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO

from logmppi_gym import make_agent
from logmppi_gym.agents.sb3 import SB3Agent
from logmppi_gym.envs.rl import RLConfig, RLWrapper

CARTPOLE = "logmppi_gym/CartPoleSwingUp-v0"
NAV = "logmppi_gym/ClutteredNav-v0"
NAV_SMALL = {"world_size": 10.0, "obstacle_spacing": 3.0}
FAST = {"num_samples": 32, "horizon": 15, "sg_window": 11}


def states(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` cartpole observations ``[x, x_dot, theta, theta_dot]``, all different."""
    return rng.uniform([-1, -1, 0, -2], [1, 1, 6.28, 2], size=(n, 4)).astype(np.float32)


def replay(env, history) -> np.ndarray:
    """The action of a fresh agent seeded 0 that was given ``history``'s ``(obs, start)``
    calls one at a time: its last one."""
    agent = make_agent("mppi", env, seed=0, **FAST)
    for obs, start in history:
        action, _ = agent.predict(obs, episode_start=np.array([start]))
    return action


@pytest.mark.parametrize(
    "calls",
    [
        # (batch size, episode_start) per call; None: no mask passed.
        [(3, None), (3, [False, False, False]), (2, [False, False]), (2, [False, True])],
        [(2, None), (2, [True, False]), (3, [False, False, False]), (3, [False, False, True])],
        [(1, None), (3, None), (1, [False]), (2, None)],
    ],
    ids=["3-then-2", "2-then-3", "1-3-1-2"],
)
def test_batched_mppi_acts_as_one_agent_per_lane_when_the_batch_size_changes(calls):
    """A batch of a new size starts new episodes in every lane (warm starts forgotten, all
    lanes drawing on from where the noise source stood); within a size each lane keeps its
    own warm start and noise position, and ``episode_start`` resets exactly the marked lanes'
    warm starts."""
    env = gym.make(CARTPOLE)
    agent = make_agent("mppi", env, seed=0, **FAST)
    rng = np.random.default_rng(0)
    histories: list[list] = []
    for n, mask in calls:
        obs = states(rng, n)
        starts = [False] * n if mask is None else list(mask)
        if n != len(histories):
            # The noise source is where the last lane left it; every lane starts afresh.
            carried = list(histories[-1]) if histories else []
            histories = [list(carried) for _ in range(n)]
            starts = [True] * n
        actions, state = agent.predict(
            obs, state="kept", episode_start=None if mask is None else np.array(mask)
        )
        assert state == "kept" and actions.shape == (n, 1)
        for i in range(n):
            histories[i].append((obs[i], starts[i]))
            np.testing.assert_array_equal(actions[i], replay(env, histories[i]), err_msg=f"{i}")


def test_an_episode_start_resets_only_the_marked_lanes_warm_start():
    env = gym.make(CARTPOLE)
    obs = np.repeat(states(np.random.default_rng(1), 1), 3, axis=0)
    agent = make_agent("mppi", env, seed=0, **FAST)
    agent.predict(obs)
    kept, _ = agent.predict(obs, episode_start=np.array([False, True, False]))
    # Lanes 0 and 2 kept the same warm start and noise: they act alike; lane 1 started over.
    np.testing.assert_array_equal(kept[0], kept[2])
    assert not np.array_equal(kept[0], kept[1])
    fresh = make_agent("mppi", env, seed=0, **FAST)
    fresh.predict(obs[:1])
    restarted, _ = fresh.predict(obs[:1], episode_start=np.array([True]))
    np.testing.assert_array_equal(kept[1], restarted[0])


@pytest.mark.parametrize("deterministic", [True, False])
def test_mppi_actions_do_not_depend_on_the_deterministic_flag(deterministic):
    """MPPI has no policy mode: a seeded agent acts the same either way."""
    env = gym.make(CARTPOLE)
    obs = states(np.random.default_rng(2), 2)
    a = make_agent("mppi", env, seed=0, **FAST)
    b = make_agent("mppi", env, seed=0, **FAST)
    for _ in range(3):
        x, _ = a.predict(obs, deterministic=deterministic)
        y, _ = b.predict(obs, deterministic=not deterministic)
        np.testing.assert_array_equal(x, y)


# -- a trained (here: untrained, but real) SB3 policy -----------------------------------------


@pytest.fixture(scope="module")
def policy():
    env = gym.make(CARTPOLE)
    model = PPO("MlpPolicy", RLWrapper(gym.make(CARTPOLE)), seed=0, n_steps=64, batch_size=32,
                policy_kwargs={"net_arch": [16]}, device="cpu")  # fmt: skip
    return env, model


def test_sb3_batches_of_any_size_are_the_single_observations_actions(policy):
    env, model = policy
    agent = SB3Agent(model, env, RLConfig())
    rng = np.random.default_rng(3)
    for n in (3, 2, 3, 1):
        obs = states(rng, n)
        actions, state = agent.predict(obs, state="s", episode_start=np.ones(n, bool),
                                       deterministic=True)  # fmt: skip
        assert state == "s" and actions.shape == (n, 1)
        for i in range(n):
            np.testing.assert_array_equal(actions[i], agent.predict(obs[i], deterministic=True)[0])
            assert env.action_space.contains(actions[i])


def test_sb3_deterministic_is_the_policy_mode_and_sampling_is_seeded(policy):
    env, model = policy
    agent = SB3Agent(model, env, RLConfig(), deterministic=True)
    obs = states(np.random.default_rng(4), 1)[0]
    mode = agent.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(mode, agent.predict(obs, deterministic=True)[0])
    agent.reset(seed=5)
    sampled = [agent.predict(obs, deterministic=False)[0] for _ in range(4)]
    agent.reset(seed=5)
    again = [agent.predict(obs, deterministic=False)[0] for _ in range(4)]
    np.testing.assert_array_equal(sampled, again)  # seeded: repeatable
    assert len({float(a[0]) for a in sampled}) > 1  # but samples, not the mode
    assert not any(np.array_equal(a, mode) for a in sampled)
    # The call's flag does not stick: act keeps the agent's own setting.
    assert agent.deterministic is True
    np.testing.assert_array_equal(agent.act(obs), mode)
    sampler = SB3Agent(model, env, RLConfig(), deterministic=False)
    np.testing.assert_array_equal(sampler.predict(obs, deterministic=True)[0], mode)
    assert sampler.deterministic is False


# -- the RL wrapper's flags ------------------------------------------------------------------


def test_the_rl_wrapper_passes_truncated_through_at_the_time_limit():
    env = RLWrapper(gym.make(CARTPOLE, max_episode_steps=3))
    env.reset(seed=0)
    flags = [env.step(np.zeros(1, np.float32))[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]


def test_the_rl_wrapper_passes_the_navigation_time_limit_through():
    env = RLWrapper(gym.make(NAV, **NAV_SMALL, time_limit=0.06))  # 3 steps
    env.reset(seed=0)
    stop = np.array([0.0, 0.0], np.float32)  # the middle of [-v_des, v_des] x [-w, w]: at rest
    flags = [env.step(stop)[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]


@pytest.mark.parametrize("bonus", [0.0, 2.0])
def test_the_rl_wrapper_passes_terminated_through_at_the_goal(bonus):
    base = gym.make(NAV, **NAV_SMALL)
    base.unwrapped.mission = dataclasses.replace(base.unwrapped.mission, goals=((0.1, 0, 0),))
    env = RLWrapper(base, success_bonus=bonus)
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(np.zeros(2, np.float32))
    assert (terminated, truncated) == (True, False)
    assert info["is_success"] is True
    env_reward = 10.0 - 0.01  # the goal bonus less one step's time penalty; no progress at rest
    assert reward == pytest.approx(env_reward + bonus)
    if bonus:
        assert info["env_reward"] == pytest.approx(env_reward)


def test_the_rl_wrapper_passes_terminated_through_at_a_collision():
    base = gym.make(NAV, **NAV_SMALL)
    make_world = base.unwrapped._make_world

    def with_a_post():
        w = make_world()
        w.centers = np.vstack([w.centers, [[0.3, 0.0]]])
        w.radii = np.append(w.radii, 0.1)
        return w

    base.unwrapped._make_world = with_a_post
    env = RLWrapper(base)
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(np.zeros(2, np.float32))
    assert (terminated, truncated) == (True, False) and info["collision"] is True
    assert reward == pytest.approx(-50.0 - 0.01)


@pytest.mark.parametrize(
    ("action", "physical"),
    [([-1.0, -1.0], [-1.5, -1.5]), ([1.0, 1.0], [1.5, 1.5]), ([0.5, -0.5], [0.75, -0.75])],
)
def test_the_rl_wrapper_maps_the_unit_box_onto_the_env_box(action, physical):
    env = RLWrapper(gym.make(NAV, **NAV_SMALL))  # v in [-1.5, 1.5] m/s, w in [-1.5, 1.5] rad/s
    np.testing.assert_allclose(env.to_env_action(np.array(action)), physical)


# -- what an agent accepts --------------------------------------------------------------------


def test_the_agent_protocols_predict_defaults_to_sb3s_deterministic_false():
    import inspect

    from logmppi_gym.agents.base import Agent

    assert inspect.signature(Agent.predict).parameters["deterministic"].default is False


def test_an_observation_is_described_by_its_keys_and_shapes():
    from logmppi_gym.agents.base import describe

    assert describe({"a": np.zeros(3), "b": np.zeros((2, 2))}) == "a dict {a: (3,), b: (2, 2)}"
    assert describe(np.zeros(4)) == "an array of shape (4,)"


def test_a_navigation_agent_refuses_an_observation_with_a_wrong_shape_or_not_a_dict():
    import types

    env = gym.make(NAV, **NAV_SMALL)
    obs, _ = env.reset(seed=0)
    agent = make_agent("mppi", env, seed=0, **FAST)
    wrong = {**obs, "costmap": obs["costmap"][:, :10]}
    with pytest.raises(ValueError, match=r"costmap: \(1, 10,"):
        agent.act(wrong)
    with pytest.raises(ValueError, match="expects observations of"):
        agent.act(types.MappingProxyType(obs))  # the keys, but not a dict


def test_a_cartpole_agent_refuses_an_array_of_another_shape():
    agent = make_agent("mppi", gym.make(CARTPOLE), seed=0, **FAST)
    with pytest.raises(ValueError, match=r"an array of shape \(5,\)"):
        agent.act(np.zeros(5, np.float32))


@pytest.mark.parametrize("shape", [(7,), (3, 5), (2, 3, 4)])
def test_predict_refuses_what_is_neither_an_observation_nor_a_batch_of_them(shape):
    agent = make_agent("mppi", gym.make(CARTPOLE), seed=0, **FAST)
    with pytest.raises(ValueError, match=r"matches neither the space's \(4,\) nor a batch"):
        agent.predict(np.zeros(shape, np.float32))


@pytest.mark.parametrize(
    ("algo", "name"), [("sac", "SAC"), ("ppo", "PPO"), ("td3", "TD3"), ("tqc", "TQC")]
)
def test_each_algorithm_name_is_its_class(algo, name):
    from logmppi_gym.agents.sb3 import algorithm_class

    assert algorithm_class(algo).__name__ == name


def test_our_layout_is_found_with_its_normalisation_and_settings(tmp_path):
    import dataclasses
    import json

    from logmppi_gym.agents.sb3 import METADATA, find_policy

    (tmp_path / METADATA).write_text(json.dumps({"rl": {"beams": 32}}))
    (tmp_path / "model.zip").write_bytes(b"")
    saved = find_policy(tmp_path)
    assert (saved.model, saved.vecnormalize, saved.rl.beams) == (tmp_path / "model.zip", None, 32)
    (tmp_path / "vecnormalize.pkl").write_bytes(b"")
    assert find_policy(tmp_path).vecnormalize == tmp_path / "vecnormalize.pkl"
    with pytest.raises(dataclasses.FrozenInstanceError):
        saved.model = tmp_path
