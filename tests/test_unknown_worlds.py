"""The lidar, the rolling costmap_2d costmap and the unknown-world envs, against independent
references (tests/oracles.py: ports of costmap_2d's rules and closed-form ray casting)."""

import itertools
import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles import costmap2d_clip_endpoint, costmap2d_inflate, costmap2d_raytrace, ray_range

from logmppi_gym import make_agent
from logmppi_gym.agents.presets import preset
from logmppi_gym.envs.navigation import (
    ROUTES,
    CostmapConfig,
    ForestGenerator,
    IndoorRoomGenerator,
    Inflation,
    Lidar,
    LidarConfig,
    RollingCostmap,
    World,
    costmap,
    inflate_layer,
)
from logmppi_gym.envs.navigation.costmap import (
    FREE,
    LETHAL,
    NO_INFORMATION,
    rasterize_boxes,
    rasterize_circles,
)
from logmppi_gym.envs.navigation.gazebo_forest import (
    authors_forest,
    forest_world,
    read_gazebo_forest,
)
from logmppi_gym.envs.navigation.indoor import INDOOR_HORIZON_S
from logmppi_gym.envs.navigation.rolling import _clear_and_mark
from logmppi_gym.envs.navigation.worlds import TREE_TRUNK_RADII, footprint_hits_boxes

FOREST, INDOOR = "logmppi_gym/ForestNav-v0", "logmppi_gym/IndoorNav-v0"
AUTHORS = Inflation(0.05, 0.22, 0.23, 10.0)  # the authors' costmap: 0.05 m cells, 0.23 m


def _lidar(world: World, beams: int = 360, max_range: float = 8.0, **kwargs) -> Lidar:
    lidar = Lidar(LidarConfig(beams=beams, **kwargs), max_range)
    lidar.bind(world)
    return lidar


def _disc_world(centers, radii, boxes=()):
    return World(np.array(centers, float), np.array(radii, float), (-10, -10, 10, 10),
                 boxes=np.array(boxes, float).reshape(-1, 5))  # fmt: skip


# -- ray casting -----------------------------------------------------------------------------
def test_a_disc_straight_ahead_reads_its_near_edge():
    lidar = _lidar(_disc_world([(3.0, 0.0)], [0.5]), beams=4)  # beams at -pi, -pi/2, 0, pi/2
    ranges, hits = lidar.scan((0.0, 0.0, 0.0))
    assert ranges[2] == pytest.approx(2.5, abs=1e-9)
    assert hits.tolist() == [False, False, True, False]
    assert ranges[[0, 1, 3]].tolist() == [8.0, 8.0, 8.0]


def test_the_heading_turns_the_beams():
    lidar = _lidar(_disc_world([(0.0, 3.0)], [0.5]), beams=4)
    ranges, _ = lidar.scan((0.0, 0.0, math.pi / 2))  # beam 2 (body angle 0) now points at +y
    assert ranges[2] == pytest.approx(2.5, abs=1e-9)


@pytest.mark.parametrize("yaw", [0.3, -0.7, 1.2])
def test_a_wall_at_an_angle_reads_the_distance_to_its_face(yaw):
    # A thin wall whose face passes through (2, 0), at angle yaw to the y axis.
    normal = np.array([math.cos(yaw), math.sin(yaw)])
    centre = np.array([2.0, 0.0]) + 0.05 * normal
    wall = [[*centre, 0.05, 4.0, yaw]]
    lidar = _lidar(_disc_world(np.zeros((0, 2)), [], wall), beams=720)
    ranges, _ = lidar.scan((0.0, 0.0, 0.0))
    angles = lidar.angles
    for b in np.flatnonzero(np.abs(angles - yaw) < 0.5):
        # Distance along a ray at angle a to the plane {x : n.x = n.(2, 0)}.
        expected = 2.0 * math.cos(yaw) / math.cos(angles[b] - yaw)
        assert ranges[b] == pytest.approx(expected, abs=1e-9)


def test_nothing_in_range_reads_max_range_and_no_return():
    lidar = _lidar(_disc_world([(9.0, 0.0)], [0.5]), beams=16, max_range=8.0)
    ranges, hits = lidar.scan((0.0, 0.0, 0.0))
    assert np.all(ranges == np.float32(8.0)) and not hits.any()


def test_hits_nearer_than_min_range_are_dropped():
    lidar = _lidar(_disc_world([(0.5, 0.0)], [0.45]), beams=4, min_range=0.1)
    ranges, hits = lidar.scan((0.0, 0.0, 0.0))
    assert not hits[2] and ranges[2] == np.float32(8.0)


def test_moving_discs_are_seen_without_an_index():
    lidar = _lidar(_disc_world(np.zeros((0, 2)), []), beams=4)
    ranges, hits = lidar.scan((0.0, 0.0, 0.0), None, np.array([[0.0, -2.0]]), np.array([0.3]))
    assert hits.tolist() == [False, True, False, False]
    assert ranges[1] == pytest.approx(1.7, abs=1e-6)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), fov=st.sampled_from([2 * math.pi, 3.0, 1.0]))
def test_scans_match_closed_form_ray_casting(seed, fov):
    """Random discs and boxes anywhere (also around the sensor's bucket edges): the indexed,
    bearing-culled kernel against every obstacle tested on every beam."""
    rng = np.random.default_rng(seed)
    centers = rng.uniform(-9, 9, (60, 2))
    radii = rng.uniform(0.05, 0.6, 60)
    boxes = np.column_stack([rng.uniform(-9, 9, (8, 2)), rng.uniform(0.05, 1.5, (8, 2)),
                             rng.uniform(-3, 3, 8)])  # fmt: skip
    world = _disc_world(centers, radii, boxes)
    lidar = _lidar(world, beams=97, max_range=6.0, fov=fov)
    pose = (*rng.uniform(-3, 3, 2), rng.uniform(-10, 10))
    ranges, _ = lidar.scan(pose)
    expected = [ray_range(pose[0], pose[1], pose[2] + a, centers, radii, boxes, 6.0)
                for a in lidar.angles]  # fmt: skip
    expected = np.where(np.array(expected) < 0.1, 6.0, expected)  # min_range drops
    np.testing.assert_allclose(ranges, expected, atol=1e-5)
    # The beams' world directions, which the costmap update reads instead of the angles.
    np.testing.assert_allclose(lidar.directions[0], np.cos(pose[2] + lidar.angles), atol=1e-14)
    np.testing.assert_allclose(lidar.directions[1], np.sin(pose[2] + lidar.angles), atol=1e-14)


