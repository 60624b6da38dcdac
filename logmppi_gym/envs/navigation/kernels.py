"""The navigation rollout as a lane task (numba), samples last: unicycle Euler steps, the
quadratic goal cost and the footprint lookup of a block of samples stepped together, so that the
innermost loop runs over samples in SIMD lanes. The heading's cosine and sine are carried from
step to step and rotated by ``dt w`` with a Taylor series where every turn of the block's step is
small (the heading that moves the robot in step ``k + 1`` is the one its footprint is checked
with after step ``k``).

The footprint points are looked up 16 lanes at a time in a window of the mask where they fit
in one (:mod:`~logmppi_gym.envs.navigation.footprint_window`), else one by one.

The controller's fused driver (:mod:`logmppi_gym.agents.fused`) draws the samples and calls
:func:`start`, :func:`advance`, :func:`finish` and :func:`time_step` with the context
``(pose (3,), params (len(PARAMS),), mask, constants, row_length, mask_bits)`` that
:meth:`~logmppi_gym.envs.navigation.problem.NavigationProblem.lane_task` builds (``row_length``:
the padded mask's, a power of two; ``mask_bits``: the mask's
:func:`~logmppi_gym.envs.navigation.footprint_window.column_bits`, or none, to look every point
up alone). The torch path
of that problem computes the same cost and is the reference.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from logmppi_gym.envs.navigation.footprint_window import (
    WINDOW,
    add_window_hits,
    has_window_lookups,
)
from logmppi_gym.numba_cache import follow_sources

# Without AVX-512 the window code is left out of the kernels altogether (a constant to numba): its
# mere presence made LLVM's code for the rest of the step 5-7 % slower.
_WINDOWS = has_window_lookups()

# Rotation by the Taylor series is exact to < 1e-12 per step below this |dt w| [rad]; a block's
# step with a larger turn uses cos and sin.
TAYLOR_LIMIT = 0.1
# Order of the constants in ``params``.
PARAMS = (
    "dt",
    "goal_x",
    "goal_y",
    "heading_target",
    "q_xy",
    "q_theta",
    "origin_x",
    "origin_y",
    "inv_resolution",
    "footprint_cells",
    "collision_cost",
    # The footprint radius [cells] that sin(theta) scales: footprint_cells, or its negative for
    # the authors' get_crash, which turns the points by -theta (NavigationCost.footprint_rotation).
    "footprint_sin_cells",
)


@numba.njit(cache=True)
def occupancy_mask(data: np.ndarray, unknown: int, row_length: int, out: np.ndarray) -> None:
    """``out`` ``((H + 2) * row_length,)``, rows of ``row_length >= W + 2`` cells: 1 where the
    costmap ``data`` ``(H, W)`` uint8 has a cost > 0 other than ``unknown`` (map row ``i``,
    column ``j`` at ``(i + 1) * row_length + j + 1``), 0 elsewhere: on a one-cell border, where
    points off the map land, and in the rows' ends."""
    height, width = data.shape
    out[:] = 0
    for row in range(height):
        base = (row + 1) * row_length + 1
        for col in range(width):
            value = data[row, col]
            out[base + col] = 1 if value > 0 and value != unknown else 0


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _cell(fx, fy, zero, max_col, max_row, padded_w):
    """Flat index of the padded-map cell under ``(fx, fy)`` [cells], clamped onto the border."""
    col = np.int32(min(max(fx, zero), max_col))
    row = np.int32(min(max(fy, zero), max_row))
    return np.int32(row * padded_w + col)


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _goal_cost(x, y, th, goal_x, goal_y, target, q_xy, q_theta, two_pi, inv_two_pi, pi):
    """Quadratic goal cost with the heading error wrapped to [-pi, pi)."""
    dx = x - goal_x
    dy = y - goal_y
    d = th - target
    d -= two_pi * np.floor((d + pi) * inv_two_pi)
    return q_xy * (dx * dx + dy * dy) + q_theta * d * d


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _footprint_cells(b, x, y, c, s, origin_x, origin_y, inv_res, r_cells, r_sin, one, zero,
                     max_col, max_row, padded_w, cells):  # fmt: skip
    """Cells of the footprint points ahead, behind, left and right at the footprint radius
    (``r_sin = -r_cells``: those points turned by minus the heading)."""
    a = c * r_cells
    e = s * r_sin
    gx = (x - origin_x) * inv_res + one
    gy = (y - origin_y) * inv_res + one
    cells[0, b] = _cell(gx + a, gy + e, zero, max_col, max_row, padded_w)
    cells[1, b] = _cell(gx - a, gy - e, zero, max_col, max_row, padded_w)
    cells[2, b] = _cell(gx - e, gy + a, zero, max_col, max_row, padded_w)
    cells[3, b] = _cell(gx + e, gy - a, zero, max_col, max_row, padded_w)


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _footprint_hits(cells, first, last, mask, crashes):
    """Add 1 to ``crashes[b]`` where any footprint point of lane ``b`` is on an occupied cell,
    for ``first <= b < last``, looked up one by one. (Unsigned indices skip numba's
    negative-index fix-up: the cells are never negative. Two pairs, not a running maximum,
    whose chain of compares took twice as long.)"""
    ahead, behind, left, right = cells[0], cells[1], cells[2], cells[3]
    for b in range(first, last):
        hit_ab = max(mask[np.uint32(ahead[b])], mask[np.uint32(behind[b])])
        hit_lr = max(mask[np.uint32(left[b])], mask[np.uint32(right[b])])
        crashes[b] += max(hit_ab, hit_lr)


