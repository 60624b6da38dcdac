"""The RL side end to end at a tiny size: the learning observation on every env id, a short
training run, the saved model as an agent on the plain env, and `compare`."""

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from registry import SMALL
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import logmppi_gym  # noqa: F401
from logmppi_gym import make_agent
from logmppi_gym.cli import main
from logmppi_gym.envs import ENV_IDS
from logmppi_gym.envs.rl import RLConfig, make_rl_env, rl_observation
from logmppi_gym.evaluation.records import read_records

CARTPOLE = "logmppi_gym/CartPoleSwingUp-v0"
NAV = "logmppi_gym/ClutteredNav-v0"


@pytest.mark.parametrize("image", [False, True])
@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_rl_observation_fits_its_space_and_both_checkers(env_id, image, recwarn):
    env = make_rl_env(env_id, RLConfig(costmap_image=image), **SMALL[env_id])
    sb3_check_env(env, warn=True)
    assert not [w for w in recwarn if "stable_baselines3" in str(w.filename)]
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert env.action_space.low.tolist() == [-1.0] * env.action_space.shape[0]
    # -1 and +1 are the env's bounds.
    box = env.unwrapped.action_space
    np.testing.assert_allclose(env.to_env_action(-np.ones(box.shape)), box.low)
    np.testing.assert_allclose(env.to_env_action(np.ones(box.shape)), box.high)


def test_cartpole_rl_observation_is_sin_cos_of_the_angle():
    x = rl_observation(np.array([0.1, -0.2, math.pi / 2, 0.3]), "cartpole-swingup",
                       RLConfig())  # fmt: skip
    np.testing.assert_allclose(x, [0.1, -0.2, 1.0, 0.0, 0.3], atol=1e-7)


def test_success_bonus_is_added_only_on_success_steps_and_the_env_reward_kept():
    plain = make_rl_env(CARTPOLE)
    shaped = make_rl_env(CARTPOLE, RLConfig(success_bonus=2.5))
    upright = {"state": [0.0, 0.0, math.pi, 0.0]}
    for state, bonus in ((upright, 2.5), ({"state": [0.0, 0.0, 0.0, 0.0]}, 0.0)):
        plain.reset(options=state)
        shaped.reset(options=state)
        _, r0, *_, info0 = plain.step(np.zeros(1))
        _, r1, *_, info1 = shaped.step(np.zeros(1))
        assert info1["is_success"] == (bonus > 0) and "env_reward" not in info0
        assert info1["env_reward"] == r0 and r1 == pytest.approx(r0 + bonus)
    for bad in (-1.0, float("nan"), True, "1"):
        with pytest.raises(ValueError, match="success_bonus must be"):
            RLConfig(success_bonus=bad)


def test_navigation_rl_observation_by_hand():
    data = np.zeros((40, 40), np.uint8)
    data[20, 30] = 254  # x in [1.5, 1.55), y in [1.0, 1.05)
    obs = {"pose": np.array([0.3, 1.025, 0.0]), "goal": np.array([0.3, 3.025, 0.0]),
           "velocity": np.array([0.5, -0.1]), "costmap": data[None],
           "costmap_origin": np.zeros(2), "costmap_resolution": np.array([0.05])}  # fmt: skip
    x = rl_observation(obs, "navigation", RLConfig(beams=4, max_range=2.0))
    # The goal 2 m to the left, at rest-ish; ahead the cell 1.2 m away (half-cell steps), the
    # other bearings free to 2 m (the window's edge is free, too).
    np.testing.assert_allclose(x[:5], [0.0, 2.0, 2.0, 0.5, -0.1], atol=1e-6)
    assert 1.2 <= 2.0 * x[5] <= 1.2 + 0.025 + 1e-6  # within one half-cell step past the edge
    np.testing.assert_allclose(x[6:], 1.0)