def test_range_noise_comes_from_the_generator_and_keeps_no_returns():
    world = _disc_world([(3.0, 0.0)], [0.5])
    lidar = _lidar(world, beams=4, range_noise_std=0.05)
    a, _ = lidar.scan((0.0, 0.0, 0.0), np.random.default_rng(1))
    b, _ = lidar.scan((0.0, 0.0, 0.0), np.random.default_rng(1))
    c, _ = lidar.scan((0.0, 0.0, 0.0), np.random.default_rng(2))
    assert a.tolist() == b.tolist() and a[2] != c[2] and a[0] == np.float32(8.0)


# -- the obstacle and inflation layers ------------------------------------------------------
def test_inflation_at_the_authors_radius_reaches_five_cells():
    grid = np.zeros((21, 21), np.uint8)
    grid[10, 10] = LETHAL
    out = np.empty_like(grid)
    inflate_layer(grid, AUTHORS, out)
    # ceil(0.23 / 0.05) = 5 cells: (5, 0) and (3, 4) are 0.25 m away, inflated like costmap_2d.
    expected_5 = int(252 * math.exp(-10 * (0.25 - 0.22)))
    assert out[10, 15] == out[13, 14] == out[6, 13] == expected_5 == 186
    assert out[10, 16] == 0 and out[14, 14] == 0  # 6 cells and 5.66 cells
    assert out[10, 14] == 253  # 0.20 m <= the inscribed radius


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 100_000),
    density=st.sampled_from([0.003, 0.02, 0.08]),
    background=st.sampled_from([FREE, NO_INFORMATION]),
    shape=st.sampled_from([(32, 37), (3, 5), (1, 7), (9, 13), (16, 16)]),
    params=st.sampled_from(
        # The authors', two wider ones, and a one-cell radius (its diagonal is beyond it).
        [
            (0.05, 0.22, 0.23, 10.0),
            (0.05, 0.1, 0.5, 3.0),
            (0.1, 0.0, 0.35, 5.0),
            (0.1, 0.05, 0.1, 5.0),
        ]
    ),
)
def test_inflation_matches_a_port_of_costmap_2d(seed, density, background, params, shape):
    """Cell for cell, with unknown cells, including where costmap_2d's wavefront leaves a cell
    at its nearest obstacle's distance uninflated (another obstacle's wave got there first);
    the shapes' cell counts are multiples of 8 or not (the search for lethal cells reads
    8-byte words, then the cells after the last whole word)."""
    rng = np.random.default_rng(seed)
    grid = np.full(shape, background, np.uint8)
    grid[rng.random(grid.shape) < 0.15] = NO_INFORMATION if background == FREE else FREE
    grid[rng.random(grid.shape) < density] = LETHAL
    out = np.empty_like(grid)
    inflate_layer(grid, Inflation(*params), out)
    np.testing.assert_array_equal(out, costmap2d_inflate(grid, *params))


@settings(max_examples=200, deadline=None)
@given(data=st.lists(st.sampled_from([0, 1, 127, 128, 252, 253, 254, 255]), min_size=8,
                     max_size=8))  # fmt: skip
def test_the_word_test_finds_every_lethal_byte_and_no_other(data):
    word = np.array(data, np.uint8).view(np.uint64)[0]
    assert costmap._has_lethal_byte(word) == (LETHAL in data)


def test_inflation_refuses_an_out_it_cannot_fill_in_place():
    grid = np.zeros((6, 8), np.uint8)
    with pytest.raises(ValueError, match="out must be a C-contiguous uint8"):
        inflate_layer(grid, AUTHORS, np.zeros((8, 6), np.uint8).T)
    with pytest.raises(ValueError, match="out must be"):
        inflate_layer(grid, AUTHORS, np.zeros((6, 8), np.int16))


def test_a_cell_at_the_waves_edge_still_spreads_to_its_other_neighbours():
    # (1, 3) is (4, 3) cells, 0.25 m, from the obstacle at (5, 0): inflated as at 5 cells. The
    # wave gets there through cells one of whose neighbours lies beyond the radius (or is the
    # other obstacle's); they must still pass it on through the others.
    grid = np.zeros((8, 4), np.uint8)
    grid[5, 0] = grid[6, 2] = LETHAL
    out = np.empty_like(grid)
    inflate_layer(grid, AUTHORS, out)
    assert out[1, 3] == int(252 * math.exp(-10 * (0.25 - 0.22))) == 186
    np.testing.assert_array_equal(out, costmap2d_inflate(grid, 0.05, 0.22, 0.23, 10.0))


def _cells(mask):
    return {tuple(int(i) for i in rc) for rc in np.argwhere(mask)}


