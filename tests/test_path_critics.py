"""The path critics (``NavigationCost(guidance="path")``): each critic's value on hand-worked
rollouts, on the lane kernels and the torch path; the two paths against each other on random
rollouts; the gates, the replanning, the settings; the default left as it was."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from logmppi_gym.agents import fused
from logmppi_gym.agents.factory import make_agent
from logmppi_gym.envs.navigation import ClutteredNavEnv
from logmppi_gym.envs.navigation.costmap import Costmap
from logmppi_gym.envs.navigation.global_path import PathPlannerConfig
from logmppi_gym.envs.navigation.path_critics import PathCritics, PathField
from logmppi_gym.envs.navigation.problem import NavigationCost, NavigationProblem
from logmppi_gym.models.unicycle import JACKAL, DiffDriveParams
from tests.registry import SMALL

RES = 0.1
ORIGIN = np.array([-10.0, -10.0])
ROW_Y = 0.05  # the centre of the map row the hand-made paths run along
ONLY = {
    name: 0.0
    for name in ("cost_weight", "path_align_weight", "path_follow_weight", "path_angle_weight",
                 "goal_weight", "goal_angle_weight", "prefer_forward_weight")
}  # fmt: skip


def critics(**weights) -> PathCritics:
    """The critics with every weight 0 but those given."""
    return PathCritics(**{**ONLY, **weights})


def problem(data=None, pose=(0.05, ROW_Y, 0.0), goal=(8.05, ROW_Y, 0.0), use_kernel=True,
            robot=JACKAL, goal_heading=True, **settings):  # fmt: skip
    """A guided problem at ``pose`` on a free 20 m map at 0.1 m (or ``data``), double precision,
    after one update (which plans)."""
    cost = NavigationCost(guidance="path", **settings)
    p = NavigationProblem(1.0, robot=robot, cost=cost, use_kernel=use_kernel,
                          goal_heading=goal_heading)  # fmt: skip
    p.bind(torch.device("cpu"), torch.float64)
    data = np.zeros((200, 200), np.uint8) if data is None else data
    obs = {"pose": np.array(pose), "goal": np.array(goal), "costmap": data[None],
           "costmap_origin": ORIGIN, "costmap_resolution": np.array([RES])}  # fmt: skip
    p.update(obs)
    return p


def cost_of(p: NavigationProblem, x0, v: float, w: float, steps: int) -> float:
    """The state cost of constant controls ``(v, w)`` for ``steps`` steps from ``x0``."""
    controls = torch.zeros(1, steps, 2, dtype=torch.float64)
    controls[..., 0], controls[..., 1] = v, w
    return float(fused.evaluate(p, torch.tensor(x0, dtype=torch.float64), controls).cost[0])


@pytest.mark.parametrize("use_kernel", [True, False])
@pytest.mark.parametrize(
    ("steps", "expected"),
    [(100, 5.0 * 3.0), (250, 0.0), (200, 5.0 * 1.0)],  # the carrot at 5 m: 5 |x_N - 5|
)
def test_path_follow_is_the_distance_of_the_last_pose_to_the_carrot(use_kernel, steps, expected):
    p = problem(use_kernel=use_kernel, critics=critics(path_follow_weight=5.0))
    np.testing.assert_allclose(p.guidance.carrot, (5.05, ROW_Y), atol=1e-12)
    cost = cost_of(p, (0.05, ROW_Y, 0.0), 1.0, 0.0, steps)
    assert cost == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("use_kernel", [True, False])
@pytest.mark.parametrize("offset_cells", [0, 3, -7])
def test_path_align_is_the_mean_distance_to_the_path(use_kernel, offset_cells):
    p = problem(use_kernel=use_kernel, critics=critics(path_align_weight=10.0))
    # Along the path's row, offset_cells rows off it: every pose that far from the path's cells.
    x0 = (0.05, ROW_Y + offset_cells * RES, 0.0)
    cost = cost_of(p, x0, 1.0, 0.0, 250)
    assert cost == pytest.approx(10.0 * abs(offset_cells) * RES, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("use_kernel", [True, False])
@pytest.mark.parametrize(
    ("value", "graded", "collides"),
    [(0, 0.0, False), (1, 1.0, False), (100, 100.0, False), (252, 252.0, False),
     (253, 0.0, True), (254, 0.0, True), (255, 0.0, False)],
)  # fmt: skip
def test_cost_critic_grades_inflated_cells_and_collides_on_inscribed_ones(
    use_kernel, value, graded, collides
):
    data = np.zeros((200, 200), np.uint8)
    data[103, 100:160] = value  # the row 0.3 m above the path's, from x = 0 to 6 m
    p = problem(data, use_kernel=use_kernel, critics=critics(cost_weight=3.81))
    cost = cost_of(p, (0.05, ROW_Y + 3 * RES, 0.0), 1.0, 0.0, 250)  # 5 m along that row
    expected = 3.81 / 254 * graded + (1e7 * 0.02 * 250 if collides else 0.0)
    assert cost == pytest.approx(expected, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("use_kernel", [True, False])
def test_unknown_cells_collide_when_the_cost_says_so(use_kernel):
    data = np.zeros((200, 200), np.uint8)
    data[103, 100:160] = 255
    p = problem(data, use_kernel=use_kernel, critics=critics(cost_weight=3.81),
                unknown_is_obstacle=True)  # fmt: skip
    assert cost_of(p, (0.05, ROW_Y + 3 * RES, 0.0), 1.0, 0.0, 250) == pytest.approx(1e7 * 5.0)


@pytest.mark.parametrize("use_kernel", [True, False])
def test_collision_threshold_closes_inflated_cells(use_kernel):
    data = np.zeros((200, 200), np.uint8)
    data[103, 100:160] = 100
    p = problem(data, use_kernel=use_kernel,
                critics=critics(cost_weight=3.81, collision_threshold=100))  # fmt: skip
    assert cost_of(p, (0.05, ROW_Y + 3 * RES, 0.0), 1.0, 0.0, 250) == pytest.approx(1e7 * 5.0)
    p = problem(data, use_kernel=use_kernel,
                critics=critics(cost_weight=3.81, collision_threshold=101))  # fmt: skip
    assert cost_of(p, (0.05, ROW_Y + 3 * RES, 0.0), 1.0, 0.0, 250) == pytest.approx(
        3.81 / 254 * 100
    )


@pytest.mark.parametrize("use_kernel", [True, False])
def test_path_angle_turns_a_robot_facing_away_from_the_carrot(use_kernel):
    weights = {"path_angle_weight": 2.2}
    p = problem(pose=(0.05, ROW_Y, math.pi / 2), use_kernel=use_kernel, critics=critics(**weights))
    assert p.guidance.angle_on
    # Standing still facing +y, the carrot straight ahead along +x: 90 degrees off.
    assert cost_of(p, (0.05, ROW_Y, math.pi / 2), 0.0, 0.0, 10) == pytest.approx(2.2 * math.pi / 2)
    # Within max_angle_to_carrot (45 degrees) of the bearing the critic is off.
    p = problem(pose=(0.05, ROW_Y, 0.7), use_kernel=use_kernel, critics=critics(**weights))
    assert not p.guidance.angle_on
    assert cost_of(p, (0.05, ROW_Y, 0.7), 0.0, 0.0, 10) == 0.0


@pytest.mark.parametrize("use_kernel", [True, False])
@pytest.mark.parametrize(
    ("goal_x", "goal_yaw", "expected"),
    [
        (1.05, 0.0, 5.0 * 1.0),  # 1 m left: the goal critic only (<= 1.4 m)
        (0.45, math.pi / 2, 5.0 * 0.4 + 3.0 * math.pi / 2),  # 0.4 m: and the goal angle (<= 0.5)
        (2.05, 0.0, 0.0),  # 2 m: neither
    ],
)
def test_goal_critics_near_the_goal(use_kernel, goal_x, goal_yaw, expected):
    p = problem(goal=(goal_x, ROW_Y, goal_yaw), use_kernel=use_kernel,
                critics=critics(goal_weight=5.0, goal_angle_weight=3.0))  # fmt: skip
    assert cost_of(p, (0.05, ROW_Y, 0.0), 0.0, 0.0, 20) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("use_kernel", [True, False])
def test_goal_angle_is_off_where_the_goal_heading_is_not_part_of_the_task(use_kernel):
    # 0.4 m from a goal whose yaw is 90 deg off the robot's: only the goal critic's 5 * 0.4.
    p = problem(goal=(0.45, ROW_Y, math.pi / 2), use_kernel=use_kernel, goal_heading=False,
                critics=critics(goal_weight=5.0, goal_angle_weight=3.0))  # fmt: skip
    assert p.guidance.weights()["goal_angle"] == 0.0
    assert cost_of(p, (0.05, ROW_Y, 0.0), 0.0, 0.0, 20) == pytest.approx(5.0 * 0.4, rel=1e-9)


# Whether each env's success needs the goal's heading, from its documented mission.
GOAL_HEADING = {"ClutteredNav": False, "ForestNav": True,
                "IndoorNav": True, "PedestrianCorridor": False, "BARN": False}  # fmt: skip


@pytest.mark.parametrize("env_id", [i for i in SMALL if "CartPole" not in i])
def test_envs_aim_at_the_goal_heading_only_where_success_needs_it(env_id):
    env = gym.make(env_id, **SMALL[env_id], cost={"guidance": "path"})
    name = env_id.split("/")[1].removesuffix("-v0")
    assert env.unwrapped.planning_problem().guidance.goal_heading is GOAL_HEADING[name]


@pytest.mark.parametrize(
    ("left", "on"),
    [
        (8.0, {"cost", "align", "follow"}),
        (1.45, {"cost", "align", "follow"}),
        (1.35, {"cost", "align", "goal"}),
        (0.55, {"cost", "align", "goal"}),
        (0.45, {"goal", "goal_angle"}),
    ],
)
def test_gates_by_the_path_left(left, on):
    p = problem(goal=(0.05 + left, ROW_Y, 0.0))
    assert p.guidance.remaining == pytest.approx(left)
    w = p.guidance.weights()
    assert {name for name, value in w.items() if value > 0 and name != "forward"} == on


@pytest.mark.parametrize(
    ("left", "on"),
    [
        (1.4, {"cost", "align", "follow", "goal"}),  # at a threshold its critic is on
        (math.nextafter(1.4, 0.0), {"cost", "align", "goal"}),
        (0.5, {"cost", "align", "goal", "goal_angle"}),
        (math.nextafter(0.5, 0.0), {"goal", "goal_angle"}),
        (math.nextafter(1.4, 2.0), {"cost", "align", "follow"}),
        (math.nextafter(0.5, 1.0), {"cost", "align", "goal"}),
    ],
)
def test_gates_at_their_thresholds(left, on):
    g = problem().guidance
    g.remaining = left
    assert {name for name, value in g.weights().items() if value > 0 and name != "forward"} == on


@pytest.mark.parametrize("use_kernel", [True, False])
@pytest.mark.parametrize(
    ("offset", "reach", "on"),
    [(0.95, 0.9, False), (0.95, 1.0, True), (0.95, 0.0, False), (0.0, 0.0, True)],
)
def test_path_align_waits_until_the_nominal_reaches_along_the_path(use_kernel, offset, reach, on):
    p = problem(use_kernel=use_kernel,
                critics=critics(path_align_weight=10.0, path_align_offset=offset))  # fmt: skip
    x0 = torch.tensor((0.05, ROW_Y, 0.0), dtype=torch.float64)
    steps = 100
    nominal = torch.zeros(steps, 2, dtype=torch.float64)
    nominal[:, 0] = reach / (steps * p.dt)  # straight along the path, ending ``reach`` ahead
    p.observe_nominal(x0, nominal)
    assert p.guidance.weights()["align"] == (10.0 if on else 0.0)
    # The gate reaches the kernels: a rollout 0.3 m off the path costs PathAlign only when on.
    cost = cost_of(p, (0.05, ROW_Y + 0.3, 0.0), 1.0, 0.0, 250)
    assert cost == pytest.approx(10.0 * 0.3 if on else 0.0, rel=1e-6, abs=1e-9)


def test_the_carrot_moves_on_along_the_straight_line_to_a_goal_off_the_map():
    # The map ends at x = 10 m; the path reaches its edge, then runs straight to x = 30.05 m.
    p = problem(goal=(30.05, ROW_Y, 0.0), critics=critics(path_follow_weight=5.0))
    for x in (2.05, 4.05, 6.05, 8.05, 10.05, 12.05, 14.05):
        obs = _obs(np.zeros((200, 200), np.uint8), goal=(30.05, ROW_Y, 0.0))
        obs["pose"] = np.array([x, ROW_Y, 0.0])
        p.update(obs)
        # The robot's place on the path is its nearest tracked point, at most a cell off.
        assert p.guidance.remaining == pytest.approx(30.05 - x, abs=RES + 1e-9)
        np.testing.assert_allclose(p.guidance.carrot, (x + 5.0, ROW_Y), atol=RES + 1e-9)


def test_path_align_stays_on_once_the_nominal_reached_the_offset_until_a_reset():
    p = problem(critics=critics(path_align_weight=10.0, path_align_offset=0.95))
    x0 = torch.tensor((0.05, ROW_Y, 0.0), dtype=torch.float64)
    rest, going = torch.zeros(100, 2, dtype=torch.float64), torch.zeros(100, 2, dtype=torch.float64)
    going[:, 0] = 1.0 / (100 * p.dt)  # ends 1 m ahead
    ons = []
    for nominal in (rest, going, rest):
        p.observe_nominal(x0, nominal)
        ons.append(p.guidance.weights()["align"] > 0)
    blocked = np.zeros((200, 200), np.uint8)
    blocked[95:106, 140] = 254  # across the path at x = 4 m: a new plan at once
    plans = p.guidance.plans
    p.update(_obs(blocked))
    p.observe_nominal(x0, rest)
    assert p.guidance.plans == plans + 1
    ons.append(p.guidance.weights()["align"] > 0)  # a new path keeps the latch
    p.reset()
    p.update(_obs(np.zeros((200, 200), np.uint8)))
    p.observe_nominal(x0, rest)
    ons.append(p.guidance.weights()["align"] > 0)
    assert ons == [False, True, True, True, False]


def test_path_align_gate_reads_only_as_far_along_as_the_nominal_drove():
    # A corridor one cell wide along y = 0.05, closed behind the robot, open 4 m ahead: the path
    # runs out 4 m along it, then back to the goal at (0.05, 2.05), above the robot.
    data = np.zeros((200, 200), np.uint8)
    data[[99, 101], 99:140] = 254
    data[100, 99] = 254
    p = problem(data, goal=(0.05, 2.05, 0.0),
                critics=critics(path_align_weight=10.0, path_align_offset=0.95))  # fmt: skip
    assert p.guidance.remaining > 7.0
    x0 = torch.tensor((0.05, ROW_Y, math.pi / 2), dtype=torch.float64)
    nominal = torch.zeros(100, 2, dtype=torch.float64)
    nominal[:, 0] = 1.9 / (100 * p.dt)  # 1.9 m straight up, ending 0.1 m from the goal
    p.observe_nominal(x0, nominal)
    # Only the path's first 1.9 m (and a cell) are within its reach: the nearest of those is the
    # robot's own point, no reach along the path.
    assert p.guidance.weights()["align"] == 0.0


@pytest.mark.parametrize(("offset", "on"), [(1.0, False), (0.0, True)])
def test_a_controller_at_rest_starts_with_path_align_off_at_an_offset(offset, on):
    env_id = "logmppi_gym/ClutteredNav-v0"
    cost = {"guidance": "path", "critics": {"path_align_offset": offset}}
    env = gym.make(env_id, cost=cost, **SMALL[env_id])
    agent = make_agent("mppi", env, seed=0)
    obs, _ = env.reset(seed=0)
    agent.reset(seed=0)
    agent.act(obs)  # the nominal is zero: its rollout stays at the robot
    assert agent.controller.problem.guidance.align_on is on


@pytest.mark.parametrize("use_kernel", [True, False])
def test_prefer_forward_charges_reversing(use_kernel):
    robot = DiffDriveParams(allow_reverse=True)
    p = problem(robot=robot, use_kernel=use_kernel, critics=critics(prefer_forward_weight=5.0))
    assert cost_of(p, (0.05, ROW_Y, 0.0), -0.5, 0.0, 50) == pytest.approx(5.0 * 0.5 * 50 * 0.02)
    assert cost_of(p, (0.05, ROW_Y, 0.0), 0.5, 0.0, 50) == 0.0


def test_kernels_and_torch_agree_on_random_rollouts_amid_obstacles():
    env = ClutteredNavEnv(world_size=10.0, obstacle_spacing=1.5)
    env.reset(seed=3)
    env.pose = (5.6, 5.0, 0.5)  # on free ground, obstacles within a metre
    obs = env._observation()
    cost = NavigationCost(guidance="path")
    fast = NavigationProblem(1.5, cost=cost)
    ref = NavigationProblem(1.5, cost=cost, use_kernel=False)
    for p in (fast, ref):
        p.bind(torch.device("cpu"), torch.float64)
    x0 = fast.update(obs)
    ref.update(obs)
    g = torch.Generator().manual_seed(0)
    v = torch.rand(500, 60, 2, generator=g, dtype=torch.float64) * torch.tensor(
        [1.5, 3.0]
    ) - torch.tensor([0.0, 1.5])
    a, b = fused.evaluate(fast, x0, v).cost, ref.evaluate(x0, v).cost
    torch.testing.assert_close(a, b, rtol=1e-9, atol=1e-6)
    assert (a > 1e5).any() and (a < 1e5).any()  # some rollouts hit obstacles, some do not


def test_path_field_is_the_distance_to_the_nearest_path_cell():
    cm = Costmap(np.zeros((40, 60), np.uint8), (0.0, 0.0), RES)
    p = problem()
    path = p.guidance.path
    field = PathField.of(path, cm, margin=0.5)
    assert (field.height, field.width) == (50, 70)
    grid = field.distance.reshape(52, 72)[1:-1, 1:-1]
    rows = np.arange(50)
    # The path runs along y = 0.05 from x = 0.05: map row 0, field row 5; columns from 5.
    expected_at_col_30 = np.abs(rows - 5) * RES
    np.testing.assert_allclose(grid[:, 30], expected_at_col_30, rtol=1e-6)
    assert grid[5, 0] == pytest.approx(0.5, rel=1e-6)  # 5 cells before the path's first cell


def _obs(data, goal=(8.05, ROW_Y, 0.0)):
    return {"pose": np.array([0.05, ROW_Y, 0.0]), "goal": np.array(goal), "costmap": data[None],
            "costmap_origin": ORIGIN, "costmap_resolution": np.array([RES])}  # fmt: skip


@pytest.mark.parametrize(("margin", "taken"), [(0.0, True), (0.1, False)])
def test_a_plan_at_the_rate_replaces_the_path_only_when_cheaper_by_the_margin(margin, taken):
    data = np.zeros((200, 200), np.uint8)
    p = problem(data, planner=PathPlannerConfig(replan_frequency=1.0, switch_margin=margin))
    g = p.guidance
    assert (g.plans, g.period) == (1, 50)
    for _ in range(49):
        p.update(_obs(data))
    assert g.plans == 1
    p.update(_obs(data))  # 50 steps of 0.02 s: 1 s; the same map gives the same path
    assert g.plans == (2 if taken else 1)
    for _ in range(49):
        p.update(_obs(data))
    assert g.plans == (2 if taken else 1)  # the timer started again either way
    p.update(_obs(data))
    assert g.plans == (3 if taken else 1)


def test_replans_at_once_on_a_new_goal_and_when_the_path_is_blocked():
    data = np.zeros((200, 200), np.uint8)
    p = problem(data)
    g = p.guidance
    p.update(_obs(data, goal=(7.05, ROW_Y, 0.0)))
    assert g.plans == 2
    blocked = data.copy()
    blocked[95:106, 140] = 254  # across the path at x = 4 m
    p.update(_obs(blocked, goal=(7.05, ROW_Y, 0.0)))
    assert g.plans == 3
    cols = np.floor((g.path.points[:, 0] - ORIGIN[0]) / RES).astype(int)
    rows = np.floor((g.path.points[:, 1] - ORIGIN[1]) / RES).astype(int)
    assert (blocked[rows, cols] < 253).all()
    p.update(_obs(blocked, goal=(7.05, ROW_Y, 0.0)))
    assert g.plans == 3  # the new path is clear
    p.reset()
    assert g.path is None and p.path is None


def test_default_cost_keeps_the_papers_kernels():
    p = NavigationProblem(1.0)
    assert p.cost.guidance is None and p.guidance is None
    p.set_costmap(Costmap(np.zeros((10, 10), np.uint8), (0.0, 0.0), RES))
    assert p.lane_task(torch.zeros(3), np.float32).module == "logmppi_gym.envs.navigation.kernels"
    assert p.path is None


def test_settings_from_mappings_and_bad_settings_named():
    cost = NavigationCost(guidance="path", critics={"path_follow_weight": 7.0},
                          planner={"replan_frequency": 2.0})  # fmt: skip
    assert cost.critics.path_follow_weight == 7.0 and cost.planner.replan_frequency == 2.0
    with pytest.raises(ValueError, match="guidance must be one of"):
        NavigationCost(guidance="paths")
    with pytest.raises(ValueError, match=r"critics has unknown field\(s\) \['follow'\]"):
        NavigationCost(critics={"follow": 1.0})
    with pytest.raises(ValueError, match="path_align_weight must be a finite number >= 0"):
        PathCritics(path_align_weight=-1.0)
    with pytest.raises(ValueError, match="collision_threshold must be an integer in"):
        PathCritics(collision_threshold=255)
    with pytest.raises(ValueError, match="carrot_time must be a finite number > 0"):
        PathCritics(carrot_time=0.0)


NAVIGATION_IDS = [i for i in SMALL if "CartPole" not in i]


@pytest.mark.parametrize("env_id", NAVIGATION_IDS)
@pytest.mark.parametrize("scheme", ["mppi", "log-mppi"])
def test_every_navigation_env_takes_the_guidance(env_id, scheme):
    env = gym.make(env_id, **SMALL[env_id], cost={"guidance": "path"})
    agent = make_agent(scheme, env, seed=0, num_samples=64, horizon=60)
    obs, _ = env.reset(seed=0)
    agent.reset(seed=0)
    for _ in range(3):
        obs, *_ = env.step(agent.act(obs))
    path = agent.controller.problem.path
    assert path is not None and path.shape[1] == 2 and len(path) >= 2
    # The path starts where the robot was at its plan, on the costmap's grid.
    assert np.isfinite(path).all()


def test_the_plan_and_the_viewer_show_the_path():
    env = gym.make("logmppi_gym/BARN-v0", world=0, cost={"guidance": "path"},
                   render_mode="rgb_array")  # fmt: skip
    agent = make_agent("mppi", env, seed=0, num_samples=64, horizon=60)
    obs, _ = env.reset(seed=0)
    agent.reset(seed=0)
    env.step(agent.act(obs))
    path = agent.controller.problem.path
    assert agent.plan.global_path is path
    env.unwrapped.attach_plan(agent.plan)
    frame = env.render()
    assert frame.ndim == 3
    drawn = np.column_stack(env.unwrapped._viewer._global_path.get_data())
    np.testing.assert_array_equal(drawn, path)


@pytest.mark.parametrize("use_kernel", [True, False])
def test_scale_multiplies_every_critic_but_not_the_collision_charge(use_kernel):
    data = np.zeros((200, 200), np.uint8)
    data[103, 100:130] = 100  # graded under the first 3 m of the rollout's row
    data[103, 130:160] = 253  # a collision under the rest (x from 3 to 6 m)
    x0 = (0.05, ROW_Y + 3 * RES, 0.0)
    both = {"cost_weight": 3.81, "path_align_weight": 10.0, "path_follow_weight": 5.0}
    base = problem(data, use_kernel=use_kernel, critics=critics(**both))
    scaled = problem(data, use_kernel=use_kernel, critics=critics(**both, scale=2.5))
    collisions = 1e7 * 0.02 * 103  # the poses at x >= 3.0: steps 148 to 250
    a, b = cost_of(base, x0, 1.0, 0.0, 250), cost_of(scaled, x0, 1.0, 0.0, 250)
    assert a > collisions
    assert b - collisions == pytest.approx(2.5 * (a - collisions), rel=1e-6)
