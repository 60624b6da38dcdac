"""Fused CPU kernels for the navigation rollout cost (numba), samples last.

One pass over a block of samples per parallel task, stepping all of them together so that the
innermost loop runs over samples in SIMD lanes: unicycle Euler steps, quadratic goal cost and
the footprint lookup. The heading's cosine and sine are carried from step to step and rotated by
``dt w`` with a Taylor series where every turn of the block's step is small (the heading that
moves the robot in step ``k + 1`` is the one its footprint is checked with after step ``k``).

Two entry points share that step: :func:`navigation_cost` rolls out a given control array
``(2 N, M)``; :func:`navigation_sampled_cost` draws the block's noise itself, perturbs, rolls out
and weighs it (the controller's recipe, :class:`logmppi_gym.planning.Perturbations`), so that
no control or perturbation array ever leaves the block. The torch path in
:mod:`logmppi_gym.envs.navigation.problem` computes the same cost and is the reference.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from logmppi_gym.numba_cache import follow_sources
from logmppi_gym.planning import BlockUpdates, Perturbations
from logmppi_gym.sample_kernels import block_update, perturb_lanes, scratch_buffers, standard_rows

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


# Rows of the per-block lane state.
_X, _Y, _TH, _COS, _SIN, _TOTAL, _CRASHES = range(7)


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _constants(width, height, dtype_of):
    """The typed constants of :func:`_step_lanes`: a float literal would promote float32
    arithmetic to float64."""
    values = (1.0, 0.5, 1 / 24, 1 / 720, 1 / 6, 1 / 120, 1 / 5040, 2 * math.pi, 0.5 / math.pi,
              math.pi, width + 1.0, height + 1.0)  # fmt: skip
    consts = np.empty(len(values), dtype_of.dtype)
    for i in range(len(values)):
        consts[i] = values[i]
    return consts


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
def _step_lanes(v_row, w_row, count, lanes, cells, params, consts, mask, padded_w):
    """One Euler step of ``count`` samples with controls ``v_row``, ``w_row``, adding the goal
    cost and the footprint hits of the new pose into ``lanes``."""
    dt, goal_x, goal_y, target = params[0], params[1], params[2], params[3]
    q_xy, q_theta, origin_x, origin_y = params[4], params[5], params[6], params[7]
    inv_res, r_cells = params[8], params[9]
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
            _footprint_cells(b, xb, yb, cb, sb, origin_x, origin_y, inv_res, r_cells, one, zero,
                             max_col, max_row, padded_w, cells)  # fmt: skip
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
    # The lookups are indirect loads, which would keep LLVM from vectorising the arithmetic
    # with them: a loop of their own. Unsigned indices skip numba's negative-index fix-up (the
    # cells are never negative): 30 % off this loop.
    ahead, behind, left, right = cells[0], cells[1], cells[2], cells[3]
    for b in range(count):
        hit_ab = max(mask[np.uint32(ahead[b])], mask[np.uint32(behind[b])])
        hit_lr = max(mask[np.uint32(left[b])], mask[np.uint32(right[b])])
        crashes[b] += max(hit_ab, hit_lr)


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _block_cost(pose, controls, first, count, params, consts, mask, padded_w, out):
    """The costs of samples ``first .. first + count`` into ``out[:count]``."""
    lanes = _start_lanes(pose, count, controls)
    cells = np.empty((4, count), np.int32)
    for k in range(controls.shape[0] // 2):
        v_row = controls[2 * k, first : first + count]
        w_row = controls[2 * k + 1, first : first + count]
        _step_lanes(v_row, w_row, count, lanes, cells, params, consts, mask, padded_w)
    dt, collision = params[0], params[10]
    for b in range(count):
        out[b] = (lanes[_TOTAL, b] + collision * lanes[_CRASHES, b]) * dt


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
    consts = _constants(width, height, controls)
    num_blocks = (num_samples + block - 1) // block
    for index in numba.prange(num_blocks):
        first = index * block
        count = min(block, num_samples - first)
        _block_cost(pose, controls, first, count, params, consts, mask, np.int32(width + 2),
                    out[first : first + count])  # fmt: skip


@numba.njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def navigation_sampled_cost(
    pose: np.ndarray,
    params: np.ndarray,
    mask: np.ndarray,
    height: int,
    width: int,
    p: Perturbations,
    out: BlockUpdates,
) -> None:
    """Draw, perturb and roll out the samples by the recipe ``p``, and weigh them, in one pass
    per block of ``p.block`` samples (``pose`` to ``width`` as :func:`navigation_cost`).

    Writes ``out.cost`` ``(M,)``, the total cost ``S`` (state and control), and block ``j``'s
    share of the update into ``out.shifts[j]``, ``out.norms[j]``, ``out.sums[j]`` ``(2 N,)``
    (:func:`logmppi_gym.sample_kernels.block_update`). A block's perturbations never leave
    its task: no ``(2 N, M)`` array is written or read.
    """
    # The recipe's fields into names before the parallel loop: numba drops writes made inside
    # a prange to arrays reached through a tuple, and reading a tuple's arrays there at every
    # step (each read takes a reference) made the iteration 3-6 % slower.
    key, nominal, nln, std, mu_ln, std_ln, low, high = p[:8]
    fold_low, fold_high, r_diag, r_quad, clip = p[8:13]
    noise_free, control_constant, lambda_, block = p[13:]
    cost_out, shifts, norms, sums = out
    num_samples = cost_out.shape[0]
    rows = nominal.shape[0]
    consts = _constants(width, height, cost_out)
    padded_w = np.int32(width + 2)
    dt, collision = params[0], params[10]
    num_blocks = (num_samples + block - 1) // block
    for index in numba.prange(num_blocks):
        first = index * block
        count = min(block, num_samples - first)
        scratch = scratch_buffers(block)
        v_row = np.empty(block, cost_out.dtype)
        w_row = np.empty(block, cost_out.dtype)
        e_block = np.empty((rows, block), cost_out.dtype)
        acc = np.zeros(block, cost_out.dtype)
        lanes = _start_lanes(pose, count, cost_out)
        cells = np.empty((4, count), np.int32)
        for k in range(rows // 2):
            # Rows 2k (v) and 2k + 1 (w): one Gaussian pair, or one NLN draw each.
            standard_rows(key, 2 * k if nln else k, num_samples, first, count, nln, mu_ln,
                          std_ln, scratch)  # fmt: skip
            perturb_lanes(scratch[0], 2 * k, first, count, nominal, std, low, high,
                          fold_low, fold_high, r_diag, r_quad, clip, noise_free,
                          e_block[2 * k], v_row, acc)  # fmt: skip
            if nln:
                standard_rows(key, 2 * k + 1, num_samples, first, count, nln, mu_ln, std_ln,
                              scratch)  # fmt: skip
            perturb_lanes(scratch[0] if nln else scratch[1], 2 * k + 1, first, count,
                          nominal, std, low, high, fold_low, fold_high, r_diag, r_quad,
                          clip, noise_free, e_block[2 * k + 1], w_row, acc)  # fmt: skip
            _step_lanes(v_row, w_row, count, lanes, cells, params, consts, mask, padded_w)
        costs = cost_out[first : first + count]
        for b in range(count):
            state = lanes[_TOTAL, b] + collision * lanes[_CRASHES, b]
            costs[b] = (state + acc[b] + control_constant) * dt
        block_update(costs, e_block, count, lambda_, index, shifts, norms, sums)


follow_sources(__name__)