def test_rasterized_circles_take_the_cells_whose_centres_lie_inside_or_on_them():
    origin = np.zeros(2)
    # 1 m cells: a unit circle at a cell's centre has its 4 neighbours' centres on its edge.
    one = rasterize_circles(np.array([[2.5, 2.5]]), np.array([1.0]), (5, 5), origin, 1.0)
    assert _cells(one) == {(2, 2), (1, 2), (3, 2), (2, 1), (2, 3)}
    # A circle off the map, then two that overlap: the second's window covers cells of the
    # first that it does not contain, which stay marked.
    centers = np.array([[-10.0, -10.0], [1.5, 1.5], [2.5, 1.5]])
    both = rasterize_circles(centers, np.ones(3), (6, 6), origin, 1.0)
    first = {(1, 1), (0, 1), (2, 1), (1, 0), (1, 2)}
    second = {(1, 2), (0, 2), (2, 2), (1, 1), (1, 3)}
    assert _cells(both) == first | second
    with pytest.raises(ValueError, match=r"^radii: one per circle, got 2 for 3 centers"):
        rasterize_circles(centers, np.ones(2), (6, 6), origin, 1.0)
    # A map whose origin is (2, 3) m, 0.5 m cells: cell (row 2, col 3) is centred at
    # (3.75, 4.25); and 2 m cells: cell (1, 4) at (9, 3).
    shifted = rasterize_circles(np.array([[3.75, 4.25]]), np.array([0.5]), (6, 8),
                                np.array([2.0, 3.0]), 0.5)  # fmt: skip
    assert _cells(shifted) == {(2, 3), (1, 3), (3, 3), (2, 2), (2, 4)}
    coarse = rasterize_circles(np.array([[9.0, 3.0]]), np.array([2.0]), (4, 6), origin, 2.0)
    assert _cells(coarse) == {(1, 4), (0, 4), (2, 4), (1, 3), (1, 5)}


def test_rasterized_boxes_take_the_cells_whose_centres_lie_inside_them():
    # 1 m cells from (0, 0); boxes (x, y, half length, half width, yaw): one off the map, a
    # thin one at 45 deg over the centres (5 + k, 5 + k) for |k| sqrt(2) <= 2.2, an
    # axis-aligned one three cells long (the end cells' centres on its ends), one three cells
    # wide (on its sides), and one cell beside the thin box, whose window covers (6, 6).
    boxes = np.array([[-50.0, -50.0, 1.0, 1.0, 0.0], [5.5, 5.5, 2.2, 0.3, math.pi / 4],
                      [1.5, 8.5, 1.0, 0.5, 0.0], [8.5, 1.5, 0.5, 1.0, 0.0],
                      [7.5, 6.5, 0.4, 0.4, 0.0]])  # fmt: skip
    mask = rasterize_boxes(boxes, (10, 10), np.zeros(2), 1.0)
    assert _cells(mask) == {(4, 4), (5, 5), (6, 6), (8, 0), (8, 1), (8, 2), (0, 8), (1, 8),
                            (2, 8), (6, 7)}  # fmt: skip


def test_a_wavefront_queue_too_small_runs_again_with_twice_the_room(monkeypatch):
    grid = np.zeros((20, 30), np.uint8)
    grid[5, 7] = grid[12, 20] = LETHAL
    want = np.empty_like(grid)
    inflate_layer(grid, AUTHORS, want)
    real, capacities = costmap._wavefront, []

    def too_small_at_first(obstacles, words, index, costs, out, capacity):
        capacities.append(capacity)
        assert len(capacities) <= 3, f"reran with {capacities}"  # room that never grows
        return len(capacities) > 2 and real(obstacles, words, index, costs, out, capacity)

    monkeypatch.setattr(costmap, "_wavefront", too_small_at_first)
    out = np.zeros_like(grid)
    inflate_layer(grid, AUTHORS, out)
    assert capacities[1:] == [2 * capacities[0], 4 * capacities[0]]
    assert capacities[0] >= 2  # room for the lethal cells at least
    np.testing.assert_array_equal(out, want)


def test_the_wavefront_reports_a_queue_too_small_for_the_lethal_cells():
    grid = np.zeros((4, 5), np.uint8)
    grid[1, 1] = grid[2, 3] = grid[3, 4] = LETHAL
    index, costs = AUTHORS.distance_bins
    out = np.empty_like(grid)
    words = grid.reshape(-1)[:16].view(np.uint64)
    assert not costmap._wavefront(grid, words, index, costs, out, 2)
    assert costmap._wavefront(grid, words, index, costs, out, 64)
    # Lethal cells only: no wave would fill a queue, so only the seeding's own check can tell
    # that the third lethal cell found no room.
    wall = np.full((1, 3), LETHAL, np.uint8)  # no whole word: the cells after the words only
    no_words = np.zeros(0, np.uint64)
    assert not costmap._wavefront(wall, no_words, index, costs, np.empty_like(wall), 2)
    assert costmap._wavefront(wall, no_words, index, costs, np.empty_like(wall), 3)


def test_the_search_for_lethal_cells_seeds_each_once_across_a_words_end():
    # Cells 7 and 8: the last of the one whole word and the cell after it. Seeded once each,
    # two entries fit a queue of two (the waves then spread one cell at a time).
    grid = np.zeros((1, 9), np.uint8)
    grid[0, 7] = grid[0, 8] = LETHAL
    index, costs = AUTHORS.distance_bins
    out = np.empty_like(grid)
    assert costmap._wavefront(grid, grid.reshape(-1)[:8].view(np.uint64), index, costs, out, 2)
    np.testing.assert_array_equal(out, costmap2d_inflate(grid, 0.05, 0.22, 0.23, 10.0))


def _rolling(cells=80, **kwargs) -> RollingCostmap:
    rc = RollingCostmap(cells, AUTHORS, **kwargs)
    rc.reset((0.0, 0.0))
    return rc


