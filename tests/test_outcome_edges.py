"""Where an episode's outcome is decided, checked at its edges with values from geometry.

Every navigation env: a static disc, a box and a moving disc exactly at the footprint's edge
end the episode (contact counts), just outside they do not; a goal exactly at its tolerance
counts, just beyond it does not; every documented ``info`` key at a success, a collision, a
stall and a time limit. The lidar's beams against discs and boxes placed at known bearings, for
full-circle and narrow fields of view. And every env id's documented defaults, one test each.

The robot is put where a case needs it by setting ``env.unwrapped.pose`` and stepping the
action (0, 0), which leaves an Euler step's pose unchanged to the bit.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

from logmppi_gym.envs.navigation.lidar import Lidar, LidarConfig
from logmppi_gym.envs.navigation.worlds import World

FOOTPRINT = 0.22  # the Jackal's disc [m], the authors' footprint
PEDESTRIAN_RADIUS = 0.3
TOLERANCE = 0.3  # goal position tolerance [m]
HEADING_TOLERANCE = 0.15  # [rad]
EPS = 1e-9  # just inside / just outside, far above the rounding of the tests' sums

NAV = {
    "logmppi_gym/ClutteredNav-v0": {"world_size": 10.0, "obstacle_spacing": 3.0},
    "logmppi_gym/ForestNav-v0": {},
    "logmppi_gym/IndoorNav-v0": {},
    "logmppi_gym/PedestrianCorridor-v0": {},
}
NAV_IDS = list(NAV)
# The start of each id's mission, from its card (the corridor's: 1 m from the end, mid-width).
START = {
    "logmppi_gym/ClutteredNav-v0": (0.0, 0.0),
    "logmppi_gym/ForestNav-v0": (0.0, 0.0),
    "logmppi_gym/IndoorNav-v0": (0.0, 0.0),
    "logmppi_gym/PedestrianCorridor-v0": (1.0, 3.0),
}
STOP = np.zeros(2, dtype=np.float32)


def short_name(env_id: str) -> str:
    return env_id.split("/")[1]


def make(env_id: str, **kwargs):
    env = gym.make(env_id, **{**NAV[env_id], **kwargs})
    return env, env.unwrapped


def add_to_world(base, discs=(), boxes=()) -> None:
    """Every world ``base`` makes from now on also holds these discs ``(x, y, r)`` and boxes
    ``(x, y, half length, half width, yaw)``."""
    make_world = base._make_world

    def with_obstacles() -> World:
        w = make_world()
        centers = np.vstack([w.centers, np.reshape([d[:2] for d in discs], (-1, 2))])
        radii = np.concatenate([w.radii, [d[2] for d in discs]])
        return World(centers, radii, w.bounds, w.meta, boxes=np.vstack([w.boxes, *boxes]))

    base._make_world = with_obstacles


def stand(env, base, pose):
    """Put the robot at ``pose`` and step (0, 0): the step's outcome there."""
    base.pose = tuple(float(v) for v in pose)
    return env.step(STOP)


# -- contact with a static disc, a box, a moving disc ----------------------------------------


@pytest.mark.parametrize("gap", [-EPS, 0.0, EPS], ids=["inside", "contact", "outside"])
@pytest.mark.parametrize("env_id", NAV_IDS, ids=short_name)
def test_a_static_disc_at_the_footprints_edge_ends_the_episode(env_id, gap):
    x, y = START[env_id]
    env, base = make(env_id)
    # 0.28 + 0.22 is 0.5 exactly, and so is (x + 0.5) - x for these starts: the centre distance
    # equals the radii's sum to the bit at gap 0.
    add_to_world(base, discs=[(x + 0.5 + gap, y, 0.28)])
    env.reset(seed=0)
    _, reward, terminated, truncated, info = stand(env, base, (x, y, 0.0))
    hit = gap <= 0
    assert info["collision"] is hit
    assert terminated is hit
    assert truncated is False
    assert info["is_success"] is False
    assert info["reward_terms"]["collision"] == (-50.0 if hit else 0.0)
    assert reward == pytest.approx(-50.0 * hit - 0.01, abs=1e-12)


@pytest.mark.parametrize("gap", [-EPS, EPS], ids=["inside", "outside"])
@pytest.mark.parametrize(
    "box",
    [
        # yaw 0, half length 0.5 along x: its near face 0.5 from its centre.
        (0.5 + FOOTPRINT, 0.0, 0.5, 0.1, 0.0),
        # turned a quarter: its half width 0.1 now lies along x.
        (0.1 + FOOTPRINT, 0.0, 0.5, 0.1, math.pi / 2),
        # behind the robot, turned 45 deg: its corner points at the robot along -x.
        (-(0.5 * math.sqrt(2) + FOOTPRINT), 0.0, 0.5, 0.5, math.pi / 4),
    ],
    ids=["yaw0", "yaw90", "corner"],
)
@pytest.mark.parametrize("env_id", NAV_IDS, ids=short_name)
def test_a_box_at_the_footprints_edge_ends_the_episode(env_id, box, gap):
    x, y = START[env_id]
    cx = box[0] + math.copysign(1.0, box[0]) * gap  # gap > 0: farther away
    env, base = make(env_id)
    add_to_world(base, boxes=[np.array([[x + cx, y, *box[2:]]])])
    env.reset(seed=0)
    _, _, terminated, truncated, info = stand(env, base, (x, y, 0.0))
    assert info["collision"] is (gap < 0)
    assert terminated is (gap < 0)
    assert truncated is False