def test_the_nearest_pedestrians_in_the_robot_frame_by_hand():
    data = np.zeros((40, 40), np.uint8)
    obs = {"pose": np.array([1.0, 1.0, math.pi / 2]), "goal": np.array([1.0, 5.0, 0.0]),
           "velocity": np.zeros(2), "costmap": data[None], "costmap_origin": np.zeros(2),
           "costmap_resolution": np.array([0.05]),
           # far, near (1 m ahead, walking to the robot's right), middle (2 m to its left)
           "pedestrians": np.array([[1.0, 7.0, 0.0, 0.0], [1.0, 2.0, 0.3, 0.0],
                                    [-1.0, 1.0, 0.0, -0.2]])}  # fmt: skip
    x = rl_observation(obs, "navigation", RLConfig(beams=4, max_range=2.0, pedestrians=4))
    people = x[5 + 4 :].reshape(4, 5)
    np.testing.assert_allclose(people[0], [0.5, 0.0, 0.0, -0.3, 1.0], atol=1e-6)
    np.testing.assert_allclose(people[1], [0.0, 1.0, -0.2, 0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(people[2], [3.0, 0.0, 0.0, 0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(people[3], 0.0)  # an empty slot
    env = make_rl_env("logmppi_gym/PedestrianCorridor-v0", RLConfig(pedestrians=2),
                      observe_pedestrians=True)  # fmt: skip
    assert env.observation_space.shape == (5 + 64 + 10,)
    sb3_check_env(env)
    with pytest.raises(ValueError, match="pedestrians must be an integer >= 0"):
        RLConfig(pedestrians=-1)


@pytest.mark.slow
def test_train_save_load_act_and_compare(tmp_path, capsys):
    run = tmp_path / "sac"
    starts = '{"start_low": -0.2, "start_high": 0.2}'
    assert main(["train", "--env", CARTPOLE, "--algo", "sac", "--timesteps", "300",
                 "--eval-episodes", "1", "--eval-freq", "200", "--out", str(run),
                 "--env-kwargs", starts, "--rl-kwargs", '{"success_bonus": 1.0}',
                 "--quiet"]) == 0  # fmt: skip
    meta = json.loads((run / "logmppi_gym.json").read_text())
    assert meta["timesteps"] == 300 and meta["algo"] == "sac"
    assert meta["rl"]["success_bonus"] == 1.0 and meta["env_kwargs"] == json.loads(starts)
    with pytest.raises(SystemExit, match=r"unknown RL setting\(s\) \['bonus'\]; allowed: \["):
        main(["train", "--env", CARTPOLE, "--rl-kwargs", '{"bonus": 1}', "--out",
              str(tmp_path / "x")])  # fmt: skip
    assert (run / "vecnormalize.pkl").is_file() and (run / "best_model.zip").is_file()
    env = gym.make(CARTPOLE)
    agent = make_agent(f"sac:{run}", env, seed=0)
    obs, _ = env.reset(seed=0)
    action = agent.act(obs)
    assert env.action_space.contains(action)
    batch, _ = agent.predict(np.stack([obs, obs]), deterministic=True)
    np.testing.assert_allclose(batch[0], agent.act(obs))
    with pytest.raises(FileExistsError):
        from logmppi_gym.training import train

        train(CARTPOLE, "sac", run, timesteps=10)
    out = tmp_path / "compare"
    assert main(["compare", "--env", CARTPOLE, "--agents", f"mppi,sac:{run}", "--tasks", "1",
                 "--out", str(out), "--quiet"]) == 0  # fmt: skip
    records = read_records(out / "episodes.jsonl")
    assert sorted(r["agent"] for r in records) == sorted(["mppi", f"sac:{run}"])
    assert all(r["steps"] == 600 for r in records)
    assert "success [95 %]" in (out / "table.md").read_text()
    assert (out / "success.png").stat().st_size > 1000


def test_a_navigation_policy_acts_on_the_plain_env(tmp_path):
    from logmppi_gym.training import train

    run = train(NAV, "sac", tmp_path / "nav", timesteps=64, eval_episodes=1, eval_freq=10**6,
                env_kwargs={**SMALL[NAV], "time_limit": 1.0}, progress=False)  # fmt: skip
    env = gym.make(NAV, **SMALL[NAV])
    agent = make_agent(f"sac:{run}", env)
    obs, _ = env.reset(seed=3)
    for _ in range(5):
        obs, *_ = env.step(agent.act(obs))
    with pytest.raises(ValueError, match="was it trained on another env"):
        make_agent(f"sac:{run}", gym.make(CARTPOLE))


@pytest.mark.parametrize(
    ("name", "error", "match"),
    [
        ("dqn:somewhere", ValueError, r"ALGO one of \('sac', 'ppo', 'td3', 'tqc'\)"),
        ("sac:/no/such/model", FileNotFoundError, "no trained model at '/no/such/model'"),
    ],
)
def test_bad_trained_agent_names(name, error, match):
    with pytest.raises(error, match=match):
        make_agent(name, gym.make(CARTPOLE))


def test_train_refuses_an_env_without_hyperparameters(tmp_path):
    with pytest.raises(SystemExit, match="no sac hyperparameters for 'logmppi_gym/IndoorNav-v0'"):
        main(["train", "--env", "logmppi_gym/IndoorNav-v0", "--out", str(tmp_path / "x")])


@pytest.mark.parametrize(
    ("hyperparams", "message"),
    [('{"bogus_rate": 1}', "hyperparams: sac does not take .*bogus_rate"), ("[1", "--hyperparams")],
)
def test_train_names_a_hyperparameter_the_algorithm_does_not_take(tmp_path, hyperparams, message):
    with pytest.raises(SystemExit, match=message):
        main(["train", "--env", CARTPOLE, "--hyperparams", hyperparams, "--timesteps", "10",
              "--out", str(tmp_path / "x"), "--quiet"])  # fmt: skip


def test_train_records_the_hyperparameters_it_was_given(tmp_path):
    main(["train", "--env", CARTPOLE, "--timesteps", "64", "--eval-freq", "1000", "--hyperparams",
          '{"gamma": 0.995, "learning_starts": 32, "batch_size": 16, "policy_kwargs": '
          '{"net_arch": [8]}}', "--out", str(tmp_path / "m"), "--quiet"])  # fmt: skip
    meta = json.loads((tmp_path / "m" / "logmppi_gym.json").read_text())
    assert meta["hyperparameters"]["gamma"] == 0.995
    model = make_agent(f"sac:{tmp_path / 'm'}", gym.make(CARTPOLE))
    assert model.model.gamma == 0.995
    assert model.model.policy.net_arch == [8]


@pytest.mark.slow
def test_rl_zoo3_trains_an_env_id_and_its_log_folder_loads_as_an_agent(tmp_path):
    pytest.importorskip("rl_zoo3")
    import subprocess
    import sys
    from importlib import resources

    conf = resources.files("logmppi_gym.hyperparams").joinpath("sac.yml")
    result = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", "sac", "--env", CARTPOLE,
         "--gym-packages", "logmppi_gym", "--conf-file", str(conf), "-n", "300",
         "--log-folder", str(tmp_path), "--eval-freq", "-1", "--seed", "0"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    (run,) = (tmp_path / "sac").iterdir()
    env = gym.make(CARTPOLE)
    agent = make_agent(f"sac:{run}", env, seed=0)
    assert agent._norm is not None  # the zoo run's VecNormalize statistics
    obs, _ = env.reset(seed=0)
    assert env.action_space.contains(agent.act(obs))