def test_one_return_marks_its_cell_and_clears_the_cells_before_it():
    rc = _rolling()
    # Sensor at (0.01, 0.01): cell (40, 40) of the window whose origin is (-2, -2) m.
    rc.update((0.01, 0.01), np.array([0.0]), np.array([1.0]), np.array([True]))
    row = rc.obstacles[40]
    assert row[60] == LETHAL  # x = 1.01 m -> column 60
    assert np.all(row[40:60] == FREE) and row[61] == NO_INFORMATION and row[39] == NO_INFORMATION
    assert rc.master[40, 60] == LETHAL and rc.master[40, 57] == 253  # 3 cells = 0.15 m
    assert rc.master[40, 55] == 186  # 5 cells; the wave crosses free cells only
    assert rc.master[40, 65] == NO_INFORMATION  # unknown, under the 253 threshold


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 100_000), cells=st.sampled_from([40, 80, 121]))
def test_clearing_follows_costmap_2d_raytrace_line(seed, cells):
    """Each beam clears exactly the cells of costmap_2d's Bresenham line from the sensor's cell
    to its end point (pulled back onto the window), limited to the raytrace range."""
    rng = np.random.default_rng(seed)
    rc = _rolling(cells, raytrace_range=1.5)
    sensor = tuple(rng.uniform(-0.04, 0.04, 2))
    angle = rng.uniform(-math.pi, math.pi, 1)
    r = rng.uniform(0.1, 5.0, 1)
    rc.update(sensor, angle, r, np.array([False]))  # a no return: clearing only
    res, (ox, oy) = rc.resolution, rc.origin
    x0, y0 = int((sensor[0] - ox) / res), int((sensor[1] - oy) / res)
    wx, wy = sensor[0] + r[0] * math.cos(angle[0]), sensor[1] + r[0] * math.sin(angle[0])
    size = cells * res
    wx, wy = costmap2d_clip_endpoint(*sensor, wx, wy, ox, oy, ox + size, oy + size)
    x1, y1 = int((wx - ox) / res), int((wy - oy) / res)
    expected = np.full((cells, cells), NO_INFORMATION, np.uint8)
    for c, row in costmap2d_raytrace(x0, y0, x1, y1, math.ceil(1.5 / res)):
        expected[row, c] = FREE
    np.testing.assert_array_equal(rc.obstacles, expected)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 100_000), beams=st.sampled_from([90, 720, 1800]))
def test_a_whole_scan_clears_and_marks_as_costmap_2d_beam_by_beam(seed, beams):
    """A scan of many beams, many ending in one cell (traced once), over a window that already
    holds obstacles: the same grid as costmap_2d's clearing of every beam's line in turn, then
    its marking of every return."""
    rng = np.random.default_rng(seed)
    world = _disc_world(rng.uniform(-6, 6, (40, 2)), rng.uniform(0.05, 0.4, 40))
    lidar = _lidar(world, beams=beams)
    rc = _rolling(121, raytrace_range=2.5, obstacle_range=3.0)
    rc.obstacles[rng.random(rc.obstacles.shape) < 0.05] = LETHAL
    expected = rc.obstacles.copy()
    pose = (*rng.uniform(-0.5, 0.5, 2), rng.uniform(-math.pi, math.pi))
    ranges, hits = lidar.scan(pose)
    rc.update(pose[:2], lidar.angles + pose[2], ranges, hits)
    res, (ox, oy), size = rc.resolution, rc.origin, 121 * rc.resolution
    x0, y0 = int((pose[0] - ox) / res), int((pose[1] - oy) / res)
    world_angles = lidar.angles + pose[2]
    ends = np.array(pose[:2]) + ranges[:, None] * np.column_stack(
        [np.cos(world_angles), np.sin(world_angles)]
    )
    for wx, wy in ends:
        wx, wy = costmap2d_clip_endpoint(*pose[:2], wx, wy, ox, oy, ox + size, oy + size)
        x1, y1 = int((wx - ox) / res), int((wy - oy) / res)
        for c, row in costmap2d_raytrace(x0, y0, x1, y1, math.ceil(2.5 / res)):
            expected[row, c] = FREE
    for (wx, wy), r in zip(ends[hits], ranges[hits], strict=True):
        col, row = math.floor((wx - ox) / res), math.floor((wy - oy) / res)
        if r < 3.0 and 0 <= col < 121 and 0 <= row < 121:
            expected[row, col] = LETHAL
    np.testing.assert_array_equal(rc.obstacles, expected)
    assert not rc._traced.any()  # the scratch is clean for the next scan


def test_moving_the_window_keeps_obstacles_at_their_world_cells():
    rc = _rolling()
    rc.update((0.01, 0.01), np.array([0.0]), np.array([1.0]), np.array([True]))
    world = rc.origin + (np.array([60, 40]) + 0.5) * rc.resolution  # the marked cell's centre
    for step in [(0.33, -0.12), (0.9, 0.4), (-0.2, 0.05)]:
        rc.move_to(step)
        col, row = np.floor((world - rc.origin) / rc.resolution).astype(int)
        assert rc.obstacles[row, col] == LETHAL
        assert np.count_nonzero(rc.obstacles == LETHAL) == 1
    rc.move_to((10.0, 10.0))  # out of the window: forgotten, the new cells unknown
    assert np.all(rc.obstacles == NO_INFORMATION)


def test_an_obstacle_removed_from_the_world_is_cleared_when_a_beam_passes():
    world = _disc_world([(2.0, 0.0)], [0.3])
    lidar = _lidar(world, beams=720)
    rc = _rolling(240)
    ranges, hits = lidar.scan((0.0, 0.0, 0.0))
    rc.update((0.0, 0.0), lidar.angles, ranges, hits)
    assert np.count_nonzero(rc.obstacles == LETHAL) > 5
    lidar.bind(_disc_world([(5.0, 0.0)], [0.3]))  # it moved behind where it was
    ranges, hits = lidar.scan((0.0, 0.0, 0.0))
    rc.update((0.0, 0.0), lidar.angles, ranges, hits)
    marked = np.argwhere(rc.obstacles == LETHAL)
    xs = rc.origin[0] + (marked[:, 1] + 0.5) * rc.resolution
    assert marked.size and np.all(xs > 4.5)  # only the new one; no trail where it stood


