import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker
from hypothesis import given, settings
from hypothesis import strategies as st

from logmppi_gym import make_agent
from logmppi_gym.agents import fused
from logmppi_gym.envs.navigation import (
    ClutteredNavEnv,
    Costmap,
    Inflation,
    NavigationCost,
    NavigationProblem,
    PoissonForestGenerator,
    inflate,
    poisson_disk,
)
from logmppi_gym.envs.navigation.worlds import footprint_hits_circles
from logmppi_gym.models import unicycle

ENV_ID = "logmppi_gym/ClutteredNav-v0"
SMALL = {"world_size": 10.0, "obstacle_spacing": 3.0}


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000), spacing=st.sampled_from([1.5, 2.0, 3.0]))
def test_generator_keeps_spacing_and_clear_start_goal(seed, spacing):
    gen = PoissonForestGenerator(
        bounds=(0, 0, 15, 15), obstacle_spacing=spacing, keep_clear=(((0, 0), 1.0), ((15, 15), 1.0))
    )
    world = gen(np.random.default_rng(seed))
    c = world.centers
    assert world.num_obstacles > 0
    d = np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= spacing
    for p in [(0, 0), (15, 15)]:
        assert np.all(np.hypot(c[:, 0] - p[0], c[:, 1] - p[1]) - world.radii > 1.0)
    assert np.all((c >= 0) & (c < 15))


def test_generator_is_deterministic_by_seed():
    gen = PoissonForestGenerator(bounds=(0, 0, 10, 10))
    a, b, c = (gen(np.random.default_rng(s)) for s in (1, 1, 2))
    np.testing.assert_array_equal(a.centers, b.centers)
    assert a.centers.shape != c.centers.shape or not np.array_equal(a.centers, c.centers)


@pytest.mark.parametrize(
    ("position", "center", "radius", "hit"),
    [
        ((0, 0), (0.5, 0.0), 0.279, False),  # the robot's disc ends at 0.22, the obstacle at 0.221
        ((0, 0), (0.5, 0.0), 0.281, True),
        ((0, 0), (0.3, 0.4), 0.279, False),  # 0.5 m apart along a diagonal
        ((0, 0), (0.3, 0.4), 0.281, True),
        ((1, 2), (1.0, 2.0), 0.01, True),
    ],
)
def test_collision_is_exact(position, center, radius, hit):
    assert footprint_hits_circles(position, 0.22, np.array([center]), np.array([radius])) is hit


def test_inflation_matches_costmap_2d_formula():
    lethal = np.zeros((41, 41), dtype=bool)
    lethal[20, 20] = True
    res = 0.05
    inflation = Inflation(res, 0.1, 0.5, 3.0)
    cost = inflate(lethal, inflation)
    rows, cols = np.indices(lethal.shape)
    d = np.hypot(rows - 20, cols - 20) * res
    expected = np.where(d <= 0.5, np.floor(252 * np.exp(-3.0 * (d - 0.1))), 0)
    expected = np.where(d <= 0.1, 253, expected)
    expected[20, 20] = 254
    np.testing.assert_array_equal(cost, expected.astype(np.uint8))
    assert inflation.cost(np.array([0.0, 1.0, 12.0])).tolist() == [254, 253, 0]


def test_env_and_model_agree():
    env = ClutteredNavEnv(**SMALL)
    env.reset(seed=0)
    controls = np.column_stack([np.full(100, 0.8), np.linspace(-1, 1, 100)])
    states = unicycle.rollout(
        torch.tensor(env.pose, dtype=torch.float64),
        torch.as_tensor(controls).unsqueeze(0),
        env.robot.dt,
    )[0].numpy()
    for k, u in enumerate(controls):
        env.step(u.astype(np.float32))
        np.testing.assert_allclose(env.pose, states[k + 1], atol=1e-9)


