"""A robot-centred rolling costmap built from scans, with costmap_2d's obstacle and inflation
layers.

The obstacle layer keeps what the scans showed: 254 where a return landed within
``obstacle_range``, 0 where a beam passed through within ``raytrace_range``, and 255 (unknown)
where nothing was seen yet (with ``track_unknown_space``; else 0). Each update first clears along
every beam, then marks every return, as costmap_2d's ObstacleLayer does, so a cell stays lethal
until a later beam passes through it: an obstacle that moves away leaves no trail once seen
through. The window follows the robot, its origin snapped to the grid; cells that scroll out are
forgotten and those that scroll in are unknown. The inflation layer
(:func:`~logmppi_gym.envs.navigation.costmap.inflate_layer`) then makes the master costmap.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from logmppi_gym.checks import check_positive, is_int
from logmppi_gym.envs.navigation.costmap import (
    FREE,
    LETHAL,
    NO_INFORMATION,
    Costmap,
    Inflation,
    inflate_layer,
)
from logmppi_gym.numba_cache import follow_sources


class RollingCostmap:
    """A ``cells x cells`` window at ``inflation.resolution`` that rolls with the robot.

    Args:
        cells: side of the window [cells] (240: 12 m at 0.05 m, the paper's local costmap).
        inflation: the inflation layer's parameters (and the resolution).
        obstacle_range: returns farther than this are not marked [m] (8).
        raytrace_range: beams clear free space up to this distance [m] (6).
        track_unknown_space: unseen cells are 255 (unknown) rather than 0 (free).
        clear_no_return: a beam with no return clears up to ``raytrace_range`` too (as with
            ``inf_is_valid``); without it, only returns clear.
    """

    def __init__(
        self,
        cells: int,
        inflation: Inflation,
        obstacle_range: float = 8.0,
        raytrace_range: float = 6.0,
        track_unknown_space: bool = True,
        clear_no_return: bool = True,
    ) -> None:
        if not (is_int(cells) and cells >= 1):
            raise ValueError(f"costmap cells must be an integer >= 1, got {cells!r}")
        check_positive("obstacle_range", obstacle_range, "m")
        check_positive("raytrace_range", raytrace_range, "m")
        self.cells = int(cells)
        self.inflation = inflation
        self.resolution = inflation.resolution
        self.obstacle_range = float(obstacle_range)
        self.raytrace_range = float(raytrace_range)
        self.unseen = NO_INFORMATION if track_unknown_space else FREE
        self.clear_no_return = bool(clear_no_return)
        self.obstacles = np.full((self.cells, self.cells), self.unseen, dtype=np.uint8)
        self.master = self.obstacles.copy()
        self._scratch = np.empty_like(self.obstacles)
        self._traced = np.zeros_like(self.obstacles)  # _clear_and_mark's scratch, all 0
        self.origin_cell = np.zeros(2, dtype=np.int64)  # (column, row) of the global grid

    @property
    def origin(self) -> np.ndarray:
        """``(2,)`` world position [m] of the window's lower-left corner."""
        return self.origin_cell * self.resolution

    def reset(self, position: tuple[float, float]) -> None:
        """Forget everything and centre the window on ``position`` [m]."""
        self.obstacles.fill(self.unseen)
        self.origin_cell = self._origin_for(position)
        self.inflate()

    def _origin_for(self, position: tuple[float, float]) -> np.ndarray:
        cell = np.floor(np.asarray(position, dtype=np.float64) / self.resolution).astype(np.int64)
        return cell - self.cells // 2

    def move_to(self, position: tuple[float, float]) -> bool:
        """Centre the window on ``position`` [m], keeping the cells both windows share; whether
        it moved (the master costmap is then stale until :meth:`update` or :meth:`inflate`)."""
        new = self._origin_for(position)
        dc, dr = (int(v) for v in new - self.origin_cell)
        if dc == 0 and dr == 0:
            return False
        n = self.cells
        out = self._scratch
        out.fill(self.unseen)
        # New cell (r, c) is old cell (r + dr, c + dc).
        rs, re = max(0, -dr), min(n, n - dr)
        cs, ce = max(0, -dc), min(n, n - dc)
        if rs < re and cs < ce:
            out[rs:re, cs:ce] = self.obstacles[rs + dr : re + dr, cs + dc : ce + dc]
        self._scratch, self.obstacles = self.obstacles, out
        self.origin_cell = new
        return True

    def update(
        self, sensor: tuple[float, float], angles: np.ndarray, ranges: np.ndarray, hits: np.ndarray
    ) -> None:
        """Clear and mark one scan taken at ``sensor`` [m]: beam world angles ``(B,)`` [rad],
        ranges ``(B,)`` [m] and returns ``(B,)`` bool; then inflate."""
        angles = np.asarray(angles, np.float64)
        self.update_along(sensor, (np.cos(angles), np.sin(angles)), ranges, hits)

    def update_along(
        self,
        sensor: tuple[float, float],
        directions: tuple[np.ndarray, np.ndarray],
        ranges: np.ndarray,
        hits: np.ndarray,
    ) -> None:
        """:meth:`update` with the beams given as world unit vectors ``(cos, sin)``, ``(B,)``
        each (a lidar's :attr:`~logmppi_gym.envs.navigation.lidar.Lidar.directions`)."""
        cos_b, sin_b = (np.asarray(d, np.float64) for d in directions)
        _clear_and_mark(
            self.obstacles, self._traced, np.empty(cos_b.shape[0], np.int64),
            float(sensor[0]), float(sensor[1]), int(self.origin_cell[0]),
            int(self.origin_cell[1]), self.resolution, cos_b, sin_b,
            np.asarray(ranges, np.float64), np.asarray(hits, np.bool_), self.obstacle_range,
            self.raytrace_range, self.clear_no_return,
        )  # fmt: skip
        self.inflate()

    def inflate(self) -> None:
        """Make the master costmap from the obstacle layer."""
        inflate_layer(self.obstacles, self.inflation, self.master)

    def costmap(self) -> Costmap:
        """A copy of the master costmap (inflated), the caller's to keep."""
        return Costmap(self.master.copy(), self.origin, self.resolution)


@numba.njit(cache=True)
def _clear_and_mark(grid, traced, ends, sx, sy, col0, row0, res, cos_b, sin_b, ranges, hits,
                    obstacle_range, raytrace_range, clear_no_return):  # fmt: skip
    """costmap_2d's ObstacleLayer for one scan from ``(sx, sy)`` [m], the beams' world unit
    vectors ``(cos_b, sin_b)``: for each beam, the end point is pulled back onto the window
    along the beam, and a Bresenham line from the sensor's cell to its cell is cleared, end cell
    included, up to ``raytrace_range`` (in cells, rounded up); then every return nearer than
    ``obstacle_range`` marks its cell lethal.

    ``traced`` (the grid's shape, all 0) and ``ends`` (one int64 per beam) are scratch: beams
    that end in one cell clear one line, which is traced once (a full circle at 0.2 deg ends
    in about half as many cells as it has beams); ``traced`` is all 0 again on return."""
    n_rows, n_cols = grid.shape
    origin_x = col0 * res
    origin_y = row0 * res
    end_x = origin_x + n_cols * res
    end_y = origin_y + n_rows * res
    if not (origin_x <= sx < end_x and origin_y <= sy < end_y):
        return
    x0 = int((sx - origin_x) / res)
    y0 = int((sy - origin_y) / res)
    max_cells = math.ceil(raytrace_range / res)
    flat = grid.reshape(-1)
    seen = traced.reshape(-1)
    count = 0
    for b in range(cos_b.shape[0]):
        if not (hits[b] or clear_no_return):
            continue
        a = ranges[b] * cos_b[b]
        c = ranges[b] * sin_b[b]
        wx = sx + a
        wy = sy + c
        if wx < origin_x:
            t = (origin_x - sx) / a
            wx = origin_x
            wy = sy + c * t
        if wy < origin_y:
            t = (origin_y - sy) / c
            wx = sx + a * t
            wy = origin_y
        if wx > end_x:
            t = (end_x - sx) / a
            wx = end_x - 0.001
            wy = sy + c * t
        if wy > end_y:
            t = (end_y - sy) / c
            wx = sx + a * t
            wy = end_y - 0.001
        if wx < origin_x or wy < origin_y:
            continue
        x1 = int((wx - origin_x) / res)
        y1 = int((wy - origin_y) / res)
        if x1 >= n_cols or y1 >= n_rows:
            continue
        cell = y1 * n_cols + x1
        if seen[cell]:
            continue
        seen[cell] = 1
        ends[count] = cell
        count += 1
        _raytrace_line(flat, n_cols, x0, y0, x1, y1, max_cells)
    for q in range(count):
        seen[ends[q]] = 0
    for b in range(cos_b.shape[0]):
        if hits[b] and ranges[b] < obstacle_range:
            px = sx + ranges[b] * cos_b[b]
            py = sy + ranges[b] * sin_b[b]
            if origin_x <= px and origin_y <= py:
                c = int((px - origin_x) / res)
                r = int((py - origin_y) / res)
                if r < n_rows and c < n_cols:
                    grid[r, c] = LETHAL


@numba.njit(cache=True)
def _raytrace_line(flat, n_cols, x0, y0, x1, y1, max_length):
    """costmap_2d's ``raytraceLine`` clearing cells: Bresenham from ``(x0, y0)`` towards
    ``(x1, y1)`` (columns, rows; both in the grid), scaled to ``max_length`` cells, the last
    cell included, in the grid ``flat`` (row-major, rows of ``n_cols``)."""
    dx = x1 - x0
    dy = y1 - y0
    adx = abs(dx)
    ady = abs(dy)
    step_x = 1 if dx > 0 else -1
    step_y = n_cols if dy > 0 else -n_cols
    dist = math.sqrt(dx * dx + dy * dy)
    scale = 1.0 if dist == 0.0 else min(1.0, max_length / dist)
    # One loop for both octant families: along the major axis every cell, along the minor one
    # when the error carries (the index moves by one column or one row).
    if adx >= ady:
        major, minor, along, across = step_x, step_y, adx, ady
    else:
        major, minor, along, across = step_y, step_x, ady, adx
    cell = y0 * n_cols + x0
    err = along // 2
    for _ in range(min(int(scale * along), along)):
        flat[cell] = FREE
        cell += major
        err += across
        carry = err >= along
        cell += minor * carry
        err -= along * carry
    flat[cell] = FREE


follow_sources(__name__)