def test_without_clear_no_return_only_returns_clear():
    rc = _rolling(clear_no_return=False)
    rc.update((0.01, 0.01), np.array([0.0, math.pi / 2]), np.array([8.0, 1.0]),
              np.array([False, True]))  # fmt: skip
    assert np.all(rc.obstacles[40, 41:] == NO_INFORMATION)  # along +x: no return, no clearing
    assert np.all(rc.obstacles[41:60, 40] == FREE)


def test_clear_and_mark_skips_a_sensor_off_the_window():
    grid = np.full((10, 10), NO_INFORMATION, np.uint8)
    _clear_and_mark(grid, np.zeros_like(grid), np.empty(1, np.int64), 5.0, 5.0, 0, 0, 0.05,
                    np.ones(1), np.zeros(1), np.ones(1), np.ones(1, bool), 8.0, 6.0,
                    True)  # fmt: skip
    assert np.all(grid == NO_INFORMATION)


# -- worlds ----------------------------------------------------------------------------------
@pytest.mark.parametrize("density", [0.1, 0.2])
def test_forests_have_the_papers_tree_count_and_the_authors_trunks(density):
    gen = ForestGenerator(density=density, keep_clear=(((0.0, 0.0), 1.0),))
    world = gen(np.random.default_rng(0))
    assert gen.num_trees == round(density * 2500)
    assert gen.num_trees - 5 <= world.num_obstacles <= gen.num_trees
    assert world.radii.min() >= 0.3 * 0.20 - 1e-12 and world.radii.max() <= 0.36 + 1e-12
    assert np.all(np.hypot(*world.centers.T) - world.radii > 1.0)
    assert np.all(np.abs(world.centers) <= 25.0)


def test_a_wider_clear_radius_leaves_out_only_the_trees_near_the_start_and_goals():
    worlds = {}
    for radius in (1.0, 3.0):
        env = gym.make(FOREST, clear_radius=radius)
        env.reset(seed=0)
        worlds[radius] = env.unwrapped.world
    points = np.array([(0.0, 0.0)] + [g[:2] for g in ROUTES["forest1"].goals])
    narrow, wide = worlds[1.0], worlds[3.0]
    reach = np.hypot(*(narrow.centers[:, None] - points[None]).transpose(2, 0, 1)).min(axis=1)
    kept = reach - narrow.radii > 3.0
    assert 0 < np.count_nonzero(~kept) < len(kept)
    np.testing.assert_array_equal(wide.centers, narrow.centers[kept])
    np.testing.assert_array_equal(wide.radii, narrow.radii[kept])


def _gazebo_world(links: str) -> str:
    return (
        f'<?xml version="1.0"?><sdf version="1.4"><world name="default"><model name="forest">'
        f"<static>true</static>{links}</model></world></sdf>"
    )


def _tree_link(name: str, pose: str, mesh: str, scale: str) -> str:
    geometry = (
        f"<geometry><mesh><uri>file://models_low_res/{mesh}</uri><scale>{scale}</scale>"
        "</mesh></geometry>"
    )
    return (
        f'<link name="{name}"><pose>{pose}</pose><visual name="visual">{geometry}</visual>'
        f'<collision name="collision">{geometry}</collision></link>'
    )


def test_a_gazebo_forest_reads_each_links_position_mesh_and_scale(tmp_path):
    path = tmp_path / "forest.world"
    path.write_text(_gazebo_world(
        _tree_link("tree0", "1.5 -2.25 0 0 0 1.8", "Tree2.dae", "0.5 0.5 0.5")
        + _tree_link("tree1", "-3 4 0 0 0 0.1", "Tree6.dae", "0.75 0.75 0.75")
    ))  # fmt: skip
    trees = read_gazebo_forest(path)
    np.testing.assert_array_equal(trees, [[1.5, -2.25, 2, 0.5], [-3, 4, 6, 0.75]])
    world = forest_world(trees)
    np.testing.assert_allclose(world.radii, [TREE_TRUNK_RADII[1] * 0.5, TREE_TRUNK_RADII[5] * 0.75])
    assert world.bounds == (-25.0, -25.0, 25.0, 25.0)


@pytest.mark.parametrize(
    ("link", "message"),
    [(_tree_link("rock", "0 0 0 0 0 0", "Rock1.dae", "1 1 1"), "not one of Tree1-6.dae"),
     (_tree_link("tree9", "0 0 0 0 0 0", "Tree7.dae", "1 1 1"), "not one of Tree1-6.dae"),
     (_tree_link("tree0", "0 0 0 0 0 0", "Tree1.dae", "1 1 2"), "only uniform scales"),
     ('<link name="bare"><pose>0 0 0 0 0 0</pose></link>', "has no pose or no mesh")],
)  # fmt: skip
def test_a_gazebo_forest_refuses_links_it_cannot_take_as_trees(tmp_path, link, message):
    path = tmp_path / "forest.world"
    path.write_text(_gazebo_world(link))
    with pytest.raises(ValueError, match=message):
        read_gazebo_forest(path)


def test_forest_world_refuses_mesh_numbers_it_has_no_trunk_for():
    with pytest.raises(ValueError, match="tree mesh numbers must be integers in 1-6"):
        forest_world(np.array([[0.0, 0.0, 7.0, 1.0]]))
    with pytest.raises(ValueError, match="tree mesh numbers must be integers in 1-6"):
        forest_world(np.array([[0.0, 0.0, 1.5, 1.0]]))


@pytest.mark.parametrize(("route", "trees"), [("forest1", 250), ("forest2", 500)])
def test_the_authors_forests_are_their_world_files_trees(route, trees):
    world = authors_forest(route)
    assert world.num_obstacles == trees  # 0.1 and 0.2 trees/m^2 on 50 m x 50 m
    assert world.meta["density"] == pytest.approx(trees / 2500)
    assert np.all(np.abs(world.centers) <= 25.0)
    assert 0.3 * 0.20 <= world.radii.min() and world.radii.max() <= 0.36
    env = gym.make(FOREST, route=route, forest="authors")
    env.reset(seed=0)
    np.testing.assert_array_equal(env.unwrapped.world.centers, world.centers)  # as they stand