@pytest.mark.parametrize("gap", [-EPS, EPS], ids=["inside", "outside"])
def test_the_corridor_wall_at_the_footprints_edge_ends_the_episode(gap):
    # The lower wall's inner face is y = 0 (the corridor is 6 m wide from y = 0).
    env, base = make("logmppi_gym/PedestrianCorridor-v0", num_pedestrians=0)
    env.reset(seed=0)
    _, _, terminated, _, info = stand(env, base, (10.0, FOOTPRINT + gap, 0.0))
    assert info["collision"] is (gap < 0)
    assert terminated is (gap < 0)


@pytest.mark.parametrize("gap", [-EPS, 0.0, EPS], ids=["inside", "contact", "outside"])
@pytest.mark.parametrize("env_id", NAV_IDS, ids=short_name)
def test_a_moving_disc_at_the_footprints_edge_ends_the_episode(env_id, gap):
    x, y = START[env_id]
    env, base = make(env_id)
    env.reset(seed=0)
    center = np.array([[x, y - 0.5 - gap]])  # below the robot: 0.28 + 0.22 = 0.5
    base.moving_obstacles = lambda: (center, np.array([0.28]))
    _, _, terminated, _, info = stand(env, base, (x, y, 0.0))
    assert info["collision"] is (gap <= 0)
    assert terminated is (gap <= 0)


@pytest.mark.parametrize("gap", [-EPS, 0.0, EPS], ids=["inside", "contact", "outside"])
def test_a_pedestrian_at_the_footprints_edge_ends_the_corridor_episode(gap):
    env, base = make("logmppi_gym/PedestrianCorridor-v0")
    env.reset(seed=0)
    base._advance_world = lambda: None  # the crowd stands still where the test puts it
    # (1 + 0.52) - 1 == 0.3 + 0.22 to the bit: contact is exact at gap 0.
    base.crowd.positions[0] = (1.0 + (PEDESTRIAN_RADIUS + FOOTPRINT) + gap, 3.0)
    _, _, terminated, truncated, info = stand(env, base, (1.0, 3.0, 0.0))
    assert info["collision"] is (gap <= 0)
    assert terminated is (gap <= 0)
    assert truncated is False
    assert info["nearest_pedestrian_m"] == pytest.approx(gap, abs=1e-12)
    np.testing.assert_array_equal(info["pedestrians"][0, :2], (1.52 + gap, 3.0))
    assert info["pedestrians"].shape == (8, 4)


# -- reaching the goal -----------------------------------------------------------------------


def with_goals(base, goals) -> None:
    base.mission = dataclasses.replace(base.mission, goals=tuple(goals))


@pytest.mark.parametrize("gap", [-EPS, EPS], ids=["inside", "outside"])
@pytest.mark.parametrize("env_id", NAV_IDS, ids=short_name)
def test_a_goal_at_the_position_tolerance(env_id, gap):
    x, y = START[env_id]
    env, base = make(env_id)
    with_goals(base, [(x, y + TOLERANCE + gap, 0.0)])
    env.reset(seed=0)
    _, _, terminated, truncated, info = stand(env, base, (x, y, 0.0))
    reached = gap < 0
    assert info["is_success"] is reached
    assert terminated is reached
    assert truncated is False
    assert info["reward_terms"]["goal"] == (10.0 if reached else 0.0)
    assert info["goals_reached"] == int(reached)
    assert info["distance_to_goal"] == pytest.approx(TOLERANCE + gap, abs=1e-12)


@pytest.mark.parametrize("env_id", [i for i in NAV_IDS if START[i] == (0.0, 0.0)], ids=short_name)
def test_a_goal_exactly_at_the_position_tolerance_counts(env_id):
    env, base = make(env_id)
    with_goals(base, [(TOLERANCE, 0.0, 0.0)])  # hypot(0.3, 0) is 0.3 to the bit
    env.reset(seed=0)
    _, _, terminated, _, info = stand(env, base, (0.0, 0.0, 0.0))
    assert info["is_success"] is True
    assert terminated is True


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["left", "right"])
@pytest.mark.parametrize("gap", [-EPS, EPS], ids=["inside", "outside"])
@pytest.mark.parametrize("env_id", ["logmppi_gym/ForestNav-v0", "logmppi_gym/IndoorNav-v0"],
                         ids=short_name)  # fmt: skip
def test_a_goal_at_the_heading_tolerance(env_id, gap, sign):
    env, base = make(env_id)
    with_goals(base, [(0.1, 0.0, 1.0)])
    env.reset(seed=0)
    _, _, terminated, _, info = stand(env, base, (0.0, 0.0, 1.0 + sign * (HEADING_TOLERANCE + gap)))
    assert info["is_success"] is (gap < 0)
    assert terminated is (gap < 0)


@pytest.mark.parametrize("turns", [-1, 1])
def test_the_heading_error_is_taken_modulo_a_turn(turns):
    env, base = make("logmppi_gym/ForestNav-v0")
    with_goals(base, [(0.1, 0.0, 0.0)])
    env.reset(seed=0)
    info = stand(env, base, (0.0, 0.0, 2 * math.pi * turns + 0.1))[-1]
    assert info["is_success"] is True


