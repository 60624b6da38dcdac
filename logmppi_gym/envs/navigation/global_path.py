"""A global path on the observed costmap: the cheapest 8-connected way from the robot to its
goal, as a navigation stack's planner server gives its local controller one.

A cell's traversal cost rises with its costmap value as NavFn weighs it: ``neutral_cost +
cost_factor * value`` per cell length for values below 253 (free cells cost ``neutral_cost``),
cells at 253 (inscribed) and 254 (lethal) impassable, unknown cells (255) planned through at
``unknown_cost`` (by default as free, costmap_2d's ``allow_unknown``; NavFn charges 253, five
free cells' worth, which ``unknown_cost=253`` reproduces) or impassable. A move costs the weight
of the cell it enters times its length in cells (1, or ``sqrt(2)`` diagonally). The search is A*
with a heuristic that never overestimates, so the path is the cheapest one.

A goal outside the map is reached through the map's edge: the space beyond it is unknown, so
a path may leave the map at any edge cell and go on in a straight line to the goal at the
unknown cells' cost (the search adds one node, the goal, which every edge cell reaches at that
cost; without ``allow_unknown`` no path leaves the map). A goal that no path reaches
(enclosed, or on an impassable cell) gives the path to the reachable cell nearest to it, with
:attr:`GlobalPath.reached` ``False``. A robot whose own cell is inscribed (the lidar marked an
obstacle close to it) may leave through the inscribed cells around it at the highest passable
cost.

numba, not scikit-image's ``MCP_Geometric`` or SciPy's ``csgraph``: the first is not among the
dependencies, the second builds a sparse graph of the map at every plan (``docs/guidance.md``
gives both timings, ``logmppi-gym bench --case global-path``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from logmppi_gym.checks import check_positive, is_number
from logmppi_gym.envs.navigation.costmap import INSCRIBED, MAX_INFLATED, NO_INFORMATION, Costmap
from logmppi_gym.numba_cache import follow_sources

# Outcomes of a search (GlobalPath.status).
GOAL, EDGE, NEAREST = "goal", "edge", "nearest"
_STATUS = (GOAL, EDGE, NEAREST)


@dataclass(frozen=True)
class PathPlannerConfig:
    """How the global path is planned and how often.

    Attributes:
        replan_frequency: plans per second [Hz] (Nav2's planner server expects 1 Hz); the path is
            also planned again at once when a cell it crosses turns impassable, and when the
            goal changes.
        neutral_cost: a free cell's cost per cell length (NavFn's ``COST_NEUTRAL``, 50).
        cost_factor: added cost per unit of costmap value (NavFn's ``COST_FACTOR``, 0.8).
        unknown_cost: an unknown cell's cost per cell length when ``allow_unknown`` (free, as
            ``neutral_cost``; NavFn's is 253), also the cost of the unknown space off the map.
        allow_unknown: plan through unknown cells (NavFn's and Nav2's default); ``False``: they
            are impassable.
        switch_margin: a plan made at the rate replaces the path being followed only when it
            costs less than ``1 - switch_margin`` times what is left of that path on the same
            costmap (:func:`polyline_cost`): two ways about equally good would otherwise take
            turns as the costmap changes, and the robot stop between them. 0 takes every plan.
    """

    replan_frequency: float = 1.0  # Nav2 planner_server: expected_planner_frequency
    neutral_cost: float = 50.0  # NavFn COST_NEUTRAL
    cost_factor: float = 0.8  # NavFn COST_FACTOR
    unknown_cost: float = 50.0  # free, as neutral_cost (NavFn: 253, COST_OBS - 1)
    allow_unknown: bool = True  # NavFn / Nav2 allow_unknown
    switch_margin: float = 0.1

    def __post_init__(self) -> None:
        check_positive("replan_frequency", self.replan_frequency, "Hz")
        check_positive("neutral_cost", self.neutral_cost)
        if not (is_number(self.cost_factor) and math.isfinite(self.cost_factor)) or (
            self.cost_factor < 0
        ):
            raise ValueError(f"cost_factor must be a finite number >= 0, got {self.cost_factor!r}")
        if not (is_number(self.unknown_cost) and self.neutral_cost <= self.unknown_cost < math.inf):
            raise ValueError(f"unknown_cost must be a finite number >= neutral_cost "
                             f"({self.neutral_cost}), got {self.unknown_cost!r}")  # fmt: skip
        if not (is_number(self.switch_margin) and 0 <= self.switch_margin < 1):
            raise ValueError(f"switch_margin must be a number in [0, 1), got "
                             f"{self.switch_margin!r}")  # fmt: skip
        if not isinstance(self.allow_unknown, bool):
            raise ValueError(f"allow_unknown must be a bool, got {self.allow_unknown!r}")


@dataclass(frozen=True)
class GlobalPath:
    """A planned path.

    Attributes:
        points: ``(P >= 2, 2)`` float64 [m], from the robot's position through the centres of
            the cells passed to the goal (status ``"goal"`` or ``"edge"``: the last point is the
            goal itself) or to the centre of the reachable cell nearest to it (``"nearest"``).
        status: ``"goal"`` (the goal's cell reached inside the map), ``"edge"`` (the goal is off
            the map; the path leaves it toward the goal) or ``"nearest"`` (no path reaches it).
        cost: the path's cost in the planner's units (``neutral_cost`` per free cell length).
    """

    points: np.ndarray
    status: str
    cost: float

    @property
    def reached(self) -> bool:
        """Whether the path ends at the goal."""
        return self.status != NEAREST

    @property
    def arc_length(self) -> np.ndarray:
        """``(P,)`` [m] distance along the path from its first point."""
        steps = np.hypot(*np.diff(self.points, axis=0).T)
        return np.concatenate(([0.0], np.cumsum(steps)))

    @property
    def length(self) -> float:
        """[m] the path's length."""
        return float(self.arc_length[-1])


# A 4-ary heap: half the levels of a binary one. With the entry moved once into the hole (not
# swapped level by level), 10,000 pushes and pops took two thirds of a binary heap's time.
@numba.njit(cache=True, inline="always")
def _heap_push(keys, nodes, size, key, node):
    i = size
    while i > 0:
        parent = (i - 1) >> 2
        if keys[parent] <= key:
            break
        keys[i] = keys[parent]
        nodes[i] = nodes[parent]
        i = parent
    keys[i] = key
    nodes[i] = node
    return size + 1


@numba.njit(cache=True, inline="always")
def _heap_pop(keys, nodes, size):
    """The smallest key's node; the last entry sifts down from the root."""
    node = nodes[0]
    size -= 1
    key, last = keys[size], nodes[size]
    i = 0
    while True:
        first = 4 * i + 1
        if first >= size:
            break
        child, smallest = first, keys[first]
        for j in range(first + 1, min(first + 4, size)):
            if keys[j] < smallest:
                child, smallest = j, keys[j]
        if key <= smallest:
            break
        keys[i] = smallest
        nodes[i] = nodes[child]
        i = child
    keys[i] = key
    nodes[i] = last
    return node, size


@numba.njit(cache=True)
def _open_start(weights, start, escape):
    """Make the inscribed cells (-1) connected to an inscribed ``start`` passable at
    ``escape``, the others impassable."""
    height, width = weights.shape
    if weights.flat[start] != -1.0:
        weights.ravel()[weights.ravel() == -1.0] = np.inf
        return
    stack = np.empty(height * width, np.int64)
    stack[0] = start
    size = 1
    weights.flat[start] = escape
    while size > 0:
        size -= 1
        cell = stack[size]
        row, col = cell // width, cell % width
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                r, c = row + dr, col + dc
                if 0 <= r < height and 0 <= c < width and weights[r, c] == -1.0:
                    weights[r, c] = escape
                    stack[size] = r * width + c
                    size += 1
    weights.ravel()[weights.ravel() == -1.0] = np.inf


@numba.njit(cache=True)
def _padded_weights(data, neutral, factor, unknown, out):
    """``out`` ``(H + 2, W + 2)``: :meth:`PathPlannerConfig.cell_weights` of ``data``
    ``(H, W)`` inside a border of ``inf``, with ``unknown`` for unknown cells and -1 for
    inscribed ones (made ``inf`` by :func:`_open_start`)."""
    height, width = data.shape
    out[:] = np.inf
    for row in range(height):
        for col in range(width):
            value = data[row, col]
            if value < INSCRIBED:
                w = neutral + factor * value
            elif value == INSCRIBED:
                w = -1.0
            elif value == NO_INFORMATION:
                w = unknown
            else:
                w = np.inf
            out[row + 1, col + 1] = w


@numba.njit(cache=True)
def _trace(parents, end):
    """The nodes from the search's start to ``end``, following ``parents``."""
    count, node = 0, end
    while node >= 0:
        count += 1
        node = parents[node]
    out = np.empty(count, np.int64)
    node = end
    for i in range(count - 1, -1, -1):
        out[i] = node
        node = parents[node]
    return out


@numba.njit(cache=True, inline="always")
def _distance(d_row, d_col, octile):
    """The octile (``octile``) or Euclidean length of ``(d_row, d_col)`` [cells]."""
    if not octile:
        return math.hypot(d_row, d_col)
    a, b = abs(d_row), abs(d_col)
    return max(a, b) + (math.sqrt(2.0) - 1.0) * min(a, b)


@numba.njit(cache=True)
def _search(weights, start, goal_row, goal_col, inside, neutral, outside, parents):
    """A* over ``weights`` ``(H + 2, W + 2)`` (a border of ``inf``; ``inf`` impassable) from the
    padded flat cell ``start`` to the cell ``(goal_row, goal_col)`` (padded; ``inside``) or, off
    the map, to the goal through any of the map's edge cells at ``outside`` per cell length
    (``inf``: not at all). Fills ``parents`` (-1: none; the last node is the off-map goal) and
    returns ``(end, cost, status)``: the node reached, its cost, 0 goal, 1 edge, 2 nearest.
    The heuristic is the octile distance to a goal on the map (the cost of the free 8-connected
    way, which the Euclidean distance underestimates by up to 8 %), the Euclidean
    distance to one off it (the straight way out may be shorter than the octile one). Ties of
    ``g + h`` go to the larger ``g`` (the deeper node), which expands fewer nodes on open
    ground."""
    height, width = weights.shape
    cells = height * width
    goal_node = cells
    g = np.full(cells + 1, np.inf)
    closed = np.zeros(cells + 1, np.uint8)
    capacity = 8 * cells + 2
    keys = np.empty(capacity)
    nodes = np.empty(capacity, np.int64)
    parents[:] = -1
    flat = weights.ravel()
    sqrt2 = math.sqrt(2.0)
    d_rows = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
    d_cols = np.array([-1, 0, 1, -1, 1, -1, 0, 1])
    lengths = np.array([sqrt2, 1.0, sqrt2, 1.0, 1.0, sqrt2, 1.0, sqrt2])
    tie = 1e-9
    g[start] = 0.0
    h0 = neutral * _distance(start // width - goal_row, start % width - goal_col, inside)
    size = _heap_push(keys, nodes, 0, h0, start)
    best, best_h2 = start, np.inf
    while size > 0:
        node, size = _heap_pop(keys, nodes, size)
        if closed[node]:
            continue
        closed[node] = 1
        if node == goal_node:
            return node, g[node], 1
        row, col = node // width, node % width
        h2 = (row - goal_row) ** 2 + (col - goal_col) ** 2
        if h2 < best_h2:
            best, best_h2 = node, h2
        if inside and h2 == 0.0:
            return node, g[node], 0
        here = g[node]
        edge = row == 1 or col == 1 or row == height - 2 or col == width - 2
        if edge and outside < np.inf:
            # Off the map through unknown space, straight to the goal.
            cost = here + outside * math.sqrt(h2)
            if cost < g[goal_node]:
                g[goal_node] = cost
                parents[goal_node] = node
                size = _heap_push(keys, nodes, size, cost * (1.0 - tie), goal_node)
        for k in range(8):
            r = row + d_rows[k]
            c = col + d_cols[k]
            nxt = r * width + c
            w = flat[nxt]
            if w == np.inf or closed[nxt]:
                continue
            cost = here + w * lengths[k]
            if cost < g[nxt]:
                g[nxt] = cost
                parents[nxt] = node
                key = cost + neutral * _distance(r - goal_row, c - goal_col, inside) - tie * cost
                size = _heap_push(keys, nodes, size, key, nxt)
    return best, g[best], 2


def polyline_pieces(points: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """The polyline ``points`` ``(P, 2)`` [m] cut into pieces at most ``spacing`` [m] long, each
    segment into equal ones: their end points ``(K, 2)`` and lengths ``(K,)`` [m]."""
    steps = np.diff(points, axis=0)
    lengths = np.hypot(*steps.T)
    counts = np.maximum(1, np.ceil(lengths / spacing).astype(np.int64))
    segment = np.repeat(np.arange(len(steps)), counts)
    # The fraction along its segment of each piece's end: 1/n, 2/n, ..., 1.
    within = np.arange(len(segment)) - np.repeat(np.cumsum(counts) - counts, counts) + 1
    ends = points[segment] + steps[segment] * (within / counts[segment])[:, None]
    return ends, np.repeat(lengths / counts, counts)


def polyline_cost(points: np.ndarray, costmap: Costmap, config: PathPlannerConfig) -> float:
    """The planner's cost of the polyline ``points`` ``(P, 2)`` [m] on ``costmap``: each piece of
    at most half a cell charged the weight of the cell it ends in (off the map: the unknown
    cost), ``inf`` where it crosses an impassable cell. It compares two paths on one costmap;
    for the planner's own paths it is close to, not equal to, :attr:`GlobalPath.cost`."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 2:
        return 0.0
    ends, lengths = polyline_pieces(points, costmap.resolution / 2)
    unknown = config.unknown_cost if config.allow_unknown else np.inf
    values = costmap.values_at(ends, NO_INFORMATION).astype(np.float64)
    weights = config.neutral_cost + config.cost_factor * values
    weights[values >= INSCRIBED] = np.inf
    weights[values == NO_INFORMATION] = unknown
    return float(np.sum(weights * (lengths / costmap.resolution)))


def plan_path(
    costmap: Costmap,
    start: np.ndarray,
    goal: np.ndarray,
    config: PathPlannerConfig | None = None,
) -> GlobalPath:
    """The cheapest path on ``costmap`` from ``start`` to ``goal`` (both ``(2,)`` [m]); the
    start must lie on the map."""
    config = config or PathPlannerConfig()
    start = np.asarray(start, dtype=np.float64).reshape(2)
    goal = np.asarray(goal, dtype=np.float64).reshape(2)
    height, width = costmap.shape
    (s_row, s_col), (g_row, g_col) = (costmap.cell_of(p) for p in (start, goal))
    if not (0 <= s_row < height and 0 <= s_col < width):
        raise ValueError(f"start {start.tolist()} m lies off the costmap of {height} x {width} "
                         f"cells at origin {costmap.origin.tolist()} m")  # fmt: skip
    padded = np.empty((height + 2, width + 2))
    unknown = config.unknown_cost if config.allow_unknown else np.inf
    _padded_weights(costmap.data, config.neutral_cost, config.cost_factor, unknown, padded)
    start_cell = int((s_row + 1) * (width + 2) + s_col + 1)
    _open_start(padded, start_cell, config.neutral_cost + config.cost_factor * MAX_INFLATED)
    inside = bool(0 <= g_row < height and 0 <= g_col < width)
    parents = np.empty(padded.size + 1, np.int64)
    outside = unknown if not inside else np.inf
    end, cost, status = _search(padded, start_cell, float(g_row + 1), float(g_col + 1), inside,
                                config.neutral_cost, outside, parents)  # fmt: skip
    cells = _trace(parents, end if end < padded.size else parents[end])
    rows, cols = np.divmod(cells, width + 2)
    centres = costmap.origin + (np.stack([cols - 1, rows - 1], axis=1) + 0.5) * costmap.resolution
    # The robot's and the goal's own positions in place of their cells' centres.
    if status == 0:
        points = [start[None], centres[1:-1], goal[None]]
    elif status == 1:
        points = [start[None], centres[1:], goal[None]]
    else:
        points = [start[None], centres[1:] if len(centres) > 1 else centres]
    return GlobalPath(np.concatenate(points, axis=0), _STATUS[status], float(cost))


follow_sources(__name__)