def _problem_with_map(use_kernel):
    data = np.zeros((40, 40), dtype=np.uint8)
    data[20, 30] = 254  # the cell [1.5, 1.55) x [1.0, 1.05) with origin (0, 0) and 0.05 m cells
    data[5, 5] = 255  # unknown: free for the controller
    p = NavigationProblem(1.5, use_kernel=use_kernel)
    p.set_costmap(Costmap(data, np.zeros(2), 0.05))
    p.goal = np.array([3.0, 1.0, 0.0])
    p.heading_target = 0.0
    return p


@pytest.mark.parametrize("use_kernel", [True, False])
@pytest.mark.parametrize(
    ("pose", "crash"),
    [
        ((1.30, 1.02, 0.0), True),  # front point (1.52, 1.02) on the lethal cell
        ((1.30, 1.02, 0.3), False),
        ((1.52, 0.80, math.pi / 2), True),  # turned: the front point is on it again
        ((1.74, 1.02, 0.0), True),  # back point
        ((1.52, 1.24, 0.0), True),  # right point
        ((0.03, 0.27, 0.0), False),  # front point (0.25, 0.27) on the unknown cell
        ((-5.0, -5.0, 0.0), False),  # off the map
    ],
)
def test_footprint_lookup_on_hand_made_map(use_kernel, pose, crash):
    p = _problem_with_map(use_kernel)
    # One zero-speed step keeps the robot at the pose: the cost is the step's cost.
    controls = torch.zeros(1, 1, 2)
    cost = float(fused.evaluate(p, torch.tensor(pose), controls).cost[0])
    state = p.q_xy * ((pose[0] - 3.0) ** 2 + (pose[1] - 1.0) ** 2) + p.q_theta * pose[2] ** 2
    assert cost == pytest.approx((state + (1e7 if crash else 0.0)) * p.dt, rel=1e-4)


def test_kernel_matches_reference_cost():
    env = ClutteredNavEnv(world_size=10.0, obstacle_spacing=1.5)
    env.reset(seed=3)
    env.pose = (5.0, 5.0, 0.5)  # amid the obstacles
    obs = env._observation()
    fast, ref = NavigationProblem(1.5), NavigationProblem(1.5, use_kernel=False)
    for p in (fast, ref):
        p.bind(torch.device("cpu"), torch.float64)
    x0 = fast.update(obs)
    ref.update(obs)
    g = torch.Generator().manual_seed(0)
    v = torch.rand(500, 200, 2, generator=g, dtype=torch.float64) * torch.tensor(
        [1.5, 3.0]
    ) - torch.tensor([0.0, 1.5])
    a, b = fused.evaluate(fast, x0, v).cost, ref.evaluate(x0, v).cost
    torch.testing.assert_close(a, b, rtol=1e-9, atol=1e-6)
    assert (a > 1e5).any()  # some rollouts hit obstacles


def test_checkers_pass():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(ENV_ID, **SMALL)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(ClutteredNavEnv(**SMALL), warn=True)
    env = gym.make(ENV_ID, render_mode="rgb_array", **SMALL)
    env.reset(seed=0)
    env_render_passive_checker(env)


def test_observation_and_info():
    env = gym.make(ENV_ID, **SMALL)
    obs, info = env.reset(seed=0)
    assert obs["costmap"].shape == (1, 340, 340) and obs["costmap"].dtype == np.uint8
    assert obs["goal"].tolist() == [10.0, 10.0, 0.0]
    assert info["is_success"] is False
    obs, reward, _terminated, _truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
    assert set(info["reward_terms"]) == {"progress", "goal", "collision", "time"}
    assert reward == pytest.approx(sum(info["reward_terms"].values()))
    assert info["path_length"] == pytest.approx(0.02)


