"""The social force crowd and PedestrianCorridor-v0."""

import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from logmppi_gym import make_agent
from logmppi_gym.envs.navigation.costmap import LETHAL
from logmppi_gym.envs.navigation.pedestrians import Crowd, SocialForceParams
from logmppi_gym.evaluation.experiments.corridor import specs as corridor_specs

CORRIDOR = "logmppi_gym/PedestrianCorridor-v0"
BOUNDS = (0.0, 0.0, 20.0, 6.0)


def _crowd(positions, goals, speeds, max_speed=0.3, **params) -> Crowd:
    positions = np.array(positions, float)
    waypoints = np.stack([positions, np.array(goals, float)], axis=1)
    return Crowd(positions, waypoints, speeds, max_speed, BOUNDS, SocialForceParams(**params))


def test_a_lone_pedestrian_walks_straight_to_its_waypoint_at_its_speed():
    crowd = _crowd([[3.0, 3.0]], [[17.0, 3.0]], [0.25])
    for _ in range(1500):  # 30 s
        crowd.step(0.02)
    assert crowd.positions[0, 1] == pytest.approx(3.0, abs=1e-3)
    assert crowd.velocities[0, 0] == pytest.approx(0.25, abs=1e-3)
    # 30 s at 0.25 m/s less the time to accelerate (tau = 0.5 s): about 7.4 m.
    assert crowd.positions[0, 0] == pytest.approx(3.0 + 0.25 * (30 - 0.5), abs=0.05)


def test_a_pedestrian_turns_back_at_the_end_of_its_lane():
    crowd = _crowd([[5.0, 3.0]], [[17.0, 3.0]], [0.3])  # its lane: x from 5 to 17
    crowd.positions[0, 0] = 16.0
    xs = []
    for _ in range(1500):
        crowd.step(0.02)
        xs.append(crowd.positions[0, 0])
    assert max(xs) == pytest.approx(17.0, abs=0.25) and xs[-1] < 10.0


def test_two_facing_pedestrians_pass_without_overlapping():
    crowd = _crowd([[5.0, 3.0], [15.0, 3.05]], [[15.0, 3.0], [5.0, 3.05]], [0.3, 0.3])
    gap, x0_max, x1_min = math.inf, 0.0, math.inf
    for _ in range(2000):  # 40 s: they meet about halfway and walk on to their waypoints
        crowd.step(0.02)
        gap = min(gap, float(np.hypot(*(crowd.positions[0] - crowd.positions[1]))))
        x0_max, x1_min = max(x0_max, crowd.positions[0, 0]), min(x1_min, crowd.positions[1, 0])
    assert gap >= 2 * crowd.params.radius
    assert x0_max > 14.5 and x1_min < 5.5


@settings(max_examples=5, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_nobody_crosses_a_wall_in_a_long_random_run(seed):
    env = gym.make(CORRIDOR, num_pedestrians=16, max_speed=1.0).unwrapped
    env.reset(seed=seed)
    crowd = env.crowd
    r = crowd.params.radius
    for _ in range(3000):
        crowd.step(0.02)
        assert np.all(crowd.positions >= np.array(BOUNDS[:2]) + r - 1e-9)
        assert np.all(crowd.positions <= np.array(BOUNDS[2:]) - r + 1e-9)


def _pysocialforce_social(pos: np.ndarray, vel: np.ndarray, factor=5.1, lam=2.0, gamma=0.35,
                          n=2.0, n_prime=3.0) -> np.ndarray:  # fmt: skip
    """pysocialforce's SocialForce (its each_diff conventions: positions self - other,
    velocities other - self), with the angle difference wrapped to (-pi, pi]."""
    k = len(pos)
    out = np.zeros((k, 2))
    for a in range(k):
        for b in range(k):
            if a == b:
                continue
            diff = pos[a] - pos[b]
            length = np.linalg.norm(diff)
            e = diff / length
            inter = lam * (vel[b] - vel[a]) + e
            t = inter / np.linalg.norm(inter)
            theta = math.atan2(t[1], t[0]) - math.atan2(e[1], e[0])
            theta = (theta + math.pi) % (2 * math.pi) - math.pi
            b_ = gamma * np.linalg.norm(inter)
            along = math.exp(-length / b_ - (n_prime * b_ * theta) ** 2)
            turn = -np.sign(theta) * math.exp(-length / b_ - (n * b_ * theta) ** 2)
            out[a] += along * t + turn * np.array([-t[1], t[0]])
    return factor * out


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 100_000))
def test_forces_match_pysocialforces_formulas(seed):
    rng = np.random.default_rng(seed)
    pos = rng.uniform([3, 1], [17, 5], (5, 2))
    vel = rng.uniform(-0.3, 0.3, (5, 2))
    goals = rng.uniform([3, 1], [17, 5], (5, 2))
    speeds = rng.uniform(0.1, 0.3, 5)
    crowd = _crowd(pos, goals, speeds, wall_factor=0.0)
    crowd.target[:] = 1
    crowd.velocities[:] = vel
    to_goal = goals - pos
    dist = np.hypot(*to_goal.T)[:, None]
    # pysocialforce's DesiredForce with the desired speed itself (its own default scales the
    # speed by max_speed_multiplier, 1.3; PedSim does not).
    desired = np.where(dist > 0.2, to_goal / dist * speeds[:, None] - vel, -vel) / 0.5
    expected = desired + _pysocialforce_social(pos, vel)
    np.testing.assert_allclose(crowd.forces(), expected, rtol=1e-9, atol=1e-12)


