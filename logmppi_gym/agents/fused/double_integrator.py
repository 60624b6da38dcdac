"""A task written as lane kernels, the way a user writes one: a point mass in the plane (a 2D
double integrator) driven to a goal, the example of :mod:`logmppi_gym.agents.fused` and the
task of its template.

State ``(px, py, vx, vy)`` [m, m, m/s, m/s], control ``(ax, ay)`` [m/s^2]; explicit Euler at
``dt``; running cost ``w_p |p - g|^2 + w_v |v|^2`` on the state after each step, terminal cost
``w_f |p_N - g|^2``. The context is ``(x0 (4,), params (6,))`` with ``params = (dt, gx, gy,
w_p, w_v, w_f)``, all in the controls' dtype. :func:`torch_problem` is the same task as torch
functions (:class:`~logmppi_gym.planning.DynamicsProblem`), the reference the lane kernels
are tested against.
"""

from __future__ import annotations

import numba
import numpy as np
import torch

from logmppi_gym.numba_cache import follow_sources
from logmppi_gym.planning import DynamicsProblem

_jit = numba.njit(fastmath=True, error_model="numpy", cache=True)
# Rows of the lane state.
_PX, _PY, _VX, _VY, _COST = range(5)


@_jit
def start(context, count):
    """``(5, count)`` lanes at ``x0``: the state and the summed running cost."""
    x0, params = context
    lanes = np.zeros((5, count), params.dtype)
    for i in range(4):
        lanes[i] = x0[i]
    return lanes


@_jit
def advance(context, lanes, u, count):
    """One Euler step of each lane with accelerations ``u`` ``(2, >= count)``, adding its
    running cost."""
    params = context[1]
    dt, gx, gy, w_p, w_v = params[0], params[1], params[2], params[3], params[4]
    px, py, vx, vy, cost = lanes[_PX], lanes[_PY], lanes[_VX], lanes[_VY], lanes[_COST]
    ax, ay = u[0], u[1]
    for b in range(count):
        px[b] += dt * vx[b]
        py[b] += dt * vy[b]
        vx[b] += dt * ax[b]
        vy[b] += dt * ay[b]
        dx, dy = px[b] - gx, py[b] - gy
        cost[b] += w_p * (dx * dx + dy * dy) + w_v * (vx[b] * vx[b] + vy[b] * vy[b])


@_jit
def finish(context, lanes, count):
    """``sum_k q(x_k) + phi(x_N) / dt`` of each lane ``(count,)``."""
    params = context[1]
    dt, gx, gy, w_f = params[0], params[1], params[2], params[5]
    out = np.empty(count, params.dtype)
    for b in range(count):
        dx, dy = lanes[_PX, b] - gx, lanes[_PY, b] - gy
        out[b] = lanes[_COST, b] + w_f * (dx * dx + dy * dy) / dt
    return out


@_jit
def time_step(context):
    return context[1][0]


def context(
    x0: np.ndarray,
    dtype: np.dtype,
    dt: float = 0.05,
    goal: tuple[float, float] = (0.0, 0.0),
    weights: tuple[float, float, float] = (1.0, 0.1, 10.0),
) -> tuple[np.ndarray, np.ndarray]:
    """The lane context at state ``x0`` ``(4,)``: ``(x0, params)`` in ``dtype``; ``weights``
    ``(w_p, w_v, w_f)``."""
    params = np.array([dt, goal[0], goal[1], *weights], dtype=dtype)
    return np.asarray(x0, dtype=dtype).reshape(4), params


def torch_problem(
    dt: float = 0.05,
    goal: tuple[float, float] = (0.0, 0.0),
    weights: tuple[float, float, float] = (1.0, 0.1, 10.0),
    accel_limit: float = 2.0,
    lanes: bool = True,
) -> DynamicsProblem:
    """The task as a :class:`~logmppi_gym.planning.DynamicsProblem` of torch functions,
    accelerations within ``+-accel_limit`` [m/s^2]; with ``lanes`` it also offers this
    module's lane kernels, which the controller then runs on the CPU (the fused driver)."""
    gx, gy = goal
    w_p, w_v, w_f = weights

    def dynamics(x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        p, v = x[:, :2], x[:, 2:]
        return torch.cat((p + dt * v, v + dt * u), dim=1)

    def running_cost(x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        d2 = (x[:, 0] - gx) ** 2 + (x[:, 1] - gy) ** 2
        return w_p * d2 + w_v * (x[:, 2] ** 2 + x[:, 3] ** 2)

    def terminal_cost(x: torch.Tensor) -> torch.Tensor:
        return w_f * ((x[:, 0] - gx) ** 2 + (x[:, 1] - gy) ** 2)

    return DynamicsProblem(
        name="double-integrator",
        state_dim=4,
        control_dim=2,
        dt=dt,
        control_low=np.full(2, -accel_limit),
        control_high=np.full(2, accel_limit),
        dynamics=dynamics,
        running_cost=running_cost,
        terminal_cost=terminal_cost,
        lane_kernels=__name__ if lanes else None,
        lane_context=(lambda x0, dtype: context(x0, dtype, dt, goal, weights)) if lanes else None,
    )


follow_sources(__name__)