def test_collision_terminates():
    env = ClutteredNavEnv(**SMALL)
    env.reset(seed=0)
    c = env.world.centers[np.argmin(np.hypot(*env.world.centers.T))]
    heading = math.atan2(c[1], c[0])
    env.pose = (0.0, 0.0, heading)
    for _ in range(2000):
        _, reward, terminated, _, info = env.step(np.array([1.5, 0.0], dtype=np.float32))
        if terminated:
            break
    assert info["collision"] and not info["is_success"] and reward < -40


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"obstacle_spacing": 0.0}, "obstacle_spacing"),
        ({"v_des": 3.0}, "v_des"),
        ({"obstacle_radius": 2.0}, "obstacle_radius"),
        ({"obstacle_model": "box"}, "obstacle_model"),
        ({"obstacle_model": "cell", "obstacle_radius": 0.25}, "obstacle_radius"),
        ({"start_clear_radius": -1.0}, "start_clear_radius"),
        ({"stall_timeout": 0.0}, "stall_timeout"),
        ({"stall_distance": -0.1}, "stall_distance"),
        ({"costmap_config": {"windw": 12.0}}, "windw"),
        ({"costmap_config": {"window": -1.0}}, "window"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ClutteredNavEnv(**kwargs)


def test_log_mppi_reaches_the_goal_in_a_small_world():
    """A regression pin, not a rate: one world and controller seed known to succeed, so that a
    change that breaks goal reaching shows here first. (World 2 succeeds with controller seeds
    1-4; world 1 has a local minimum in front of a tree that traps log-MPPI in 4 of 6 seeds.)
    Success rates are measured by the reproduce commands, not by tests."""
    env = gym.make(ENV_ID, **SMALL)
    obs, _ = env.reset(seed=2)
    agent = make_agent("log-mppi", env, seed=1, num_samples=500, horizon=150)
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(agent.act(obs))
    assert info["is_success"], info


def test_attached_plan_shows_up_in_the_frame():
    env = gym.make(ENV_ID, render_mode="rgb_array", **SMALL)
    obs, _ = env.reset(seed=1)
    agent = make_agent("log-mppi", env, seed=1, num_samples=100, horizon=100, num_plot_rollouts=16)
    for _ in range(40):  # get the robot moving, so the rollouts reach out of its disc
        obs, *_ = env.step(agent.act(obs))
    before = env.render()
    env.unwrapped.attach_plan(agent.plan)
    after = env.render()
    assert before.shape == after.shape == (600, 600, 3) and before.dtype == np.uint8
    assert np.any(before != after)


def _poisson_disk_plain(rng, bounds, min_distance, attempts=30):
    """Bridson's algorithm in plain Python, drawing as :func:`poisson_disk` does: the oracle."""
    x0, y0, x1, y1 = bounds
    cell = min_distance / math.sqrt(2.0)
    nx, ny = math.ceil((x1 - x0) / cell), math.ceil((y1 - y0) / cell)
    grid = -np.ones((ny, nx), dtype=np.int64)
    points, active = [], []

    def fits(p):
        if not (x0 <= p[0] < x1 and y0 <= p[1] < y1):
            return False
        gx, gy = int((p[0] - x0) / cell), int((p[1] - y0) / cell)
        for j in range(max(gy - 2, 0), min(gy + 3, ny)):
            for i in range(max(gx - 2, 0), min(gx + 3, nx)):
                k = grid[j, i]
                if k >= 0 and (points[k][0] - p[0]) ** 2 + (points[k][1] - p[1]) ** 2 < (
                    min_distance**2
                ):
                    return False
        return True

    def add(p):
        grid[int((p[1] - y0) / cell), int((p[0] - x0) / cell)] = len(points)
        points.append(p)
        active.append(len(points) - 1)

    add((float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))))
    while active:
        idx = int(rng.integers(len(active)))
        px, py = points[active[idx]]
        radius = rng.uniform(min_distance, 2 * min_distance, size=attempts)
        angle = rng.uniform(0.0, 2 * math.pi, size=attempts)
        for r, a in zip(radius, angle, strict=True):
            cand = (px + r * math.cos(a), py + r * math.sin(a))
            if fits(cand):
                add(cand)
                break
        else:
            active[idx] = active[-1]
            active.pop()
    return np.array(points).reshape(-1, 2)


@pytest.mark.parametrize(("seed", "spacing"), [(0, 1.5), (3, 2.0), (7, 0.7)])
def test_poisson_disk_draws_the_same_worlds_as_the_plain_algorithm(seed, spacing):
    bounds = (0.0, 0.0, 20.0, 15.0)
    fast = poisson_disk(np.random.default_rng(seed), bounds, spacing)
    plain = _poisson_disk_plain(np.random.default_rng(seed), bounds, spacing)
    np.testing.assert_array_equal(fast, plain)
    d = np.linalg.norm(fast[:, None] - fast[None], axis=-1) + np.eye(len(fast)) * 1e9
    assert d.min() >= spacing


