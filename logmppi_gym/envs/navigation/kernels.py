"""Fused CPU kernel for the navigation rollout cost (numba), samples last.

One pass over a block of samples per parallel task, stepping all of them together so that the
innermost loop runs over samples in SIMD lanes: unicycle Euler steps, quadratic goal cost and
the footprint lookup. The heading's cosine and sine are carried from step to step and rotated by
``dt w`` with a Taylor series (the heading that moves the robot in step ``k + 1`` is the one its
footprint is checked with after step ``k``). The torch path in
:mod:`logmppi_gym.envs.navigation.problem` computes the same cost and is the reference.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# Rotation by the Taylor series is exact to < 1e-12 per step below this |dt w| [rad]; blocks
# with a larger turn use cos and sin.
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
)


@numba.njit(cache=True)
def occupancy_mask(data: np.ndarray, unknown: int, out: np.ndarray) -> None:
    """``out`` ``((H + 2) * (W + 2),)``: 1 where the costmap ``data`` ``(H, W)`` uint8 has a cost
    > 0 other than ``unknown``, 0 elsewhere and on a one-cell border (where points off the map
    land)."""
    height, width = data.shape
    padded_w = width + 2
    out[:] = 0
    for row in range(height):
        base = (row + 1) * padded_w + 1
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
def _footprint_cells(b, x, y, c, s, origin_x, origin_y, inv_res, r_cells, one, zero, max_col,
                     max_row, padded_w, cells):  # fmt: skip
    """Cells of the footprint points ahead, behind, left and right at the footprint radius."""
    a = c * r_cells
    e = s * r_cells
    gx = (x - origin_x) * inv_res + one
    gy = (y - origin_y) * inv_res + one
    cells[0, b] = _cell(gx + a, gy + e, zero, max_col, max_row, padded_w)
    cells[1, b] = _cell(gx - a, gy - e, zero, max_col, max_row, padded_w)
    cells[2, b] = _cell(gx - e, gy + a, zero, max_col, max_row, padded_w)
    cells[3, b] = _cell(gx + e, gy - a, zero, max_col, max_row, padded_w)


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _block_cost(pose, controls, first, count, params, consts, mask, padded_w, taylor, out):
    """The costs of samples ``first .. first + count`` into ``out[:count]``."""
    rows = controls.shape[0]
    dtype = controls.dtype
    dt, goal_x, goal_y, target = params[0], params[1], params[2], params[3]
    q_xy, q_theta, origin_x, origin_y = params[4], params[5], params[6], params[7]
    inv_res, r_cells, collision = params[8], params[9], params[10]
    one, half, c24, c720, c6, c120, c5040, two_pi, inv_two_pi, pi, max_col, max_row = (
        consts[0], consts[1], consts[2], consts[3], consts[4], consts[5], consts[6], consts[7],
        consts[8], consts[9], consts[10], consts[11],
    )  # fmt: skip
    zero = one - one
    x = np.full(count, pose[0], dtype)
    y = np.full(count, pose[1], dtype)
    th = np.full(count, pose[2], dtype)
    c = np.full(count, math.cos(pose[2]), dtype)
    s = np.full(count, math.sin(pose[2]), dtype)
    total = np.zeros(count, dtype)
    cells = np.empty((4, count), np.int32)
    ahead, behind, left, right = cells[0], cells[1], cells[2], cells[3]
    crashes = np.zeros(count, dtype)
    for step_index in range(rows // 2):
        v_row = controls[2 * step_index, first : first + count]
        w_row = controls[2 * step_index + 1, first : first + count]
        # The turn is a branch outside the lane loops: inside, LLVM would predicate it and call
        # cos and sin for every lane.
        if taylor:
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
                total[b] += _goal_cost(xb, yb, thb, goal_x, goal_y, target, q_xy, q_theta,
                                       two_pi, inv_two_pi, pi)  # fmt: skip
                _footprint_cells(b, xb, yb, cb, sb, origin_x, origin_y, inv_res, r_cells, one,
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
                                 one, zero, max_col, max_row, padded_w, cells)  # fmt: skip
        # The lookups are indirect loads, which would keep LLVM from vectorising the
        # arithmetic with them: a loop of their own.
        for b in range(count):
            crashes[b] += max(
                max(mask[ahead[b]], mask[behind[b]]), max(mask[left[b]], mask[right[b]])
            )
    for b in range(count):
        out[b] = (total[b] + collision * crashes[b]) * dt


@numba.njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def navigation_cost(
    pose: np.ndarray,
    controls: np.ndarray,
    params: np.ndarray,
    mask: np.ndarray,
    height: int,
    width: int,
    block: int,
    out: np.ndarray,
) -> None:
    """Write ``dt * sum_{k=1..N} q(x_k)`` of each rollout into ``out`` ``(M,)``.

    Args:
        pose: ``(3,)`` start ``[x, y, theta]`` [m, m, rad].
        controls: ``(2 N, M)`` rows ``v_0, w_0, v_1, w_1, ...`` [m/s, rad/s], samples last.
        params: the constants named in :data:`PARAMS`, in the dtype of ``controls``.
        mask: ``((H + 2) * (W + 2),)`` 1 on occupied cells, in the dtype of ``controls``; a free
            border of one cell catches points off the map.
        height, width: ``H``, ``W`` of the costmap [cells].
        block: samples per parallel task.
        out: ``(M,)`` costs.
    """
    num_samples = controls.shape[1]
    # Typed constants: a float literal would promote float32 arithmetic to float64.
    values = (1.0, 0.5, 1 / 24, 1 / 720, 1 / 6, 1 / 120, 1 / 5040, 2 * math.pi, 0.5 / math.pi,
              math.pi, width + 1.0, height + 1.0)  # fmt: skip
    consts = np.empty(len(values), controls.dtype)
    for i in range(len(values)):
        consts[i] = values[i]
    turn = np.abs(controls[1::2]).max() if controls.size else 0.0
    taylor = turn * params[0] < TAYLOR_LIMIT
    num_blocks = (num_samples + block - 1) // block
    for index in numba.prange(num_blocks):
        first = index * block
        count = min(block, num_samples - first)
        _block_cost(pose, controls, first, count, params, consts, mask, np.int32(width + 2), taylor,
                    out[first : first + count])  # fmt: skip