def test_the_authors_forest_one_starts_with_their_first_tree():
    # forest0.world's first link: Tree2.dae scaled by 0.834058720344 at (13.49, -22.09).
    world = authors_forest("forest1")
    np.testing.assert_allclose(world.centers[0], [13.491167, -22.085684])
    assert world.radii[0] == pytest.approx(TREE_TRUNK_RADII[1] * 0.834059)


def test_a_clear_radius_on_the_authors_forest_cuts_the_trees_near_the_goals():
    env = gym.make(FOREST, route="forest2", forest="authors", clear_radius=1.0)
    env.reset(seed=0)
    world, full = env.unwrapped.world, authors_forest("forest2")
    points = np.array([(0.0, 0.0)] + [g[:2] for g in ROUTES["forest2"].goals])
    reach = np.hypot(*(full.centers[:, None] - points[None]).transpose(2, 0, 1)).min(axis=1)
    kept = reach - full.radii > 1.0
    assert np.count_nonzero(~kept) == 2  # the trunks 0.61 m and 0.83 m from G2
    np.testing.assert_array_equal(world.centers, full.centers[kept])


def test_table2_runs_in_the_authors_forests_unless_asked_for_generated_ones():
    from logmppi_gym.evaluation.experiments.unknown_worlds import table2_specs

    paper = table2_specs(trials=2)
    assert {(s.group, s.env_kwargs["forest"]) for s in paper} == {
        ("forest1", "authors"), ("forest2", "authors")}  # fmt: skip
    assert len(paper) == 2 * 2 * 2 and all("forest_seed" not in s.env_kwargs for s in paper)
    generated = table2_specs(trials=1, forests=2)
    assert sorted({(s.group, s.env_kwargs["forest_seed"]) for s in generated}) == [
        ("forest1 forest 0", 0), ("forest1 forest 1", 1), ("forest2 forest 0", 0),
        ("forest2 forest 1", 1)]  # fmt: skip
    assert all("forest" not in s.env_kwargs for s in generated)
    assert {s.group for s in table2_specs(trials=1, forests=1)} == {
        "forest1 forest 0", "forest2 forest 0"}  # fmt: skip
    with pytest.raises(ValueError, match="forests must be >= 1"):
        table2_specs(forests=0)


def test_the_indoor_room_keeps_boxes_apart_and_walls_around():
    gen = IndoorRoomGenerator(keep_clear=(((0.0, 0.0), 0.6),))
    world = gen(np.random.default_rng(3))
    walls, boxes = world.boxes[:4], world.boxes[4:]
    assert len(boxes) >= 6
    reach = boxes[:, 2] * math.sqrt(2.0)  # the circle around each box
    d = np.hypot(*(boxes[:, None, :2] - boxes[None, :, :2]).transpose(2, 0, 1))
    gap = d - reach[:, None] - reach[None, :]
    np.fill_diagonal(gap, np.inf)
    assert gen.box_gap == 0.9 and gap.min() >= gen.box_gap - 1e-12
    assert np.all(np.hypot(*boxes[:, :2].T) - boxes[:, 2] * math.sqrt(2) > 0.6)
    # Every goal of the route is inside the walls, with room for the robot.
    for x, y in [(0, 0), (7, 5.1), (5.5, 1.5), (0, 3)]:
        assert not footprint_hits_boxes((x, y), 0.22 + 0.3, walls)


@pytest.mark.parametrize(
    ("position", "hit"),
    [((0.0, 0.0), True), ((0.6, 0.0), True), ((0.73, 0.0), False), ((0.65, 0.45), False),
     ((0.55, 0.35), True)],
)  # fmt: skip
def test_box_collision_is_exact(position, hit):
    box = np.array([[0.0, 0.0, 0.5, 0.2, 0.0]])  # 1 m x 0.4 m; the robot's disc is 0.22 m
    assert footprint_hits_boxes(position, 0.22, box) is hit


# -- the envs --------------------------------------------------------------------------------
def test_forest_routes_are_the_papers():
    assert ROUTES["forest1"].length() == pytest.approx(155.7, abs=0.1)
    assert ROUTES["forest2"].length() == pytest.approx(70.3, abs=0.1)
    env = gym.make(FOREST, route="forest2")
    obs, info = env.reset(seed=0)
    assert env.unwrapped.world.num_obstacles > 480  # 500 trees less the clear areas
    assert obs["scan"].shape == (1800,) and obs["costmap"].shape == (1, 240, 240)
    assert env.action_space.high[0] == 1.5 and info["goal_index"] == 0


def test_the_forest_is_fixed_by_forest_seed_and_the_reset_seed_moves_the_noise():
    env = gym.make(FOREST)
    a, _ = env.reset(seed=0)
    w0 = env.unwrapped.world
    b, _ = env.reset(seed=1)
    assert env.unwrapped.world is w0
    assert not np.array_equal(a["scan"], b["scan"])  # sensor noise
    other = gym.make(FOREST, forest_seed=1)
    other.reset(seed=0)
    assert not np.array_equal(other.unwrapped.world.centers, w0.centers)