@pytest.mark.parametrize("seed", [0, 7])
def test_cell_obstacles_are_one_costmap_cell_each(seed):
    """The authors' obstacle model: each obstacle is the cell its centre falls in, one lethal
    cell on the known map (254), inflated around it, and a crash only on that cell's disc."""
    env = ClutteredNavEnv(obstacle_model="cell", **SMALL)
    env.reset(seed=seed)
    world, res = env.world, env.costmap_config.resolution
    assert len(world.centers) > 3
    np.testing.assert_allclose(world.radii, res / 2)
    # Centres at cell centres of the global grid (multiples of res plus a half).
    np.testing.assert_allclose((world.centers / res - 0.5) % 1.0 % 0.999999, 0.0, atol=1e-6)
    gm = env.unwrapped.sensor.global_costmap
    assert (gm.data == 254).sum() == len(world.centers)
    rows, cols = gm.cell_of(world.centers)
    assert np.all(gm.data[rows, cols] == 254)
    # The same Poisson draw as the disc model, snapped to the grid.
    disc = ClutteredNavEnv(**SMALL)
    disc.reset(seed=seed)
    assert len(disc.world.centers) == len(world.centers)
    np.testing.assert_allclose(world.centers, disc.world.centers, atol=res)
    c = world.centers[0]
    assert world.collides(c + np.array([0.22 + 0.02, 0.0]), 0.22)
    assert not world.collides(c + np.array([0.22 + 0.03, 0.0]), 0.22)


@pytest.mark.parametrize("radius", [1.0, 2.5])
def test_start_clear_radius_keeps_the_start_free(radius):
    for seed in range(3):
        env = ClutteredNavEnv(start_clear_radius=radius, world_size=10.0, obstacle_spacing=1.5)
        env.reset(seed=seed)
        gaps = np.hypot(*env.world.centers.T) - env.world.radii
        assert gaps.min() > radius
    assert gaps.min() < radius + 1.0  # the zone is no bigger than asked


def test_stall_truncates_a_robot_that_does_not_move():
    env = ClutteredNavEnv(stall_timeout=1.0, **SMALL)
    _, info = env.reset(seed=0)
    assert info["stalled"] is False
    steps = 0
    truncated = terminated = False
    while not (terminated or truncated):  # creeping at 0.2 m/s: 0.2 m per second, under 0.25
        _, _, terminated, truncated, info = env.step(np.array([0.2, 0.0]))
        steps += 1
    assert truncated and info["stalled"] and not terminated
    assert steps == 50  # the first step at which a whole second lies behind the robot
    env.reset(seed=0)
    for _ in range(60):  # 0.3 m/s moves 0.3 m per second: never stalled
        _, _, terminated, truncated, info = env.step(np.array([0.3, 0.0]))
        assert not truncated and not info["stalled"]


def test_costmap_config_from_a_mapping():
    env = ClutteredNavEnv(costmap_config={"window": 12.0}, **SMALL)
    obs, _ = env.reset(seed=0)
    assert obs["costmap"].shape == (1, 240, 240)


