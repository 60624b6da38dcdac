"""The navigation rollout under the path critics (:mod:`.path_critics`) as a lane task (numba):
the unicycle steps of :mod:`.kernels`, then per pose the costmap value under the robot's centre
(collision at or above the threshold, else the graded cost), the distance to the path from its
field, the goal terms; per rollout the carrot terms at its last pose.

The context (:meth:`~logmppi_gym.envs.navigation.problem.NavigationProblem.lane_task`):
``(pose (3,), params (len(PARAMS),), grade, field, consts)``: ``grade`` the costmap values as
floats on a one-cell border of 0 (``(H + 2) (W + 2)``), ``field`` the path's distance field
(:class:`~logmppi_gym.envs.navigation.path_critics.PathField`), ``consts`` those of
:func:`lane_constants`. The torch path (:func:`~logmppi_gym.envs.navigation.path_critics.
path_cost_torch`) computes the same cost and is the reference.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from logmppi_gym.envs.navigation.kernels import TAYLOR_LIMIT, _cell
from logmppi_gym.numba_cache import follow_sources

PARAMS = (
    "dt",
    "origin_x",
    "origin_y",
    "inv_resolution",
    "field_origin_x",
    "field_origin_y",
    "field_inv_resolution",
    "collision_threshold",
    "cost_weight",  # already divided by 254; 0 while off
    "align_weight",
    "goal_weight",
    "goal_x",
    "goal_y",
    "goal_yaw",
    "goal_angle_weight",
    "forward_weight",
    "carrot_x",
    "carrot_y",
    "follow_weight",
    "angle_weight",
    "collision_cost",
)

# Rows of the per-block lane state: pose, heading's cosine and sine, the summed per-pose
# critics, PreferForward's sum, the colliding steps, the steps taken.
_X, _Y, _TH, _COS, _SIN, _MEAN, _FORWARD, _CRASHES, _STEPS = range(9)


def lane_constants(width: int, height: int, field_width: int, field_height: int,
                   dtype: np.dtype) -> np.ndarray:  # fmt: skip
    """The kernel's constants as an array of the lanes' ``dtype`` (float literals would promote
    float32 arithmetic to float64)."""
    return np.array([1.0, 0.5, 1 / 24, 1 / 720, 1 / 6, 1 / 120, 1 / 5040, 2 * math.pi,
                     0.5 / math.pi, math.pi, width + 1.0, height + 1.0, field_width + 1.0,
                     field_height + 1.0], dtype)  # fmt: skip


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _start_lanes(pose, count, dtype_of):
    lanes = np.zeros((9, count), dtype_of.dtype)
    lanes[_X] = pose[0]
    lanes[_Y] = pose[1]
    lanes[_TH] = pose[2]
    lanes[_COS] = math.cos(pose[2])
    lanes[_SIN] = math.sin(pose[2])
    return lanes


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _step_lanes(v_row, w_row, count, lanes, cells, params, consts, grade, field):
    """One Euler step of ``count`` samples, adding the per-pose critics of the new poses."""
    dt, origin_x, origin_y, inv_res = params[0], params[1], params[2], params[3]
    f_origin_x, f_origin_y, f_inv_res, threshold = params[4], params[5], params[6], params[7]
    w_cost, w_align, w_goal, goal_x = params[8], params[9], params[10], params[11]
    goal_y, goal_yaw, w_goal_angle, w_forward = params[12], params[13], params[14], params[15]
    one, half, c24, c720, c6, c120, c5040, two_pi, inv_two_pi, pi = (
        consts[0], consts[1], consts[2], consts[3], consts[4], consts[5], consts[6], consts[7],
        consts[8], consts[9],
    )  # fmt: skip
    max_col, max_row, f_max_col, f_max_row = consts[10], consts[11], consts[12], consts[13]
    zero = one - one
    padded_w = np.int32(max_col + one)  # W + 2
    f_padded_w = np.int32(f_max_col + one)
    x, y, th, c, s = lanes[_X], lanes[_Y], lanes[_TH], lanes[_COS], lanes[_SIN]
    mean, forward, crashes, steps = lanes[_MEAN], lanes[_FORWARD], lanes[_CRASHES], lanes[_STEPS]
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
            cb = c[b] * cd - s[b] * sd
            sb = s[b] * cd + c[b] * sd
            x[b], y[b], th[b], c[b], s[b] = xb, yb, th[b] + delta, cb, sb
    else:
        for b in range(count):
            step = dt * v_row[b]
            x[b] += step * c[b]
            y[b] += step * s[b]
            th[b] += dt * w_row[b]
            c[b] = math.cos(th[b])
            s[b] = math.sin(th[b])
    for b in range(count):
        xb, yb = x[b], y[b]
        cells[0, b] = _cell((xb - origin_x) * inv_res + one, (yb - origin_y) * inv_res + one,
                            zero, max_col, max_row, padded_w)  # fmt: skip
        cells[1, b] = _cell((xb - f_origin_x) * f_inv_res + one,
                            (yb - f_origin_y) * f_inv_res + one, zero, f_max_col, f_max_row,
                            f_padded_w)  # fmt: skip
        dx = xb - goal_x
        dy = yb - goal_y
        d = th[b] - goal_yaw
        d -= two_pi * np.floor((d + pi) * inv_two_pi)
        mean[b] += w_goal * math.sqrt(dx * dx + dy * dy) + w_goal_angle * abs(d)
        forward[b] += w_forward * max(-v_row[b], zero)
        steps[b] += one
    # The lookups are indirect loads: a loop of their own, as in .kernels.
    for b in range(count):
        value = grade[np.uint32(cells[0, b])]
        hit = one if value >= threshold else zero
        crashes[b] += hit
        mean[b] += w_cost * (value - hit * value) + w_align * field[np.uint32(cells[1, b])]


_lane = numba.njit(fastmath=True, error_model="numpy", cache=True, inline="always")


@_lane
def start(context, count):
    """The lanes of a block of ``count`` samples at the context's pose: ``(9, count)`` state
    and sums, and the ``(2, count)`` cells of the last pose (costmap, field)."""
    pose, params = context[0], context[1]
    return _start_lanes(pose, count, params), np.empty((2, count), np.int32)


@_lane
def advance(context, lanes, u, count):
    """One step of each lane with ``u`` ``(2, >= count)`` rows ``v``, ``w`` [m/s, rad/s]."""
    _, params, grade, field, consts = context
    state, cells = lanes
    _step_lanes(u[0], u[1], count, state, cells, params, consts, grade, field)


@_lane
def finish(context, lanes, count):
    """Each lane's critics divided by ``dt`` plus ``collision_cost`` per colliding step (the
    driver multiplies by ``dt``)."""
    params, consts = context[1], context[4]
    state = lanes[0]
    dt, carrot_x, carrot_y = params[0], params[16], params[17]
    w_follow, w_angle, collision = params[18], params[19], params[20]
    two_pi, inv_two_pi, pi = consts[7], consts[8], consts[9]
    out = np.empty(count, params.dtype)
    for b in range(count):
        dx = carrot_x - state[_X, b]
        dy = carrot_y - state[_Y, b]
        d = state[_TH, b] - math.atan2(dy, dx)
        d -= two_pi * np.floor((d + pi) * inv_two_pi)
        total = (state[_MEAN, b] / state[_STEPS, b] + w_follow * math.sqrt(dx * dx + dy * dy)
                 + w_angle * abs(d) + state[_FORWARD, b])  # fmt: skip
        out[b] = total / dt + collision * state[_CRASHES, b]
    return out


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def time_step(context):
    return context[1][0]


follow_sources(__name__)