def test_clutterednav_reaches_its_goal_whatever_the_heading():
    env, base = make("logmppi_gym/ClutteredNav-v0")
    with_goals(base, [(0.1, 0.0, 0.0)])
    env.reset(seed=0)
    info = stand(env, base, (0.0, 0.0, 3.0))[-1]
    assert info["is_success"] is True


@pytest.mark.parametrize(
    ("env_id", "goals"),
    [
        ("logmppi_gym/ForestNav-v0",
         [(20, 20, 45), (-18, 2, 0), (20, -21, 90), (20, 20, 0)]),
        ("logmppi_gym/IndoorNav-v0",
         [(7, 5.1, 45), (5.5, 1.5, 0), (0, 3, 45), (7, 5.1, 45), (0, 0, 0)]),
    ],
    ids=["ForestNav-v0", "IndoorNav-v0"],
)  # fmt: skip
def test_a_route_counts_its_goals_in_order(env_id, goals):
    """The cards' routes (Table II's forest #1, Table III's room), driven by teleporting to each
    goal in turn: each counts once, the last ends the episode."""
    env, base = make(env_id)
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(obs["goal"], (*goals[0][:2], math.radians(goals[0][2])), atol=1e-6)
    assert (info["goal_index"], info["goals_reached"]) == (0, 0)
    previous = (0.0, 0.0)
    for i, (gx, gy, deg) in enumerate(goals):
        last = i == len(goals) - 1
        obs, _, terminated, truncated, info = stand(env, base, (gx, gy, math.radians(deg)))
        assert terminated is last and truncated is False
        assert info["is_success"] is last
        assert info["goals_reached"] == i + 1
        assert info["goal_index"] == (i if last else i + 1)
        assert info["reward_terms"]["goal"] == 10.0
        # The step's progress: the whole way from the previous goal, in one jump.
        jump = math.hypot(gx - previous[0], gy - previous[1])
        assert info["reward_terms"]["progress"] == pytest.approx(jump)
        upcoming = goals[i] if last else goals[i + 1]
        np.testing.assert_allclose(obs["goal"][:2], upcoming[:2], atol=1e-6)
        distance = math.hypot(upcoming[0] - gx, upcoming[1] - gy)
        assert info["distance_to_goal"] == pytest.approx(distance)
        previous = (gx, gy)


# -- every info key at each way an episode ends ----------------------------------------------

INFO_KEYS = {
    "is_success", "collision", "stalled", "goal_index", "goals_reached", "distance_to_goal",
    "path_length", "reward_terms", "speed", "action_saturated",
}  # fmt: skip
CORRIDOR_KEYS = {"nearest_pedestrian_m", "pedestrians"}


def keys_of(env_id: str) -> set[str]:
    return INFO_KEYS | (CORRIDOR_KEYS if "Corridor" in env_id else set())


@pytest.mark.parametrize("env_id", NAV_IDS, ids=short_name)
def test_info_at_a_collision(env_id):
    x, y = START[env_id]
    env, base = make(env_id)
    add_to_world(base, discs=[(x + 0.4, y, 0.2)])
    _, info = env.reset(seed=0)
    assert set(info) == keys_of(env_id)
    _, reward, terminated, truncated, info = env.step(np.array([0.5, 0.0], np.float32))
    assert set(info) == keys_of(env_id)
    assert (terminated, truncated) == (True, False)
    assert info["collision"] is True
    assert info["is_success"] is False and info["stalled"] is False
    assert (info["goal_index"], info["goals_reached"]) == (0, 0)
    assert info["path_length"] == pytest.approx(0.5 * 0.02)  # one step at 0.5 m/s
    assert info["speed"] == 0.5
    assert info["action_saturated"] is False
    assert info["reward_terms"]["collision"] == -50.0
    assert info["reward_terms"]["goal"] == 0.0
    assert info["reward_terms"]["time"] == -0.01
    gx, gy, _ = base.mission.goals[0]
    before, after = math.hypot(gx - x, gy - y), math.hypot(gx - x - 0.01, gy - y)
    assert info["reward_terms"]["progress"] == pytest.approx(before - after)
    assert info["distance_to_goal"] == pytest.approx(after)
    assert reward == pytest.approx(sum(info["reward_terms"].values()))


@pytest.mark.parametrize("env_id", NAV_IDS, ids=short_name)
def test_info_at_a_success(env_id):
    x, y = START[env_id]
    env, base = make(env_id)
    with_goals(base, [(x + 0.2, y, 0.0)])
    env.reset(seed=0)
    # 2 m/s asked of a robot whose v_des is lower: saturated at the action box.
    _, reward, terminated, truncated, info = env.step(np.array([2.5, 0.0], np.float32))
    v = base.v_des
    assert set(info) == keys_of(env_id)
    assert (terminated, truncated) == (True, False)
    assert info["is_success"] is True
    assert info["collision"] is False and info["stalled"] is False
    assert (info["goal_index"], info["goals_reached"]) == (0, 1)
    assert info["speed"] == v
    assert info["action_saturated"] is True
    assert info["path_length"] == pytest.approx(0.02 * v)
    assert info["distance_to_goal"] == pytest.approx(0.2 - 0.02 * v)
    assert info["reward_terms"] == pytest.approx(
        {"progress": 0.02 * v, "goal": 10.0, "collision": 0.0, "time": -0.01}
    )
    assert reward == pytest.approx(0.02 * v + 10.0 - 0.01)


