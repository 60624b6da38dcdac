"""BARN-v0: the world files' reader, the shipped data against two of the challenge's files
(tests/data, gzipped), the env's task, clock and score at their edges, and the challenge's
report figures against its published runs."""

import gzip
import itertools
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import logmppi_gym  # noqa: F401
from logmppi_gym.envs.navigation import World
from logmppi_gym.envs.navigation import barn as barn_env
from logmppi_gym.envs.navigation.barn import (
    TEST_WORLDS,
    TRAIN_WORLDS,
    barn_score,
    barn_world,
)
from logmppi_gym.envs.navigation.barn_worlds import (
    GRID_SHAPE,
    barn_record,
    decode,
    encode,
    filled,
    interior,
    occupancy_of,
    read_barn_world,
    record_from_files,
)
from logmppi_gym.evaluation import barn_results
from logmppi_gym.evaluation.experiments import barn as barn_experiment

ENV_ID = "logmppi_gym/BARN-v0"
DATA = Path(__file__).parent / "data"


def _sdf(models: str) -> str:
    ground = "<model name='ground_plane'><static>1</static><link name='link'/></model>"
    return f"<sdf version='1.6'><world name='default'>{ground}{models}</world></sdf>"


def _cylinder(name: str, pose: str, radius: str = "0.075000") -> str:
    return (f"<model name='{name}'><static>1</static><pose frame=''>{pose}</pose><link "
            f"name='link'><collision name='collision'><geometry><cylinder><radius>{radius}"
            "</radius><length>1</length></cylinder></geometry></collision></link>"
            "</model>")  # fmt: skip


# -- the reader ------------------------------------------------------------------------------
def test_a_hand_written_world_reads_as_its_cylinders(tmp_path):
    path = tmp_path / "world.world"
    path.write_text(_sdf(_cylinder("c0", "-0.075 0.075 0 0 0 0")
                         + _cylinder("c1", "-0.225 0.375 0 0 -0 0.3")))  # fmt: skip
    cylinders = read_barn_world(path)
    np.testing.assert_array_equal(cylinders, [[-0.075, 0.075, 0.075], [-0.225, 0.375, 0.075]])
    grid = occupancy_of(cylinders)
    # x = -0.075 - 0.15 c, y = 0.075 + 0.15 r: (0, 0) and (row 2, column 1).
    assert grid.shape == GRID_SHAPE == (64, 30)
    assert list(zip(*np.nonzero(grid), strict=True)) == [(0, 0), (2, 1)]


@pytest.mark.parametrize(
    ("model", "message"),
    [("<model name='box'><pose>0 0 0 0 0 0</pose><link name='link'><collision name='c'>"
      "<geometry><box><size>1 1 1</size></box></geometry></collision></link></model>",
      "'box' has no pose or is not a cylinder"),
     (_cylinder("tilted", "-0.075 0.075 0 0.1 0 0"), "an upright cylinder's"),
     (_cylinder("short", "-0.075 0.075 0"), "an upright cylinder's")],
)  # fmt: skip
def test_the_reader_refuses_models_that_are_not_upright_cylinders(tmp_path, model, message):
    path = tmp_path / "world.world"
    path.write_text(_sdf(model))
    with pytest.raises(ValueError, match=message):
        read_barn_world(path)


@pytest.mark.parametrize(
    ("cylinders", "message"),
    [([[-0.075, 0.075, 0.1]], "radius 0.075 m"),
     ([[-0.075, 0.075, 0.075 + 1.5e-9]], "radius 0.075 m"),  # past the 1e-9 m tolerance
     ([[-0.1, 0.075, 0.075]], "not on the BARN grid"),
     ([[0.075, 0.075, 0.075]], "not on the BARN grid"),  # column -1
     ([[-0.075, 0.075 + 0.15 * 64, 0.075]], "not on the BARN grid"),  # row 64
     ([[-0.075 - 0.15 * 30, 0.075, 0.075]], "not on the BARN grid"),  # column 30
     ([[-0.075, 0.075, 0.075], [-0.075, 0.075, 0.075]], "two cylinders")],
)  # fmt: skip
def test_cylinders_off_the_grid_are_refused(cylinders, message):
    with pytest.raises(ValueError, match=message):
        occupancy_of(np.array(cylinders))