# The lane task's functions are inlined into the driver by numba itself: the arrays they read
# from the context tuple then take no reference at every step (docs/lab-notes.md).
_lane = numba.njit(fastmath=True, error_model="numpy", cache=True, inline="always")

# Rows of the per-block lane state.
_X, _Y, _TH, _COS, _SIN, _TOTAL, _CRASHES = range(7)


def lane_constants(width: int, height: int, dtype: np.dtype) -> np.ndarray:
    """The constants of :func:`_step_lanes` for a ``height`` x ``width`` costmap as an array
    of ``dtype`` (the lanes'): a float literal in the kernel would promote float32 arithmetic
    to float64."""
    return np.array([1.0, 0.5, 1 / 24, 1 / 720, 1 / 6, 1 / 120, 1 / 5040, 2 * math.pi,
                     0.5 / math.pi, math.pi, width + 1.0, height + 1.0], dtype)  # fmt: skip


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _start_lanes(pose, count, dtype_of):
    """``(7, count)`` lane state at ``pose``: x, y, theta, cos, sin, summed cost, crashes."""
    lanes = np.zeros((7, count), dtype_of.dtype)
    lanes[_X] = pose[0]
    lanes[_Y] = pose[1]
    lanes[_TH] = pose[2]
    lanes[_COS] = math.cos(pose[2])
    lanes[_SIN] = math.sin(pose[2])
    return lanes


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _step_lanes(v_row, w_row, count, lanes, cells, params, consts, mask, padded_w, bits):
    """One Euler step of ``count`` samples with controls ``v_row``, ``w_row``, adding the goal
    cost and the footprint hits of the new pose into ``lanes``."""
    dt, goal_x, goal_y, target = params[0], params[1], params[2], params[3]
    q_xy, q_theta, origin_x, origin_y = params[4], params[5], params[6], params[7]
    inv_res, r_cells, r_sin = params[8], params[9], params[11]
    one, half, c24, c720, c6, c120, c5040, two_pi, inv_two_pi, pi, max_col, max_row = (
        consts[0], consts[1], consts[2], consts[3], consts[4], consts[5], consts[6], consts[7],
        consts[8], consts[9], consts[10], consts[11],
    )  # fmt: skip
    zero = one - one
    x, y, th, c, s = lanes[_X], lanes[_Y], lanes[_TH], lanes[_COS], lanes[_SIN]
    total, crashes = lanes[_TOTAL], lanes[_CRASHES]
    # The turn is a branch outside the lane loops: inside, LLVM would predicate it and call cos
    # and sin for every lane. Counted as a sum, which vectorises (a running max did not: it
    # took a third of the step).
    limit = TAYLOR_LIMIT / dt
    large_turns = zero
    for b in range(count):
        large_turns += one if abs(w_row[b]) >= limit else zero
    if large_turns == zero:
        for b in range(count):
            delta = dt * w_row[b]
            d2 = delta * delta
            cd = one - d2 * (half - d2 * (c24 - d2 * c720))
            sd = delta * (one - d2 * (c6 - d2 * (c120 - d2 * c5040)))
            step = dt * v_row[b]
            xb = x[b] + step * c[b]
            yb = y[b] + step * s[b]
            thb = th[b] + delta
            cb = c[b] * cd - s[b] * sd
            sb = s[b] * cd + c[b] * sd
            x[b], y[b], th[b], c[b], s[b] = xb, yb, thb, cb, sb
            total[b] += _goal_cost(xb, yb, thb, goal_x, goal_y, target, q_xy, q_theta, two_pi,
                                   inv_two_pi, pi)  # fmt: skip
            _footprint_cells(b, xb, yb, cb, sb, origin_x, origin_y, inv_res, r_cells, r_sin, one,
                             zero, max_col, max_row, padded_w, cells)  # fmt: skip
    else:
        for b in range(count):
            step = dt * v_row[b]
            x[b] += step * c[b]
            y[b] += step * s[b]
            th[b] += dt * w_row[b]
            c[b] = math.cos(th[b])
            s[b] = math.sin(th[b])
        for b in range(count):
            total[b] += _goal_cost(x[b], y[b], th[b], goal_x, goal_y, target, q_xy, q_theta,
                                   two_pi, inv_two_pi, pi)  # fmt: skip
            _footprint_cells(b, x[b], y[b], c[b], s[b], origin_x, origin_y, inv_res, r_cells,
                             r_sin, one, zero, max_col, max_row, padded_w, cells)  # fmt: skip
    # The lookups are indirect loads, which would keep LLVM from vectorising the arithmetic
    # with them: loops of their own.
    groups = 0
    if _WINDOWS and bits.shape[0] > 0:  # no bits: one by one
        groups = count - count % WINDOW
        bits_at, cells_at, stride = bits.ctypes.data, cells.ctypes.data, cells.strides[0]
        for first in range(0, groups, WINDOW):
            # (4 * first: bytes, the cells are int32)
            if add_window_hits(bits_at, padded_w, cells_at + 4 * first, stride, crashes,
                               first) < 0:  # fmt: skip
                _footprint_hits(cells, first, first + WINDOW, mask, crashes)
    _footprint_hits(cells, groups, count, mask, crashes)


@_lane
def start(context, count):
    """The lanes of a block of ``count`` samples at the context's pose: ``(7, count)`` state
    and cost rows, and the ``(4, count)`` footprint cells of the last step."""
    pose, params = context[0], context[1]
    return _start_lanes(pose, count, params), np.empty((4, count), np.int32)


@_lane
def advance(context, lanes, u, count):
    """One step of each lane with ``u`` ``(2, >= count)`` rows ``v``, ``w`` [m/s, rad/s]."""
    _, params, mask, consts, padded_w, bits = context
    state, cells = lanes
    _step_lanes(u[0], u[1], count, state, cells, params, consts, mask, padded_w, bits)


@_lane
def finish(context, lanes, count):
    """Each lane's ``sum_k (q_goal(x_k) + C_crash [x_k hits])`` ``(count,)`` (Eq. 12)."""
    params = context[1]
    state = lanes[0]
    collision = params[10]
    out = np.empty(count, params.dtype)
    for b in range(count):
        out[b] = state[_TOTAL, b] + collision * state[_CRASHES, b]
    return out


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def time_step(context):
    return context[1][0]


follow_sources(__name__)