@pytest.mark.parametrize("env_id", NAV_IDS, ids=short_name)
def test_info_at_the_time_limit(env_id):
    env, _ = make(env_id, time_limit=0.1)  # 5 steps of 0.02 s
    env.reset(seed=0)
    for step in range(1, 6):
        _, _, terminated, truncated, info = env.step(STOP)
        assert terminated is False
        assert truncated is (step == 5), step
    assert set(info) == keys_of(env_id)
    assert info["is_success"] is False and info["collision"] is False
    assert info["stalled"] is False
    assert (info["goal_index"], info["goals_reached"]) == (0, 0)
    assert info["path_length"] == 0.0 and info["speed"] == 0.0


@pytest.mark.parametrize(
    ("moved", "stalled"), [(0.25 - EPS, True), (0.25, False)], ids=["short", "exact"]
)
def test_a_stall_truncates_a_robot_that_moved_less_than_the_stall_distance(moved, stalled):
    env, base = make("logmppi_gym/ClutteredNav-v0", stall_timeout=0.1)  # 5 steps
    env.reset(seed=0)
    for _ in range(4):
        _, _, _, truncated, info = env.step(STOP)
        assert truncated is False and info["stalled"] is False
    _, _, terminated, truncated, info = stand(env, base, (moved, 0.0, 0.0))
    assert set(info) == INFO_KEYS
    assert terminated is False
    assert truncated is stalled
    assert info["stalled"] is stalled
    assert info["is_success"] is False and info["collision"] is False


# -- the lidar from first principles -----------------------------------------------------------


def ray_to_disc(px, py, angle, cx, cy, r) -> float:
    """Distance from ``(px, py)`` along ``angle`` to the disc, ``inf`` if the ray misses it:
    the smaller root of |p + t u - c| = r."""
    ux, uy = math.cos(angle), math.sin(angle)
    dx, dy = px - cx, py - cy
    b = dx * ux + dy * uy
    disc = b * b - (dx * dx + dy * dy - r * r)
    if disc < 0:
        return math.inf
    t = -b - math.sqrt(disc)
    return t if t >= 0 else math.inf


def full_circle(n: int) -> np.ndarray:
    """The card's beams of a full circle: ``-pi + 2 pi k / n``."""
    return np.array([-math.pi + 2 * math.pi * k / n for k in range(n)])


def narrow(fov: float, n: int) -> np.ndarray:
    """The card's beams of a narrower field: ``-fov / 2 + fov k / (n - 1)``, centred on the
    heading."""
    return np.array([-fov / 2 + fov * k / (n - 1) for k in range(n)])


def expected_scan(pose, angles, discs, max_range=8.0, min_range=0.1) -> np.ndarray:
    x, y, h = pose
    out = []
    for a in angles:
        t = min((ray_to_disc(x, y, h + a, *d) for d in discs), default=math.inf)
        out.append(t if min_range <= t < max_range else max_range)
    return np.array(out)


def scan(config: LidarConfig, pose, discs=(), boxes=(), moving=None):
    lidar = Lidar(config, max_range=8.0)
    centers = np.reshape([d[:2] for d in discs], (-1, 2))
    radii = np.array([d[2] for d in discs])
    box_array = np.reshape(np.array(boxes, dtype=np.float64), (-1, 5))
    lidar.bind(World(centers, radii, (-20.0, -20.0, 20.0, 20.0), boxes=box_array))
    mc, mr = (None, None) if moving is None else moving
    ranges, hits = lidar.scan(pose, None, mc, mr)
    return lidar, ranges, hits


def disc_at(pose, bearing, distance, radius):
    """A disc whose centre is ``distance`` from the robot at ``bearing`` from its heading."""
    x, y, h = pose
    return (x + distance * math.cos(h + bearing), y + distance * math.sin(h + bearing), radius)


@pytest.mark.parametrize(
    ("fov", "beams", "bearing", "index"),
    [
        (2 * math.pi, 360, math.pi / 2, 270),
        (2 * math.pi, 360, -math.pi / 2, 90),
        (2 * math.pi, 360, 0.0, 180),
        (2 * math.pi, 360, -math.pi, 0),
        (math.pi / 2, 91, math.pi / 6, 75),  # 90 deg at 1 deg: beam k at -45 + k deg
        (math.pi / 2, 91, 0.0, 45),
        (1.5 * math.pi, 1081, 0.75 * math.pi, 1080),  # a UST-10: 270 deg at 0.25 deg
        (1.5 * math.pi, 1081, -0.75 * math.pi, 0),
        (1.5 * math.pi, 1081, math.radians(10), 580),
    ],
)
@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (1.0, -2.0, 0.7), (-3.0, 4.0, -2.5)])
def test_a_beam_at_a_discs_bearing_reads_its_near_edge(fov, beams, bearing, index, pose):
    disc = disc_at(pose, bearing, 3.0, 0.2)
    lidar, ranges, hits = scan(LidarConfig(beams=beams, fov=fov), pose, [disc])
    assert ranges[index] == pytest.approx(2.8, abs=1e-9)
    assert hits[index]
    angles = full_circle(beams) if fov == 2 * math.pi else narrow(fov, beams)
    np.testing.assert_allclose(ranges, expected_scan(pose, angles, [disc]), atol=1e-9)
    np.testing.assert_array_equal(hits, ranges < 8.0)
    # The beams' world directions: the heading turned by each beam's angle.
    np.testing.assert_allclose(lidar.directions[0], np.cos(pose[2] + angles), atol=1e-12)
    np.testing.assert_allclose(lidar.directions[1], np.sin(pose[2] + angles), atol=1e-12)


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (1.0, -2.0, 0.7)])
def test_a_270_degree_scanner_sees_nothing_behind_it(pose):
    behind = disc_at(pose, math.pi, 2.0, 0.3)
    _, ranges, hits = scan(LidarConfig(beams=1081, fov=1.5 * math.pi), pose, [behind])
    assert not hits.any()
    np.testing.assert_array_equal(ranges, 8.0)