def test_a_generator_of_ones_own_makes_the_worlds():
    from logmppi_gym.envs.navigation.worlds import World

    def one_post(rng):
        y = rng.uniform(-0.5, 0.5)
        return World(np.array([[3.0, y]]), np.array([0.3]), (0.0, -5.0, 10.0, 10.0))

    nav = "logmppi_gym/ClutteredNav-v0"
    env = gym.make(nav, world_size=10.0, generator=one_post)
    obs, _ = env.reset(seed=1)
    world = env.unwrapped.world
    assert world.num_obstacles == 1 and world.centers[0, 0] == 3.0
    assert env.reset(seed=1)[0]["costmap"].tobytes() == obs["costmap"].tobytes()

    def value_at(point):
        col, row = ((point - obs["costmap_origin"]) / obs["costmap_resolution"][0]).astype(int)
        return obs["costmap"][0, row, col]

    # The post is in the map: lethal at its centre, free 1 m to its side.
    assert value_at(world.centers[0]) == 254 and value_at(world.centers[0] + [0.0, 1.0]) == 0
    assert "generator=" in repr(env.unwrapped)
    with pytest.raises(ValueError, match=r"\['obstacle_spacing'\] are settings of the built-in"):
        gym.make(nav, obstacle_spacing=1.5, generator=one_post)
    with pytest.raises(TypeError, match="must return a World, got list"):
        gym.make(nav, generator=lambda rng: []).reset(seed=0)


@pytest.mark.parametrize("v_des", [0.0, -1.0, 2.01])
def test_problem_rejects_a_desired_speed_outside_the_robots_range(v_des):
    with pytest.raises(ValueError, match=r"^v_des must be in \(0, 2.0\] m/s"):
        NavigationProblem(v_des)


def test_problem_defaults_and_its_state_size():
    p = NavigationProblem(2.0)  # the robot's top speed is allowed
    assert (p.name, p.use_kernel, p.state_dim, p.control_dim) == ("navigation", True, 3, 2)
    assert p.v_des == 2.0 and p.use_kernel is True
    np.testing.assert_array_equal(p.control_low, [-2.0, -1.5])
    np.testing.assert_array_equal(p.control_high, [2.0, 1.5])
    states = p.rollout(torch.zeros(3), torch.zeros(4, 5, p.control_dim))
    assert states.shape == (4, 6, p.state_dim)


@pytest.mark.parametrize("use_kernel", [True, False])
def test_problem_keeps_its_costmap_through_a_new_binding(use_kernel):
    # The controller binds the problem to its device and dtype after the first costmap may
    # have arrived: the map must survive, for the kernel and for the torch path.
    p = _problem_with_map(use_kernel)
    x0 = torch.tensor([1.2, 1.02, 0.0])
    controls = torch.full((3, 20, 2), 0.5)  # drives over the lethal cell
    before = fused.evaluate(p, x0, controls).cost.clone()
    assert before.min() >= 0.02 * 1e7  # at least one colliding step: the map counts
    p.bind(torch.device("cpu"), torch.float64)
    assert (p.lane_task(x0, np.float64) is not None) == use_kernel
    after = fused.evaluate(p, x0.double(), controls.double()).cost
    np.testing.assert_allclose(after.numpy(), before.numpy(), rtol=1e-5)


@pytest.mark.parametrize("use_kernel", [True, False])
def test_footprint_lookup_on_a_map_whose_origin_is_not_the_world_origin(use_kernel):
    data = np.zeros((40, 40), dtype=np.uint8)
    data[10, 20] = 254  # cell centre (2.0 + 20.5 * 0.05, -1.0 + 10.5 * 0.05) = (3.025, -0.475)
    p = NavigationProblem(1.5, use_kernel=use_kernel)
    p.set_costmap(Costmap(data, np.array([2.0, -1.0]), 0.05))
    p.goal = np.array([3.0, 0.0, 0.0])
    controls = torch.zeros(2, 1, 2)
    poses = [(3.025 - 0.22, -0.475, 0.0), (3.025 - 0.22, 0.525, 0.0)]  # front point on it; not
    costs = [float(fused.evaluate(p, torch.tensor(x), controls).cost[0]) for x in poses]
    assert costs[0] > 0.02 * 1e7 > costs[1]


