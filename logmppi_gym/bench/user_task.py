"""The navigation task written as lane kernels the way a user would, following the README's
guidance for lane loops (the benchmark case ``user-numba-task``): the unicycle Euler step with
the cosine and sine of the new heading at every step (:mod:`logmppi_gym.lane_math`'s, which
vectorise in the lanes' dtype, where libm's would not), kept for the footprint and the next
step, the quadratic goal cost, and the four footprint points looked up on the costmap. As the
guidance says: every constant comes from the context in the lanes' dtype (a Python float would
promote a float32 loop to float64), the rows are taken as 1-D views before the loops, the cells'
coordinates become ``np.int32`` (a float's conversion to int64, as ``int()`` does, has no AVX2
instruction and keeps the loop scalar), and the table lookups have a loop of their own
(indirect loads in a loop keep LLVM from vectorising the arithmetic beside them), indexed by
unsigned 32-bit integers (numba checks a signed index for a negative value).
It computes what :func:`~logmppi_gym.bench.peers.navigation_functions` computes in torch
(tested), without the built-in kernel's own tuning (the heading rotated by a series).

Context ``(pose (3,), params (17,), mask)``: ``params = (dt, goal_x, goal_y, heading_target,
q_xy, q_theta, collision_cost, footprint_cells, origin_x, origin_y, 1 / resolution, 2 pi,
1 / (2 pi), pi, W + 1, H + 1, L)`` in the controls' dtype, and ``mask`` the problem's padded
occupancy ``((H + 2) * L,)`` in rows of ``L`` cells, 1 on occupied cells.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from logmppi_gym import lane_math
from logmppi_gym.envs.navigation.problem import NavigationProblem
from logmppi_gym.numba_cache import follow_sources
from logmppi_gym.planning import DynamicsProblem

_jit = numba.njit(fastmath=True, error_model="numpy", cache=True)


@_jit
def start(context, count):
    """Lanes: ``(6, count)`` x, y, theta, cos theta, sin theta, the summed cost; ``(4, count)``
    the footprint points' cells of the last step."""
    pose, params = context[0], context[1]
    state = np.zeros((6, count), params.dtype)
    state[0] = pose[0]
    state[1] = pose[1]
    state[2] = pose[2]
    state[3] = math.cos(pose[2])  # once per block, outside the lane loop: libm's is fine
    state[4] = math.sin(pose[2])
    return state, np.empty((4, count), np.uint32)


@_jit
def _cell(fx, fy, zero, max_col, max_row, padded_w):
    """Flat index of the padded-map cell under ``(fx, fy)`` [cells]; points off the map land on
    its free border."""
    row = np.int32(min(max(fy, zero), max_row))
    return np.uint32(row * padded_w + np.int32(min(max(fx, zero), max_col)))


@_jit
def advance(context, lanes, u, count):
    """One step with ``u`` ``(2, >= count)`` rows ``v``, ``w`` [m/s, rad/s], adding the goal
    cost and the collision cost of the new pose."""
    params, mask = context[1], context[2]
    state, cells = lanes
    dt, gx, gy, target = params[0], params[1], params[2], params[3]
    q_xy, q_theta = params[4], params[5]
    collision, r_cells, ox, oy, inv_res = params[6], params[7], params[8], params[9], params[10]
    two_pi, inv_two_pi, pi = params[11], params[12], params[13]
    max_col, max_row, padded_w = params[14], params[15], np.int32(params[16])
    zero = dt - dt
    one = dt / dt
    x, y, th, c, s, total = state[0], state[1], state[2], state[3], state[4], state[5]
    ahead, behind, left, right = cells[0], cells[1], cells[2], cells[3]
    v, w = u[0], u[1]
    for b in range(count):
        xb = x[b] + dt * v[b] * c[b]
        yb = y[b] + dt * v[b] * s[b]
        thb = th[b] + dt * w[b]
        cb, sb = lane_math.cos(thb), lane_math.sin(thb)
        x[b], y[b], th[b], c[b], s[b] = xb, yb, thb, cb, sb
        err = thb - target
        err -= two_pi * np.floor((err + pi) * inv_two_pi)  # floor, not %: % branches on the sign
        total[b] += q_xy * ((xb - gx) ** 2 + (yb - gy) ** 2) + q_theta * err * err
        a, e = cb * r_cells, sb * r_cells
        cx, cy = (xb - ox) * inv_res + one, (yb - oy) * inv_res + one
        ahead[b] = _cell(cx + a, cy + e, zero, max_col, max_row, padded_w)
        behind[b] = _cell(cx - a, cy - e, zero, max_col, max_row, padded_w)
        left[b] = _cell(cx - e, cy + a, zero, max_col, max_row, padded_w)
        right[b] = _cell(cx + e, cy - a, zero, max_col, max_row, padded_w)
    for b in range(count):  # the lookups: max, not or, so that nothing branches
        hits = max(max(mask[ahead[b]], mask[behind[b]]), max(mask[left[b]], mask[right[b]]))
        total[b] += collision * hits


@_jit
def finish(context, lanes, count):
    return lanes[0][5, :count].copy()


@_jit
def time_step(context):
    return context[1][0]


def user_problem(problem: NavigationProblem) -> DynamicsProblem:
    """``problem``'s task as a user gives it: the torch step functions of
    :func:`~logmppi_gym.bench.peers.generic_problem` (the reference, and what pytorch-mppi
    runs) and this module's lane kernels, with the context read from ``problem`` after its
    last ``update``."""
    from logmppi_gym.bench.peers import generic_problem

    def context(x0: np.ndarray, dtype: np.dtype) -> tuple:
        grid = problem.occupancy
        values = [problem.dt, *problem.goal[:2], problem.heading_target, problem.q_xy,
                  problem.q_theta, problem.cost.collision_cost,
                  problem.robot.footprint_radius / grid.resolution, *grid.origin,
                  1.0 / grid.resolution, 2.0 * math.pi, 0.5 / math.pi, math.pi, grid.width + 1.0,
                  grid.height + 1.0, float(grid.row_length)]  # fmt: skip
        return (x0.astype(dtype), np.array(values, dtype), np.asarray(grid.mask, dtype))

    return generic_problem(problem, lane_kernels=__name__, lane_context=context)


follow_sources(__name__)