def test_beams_wrap_across_the_back_of_a_full_circle():
    # A disc straight behind spans beams on both sides of index 0 (angle -pi).
    pose = (0.0, 0.0, 0.0)
    disc = disc_at(pose, math.pi, 2.0, 0.3)
    _, ranges, _ = scan(LidarConfig(beams=360), pose, [disc])
    np.testing.assert_allclose(ranges, expected_scan(pose, full_circle(360), [disc]), atol=1e-9)
    assert ranges[0] == pytest.approx(1.7) and ranges[359] < 8.0 and ranges[1] < 8.0


def test_the_nearest_of_two_discs_on_a_beam_is_read():
    pose = (0.0, 0.0, 0.0)
    discs = [(3.0, 0.0, 0.2), (5.0, 0.0, 0.5)]
    _, ranges, _ = scan(LidarConfig(beams=360), pose, discs)
    assert ranges[180] == pytest.approx(2.8)
    np.testing.assert_allclose(ranges, expected_scan(pose, full_circle(360), discs), atol=1e-9)


@pytest.mark.parametrize(
    ("box", "distance"),
    [
        ((3.0, 0.0, 0.5, 0.5, 0.0), 2.5),  # its face
        ((3.0, 0.0, 0.5, 0.5, math.pi / 4), 3.0 - 0.5 * math.sqrt(2)),  # its corner
        ((3.0, 0.0, 1.0, 0.2, math.pi / 2), 2.8),  # turned: half width 0.2 along x
    ],
    ids=["face", "corner", "turned"],
)
@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (1.0, -2.0, 0.7)])
def test_a_beam_at_a_boxs_bearing_reads_its_near_face(box, distance, pose):
    x, y, h = pose
    # The box's centre 3 m ahead along the heading, its yaw turned with the robot's.
    cx, cy = x + box[0] * math.cos(h), y + box[0] * math.sin(h)
    placed = (cx, cy, box[2], box[3], box[4] + h)
    _, ranges, hits = scan(LidarConfig(beams=360), pose, boxes=[placed])
    assert ranges[180] == pytest.approx(distance, abs=1e-9)
    assert hits[180]
    assert not hits[0] and not hits[90] and not hits[270]


def test_returns_nearer_than_min_range_are_dropped():
    pose = (0.0, 0.0, 0.0)
    # Its near edge 0.05 m ahead, under the 0.1 m minimum: the beam reads no return.
    _, ranges, hits = scan(LidarConfig(beams=360, min_range=0.1), pose, [(0.3, 0.0, 0.25)])
    assert ranges[180] == 8.0 and not hits[180]
    _, ranges, hits = scan(LidarConfig(beams=360, min_range=0.01), pose, [(0.3, 0.0, 0.25)])
    assert ranges[180] == pytest.approx(0.05) and hits[180]


@pytest.mark.parametrize(("near_edge", "hit"), [(7.9, True), (8.1, False)])
def test_returns_beyond_max_range_are_no_returns(near_edge, hit):
    _, ranges, hits = scan(LidarConfig(beams=360), (0.0, 0.0, 0.0), [(near_edge + 0.2, 0.0, 0.2)])
    assert bool(hits[180]) is hit
    assert ranges[180] == (pytest.approx(near_edge) if hit else 8.0)


def test_moving_discs_are_seen_as_static_ones_are():
    pose = (1.0, -2.0, 0.7)
    moving = disc_at(pose, -math.pi / 2, 2.0, 0.5)
    _, ranges, _ = scan(
        LidarConfig(beams=360), pose, moving=(np.array([moving[:2]]), np.array([0.5]))
    )
    assert ranges[90] == pytest.approx(1.5)
    np.testing.assert_allclose(ranges, expected_scan(pose, full_circle(360), [moving]), atol=1e-9)


def test_the_env_scan_is_taken_from_the_robots_pose_and_heading():
    heading, bearing = 0.7, math.pi / 3  # beam 240 of 360
    env, base = make("logmppi_gym/ForestNav-v0", lidar=LidarConfig(beams=360))
    add_to_world(base, discs=[disc_at((0.0, 0.0, heading), bearing, 0.8, 0.1)])
    env.reset(seed=0)
    obs, _, terminated, _, _ = stand(env, base, (0.0, 0.0, heading))
    assert terminated is False
    assert obs["scan"].shape == (360,)
    assert obs["scan"][240] == pytest.approx(0.7, abs=1e-6)
    assert obs["scan"].min() == obs["scan"][240]


