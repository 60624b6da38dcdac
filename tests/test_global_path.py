"""The global planner against a plain Dijkstra written here from NavFn's rule, on hand-made maps:
a wall with one door, a U-shaped trap, unknown space, a goal off the map, an enclosed goal, a
robot on an inscribed cell."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
import pytest

from logmppi_gym.envs.navigation.costmap import Costmap
from logmppi_gym.envs.navigation.global_path import GlobalPath, PathPlannerConfig, plan_path

RES = 0.1
SQRT2 = math.sqrt(2.0)


def weight(value: int, neutral=50.0, factor=0.8, unknown=50.0, allow_unknown=True) -> float:
    """NavFn's cost of entering a cell, per cell length, written out from its rule."""
    if value == 255:
        return unknown if allow_unknown else math.inf
    if value >= 253:
        return math.inf
    return neutral + factor * value


def dijkstra(data, start, goal, outside=None, **rule):
    """Cheapest cost from cell ``start`` to cell ``goal`` (both (row, col)), or, with
    ``outside`` (cost per cell length off the map) and ``goal`` a point [cells, centre
    coordinates] off the map, to the goal through any edge cell in a straight line."""
    h, w = data.shape
    dist = {start: 0.0}
    queue = [(0.0, start)]
    best_out = math.inf
    while queue:
        d, (r, c) = heapq.heappop(queue)
        if d > dist[(r, c)]:
            continue
        if outside is not None and (r in (0, h - 1) or c in (0, w - 1)):
            best_out = min(best_out, d + outside * math.hypot(r - goal[0], c - goal[1]))
        if outside is None and (r, c) == goal:
            return d
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if (dr, dc) == (0, 0) or not (0 <= rr < h and 0 <= cc < w):
                    continue
                step = weight(int(data[rr, cc]), **rule) * (SQRT2 if dr and dc else 1.0)
                if d + step < dist.get((rr, cc), math.inf):
                    dist[(rr, cc)] = d + step
                    heapq.heappush(queue, (d + step, (rr, cc)))
    return best_out if outside is not None else math.inf


def centre(row: int, col: int) -> np.ndarray:
    """The world point [m] at the centre of cell (row, col) of a map at origin (0, 0)."""
    return np.array([(col + 0.5) * RES, (row + 0.5) * RES])


def cells_of(path: GlobalPath) -> list[tuple[int, int]]:
    """The cells [row, col] of the path's points between its first and last (cell centres)."""
    return [(round(y / RES - 0.5), round(x / RES - 0.5)) for x, y in path.points[1:-1]]


def path_cost(data, cells, **rule) -> float:
    total = 0.0
    for (r0, c0), (r1, c1) in itertools.pairwise(cells):
        assert max(abs(r1 - r0), abs(c1 - c0)) == 1, "the path's cells are 8-neighbours"
        total += weight(int(data[r1, c1]), **rule) * (SQRT2 if r1 != r0 and c1 != c0 else 1.0)
    return total


def wall_with_door(door_col: int) -> np.ndarray:
    data = np.zeros((30, 40), np.uint8)
    data[15, :] = 254
    data[14, :] = data[16, :] = 253
    data[14:17, door_col - 1 : door_col + 2] = (0, 120, 0)  # an inflated door post in the middle
    return data


def test_path_through_the_only_door_is_the_cheapest():
    data = wall_with_door(door_col=33)
    start, goal = (3, 5), (27, 5)
    path = plan_path(Costmap(data, (0, 0), RES), centre(*start), centre(*goal))
    assert path.status == "goal" and path.reached
    cells = [start, *cells_of(path), goal]
    assert (15, 32) in cells or (15, 34) in cells, "the path goes through the door"
    assert all(weight(int(data[r, c])) < math.inf for r, c in cells)
    expected = dijkstra(data, start, goal)
    assert path.cost == pytest.approx(expected, rel=1e-12)
    assert path_cost(data, cells) == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(path.points[0], centre(*start))
    np.testing.assert_allclose(path.points[-1], centre(*goal))


def test_inflated_cells_cost_more_than_free_ones():
    # The door's middle cell is inflated (120): of the two free cells beside it, the path takes
    # one, since 50 + 0.8 * 120 = 146 per cell is dearer than the free detour of one diagonal.
    data = wall_with_door(door_col=20)
    path = plan_path(Costmap(data, (0, 0), RES), centre(10, 20), centre(20, 20))
    assert (15, 20) not in cells_of(path)
    assert path.cost == pytest.approx(dijkstra(data, (10, 20), (20, 20)), rel=1e-12)


def test_u_trap_is_left_through_its_open_side():
    data = np.zeros((40, 40), np.uint8)
    data[25, 10:31] = 254  # the U's bottom, across the way to the goal
    data[10:26, 10] = data[10:26, 30] = 254  # its arms, open toward -y
    start, goal = (20, 20), (35, 20)
    path = plan_path(Costmap(data, (0, 0), RES), centre(*start), centre(*goal))
    cells = cells_of(path)
    assert min(r for r, _ in cells) < 10, "out of the U through its mouth at row 10"
    assert path.cost == pytest.approx(dijkstra(data, start, goal), rel=1e-12)