def test_the_last_cell_of_the_grid_is_on_it():
    grid = occupancy_of(np.array([[-0.075 - 0.15 * 29, 0.075 + 0.15 * 63, 0.075]]))
    assert grid[63, 29] and grid.sum() == 1


def _grid(rows: list[str]) -> np.ndarray:
    """A small occupancy from text, its first line the top row; put in the grid's corner
    away from its edges."""
    grid = np.zeros(GRID_SHAPE, dtype=bool)
    block = np.array([[ch == "#" for ch in row] for row in rows[::-1]])
    grid[10 : 10 + block.shape[0], 10 : 10 + block.shape[1]] = block
    return grid


def test_a_ring_is_filled_but_one_open_at_a_corner_is_not():
    ring = _grid(["###", "#.#", "###"])
    assert filled(ring)[11, 11] and filled(ring).sum() == 9
    # A free diagonal neighbour: the centre cannot be a left-out cylinder (whose 8 neighbours
    # are all occupied), though its 4 neighbours are.
    open_corner = _grid(["##.", "#.#", "###"])
    np.testing.assert_array_equal(filled(open_corner), open_corner)


def test_a_block_with_its_core_left_out_is_whole_again():
    hollow = _grid(["#####", "#...#", "#...#", "#...#", "#####"])
    whole = _grid(["#####"] * 5)
    np.testing.assert_array_equal(filled(hollow), whole)
    # The left-out cells are the whole block's interior.
    np.testing.assert_array_equal(whole & ~hollow, interior(whole))


def test_a_pocket_open_to_the_grid_edge_stays_free():
    grid = np.zeros(GRID_SHAPE, dtype=bool)
    grid[0:3, 0] = grid[0, 0:3] = grid[2, 0:3] = True  # a U whose mouth is the grid's edge...
    grid[1, 2] = True  # ...closed on the far side: cell (1, 1) is open only off the grid
    grid[1, 0] = False
    np.testing.assert_array_equal(filled(grid), grid)


@pytest.mark.parametrize("index", [0, 294])
def test_the_shipped_world_is_its_file(index):
    with gzip.open(DATA / f"barn_world_{index}.world.gz") as f:
        from_file = record_from_files(index, f, DATA / f"barn_path_{index}.npy")
    shipped = barn_record(index)
    np.testing.assert_array_equal(shipped.occupancy, from_file.occupancy)
    np.testing.assert_array_equal(shipped.path_cells, from_file.path_cells)
    with gzip.open(DATA / f"barn_world_{index}.world.gz") as f:
        assert shipped.occupancy.sum() == len(read_barn_world(f))


def test_world_0_has_209_cylinders_in_its_file_and_a_closed_bottom_row():
    # The file holds 418 cylinder models, each listed twice (the world and its saved state).
    record = barn_record(0)
    assert record.occupancy.sum() == 209
    assert record.occupancy[0].all() and record.occupancy[:, 0].all()
    assert record.occupancy[:, -1].all() and not record.occupancy[-1, 1:-1].any()


def test_every_cell_put_back_had_8_occupied_neighbours():
    for i in range(300):
        record = barn_record(i)
        whole = filled(record.occupancy)
        added = whole & ~record.occupancy
        assert not (added & ~interior(whole)).any(), i


def test_a_record_round_trips_through_its_line():
    record = barn_record(17)
    again = decode(encode(record))
    assert again.index == 17
    np.testing.assert_array_equal(again.occupancy, record.occupancy)
    np.testing.assert_array_equal(again.path_cells, record.path_cells)


def test_the_reference_length_is_run_pys():
    cells = np.load(DATA / "barn_path_0.npy")
    # run.py: x = 0.15 c - 0.075 - 4.5, y = 0.15 r + 0.075 + 5, the start and goal added.
    points = [(-2.25, 3.0)] + [(0.15 * c - 4.575, 0.15 * r + 5.075) for c, r in cells]
    points.append((-2.25, 13.0))
    length = sum(math.dist(p, q) for p, q in itertools.pairwise(points))
    assert barn_record(0).reference_length() == pytest.approx(length, rel=1e-12)


@pytest.mark.parametrize("index", [-1, 300, 1.0, True, "0"])
def test_a_world_index_out_of_range_names_the_range(index):
    with pytest.raises(ValueError, match="0-299"):
        barn_record(index)
    with pytest.raises(ValueError, match="world must be an integer in 0-299"):
        gym.make(ENV_ID, world=index)