def test_the_nearest_wall_pushes_away_from_it():
    crowd = _crowd([[10.0, 0.5]], [[10.0, 0.5]], [0.2], desired_factor=0.0)
    force = crowd.forces()[0]
    assert force[0] == pytest.approx(0.0) and force[1] == pytest.approx(10 * math.exp(-0.2 / 0.2))


def test_pedestrians_avoid_the_robot_unless_blind_to_it():
    def side_step(robot):
        crowd = _crowd([[10.0, 3.0]], [[2.0, 3.0]], [0.3])
        for _ in range(400):
            crowd.step(0.02, robot)
        return abs(crowd.positions[0, 1] - 3.0)

    robot = np.array([8.0, 3.0, 0.0, 0.0])  # standing in the pedestrian's lane
    assert side_step(robot) > 0.1 and side_step(None) == pytest.approx(0.0, abs=1e-6)


def test_the_corridor_env_reports_the_crowd():
    env = gym.make(CORRIDOR)
    obs, info = env.reset(seed=0)
    assert info["pedestrians"].shape == (8, 4) and "scan" in obs
    assert info["nearest_pedestrian_m"] > 1.5 - 0.3 - 0.22 - 1e-9  # placed 1.5 m from the robot
    speeds = env.unwrapped.crowd.desired_speeds
    assert np.all((speeds >= 0.15) & (speeds <= 0.3))
    before = info["pedestrians"][:, :2].copy()
    _, _, _, _, info = env.step(np.zeros(2, np.float32))
    assert not np.array_equal(before, info["pedestrians"][:, :2])


def test_observed_pedestrians_are_the_crowds_states_and_pass_the_checkers():
    from gymnasium.utils.env_checker import check_env

    env = gym.make(CORRIDOR, observe_pedestrians=True, num_pedestrians=3)
    obs, info = env.reset(seed=2)
    assert env.observation_space["pedestrians"].contains(obs["pedestrians"])
    for _ in range(3):
        np.testing.assert_allclose(obs["pedestrians"], info["pedestrians"], rtol=1e-6)
        obs, _, _, _, info = env.step(np.array([0.5, 0.0], np.float32))
    assert "pedestrians" not in gym.make(CORRIDOR).reset(seed=2)[0]
    check_env(env.unwrapped, skip_render_check=True)


def test_same_seed_same_crowd():
    a, b, c = (gym.make(CORRIDOR) for _ in range(3))
    pa, pb, pc = (e.reset(seed=s)[1]["pedestrians"] for e, s in ((a, 5), (b, 5), (c, 6)))
    assert np.array_equal(pa, pb) and not np.array_equal(pa, pc)