@pytest.mark.parametrize("use_kernel", [False, True])
@pytest.mark.parametrize("rotation", ["heading", "authors"])
def test_the_footprint_turns_with_the_heading_or_as_the_authors_get_crash(use_kernel, rotation):
    # One occupied cell; the robot heads 30 deg. The authors' get_crash puts the point "ahead"
    # at R(theta)^T (0.22, 0) = 0.22 (cos 30, -sin 30) from the centre, ours at 0.22 (cos 30,
    # sin 30); the two crosses share no point at this heading.
    data = np.zeros((40, 40), np.uint8)
    data[20, 20] = 254  # centre (1.025, 1.025) with origin (0, 0) and 0.05 m cells
    p = NavigationProblem(1.5, use_kernel=use_kernel,
                          cost=NavigationCost(footprint_rotation=rotation))  # fmt: skip
    p.set_costmap(Costmap(data, np.zeros(2), 0.05))
    p.goal = np.array([3.0, 0.0, 0.0])
    th = math.radians(30.0)
    ahead = {"heading": (math.cos(th), math.sin(th)), "authors": (math.cos(th), -math.sin(th))}
    costs = {}
    for name, (dx, dy) in ahead.items():
        pose = torch.tensor([1.025 - 0.22 * dx, 1.025 - 0.22 * dy, th], dtype=torch.float64)
        # One step at rest: the pose is checked where it stands.
        costs[name] = float(fused.evaluate(p, pose, torch.zeros(1, 1, 2)).cost[0])
    other = "authors" if rotation == "heading" else "heading"
    assert costs[rotation] > 0.02 * 1e7 > costs[other]


def test_the_footprint_rotation_is_one_of_two():
    assert NavigationCost().footprint_sin_sign == 1.0
    assert NavigationCost(footprint_rotation="authors").footprint_sin_sign == -1.0
    with pytest.raises(
        ValueError,
        match=r"footprint_rotation must be one of \['heading', 'authors'\], got 'mirror'",
    ):
        NavigationCost(footprint_rotation="mirror")


@pytest.mark.parametrize("unknown_is_obstacle", [False, True])
def test_occupancy_is_the_grid_the_collision_cost_reads(unknown_is_obstacle):
    p = NavigationProblem(1.0, cost=NavigationCost(unknown_is_obstacle=unknown_is_obstacle))
    assert p.occupancy is None
    data = np.zeros((3, 4), dtype=np.uint8)
    data[0, 1], data[2, 3], data[1, 0], data[1, 2] = 254, 1, 255, 253
    p.set_costmap(Costmap(data, np.array([2.0, -1.0]), 0.5))
    grid = p.occupancy
    assert (grid.height, grid.width, grid.origin, grid.resolution) == (3, 4, (2.0, -1.0), 0.5)
    assert grid.row_length == 8  # the power of two at or above 4 + 2 columns
    want = np.zeros((5, 8))
    want[1, 2] = want[3, 4] = want[2, 3] = 1.0  # map row i, column j at padded (i + 1, j + 1)
    want[2, 1] = 1.0 if unknown_is_obstacle else 0.0
    np.testing.assert_array_equal(grid.mask.reshape(5, 8), want)
    assert grid.mask.dtype == np.float32
    # The collision cost reads that grid: a robot whose front point is on map cell (0, 1).
    p.goal = np.array([0.0, 0.0, 0.0])
    x0 = torch.tensor([2.75 - 0.22, -0.75, 0.0])
    assert float(fused.evaluate(p, x0, torch.zeros(1, 1, 2)).cost[0]) > 0.02 * 1e7


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_occupancy_follows_maps_of_another_size_and_the_bound_dtype(dtype):
    # The problem keeps its occupancy buffer from map to map of one size; a map of another
    # size or a new dtype gets a buffer of its own. The same for the lane task's mask bits
    # (made where the kernels compile with the footprint windows, which read them).
    from logmppi_gym.envs.navigation.footprint_window import column_bits, has_window_lookups

    p = NavigationProblem(1.0)
    seen, seen_bits = [], []
    for shape in ((3, 4), (3, 4), (6, 2), (2, 9)):
        data = np.zeros(shape, dtype=np.uint8)
        data[-1, -1] = 254
        p.set_costmap(Costmap(data, np.array([0.0, 0.0]), 0.5))
        if shape == (6, 2):
            p.bind(torch.device("cpu"), dtype)
            p.set_costmap(Costmap(data, np.array([0.0, 0.0]), 0.5))
        grid = p.occupancy
        length = {4: 8, 2: 4, 9: 16}[shape[1]]
        assert grid.row_length == length
        want = np.zeros((shape[0] + 2, length))
        want[shape[0], shape[1]] = 1.0
        np.testing.assert_array_equal(grid.mask.reshape(want.shape), want)
        assert (grid.height, grid.width) == shape
        seen.append(grid.mask)
        bits = p.lane_task(torch.zeros(3), np.dtype(np.float32)).context[5]
        if not has_window_lookups():
            assert bits.size == 0
            continue
        expected = np.empty(grid.mask.size + 16, np.uint32)
        column_bits(grid.mask, length, expected)
        assert bits.tolist() == expected.tolist()
        seen_bits.append(bits)
    assert seen[1] is seen[0]  # the same size: the same buffer
    if has_window_lookups():
        assert seen_bits[1] is seen_bits[0] and seen_bits[2] is not seen_bits[1]
    assert seen[2].dtype == seen[3].dtype == np.dtype(str(dtype).removeprefix("torch."))