@pytest.mark.parametrize("env_id", [FOREST, INDOOR])
def test_the_lidar_costmap_shows_only_what_was_seen(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    cm = obs["costmap"][0]
    assert (cm == NO_INFORMATION).any() and (cm == LETHAL).any() and (cm == FREE).any()
    # Every lethal cell lies on (or within a cell of) an obstacle of the world.
    u = env.unwrapped
    rows, cols = np.nonzero(cm == LETHAL)
    xy = obs["costmap_origin"] + (np.column_stack([cols, rows]) + 0.5) * 0.05
    near = [u.world.collides(tuple(p), 0.05 * math.sqrt(2) + 0.03) for p in xy]
    assert all(near)


@pytest.mark.parametrize(("env_id", "kwargs", "side"),
                         [(FOREST, {"route": "forest2"}, 12.0), (INDOOR, {}, 6.0)])  # fmt: skip
def test_known_and_lidar_costmaps_agree_where_the_lidar_has_seen(env_id, kwargs, side):
    window = CostmapConfig(window=side, lookahead=8.0)
    known = gym.make(env_id, costmap="known", costmap_config=window, **kwargs)
    lidar = gym.make(env_id, **kwargs, lidar=LidarConfig(beams=3600))
    k, _ = known.reset(seed=0)
    s, _ = lidar.reset(seed=0)
    assert "scan" not in k and k["costmap"].shape == s["costmap"].shape
    assert np.array_equal(k["costmap_origin"], s["costmap_origin"])
    seen_lethal = s["costmap"][0] == LETHAL
    assert seen_lethal.any()
    # A return marks a cell on the trunk's edge: the known map has it as lethal or within one
    # cell of lethal (rasterising tests the cell's centre, the lidar the surface).
    assert np.all(k["costmap"][0][seen_lethal] >= 253)


def test_same_seed_same_episode():
    def run():
        env = gym.make(FOREST, route="forest2")
        obs, _ = env.reset(seed=4)
        out = [obs["scan"].copy()]
        for k in range(30):
            obs, r, *_ = env.step(np.array([1.0, 0.5 * math.sin(k / 5)], np.float32))
            out += [obs["scan"].copy(), obs["costmap"].copy(), np.array([r])]
        return out

    for a, b in zip(run(), run(), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: gym.make(FOREST, density=-0.1), "density must be a finite number > 0"),
        (lambda: gym.make(FOREST, route="forest3"), "route must be one of"),
        (lambda: gym.make(FOREST, lidar=LidarConfig(beams=0)), "beams must be an integer >= 1"),
        (lambda: gym.make(FOREST, forest_seed=-1), "forest_seed must be an integer >= 0"),
        (lambda: gym.make(FOREST, clear_radius=-1.0), "clear_radius must be a finite number >= 0"),
        (lambda: gym.make(FOREST, forest="gazebo"), "forest must be one of"),
        (lambda: gym.make(FOREST, forest="authors", forest_seed=3), "takes no forest_seed"),
        (lambda: gym.make(FOREST, forest="authors", forest_seed=None), "takes no forest_seed"),
        (lambda: gym.make(FOREST, forest="authors", density=0.1), "and no density"),
        (lambda: gym.make(INDOOR, room_seed=1.5), "room_seed must be an integer >= 0"),
        (lambda: gym.make(FOREST, costmap="sonar"), "costmap must be one of"),
        (lambda: gym.make(FOREST, costmap="known", lidar=LidarConfig()), "costmap='known' has no"),
        (lambda: LidarConfig(fov=7.0), r"fov must be in \(0, 2 pi\]"),
        (lambda: LidarConfig(min_range=2.0, max_range=1.0), "max_range"),
        (lambda: LidarConfig(scan_every=0), "scan_every must be an integer >= 1"),
        (lambda: CostmapConfig(raytrace_range=0.0), "raytrace_range must be a finite number > 0"),
        (lambda: CostmapConfig(track_unknown_space=1), "track_unknown_space must be a bool"),
        (lambda: CostmapConfig(update_frequency=0.0), "update_frequency must be a finite number"),
        (lambda: CostmapConfig(update_frequency=math.nan), "update_frequency must be a finite"),
        (
            lambda: gym.make(FOREST, costmap_config={"update_frequency": 60.0}),
            "update_frequency must be at most the control rate 1/dt = 50 Hz",
        ),
        (
            lambda: gym.make(FOREST, costmap="known", costmap_config={"update_frequency": 20.0}),
            "costmap='known' shows the map as it is",
        ),
        (lambda: ForestGenerator(scale=(1.0, 0.5)), "scale must be"),
        (lambda: IndoorRoomGenerator(box_side=(0.5, 0.3)), "box_side must be"),
        (lambda: IndoorRoomGenerator(box_gap=0.0), "box_gap must be a finite number > 0"),
    ],
)
def test_bad_settings_name_themselves(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_a_scan_every_few_steps_keeps_the_last_scan():
    env = gym.make(FOREST, lidar=LidarConfig(scan_every=3))
    env.reset(seed=0)
    scans = [env.step(np.array([1.0, 0.0], np.float32))[0]["scan"] for _ in range(6)]
    assert np.array_equal(scans[0], scans[1]) and not np.array_equal(scans[1], scans[2])
    assert np.array_equal(scans[2], scans[3]) and np.array_equal(scans[3], scans[4])


# update_frequency [Hz] -> the control steps (dt = 0.02 s) at which the costmap updates.
UPDATE_STEPS = {20.0: [3, 5, 8, 10, 13], 12.5: [4, 8, 12], 50.0: list(range(1, 14))}


@pytest.mark.parametrize(("rate", "updates"), UPDATE_STEPS.items())
def test_the_costmap_updates_at_its_update_frequency_from_the_latest_scan(rate, updates):
    """costmap_2d's update_frequency: the window rolls to the robot and takes in the latest
    scan only on the steps in which steps x dt x rate passes a whole number; in between the
    robot observes the same costmap, while the scan itself comes at every step."""
    env = gym.make(FOREST, costmap_config={"update_frequency": rate})
    obs, _ = env.reset(seed=0)
    every = gym.make(FOREST)  # the same robot and scans, its costmap updated every step
    every.reset(seed=0)
    scans = [obs["scan"]]
    for step in range(1, 14):
        before = obs
        action = np.array([1.5, 0.3], np.float32)
        obs, reference = env.step(action)[0], every.step(action)[0]
        scans.append(obs["scan"])
        np.testing.assert_array_equal(obs["scan"], reference["scan"])
        assert env.unwrapped.sensor.updates_at(step) == (step in updates)
        if step in updates:
            np.testing.assert_array_equal(obs["costmap_origin"], reference["costmap_origin"])
            assert not env.unwrapped.sensor._unapplied
            if rate == 50.0:  # every step: the very costmap of the default
                np.testing.assert_array_equal(obs["costmap"], reference["costmap"])
        else:
            np.testing.assert_array_equal(obs["costmap"], before["costmap"])
            np.testing.assert_array_equal(obs["costmap_origin"], before["costmap_origin"])
    assert not any(np.array_equal(a, b) for a, b in itertools.pairwise(scans))  # a scan a step


def test_the_indoor_preset_has_the_papers_horizon():
    env = gym.make(INDOOR)
    problem = env.unwrapped.planning_problem()
    assert problem.name == "navigation-indoor"
    for scheme in ("mppi", "log-mppi"):
        assert preset(problem.name, scheme)["horizon"] * problem.dt == pytest.approx(
            INDOOR_HORIZON_S
        )
    assert env.unwrapped.costmap_config.lookahead == INDOOR_HORIZON_S
    assert env.observation_space["costmap"].shape == (1, 120, 120)


@pytest.mark.parametrize(("env_id", "kwargs"), [(FOREST, {"route": "forest2"}), (INDOOR, {})])
@pytest.mark.parametrize("scheme", ["mppi", "log-mppi"])
def test_both_agents_drive_on_the_lidar_costmap(env_id, kwargs, scheme):
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=0)
    agent = make_agent(scheme, env, seed=0, num_samples=256, horizon=60, sg_window=21)
    start = env.unwrapped._goal_distance()
    for _ in range(60):
        obs, _, terminated, truncated, info = env.step(agent.act(obs))
        assert not (terminated or truncated)
    assert info["distance_to_goal"] < start - 0.5  # it heads for the first goal
    assert np.isfinite(agent.plan.iteration_ms)