# -- every env id's documented defaults -----------------------------------------------------

CLUTTERED, FOREST = "logmppi_gym/ClutteredNav-v0", "logmppi_gym/ForestNav-v0"
INDOOR, CORRIDOR = "logmppi_gym/IndoorNav-v0", "logmppi_gym/PedestrianCorridor-v0"
CARTPOLE = "logmppi_gym/CartPoleSwingUp-v0"


def _deg(x, y, d):
    return (x, y, math.radians(d))


def costmap_cells(e) -> int:
    return e.observation_space["costmap"].shape[1]


def lidar_of(e):
    return e.sensor.lidar.config


# (env id, what, read off the unwrapped env, the card's value)
DEFAULTS = [
    (CLUTTERED, "v_des", lambda e: e.v_des, 1.5),
    (CLUTTERED, "time_limit steps", lambda e: e.max_steps, 5000),
    (CLUTTERED, "goal", lambda e: e.mission.goals, ((50.0, 50.0, 0.0),)),
    (CLUTTERED, "start", lambda e: e.mission.start, (0.0, 0.0, 0.0)),
    (CLUTTERED, "position_tolerance", lambda e: e.mission.position_tolerance, 0.3),
    (CLUTTERED, "use_heading", lambda e: e.mission.use_heading, False),
    (CLUTTERED, "costmap", lambda e: e.sensor.name, "known"),
    (CLUTTERED, "obstacle_spacing", lambda e: e.generator.obstacle_spacing, 2.0),
    (CLUTTERED, "obstacle_radius", lambda e: e.generator.obstacle_radius, 0.25),
    (CLUTTERED, "obstacle_model", lambda e: e.generator.obstacle_model, "disc"),
    (CLUTTERED, "start_clear_radius", lambda e: e.generator.keep_clear[0], ((0.0, 0.0), 1.0)),
    (CLUTTERED, "stall_timeout", lambda e: e.stall_steps, None),
    (CLUTTERED, "stall_distance", lambda e: e.stall_distance, 0.25),
    (CLUTTERED, "costmap cells", costmap_cells, 340),
    (FOREST, "route", lambda e: e.route, "forest1"),
    (FOREST, "forest", lambda e: e.forest, "generated"),
    (FOREST, "forest_seed", lambda e: e.forest_seed, 0),
    (FOREST, "density", lambda e: e.generator.density, 0.1),
    (FOREST, "clear_radius", lambda e: {r for _, r in e.keep_clear}, {1.0}),
    (FOREST, "v_des", lambda e: e.v_des, 2.0),
    (FOREST, "time_limit steps", lambda e: e.max_steps, 9000),
    (FOREST, "goals", lambda e: e.mission.goals,
     (_deg(20, 20, 45), _deg(-18, 2, 0), _deg(20, -21, 90), _deg(20, 20, 0))),
    (FOREST, "start", lambda e: e.mission.start, (0.0, 0.0, 0.0)),
    (FOREST, "use_heading", lambda e: e.mission.use_heading, True),
    (FOREST, "heading_tolerance", lambda e: e.mission.heading_tolerance, 0.15),
    (FOREST, "costmap", lambda e: e.sensor.name, "lidar"),
    (FOREST, "lidar beams", lambda e: lidar_of(e).beams, 1800),
    (FOREST, "lidar fov", lambda e: lidar_of(e).fov, 2 * math.pi),
    (FOREST, "lidar noise", lambda e: lidar_of(e).range_noise_std, 0.008),
    (FOREST, "lidar min_range", lambda e: lidar_of(e).min_range, 0.1),
    (FOREST, "lidar max_range", lambda e: e.sensor.lidar.max_range, 8.0),
    (FOREST, "costmap cells", costmap_cells, 240),
    (INDOOR, "room_seed", lambda e: e.room_seed, 0),
    (INDOOR, "v_des", lambda e: e.v_des, 0.75),
    (INDOOR, "time_limit steps", lambda e: e.max_steps, 7500),
    (INDOOR, "goals", lambda e: e.mission.goals,
     (_deg(7, 5.1, 45), _deg(5.5, 1.5, 0), _deg(0, 3, 45), _deg(7, 5.1, 45), (0.0, 0.0, 0.0))),
    (INDOOR, "use_heading", lambda e: e.mission.use_heading, True),
    (INDOOR, "costmap", lambda e: e.sensor.name, "lidar"),
    (INDOOR, "lidar noise", lambda e: lidar_of(e).range_noise_std, 0.008),
    (INDOOR, "costmap cells", costmap_cells, 120),
    (CORRIDOR, "num_pedestrians", lambda e: e.num_pedestrians, 8),
    (CORRIDOR, "max_speed", lambda e: e.max_speed, 0.3),
    (CORRIDOR, "corridor_size", lambda e: e.corridor_size, (20.0, 6.0)),
    (CORRIDOR, "pedestrians_see_robot", lambda e: e.pedestrians_see_robot, True),
    (CORRIDOR, "observe_pedestrians", lambda e: e.observe_pedestrians, False),
    (CORRIDOR, "pedestrian radius", lambda e: e.social_force.radius, 0.3),
    (CORRIDOR, "v_des", lambda e: e.v_des, 1.5),
    (CORRIDOR, "time_limit steps", lambda e: e.max_steps, 3000),
    (CORRIDOR, "start", lambda e: e.mission.start, (1.0, 3.0, 0.0)),
    (CORRIDOR, "goal", lambda e: e.mission.goals, ((19.0, 3.0, 0.0),)),
    (CORRIDOR, "costmap", lambda e: e.sensor.name, "lidar"),
    (CORRIDOR, "lidar noise", lambda e: lidar_of(e).range_noise_std, 0.008),
    (CARTPOLE, "max_force", lambda e: e.params.max_force, 10.0),
    (CARTPOLE, "dt", lambda e: e.params.dt, 0.02),
    (CARTPOLE, "pole_length", lambda e: e.params.pole_length, 1.0),
    (CARTPOLE, "masses", lambda e: (e.params.cart_mass, e.params.pole_mass), (1.0, 1.0)),
    (CARTPOLE, "track_limit", lambda e: e.track_limit, None),
    (CARTPOLE, "tolerance", lambda e: (e.tolerance.x, e.tolerance.theta), (0.05, 0.05)),
    (CARTPOLE, "max_episode_steps", lambda e: gym.spec(CARTPOLE).max_episode_steps, 600),
]  # fmt: skip
DEFAULTS += [
    (env_id, what, read, value)
    for env_id in NAV_IDS
    for what, read, value in [
        ("footprint_radius", lambda e: e.robot.footprint_radius, 0.22),
        ("reward", lambda e: dataclasses.astuple(e.reward_config), (1.0, 10.0, 50.0, 0.01)),
        ("dt", lambda e: e.robot.dt, 0.02),
    ]
]