@pytest.mark.parametrize(
    ("unknown_cost", "allow_unknown", "through_unknown"),
    [(50.0, True, True), (253.0, True, False), (50.0, False, False)],
)
def test_unknown_space(unknown_cost, allow_unknown, through_unknown):
    # A wall with an unknown gap on the straight line and a free gap 3 cells beside it: the
    # detour through the free one is dearer than one free cell, cheaper than one at 253.
    data = np.zeros((30, 60), np.uint8)
    data[15, :] = 254
    data[15, 29:32] = 255
    data[15, 27] = 0
    start, goal = (5, 30), (25, 30)
    config = PathPlannerConfig(unknown_cost=unknown_cost, allow_unknown=allow_unknown)
    path = plan_path(Costmap(data, (0, 0), RES), centre(*start), centre(*goal), config)
    assert any(data[r, c] == 255 for r, c in cells_of(path)) == through_unknown
    rule = {"unknown": unknown_cost, "allow_unknown": allow_unknown}
    assert path.cost == pytest.approx(dijkstra(data, start, goal, **rule), rel=1e-12)


@pytest.mark.parametrize("goal_cell", [(60.5, 10.5), (10.5, -25.5), (45.5, 55.5)])
def test_goal_off_the_map_is_reached_through_the_edge(goal_cell):
    data = np.zeros((30, 40), np.uint8)
    data[20, 5:35] = 254
    start = (10, 20)
    goal = np.array([goal_cell[1] * RES, goal_cell[0] * RES])  # a point, not a cell centre
    path = plan_path(Costmap(data, (0, 0), RES), centre(*start), goal)
    assert path.status == "edge" and path.reached
    np.testing.assert_allclose(path.points[-1], goal)
    r, c = cells_of(path)[-1]
    assert r in (0, 29) or c in (0, 39), "the path leaves the map at an edge cell"
    # The goal point in cell coordinates of centres: (row + 0.5) RES is row's centre.
    expected = dijkstra(data, start, (goal_cell[0] - 0.5, goal_cell[1] - 0.5), outside=50.0)
    assert path.cost == pytest.approx(expected, rel=1e-9)


def test_goal_off_the_map_without_unknown_gives_the_nearest_cell():
    data = np.zeros((20, 20), np.uint8)
    config = PathPlannerConfig(allow_unknown=False)
    path = plan_path(Costmap(data, (0, 0), RES), centre(10, 10), np.array([1.05, 5.0]), config)
    assert path.status == "nearest" and not path.reached
    np.testing.assert_allclose(path.points[-1], centre(19, 10))


def test_enclosed_goal_gives_the_path_to_the_nearest_reachable_cell():
    data = np.zeros((30, 30), np.uint8)
    data[18:23, 18:23] = 254
    data[19:22, 19:22] = 0  # a free pocket around the goal, walled in
    path = plan_path(Costmap(data, (0, 0), RES), centre(5, 5), centre(20, 20))
    assert path.status == "nearest"
    # The reachable cells nearest to (20, 20) are the four 3 cells away, beside the wall's sides.
    nearest = [centre(*cell) for cell in ((17, 20), (20, 17), (23, 20), (20, 23))]
    assert min(np.abs(path.points[-1] - p).max() for p in nearest) < 1e-12


@pytest.mark.parametrize("ring", [False, True])
def test_start_on_an_inscribed_cell_leaves_through_the_inscribed_cells_around_it(ring):
    data = np.zeros((30, 30), np.uint8)
    data[10:13, 10:13] = 253  # the robot's inscribed block around a lethal cell
    data[11, 11] = 254
    if ring:  # an inscribed ring around it, apart from the block: impassable as ever
        data[7:16, 7] = data[7:16, 15] = data[7, 7:16] = data[15, 7:16] = 253
    start, goal = (10, 12), (25, 25)
    path = plan_path(Costmap(data, (0, 0), RES), centre(*start), centre(*goal))
    if ring:
        assert path.status == "nearest"
        assert all(8 <= r <= 14 and 8 <= c <= 14 for r, c in cells_of(path))
        return
    assert path.status == "goal"
    opened = data.copy()
    opened[data == 253] = 252  # the dearest passable value: what the block's cells cost
    assert path.cost == pytest.approx(dijkstra(opened, start, goal), rel=1e-12)


def test_open_ground_gives_the_straight_line():
    data = np.zeros((20, 20), np.uint8)
    path = plan_path(Costmap(data, (0, 0), RES), centre(2, 2), centre(2, 17))
    assert cells_of(path) == [(2, c) for c in range(3, 17)]
    assert path.length == pytest.approx(1.5)
    assert path.cost == pytest.approx(15 * 50.0)


def test_start_off_the_map_is_refused():
    with pytest.raises(ValueError, match=r"start .* off the costmap"):
        plan_path(Costmap(np.zeros((5, 5), np.uint8), (0, 0), RES), (1.0, 0.2), (0.2, 0.2))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("replan_frequency", 0.0, "replan_frequency must be a finite number > 0"),
        ("neutral_cost", -1.0, "neutral_cost must be a finite number > 0"),
        ("cost_factor", -0.1, "cost_factor must be a finite number >= 0"),
        ("cost_factor", math.nan, "cost_factor must be a finite number >= 0"),
        ("unknown_cost", 10.0, "unknown_cost must be a finite number >= neutral_cost"),
        ("allow_unknown", 1, "allow_unknown must be a bool"),
    ],
)
def test_bad_planner_settings_are_named(field, value, message):
    with pytest.raises(ValueError, match=message):
        PathPlannerConfig(**{field: value})