def test_unknown_cells_as_obstacles_is_a_setting_of_the_cost():
    from logmppi_gym.envs.navigation import Costmap, NavigationCost, NavigationProblem

    cautious = NavigationCost(unknown_is_obstacle=True)
    assert gym.make(FOREST, cost=cautious).unwrapped.planning_problem().cost is cautious
    from_json = gym.make(FOREST, cost={"unknown_is_obstacle": True}).unwrapped
    assert from_json.planning_problem().cost == cautious  # a mapping, as JSON kwargs give
    with pytest.raises(ValueError, match=r"cost has unknown field\(s\) \['nope'\]"):
        gym.make(FOREST, cost={"nope": 1})
    with pytest.raises(ValueError, match="cost must be a NavigationCost or a mapping"):
        gym.make(FOREST, cost=3)
    data = np.full((20, 20), NO_INFORMATION, np.uint8)
    for unknown_is_obstacle, expected in ((False, 0.0), (True, 1.0)):
        p = NavigationProblem(1.0, cost=NavigationCost(unknown_is_obstacle=unknown_is_obstacle))
        p.set_costmap(Costmap(data, np.zeros(2), 0.05))
        assert p._mask_np[(20 + 2) * 10 + 10] == expected


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [(FOREST, {"route": "forest2"}), (INDOOR, {}), ("logmppi_gym/PedestrianCorridor-v0", {})],
)
def test_gymnasium_and_sb3_checkers_pass(env_id, kwargs):
    from gymnasium.utils.env_checker import check_env as gym_check_env
    from gymnasium.utils.passive_env_checker import env_render_passive_checker
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    gym_check_env(gym.make(env_id, **kwargs).unwrapped, skip_render_check=True)
    sb3_check_env(gym.make(env_id, **kwargs).unwrapped, warn=True)
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    env.reset(seed=0)
    env_render_passive_checker(env)


TINY_AGENT = '{"num_samples": 32, "horizon": 20, "sg_window": 11}'


@pytest.mark.parametrize(
    ("experiment", "options", "groups"),
    [("table2", ["--forests", "2"], {"forest1 forest 0", "forest1 forest 1", "forest2 forest 0",
                                     "forest2 forest 1"}),
     ("table3", [], {"indoor"})],
)  # fmt: skip
def test_reproduce_runs_resumes_and_writes_its_table(tmp_path, capsys, experiment, options, groups):
    from logmppi_gym.cli import main
    from logmppi_gym.evaluation.records import read_records

    argv = ["reproduce", experiment, "--trials", "1", *options, "--quiet", "--out", str(tmp_path),
            "--env-kwargs", '{"time_limit": 0.2}', "--agent-kwargs", TINY_AGENT]  # fmt: skip
    assert main(argv) == 0
    records = read_records(tmp_path / "episodes.jsonl")
    assert {r["group"] for r in records} == groups and len(records) == 2 * len(groups)
    assert all(r["steps"] == 10 and r["outcome"] == "timeout" for r in records)
    table = (tmp_path / "table.md").read_text()
    assert "The paper's" in table and "N_crash" in table and (tmp_path / "paths.png").stat().st_size
    assert main(argv) == 0  # resumes: nothing new
    assert len(read_records(tmp_path / "episodes.jsonl")) == len(records)


@pytest.mark.parametrize(
    ("argv", "message"),
    [(["--env-kwargs", "{nope"], "--env-kwargs must be a JSON object"),
     (["--agent-kwargs", "[1]"], "--agent-kwargs must be a JSON object"),
     (["--trials", "0"], "--trials must be >= 1")],
)  # fmt: skip
def test_reproduce_refuses_bad_options_in_one_line(tmp_path, argv, message):
    from logmppi_gym.cli import main

    with pytest.raises(SystemExit, match=message):
        main(["reproduce", "table3", "--out", str(tmp_path), *argv])