@pytest.mark.parametrize(
    ("env_id", "what", "read", "value"),
    DEFAULTS,
    ids=[f"{short_name(i)}:{w}" for i, w, _, _ in DEFAULTS],
)
def test_a_documented_default(env_id, what, read, value):
    env = gym.make(env_id)
    assert read(env.unwrapped) == value, f"{env_id} default {what}"
    env.close()


def test_the_missions_and_rewards_defaults():
    from logmppi_gym.envs.navigation.env import Mission, RewardConfig

    m = Mission()
    assert (m.goals, m.start) == (((50.0, 50.0, 0.0),), (0.0, 0.0, 0.0))
    assert (m.position_tolerance, m.heading_tolerance, m.use_heading) == (0.3, 0.15, False)
    assert dataclasses.astuple(RewardConfig()) == (1.0, 10.0, 50.0, 0.01)
    for frozen in (m, RewardConfig()):
        with pytest.raises(dataclasses.FrozenInstanceError):
            frozen.__setattr__(dataclasses.fields(frozen)[0].name, None)


@pytest.mark.parametrize("env_id", [*NAV_IDS, CARTPOLE], ids=short_name)
def test_every_env_renders_to_an_array_or_a_window(env_id):
    assert gym.spec(env_id).entry_point  # registered
    env = gym.make(env_id)
    assert env.unwrapped.metadata["render_modes"] == ["human", "rgb_array"]
    assert env.unwrapped.metadata["render_fps"] == 50  # one frame per 0.02 s step


def test_the_navigation_base_envs_documented_defaults():
    from logmppi_gym.envs.navigation.env import NavigationEnv
    from logmppi_gym.envs.navigation.problem import NavigationCost

    base = NavigationEnv()
    assert (base.v_des, base.max_steps, base.stall_steps, base.stall_distance) == (
        1.5, 7500, None, 0.25
    )  # fmt: skip
    assert base.sensor.name == "known"
    assert base.cost == NavigationCost()
    assert base.planning_problem().cost == NavigationCost()
    assert NavigationEnv.default_lidar == LidarConfig()
    assert base.world is None and base.plan is None


def test_cluttered_navs_lidar_is_the_default_scanner_without_noise():
    env = gym.make(CLUTTERED, costmap="lidar", **NAV[CLUTTERED])
    assert env.unwrapped.sensor.lidar.config == LidarConfig()
    assert env.unwrapped.sensor.lidar.config.range_noise_std == 0.0


@pytest.mark.parametrize("env_id", NAV_IDS, ids=short_name)
def test_an_action_below_the_box_is_saturated_at_its_low_corner(env_id):
    env, base = make(env_id)
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(obs["velocity"], (0.0, 0.0))  # at rest
    assert info["speed"] == 0.0
    _, _, _, _, info = env.step(np.array([-9.0, -9.0], np.float32))
    assert base.velocity == (-base.v_des, -1.5)
    assert info["action_saturated"] is True and info["speed"] == -base.v_des


def test_a_robot_that_cannot_reverse_has_zero_as_its_lowest_speed_in_the_env():
    from logmppi_gym.models.unicycle import JACKAL

    robot = dataclasses.replace(JACKAL, allow_reverse=False)
    env = gym.make(CLUTTERED, robot=robot, **NAV[CLUTTERED])
    np.testing.assert_array_equal(env.action_space.low, [0.0, -1.5])


