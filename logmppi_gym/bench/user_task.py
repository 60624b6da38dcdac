"""The navigation task written as lane kernels the way a user would, following the docs (the
benchmark case ``user-numba-task``): the unicycle Euler step with the cosine and sine of the new
heading at every step (:mod:`logmppi_gym.lane_math`'s, which vectorise, where libm's would not),
kept for the footprint and the next step, the quadratic goal cost, and the four footprint
points looked up on the costmap, lane by lane in one loop. It computes what
:func:`~logmppi_gym.bench.peers.navigation_functions` computes in torch (tested), without the
built-in kernel's tuning (the heading rotated by a series, the lookups in a loop of their own).

Context ``(pose (3,), params (8,), mask, shape (5,))``: ``params = (dt, goal_x, goal_y,
heading_target, q_xy, q_theta, collision_cost, footprint_cells)`` in the controls' dtype,
``mask`` the problem's padded occupancy ``((H + 2) * (W + 2),)`` and ``shape = (H, W,
origin_x, origin_y, 1 / resolution)`` float64.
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
    """Lanes ``(7, count)``: x, y, theta, cos theta, sin theta, the summed cost and crashes."""
    pose, params = context[0], context[1]
    lanes = np.zeros((7, count), params.dtype)
    lanes[0] = pose[0]
    lanes[1] = pose[1]
    lanes[2] = pose[2]
    lanes[3] = math.cos(pose[2])
    lanes[4] = math.sin(pose[2])
    return lanes


@_jit
def _occupancy(mask, fx, fy, height, width):
    """The padded map's occupancy (0 or 1) under ``(fx, fy)`` [cells, border included]: points
    off the map land on the free border."""
    col = int(min(max(fx, 0.0), width + 1.0))
    row = int(min(max(fy, 0.0), height + 1.0))
    return mask[row * (width + 2) + col]


@_jit
def advance(context, lanes, u, count):
    _, params, mask, shape = context
    dt, gx, gy, target = params[0], params[1], params[2], params[3]
    q_xy, q_theta, r_cells = params[4], params[5], params[7]
    height, width = int(shape[0]), int(shape[1])
    ox, oy, inv_res = shape[2], shape[3], shape[4]
    for b in range(count):
        v, w = u[0, b], u[1, b]
        x = lanes[0, b] + dt * v * lanes[3, b]
        y = lanes[1, b] + dt * v * lanes[4, b]
        th = lanes[2, b] + dt * w
        c, s = lane_math.cos(th), lane_math.sin(th)
        lanes[0, b], lanes[1, b], lanes[2, b], lanes[3, b], lanes[4, b] = x, y, th, c, s
        # floor, not %: Python's modulo branches on the sign.
        err = th - target
        err -= 2.0 * math.pi * math.floor((err + math.pi) / (2.0 * math.pi))
        lanes[5, b] += q_xy * ((x - gx) ** 2 + (y - gy) ** 2) + q_theta * err * err
        a, e = c * r_cells, s * r_cells
        cx, cy = (x - ox) * inv_res + 1.0, (y - oy) * inv_res + 1.0
        # max, not or: no branch in the lane loop.
        lanes[6, b] += max(max(_occupancy(mask, cx + a, cy + e, height, width),
                               _occupancy(mask, cx - a, cy - e, height, width)),
                           max(_occupancy(mask, cx - e, cy + a, height, width),
                               _occupancy(mask, cx + e, cy - a, height, width)))  # fmt: skip


@_jit
def finish(context, lanes, count):
    collision = context[1][6]
    return lanes[5, :count] + collision * lanes[6, :count]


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
        h, w = problem._map_shape
        values = [problem.dt, *problem.goal[:2], problem.heading_target, problem.q_xy,
                  problem.q_theta, problem.cost.collision_cost,
                  problem.robot.footprint_radius / problem._resolution]  # fmt: skip
        params = np.array(values, dtype)
        shape = np.array([h, w, *problem._origin, 1.0 / problem._resolution], np.float64)
        mask = problem._mask_np
        return (x0.astype(dtype), params, mask, shape)

    return generic_problem(problem, lane_kernels=__name__, lane_context=context)


follow_sources(__name__)