# -- the score -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("success", "at", "expected", "expected_2022"),
    [(False, 5.0, 0.0, 0.0),
     (True, 5.0, 0.5, 0.25),     # faster than 2 OT: clipped to 2 OT (4 OT)
     (True, 20.0, 0.5, 0.25),    # exactly 2 OT
     (True, 30.0, 1 / 3, 0.25),  # between the two clips
     (True, 40.0, 0.25, 0.25),   # 4 OT
     (True, 80.0, 0.125, 0.125),  # 8 OT
     (True, 99.0, 0.125, 0.125)],  # slower than 8 OT: clipped
)  # fmt: skip
def test_the_score_at_its_clips(success, at, expected, expected_2022):
    ot = 10.0
    assert barn_score(success, at, ot) == pytest.approx(expected)
    assert barn_score(success, at, ot, (4.0, 8.0)) == pytest.approx(expected_2022)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"optimal_time": 0.0}, "optimal_time must be > 0"),
     ({"clip": (0.0, 8.0)}, "clip must be"),
     ({"clip": (8.0, 4.0)}, "clip must be")],
)  # fmt: skip
def test_the_score_refuses_bad_inputs(kwargs, message):
    with pytest.raises(ValueError, match=message):
        barn_score(True, 5.0, **{"optimal_time": 10.0, **kwargs})


def test_the_score_takes_short_optimal_times_and_any_positive_clip():
    # The edges of what is allowed: an optimal time under 1 s, a clip below 1, a clip of one
    # value.
    assert barn_score(True, 0.5, 0.5) == 0.5  # AT = OT, clipped to 2 OT
    assert barn_score(True, 5.0, 10.0, (0.5, 8.0)) == 2.0
    assert barn_score(True, 10.0, 10.0, (4.0, 4.0)) == 0.25