def test_the_frame_rate_is_the_control_rate_of_the_robot():
    from logmppi_gym.models.unicycle import JACKAL

    env = gym.make(CLUTTERED, robot=dataclasses.replace(JACKAL, dt=0.05), **NAV[CLUTTERED])
    assert env.unwrapped.metadata["render_fps"] == 20


def test_the_stall_window_is_exactly_stall_timeout_long():
    env, base = make(CLUTTERED, stall_timeout=0.1)  # 5 steps
    env.reset(seed=0)
    stand(env, base, (1.0, 5.0, 0.0))  # step 1: 5.1 m from the start
    flags = [stand(env, base, (1.0, 5.0, 0.0))[3] for _ in range(5)]  # steps 2-6, at rest
    # Step 5's window reaches back to the start; step 6's holds only the rest.
    assert flags == [False, False, False, False, True]


@pytest.mark.parametrize("env_id", NAV_IDS, ids=short_name)
def test_the_path_length_adds_up_every_step(env_id):
    env, _ = make(env_id)
    env.reset(seed=0)
    for _ in range(3):
        info = env.step(np.array([0.5, 0.0], np.float32))[-1]
    assert info["path_length"] == pytest.approx(3 * 0.5 * 0.02)


def test_an_env_without_a_render_mode_draws_nothing_and_warns_nothing():
    import warnings

    env, base = make(CLUTTERED)
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.step(STOP)
    assert base._viewer is None


def test_human_mode_draws_every_step():
    import warnings

    env, base = make(CLUTTERED, render_mode="human")
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # no display: drawn off screen, with a warning
        env.step(STOP)
    assert base._viewer is not None
    env.close()


@pytest.mark.parametrize("env_id", NAV_IDS, ids=short_name)
def test_info_at_the_reset(env_id):
    env, _ = make(env_id)
    _, info = env.reset(seed=0)
    assert set(info) == keys_of(env_id)
    assert (info["is_success"], info["collision"], info["stalled"]) == (False, False, False)
    assert info["action_saturated"] is False and info["speed"] == 0.0
    assert (info["goal_index"], info["goals_reached"], info["path_length"]) == (0, 0, 0.0)
    assert info["reward_terms"] == {}


def test_a_frame_after_close_is_drawn_again():
    env, base = make(CLUTTERED, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    env.close()
    assert base._viewer is None
    np.testing.assert_array_equal(env.render(), first)


def test_the_first_scan_is_taken_at_the_reset_whatever_the_scan_rate():
    env, _ = make(FOREST, lidar=LidarConfig(beams=360, scan_every=5))
    obs, _ = env.reset(seed=0)
    assert obs["scan"].min() < 8.0  # trees within the 8 m range are seen at once


def test_the_class_metadata_holds_the_render_modes_and_rate_only():
    from logmppi_gym.envs.navigation.env import NavigationEnv

    assert NavigationEnv.metadata == {"render_modes": ["human", "rgb_array"], "render_fps": 50}


def test_a_frame_asked_of_an_env_without_a_render_mode_says_how_to_get_one():
    env, _ = make(CLUTTERED)
    env.reset(seed=0)
    message = r"WARN: render\(\) called without a render_mode; pass render_mode='rgb_array'"
    with pytest.warns(UserWarning, match=message):
        assert env.unwrapped.render() is None


@pytest.mark.parametrize(
    ("make_it", "match"),
    [
        (lambda: gym.make(CLUTTERED, time_limit=0.0), r"time_limit must be a finite number > 0 s,"),
        (lambda: gym.make(CLUTTERED, stall_timeout=0.0),
         r"stall_timeout must be a finite number > 0 s,"),
        (lambda: gym.make(CLUTTERED, stall_distance=0.0),
         r"stall_distance must be a finite number > 0 m,"),
        (lambda: gym.make(CLUTTERED, v_des=0.0), r"v_des must be in \(0, 2.0\] m/s, got 0.0"),
        (lambda: gym.make(CLUTTERED, render_mode="bogus"), "render_mode"),
        (lambda: gym.make(CLUTTERED, costmap_config={"bogus": 1}),
         r"costmap_config has unknown field\(s\) \['bogus'\]"),
        (lambda: gym.make(CLUTTERED, cost={"bogus": 1}), r"^cost has unknown field\(s\)"),
    ],
    ids=["time_limit", "stall_timeout", "stall_distance", "v_des", "render_mode",
         "costmap_config", "cost"],
)  # fmt: skip
def test_a_bad_setting_is_refused_by_name_and_unit(make_it, match):
    with pytest.raises(ValueError, match=match):
        make_it()


@pytest.mark.parametrize(
    ("field", "unit"), [("position_tolerance", "m"), ("heading_tolerance", "rad")]
)
def test_a_bad_tolerance_is_refused_by_name_and_unit(field, unit):
    from logmppi_gym.envs.navigation.env import Mission

    with pytest.raises(ValueError, match=f"{field} must be a finite number > 0 {unit},"):
        Mission(**{field: 0.0})


@pytest.mark.parametrize("action", [np.zeros(3), np.zeros(1), np.array([0.0, np.nan])])
def test_an_action_that_is_not_two_finite_numbers_is_refused(action):
    env, _ = make(CLUTTERED)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be two finite numbers"):
        env.unwrapped.step(action)