def test_footprint_windows_are_on_by_default_and_off_leave_the_lane_task_no_bits():
    from logmppi_gym.envs.navigation.footprint_window import has_window_lookups

    p = NavigationProblem(1.0)
    assert p.window_lookups is True
    windows = has_window_lookups()
    x0 = torch.zeros(3)
    # A small map and a large one (2^22 padded cells): the bits of rows of a power of two.
    for shape, length in (((5, 7), 16), ((2046, 2046), 2048)):
        p.set_costmap(Costmap(np.zeros(shape, np.uint8), np.array([0.0, 0.0]), 0.5))
        context = p.lane_task(x0, np.dtype(np.float32)).context
        assert context[4] == length
        assert context[5].shape == (((shape[0] + 2) * length + 16) if windows else 0,)
    p.window_lookups = False
    bits = p.lane_task(x0, np.dtype(np.float32)).context[5]
    assert bits.shape == (0,) and bits.dtype == np.uint32


def test_heading_error_wraps_to_half_a_turn_and_switches_at_the_exact_distance():
    # Eq. 12's heading term: the error wrapped to [-pi, pi); the goal's yaw becomes the target
    # at heading_switch_distance (0.4 m) and closer.
    p = NavigationProblem(1.0, use_kernel=False)
    obs = {"pose": np.array([0.0, 0.0, 4.0]), "goal": np.array([0.4, 0.0, 0.0])}
    x0 = p.update(obs)
    assert p.heading_target == 0.0  # exactly 0.4 m away: the goal's yaw
    cost = float(p.evaluate(x0.double(), torch.zeros(1, 1, 2, dtype=torch.float64)).cost[0])
    wrapped = 4.0 - 2 * math.pi
    assert cost == pytest.approx(0.02 * (5.0 * 0.4**2 + 2.0 * wrapped**2), rel=1e-9)


def test_a_robot_that_cannot_reverse_has_zero_as_its_lowest_speed():
    p = NavigationProblem(1.0, robot=unicycle.DiffDriveParams(allow_reverse=False))
    np.testing.assert_array_equal(p.control_low, [0.0, -1.5])


@pytest.mark.parametrize("use_kernel", [True, False])
@pytest.mark.parametrize("pose", [(-1.0, 1.0), (3.0, 1.0), (1.0, -1.0), (1.0, 3.0), (3.0, 3.0)])
def test_points_off_the_map_are_free_beside_an_occupied_edge(use_kernel, pose):
    # A lethal frame two cells wide: a lookup that clamps an off-map point onto the map's own
    # edge, not onto the free padding around it, would find it.
    data = np.zeros((40, 40), dtype=np.uint8)
    data[:2, :] = data[-2:, :] = data[:, :2] = data[:, -2:] = 254
    p = NavigationProblem(1.5, use_kernel=use_kernel)
    p.set_costmap(Costmap(data, np.zeros(2), 0.05))
    p.goal = np.array([1.0, 1.0, 0.0])
    cost = float(fused.evaluate(p, torch.tensor([*pose, 0.0]), torch.zeros(1, 1, 2)).cost[0])
    assert cost < 0.02 * 1e7