def test_the_lidar_costmap_keeps_no_trail_behind_a_walking_pedestrian():
    env = gym.make(CORRIDOR, num_pedestrians=1, pedestrians_see_robot=False).unwrapped
    env.reset(seed=2)
    for _ in range(250):  # 5 s: it walks more than its diameter
        obs, *_ = env.step(np.zeros(2, np.float32))
    cm = obs["costmap"][0]
    rows, cols = np.nonzero(cm == LETHAL)
    xy = obs["costmap_origin"] + (np.column_stack([cols, rows]) + 0.5) * 0.05
    person = env.crowd.positions[0]
    near_person = np.hypot(*(xy - person).T) < env.crowd.params.radius + 0.1
    near_wall = [env.world.collides(tuple(p), 0.1) for p in xy]
    assert near_person.any()
    assert np.all(near_person | np.array(near_wall))


def test_the_known_map_shows_each_pedestrians_disc_where_it_is():
    env = gym.make(CORRIDOR, costmap="known").unwrapped
    obs, info = env.reset(seed=0)
    cm = obs["costmap"][0]
    origin = obs["costmap_origin"]
    for x, y in info["pedestrians"][:, :2]:
        col, row = np.floor((np.array([x, y]) - origin) / 0.05).astype(int)
        if 0 <= row < cm.shape[0] and 0 <= col < cm.shape[1]:
            assert cm[row, col] == LETHAL


@pytest.mark.parametrize("scheme", ["mppi", "log-mppi"])
def test_both_agents_drive_down_the_corridor(scheme):
    env = gym.make(CORRIDOR)
    obs, _ = env.reset(seed=0)
    agent = make_agent(scheme, env, seed=0, num_samples=256, horizon=60, sg_window=21)
    for _ in range(100):
        obs, _, terminated, truncated, info = env.step(agent.act(obs))
        if terminated or truncated:
            break
    assert env.unwrapped.pose[0] > 2.0 and not info["collision"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_speed": -0.3}, "max_speed must be a finite number > 0"),
        ({"num_pedestrians": 500}, "num_pedestrians must be at most"),
        ({"num_pedestrians": 2.5}, "num_pedestrians must be an integer >= 0"),
        ({"corridor_size": (4.0, 6.0)}, "corridor_size must be"),
        ({"pedestrians_see_robot": 1}, "pedestrians_see_robot must be a bool"),
        ({"observe_pedestrians": "yes"}, "observe_pedestrians must be a bool"),
        (
            {"social_force": lambda: SocialForceParams(radius=0.0)},
            "radius must be a finite number > 0",
        ),
    ],
)
def test_bad_corridor_settings_name_themselves(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make(CORRIDOR, **{k: (v() if callable(v) else v) for k, v in kwargs.items()})


def test_desired_speeds_above_the_cap_are_refused():
    with pytest.raises(ValueError, match="desired speeds must be in"):
        _crowd([[3.0, 3.0]], [[17.0, 3.0]], [0.5], max_speed=0.3)


def test_the_corridor_experiment_covers_the_paper_and_the_sweep():
    s = corridor_specs(seeds=3, sweep_seeds=2)
    groups = {x.group: 0 for x in s}
    for x in s:
        groups[x.group] += 1
    assert groups.pop("8 peds, 0.3 m/s") == 6 and set(groups.values()) == {4}
    assert len(groups) == 8


def test_reproduce_corridor_runs_at_a_tiny_size_and_resumes(tmp_path):
    from logmppi_gym.cli import main
    from logmppi_gym.evaluation.records import read_records

    argv = ["reproduce", "corridor", "--seeds-corridor", "1", "--sweep-seeds", "0", "--quiet",
            "--out", str(tmp_path), "--env-kwargs", '{"time_limit": 0.1}', "--agent-kwargs",
            '{"num_samples": 32, "horizon": 20, "sg_window": 11}', "--gif-every", "2"]  # fmt: skip
    assert main(argv) == 0
    records = read_records(tmp_path / "episodes.jsonl")
    assert len(records) == 2 and all(r["pedestrian_min_gap_m"] > 0 for r in records)
    assert all(r["sim_time_s"] == pytest.approx(0.1) for r in records)
    assert "time within 0.5 m" in (tmp_path / "table.md").read_text()
    assert (tmp_path / "mppi.gif").stat().st_size and (tmp_path / "rates.png").stat().st_size
    assert main(argv) == 0 and len(read_records(tmp_path / "episodes.jsonl")) == 2