# -- the env ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"world": 3, "worlds": "test"}, "not both"),
     ({"worlds": "val"}, "worlds must be one of"),
     ({"worlds": []}, "at least one"),
     ({"worlds": [0, 300]}, "indices in 0-299, got 300"),
     ({"costmap": "gps"}, "costmap must be one of")],
)  # fmt: skip
def test_bad_env_kwargs_name_what_is_allowed(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make(ENV_ID, **kwargs)


def test_the_splits_are_the_protocol_worlds_and_the_rest():
    assert TEST_WORLDS == tuple(range(0, 300, 6)) and len(TEST_WORLDS) == 50
    assert len(TRAIN_WORLDS) == 250 and not set(TEST_WORLDS) & set(TRAIN_WORLDS)


@pytest.mark.parametrize("split", ["test", "train"])
def test_a_split_draws_its_worlds_by_the_seed(split):
    env = gym.make(ENV_ID, worlds=split, costmap="known")
    drawn = []
    for seed in range(12):
        _, info = env.reset(seed=seed)
        drawn.append(info["barn_world"])
        assert env.unwrapped.world.meta["barn_world"] == info["barn_world"]
    allowed = TEST_WORLDS if split == "test" else TRAIN_WORLDS
    assert set(drawn) <= set(allowed) and len(set(drawn)) > 3
    again = [env.reset(seed=seed)[1]["barn_world"] for seed in range(12)]
    assert again == drawn


def test_the_start_goal_and_world_are_the_challenges():
    env = gym.make(ENV_ID, world=0)
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(obs["pose"], [-2.25, 3.0, 1.57], atol=1e-6)
    np.testing.assert_allclose(obs["goal"][:2], [-2.25, 13.0])
    assert obs["scan"].shape == (720,) and info["barn_world"] == 0
    assert not info["collision"] and not info["stalled"] and not info["is_success"]
    world = env.unwrapped.world
    assert len(world.centers) == filled(barn_record(0).occupancy).sum()
    assert np.all(world.radii == 0.075)
    # A cylinder of the bottom row at (-2.175, 0.075); the disc's edge touches it at 0.295 m.
    assert world.collides((-2.175, 0.075 + 0.295), 0.22)
    assert not world.collides((-2.175, 0.075 + 0.296), 0.22)


def _empty(env) -> None:
    """World 0 without its cylinders (the same reference path), for the clock's tests."""
    u = env.unwrapped
    real = barn_world(barn_record(0))
    u._worlds[0] = World(np.zeros((0, 2)), np.zeros(0), real.bounds, dict(real.meta))


def test_the_clock_starts_at_0_1_m_and_success_is_within_1_m():
    env = gym.make(ENV_ID, world=0, costmap="known")
    _empty(env)
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step([0.9, 0.0])
        steps += 1
        if terminated or truncated:
            break
    # 0.018 m a step: 0.1 m from the start during step 6 (the clock starts there); within 1 m
    # of the goal, 10 m ahead, during step 501: after 500 (9 m) the heading 1.57, not pi/2,
    # leaves the robot 7.2 mm to the side, 1.00003 m from the goal.
    assert terminated and info["is_success"] and steps == 501
    assert env.unwrapped.motion_step == 6
    assert info["barn_time_s"] == pytest.approx(495 * 0.02)
    ot = barn_record(0).reference_length() / 2
    assert info["barn_optimal_time_s"] == pytest.approx(ot)
    assert 9.9 < 2 * ot  # faster than twice the optimal time: the full score
    assert info["barn_score"] == pytest.approx(0.5)
    assert info["barn_score_2022"] == pytest.approx(0.25)
    assert info["task_metrics"]["barn_score"] == info["barn_score"]


def test_a_robot_that_never_moves_times_out_at_the_limit_from_the_reset():
    env = gym.make(ENV_ID, world=0, costmap="known", time_limit=1.0)
    env.reset(seed=0)
    for step in range(1, 51):
        _, _, terminated, truncated, info = env.step([0.0, 1.0])  # turning on the spot
        assert not terminated and truncated == (step == 50)
    assert info["barn_score"] == 0.0 and info["barn_time_s"] == pytest.approx(1.0)
    assert env.unwrapped.motion_step is None


def test_the_limit_runs_from_the_first_0_1_m():
    env = gym.make(ENV_ID, world=0, costmap="known", time_limit=1.0)
    _empty(env)
    env.reset(seed=0)
    for step in range(1, 68):
        # 0.006 m a step: 0.1 m during step 17, then 50 more steps to the 1 s limit.
        _, _, terminated, truncated, info = env.step([0.3, 0.0])
        assert not terminated and truncated == (step == 67), step
    assert info["barn_time_s"] == pytest.approx(1.0) and not info["is_success"]


def test_backing_into_the_bottom_row_collides_at_the_first_touching_step():
    env = gym.make(ENV_ID, world=0, costmap="known")
    env.reset(seed=0)
    # Backing at 1 m/s from y = 3: y = 3 - 0.02 k. The nearest cylinders of the bottom row,
    # (-2.175, 0.075) and (-2.325, 0.075), are 0.075 m to either side: the 0.22 m disc touches
    # one at y <= 0.075 + sqrt(0.295^2 - 0.075^2) = 0.36, first at k = 132 (y = 0.36).
    for k in range(1, 133):
        _, _, terminated, _, info = env.step([-1.0, 0.0])
        assert terminated == (k == 132), k
    assert info["collision"] and info["barn_score"] == 0.0


# -- the report ------------------------------------------------------------------------------
def test_the_published_dwa_runs_give_their_figures():
    runs = barn_results.published_dwa()
    assert len(runs) == 500 and {r["world"] for r in runs} == set(TEST_WORLDS)
    s = barn_results.summary(runs)
    assert (s["worlds"], s["runs"]) == (50, 500)
    assert s["success"] == pytest.approx(0.85)
    assert s["collision"] == pytest.approx(0.056)
    assert s["timeout"] == pytest.approx(0.094)
    assert s["time_s"] == pytest.approx(34.1, abs=0.05)
    lo, hi = s["success_ci"]
    assert lo < 0.85 < hi


def test_the_summary_averages_per_world_then_over_worlds(monkeypatch):
    monkeypatch.setattr(barn_results, "optimal_time", lambda world: 10.0)
    run = {"success": False, "collision": False, "timeout": False}
    runs = [{**run, "world": 0, "success": True, "time_s": 30.0},
            {**run, "world": 0, "collision": True, "time_s": 3.0},
            {**run, "world": 6, "timeout": True, "time_s": 100.0}]  # fmt: skip
    s = barn_results.summary(runs)
    # World 0: success 1/2, collision 1/2; world 6: a timeout. Then the mean of the two.
    assert (s["success"], s["collision"], s["timeout"]) == (0.25, 0.25, 0.5)
    assert s["time_s"] == 30.0  # world 6 has no success and no time
    assert s["score"] == pytest.approx((1 / 3 / 2 + 0) / 2)
    assert s["score_2022"] == pytest.approx((0.25 / 2 + 0) / 2)


def test_a_stalled_run_counts_as_a_timeout():
    record = {"agent": "mppi", "seed": 0, "env_kwargs": {"world": 6}, "outcome": "stalled",
              "task_metrics": {"barn_time_s": 12.0}}  # fmt: skip
    (run,) = barn_results.runs_of([record])
    assert run["timeout"] and not run["success"] and not run["collision"]
    with pytest.raises(ValueError, match="no BARN metrics"):
        barn_results.runs_of([{**record, "task_metrics": None}])


@pytest.mark.parametrize(
    ("worlds", "expected"),
    [("test", TEST_WORLDS), ("train", TRAIN_WORLDS), ("all", tuple(range(300))),
     ("0,6,12", (0, 6, 12)), ([5], (5,))],
)  # fmt: skip
def test_the_experiments_worlds(worlds, expected):
    assert barn_experiment.world_ids(worlds) == expected


@pytest.mark.parametrize("worlds", ["0,300", "0,0", "x", [], [-1], [1.5], [True]])
def test_the_experiment_refuses_bad_worlds(worlds):
    with pytest.raises(ValueError, match="worlds must be"):
        barn_experiment.world_ids(worlds)


def test_the_experiment_runs_trials_across_the_worlds_with_the_stall_rule():
    specs = barn_experiment.specs("0,6", trials=2)
    assert [(s.seed, s.env_kwargs["world"], s.agent) for s in specs] == [
        (0, 0, "mppi"), (0, 0, "log-mppi"), (0, 6, "mppi"), (0, 6, "log-mppi"),
        (1, 0, "mppi"), (1, 0, "log-mppi"), (1, 6, "mppi"), (1, 6, "log-mppi"),
    ]  # fmt: skip
    assert all(s.env_kwargs["stall_timeout"] == 10.0 for s in specs)


@pytest.mark.parametrize(("gap_cells", "expected"), [(5, 0.375), (6, 0.45)])
def test_the_narrowest_passage_is_a_gap_of_free_cells(monkeypatch, gap_cells, expected):
    # Walls on three sides and a row of cylinders across, but for `gap_cells` free cells: the
    # neighbours of the gap stand (gap_cells + 1) 0.15 m apart, their edges 0.15 gap_cells;
    # the widest way through keeps half that from each.
    grid = np.zeros(GRID_SHAPE, dtype=bool)
    grid[0, :] = grid[:, 0] = grid[:, -1] = True
    grid[40, :] = True
    grid[40, 12 : 12 + gap_cells] = False
    record = barn_record(0).__class__(999, grid, np.zeros((0, 2), dtype=np.int64))
    monkeypatch.setattr(barn_results, "barn_record", lambda world: record)
    clearance = barn_results.passage_clearance.__wrapped__(999)
    assert expected - 0.02 < clearance <= expected + 1e-9  # the 0.02 m grid samples it


def test_the_defaults_are_the_challenges():
    env = gym.make(ENV_ID).unwrapped
    # run.py: 100 s, 1 m, the goal 10 m ahead of (-2.25, 3, 1.57); the 50 Hz control step.
    assert env.max_steps == 5000 and env.robot.dt == 0.02
    assert env.mission.position_tolerance == 1.0 and not env.mission.use_heading
    assert env.mission.start == (-2.25, 3.0, 1.57)
    assert env.mission.goals[0][:2] == (-2.25, 13.0)
    assert env.world_ids == (0,) and env.v_des == 1.0 and env.sensor.name == "lidar"
    assert env.stall_steps is None and env.stall_distance == 0.25
    assert env.motion_step is None  # before any reset too
    assert repr(env) == "BarnEnv(world=0, v_des=1.0, costmap='lidar')"
    drawn = gym.make(ENV_ID, worlds="test", costmap="known").unwrapped
    assert repr(drawn) == "BarnEnv(worlds=50 drawn per reset, v_des=1.0, costmap='known')"
    lidar = env.sensor.lidar.config
    assert (lidar.beams, lidar.fov, lidar.min_range, lidar.range_noise_std) == (
        720, 4.71238, 0.1, 0.001)  # fmt: skip


def test_the_recomputed_scores_use_both_clips(monkeypatch):
    monkeypatch.setattr(barn_results, "optimal_time", lambda world: 10.0)
    run = {"world": 0, "success": True, "collision": False, "timeout": False}
    slow, mid = barn_results.with_scores([{**run, "time_s": 99.0}, {**run, "time_s": 30.0}])
    # Past 8 OT both clip at 80 s; at 3 OT run.py's clip keeps 30 s, the 2022 one 40 s.
    assert (slow["score"], slow["score_2022"]) == (0.125, 0.125)
    assert mid["score"] == pytest.approx(1 / 3) and mid["score_2022"] == 0.25


def test_the_world_bounds_are_the_grids_edges():
    # Columns 0-29 at x = -0.075 - 0.15 c, rows 0-63 at y = 0.075 + 0.15 r: cell edges from
    # x = -4.5 to 0 and y = 0 to 9.6.
    bounds = barn_world(barn_record(0)).bounds
    np.testing.assert_allclose(bounds, (-4.5, 0.0, 0.0, 9.6), atol=1e-12)


def test_the_clock_starts_at_exactly_its_distance(monkeypatch):
    # 0.1 m is no difference of two floats near the start's coordinates; 0.125 m is one, and
    # the rule is the same comparison.
    monkeypatch.setattr(barn_env, "MOTION_START", 0.125)
    env = gym.make(ENV_ID, world=0, costmap="known")
    env.reset(seed=0)
    u = env.unwrapped
    x0, y0, th = u.pose
    u.pose = (x0 + 0.125, y0, th)  # -2.125: exactly 0.125 m from -2.25
    env.step([0.0, 0.0])  # standing there
    assert u.motion_step == 1


def test_the_writer_makes_the_shipped_file_from_the_same_records(tmp_path, monkeypatch):
    from importlib import resources

    from logmppi_gym.envs.navigation import barn_worlds

    # The records as the world files give them (two of which the tests above compare).
    monkeypatch.setattr(barn_worlds, "record_from_files", lambda i, *_: barn_record(i))
    barn_worlds.write_barn_data(tmp_path, tmp_path / "out.txt")
    shipped = resources.files("logmppi_gym.envs.navigation").joinpath("data", "barn_worlds.txt")
    text = (tmp_path / "out.txt").read_text()
    assert text == shipped.read_text()
    assert "from https://github.com/Daffan/the-barn-challenge, as read by" in text
    assert "# Copyright (c) 2022 Zifan Xu" in text


@pytest.mark.parametrize("axis", [0, 1])
def test_the_grid_points_are_kept_to_1_um(axis):
    near, far = np.array([[-0.075, 0.075, 0.075]]), np.array([[-0.075, 0.075, 0.075]])
    near[0, axis] += 0.5e-6
    far[0, axis] += 1.5e-6
    assert occupancy_of(near)[0, 0]
    with pytest.raises(ValueError, match="not on the BARN grid"):
        occupancy_of(far)


def test_off_the_grid_counts_as_free_for_the_interior():
    full = np.ones(GRID_SHAPE, dtype=bool)
    core = interior(full)
    assert core[1:-1, 1:-1].all()
    assert not core[0].any() and not core[-1].any() and not core[:, 0].any()


@pytest.mark.parametrize(
    ("env_kwargs", "words"),
    [
        ({}, "the paper's MPPI (Sec. IV-B1), goal-only cost, lidar costmap, v_des 1 m/s"),
        ({"cost": {"guidance": "path"}, "costmap_config": {"inflation_radius": 0.55}},
         "the paper's MPPI (Sec. IV-B1), global path and Nav2's critics, lidar costmap, "
         "v_des 1 m/s, env overrides {'costmap_config': {'inflation_radius': 0.55}}"),
        ({"cost": {"guidance": None}}, "the paper's MPPI (Sec. IV-B1), goal-only cost, lidar "
         "costmap, v_des 1 m/s"),
    ],
)  # fmt: skip
def test_the_tables_name_each_stacks_cost(env_kwargs, words):
    from logmppi_gym.evaluation.experiments.barn import stack_settings

    assert stack_settings("mppi", env_kwargs, {}) == words
