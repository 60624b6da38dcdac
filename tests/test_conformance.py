"""The same conformance checks for every registered env id (new ids are covered by default),
as Gymnasium's own env tests: the checker, determinism, pickling, reset options, bad actions."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from registry import SMALL

import logmppi_gym  # noqa: F401
from logmppi_gym.envs import ENV_IDS

IDS = sorted(ENV_IDS)


def test_every_env_id_has_small_settings():
    assert set(SMALL) == set(ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_checker_with_defaults(env_id, monkeypatch):
    """``check_env(env)`` as a user calls it, render modes included ('human' off screen when
    there is no display)."""
    from logmppi_gym.envs import rendering

    monkeypatch.setattr(rendering, "_warned_headless", True)  # the warning has its own test
    check_env(gym.make(env_id).unwrapped)


def _rollout(env_id: str, steps: int = 40) -> list:
    env = gym.make(env_id, **SMALL[env_id])
    obs, info = env.reset(seed=7)
    env.action_space.seed(7)
    out = [obs, info]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out += [obs, reward, terminated, truncated, info]
        if terminated or truncated:
            break
    return out


def _assert_same(a, b) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _assert_same(a[k], b[k])
    else:
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_and_actions_give_the_same_episode(env_id):
    for a, b in zip(_rollout(env_id), _rollout(env_id), strict=True):
        _assert_same(a, b)


@pytest.mark.parametrize("env_id", IDS)
def test_a_pickled_env_goes_on_as_the_original(env_id):
    env = gym.make(env_id, **SMALL[env_id]).unwrapped
    env.reset(seed=3)
    action = env.action_space.sample() * 0 + env.action_space.high / 2
    env.step(action)
    copy = pickle.loads(pickle.dumps(env))
    for _ in range(5):
        a, b = env.step(action), copy.step(action)
        for x, y in zip(a, b, strict=True):
            _assert_same(x, y)


@pytest.mark.parametrize("env_id", IDS)
def test_unknown_reset_options_raise(env_id):
    env = gym.make(env_id, **SMALL[env_id])
    env.reset(seed=0, options=None)
    with pytest.raises(ValueError, match="reset option"):
        env.reset(seed=0, options={"no_such_option": 1})


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("bad", ["nan", "shape"])
def test_bad_actions_raise(env_id, bad):
    env = gym.make(env_id, **SMALL[env_id])
    env.reset(seed=0)
    n = env.action_space.shape[0]
    action = np.full(n, np.nan, np.float32) if bad == "nan" else np.zeros(n + 1, np.float32)
    with pytest.raises(ValueError, match="action"):
        env.step(action)
