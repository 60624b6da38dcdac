"""The cartpole rollout as a lane task (numba): the model's and the cost's own source, compiled.

The controller's fused driver (:mod:`logmppi_gym.agents.fused`) steps a block of samples
together, so the innermost loop runs over samples in SIMD lanes; the context is the flat tuple
of 13 floats ``x0 + constants + weights`` (the state, :attr:`~logmppi_gym.models.cartpole.
CartPoleParams.constants`, :attr:`~logmppi_gym.envs.cartpole.cost.SwingUpCost.weights`):
numba's parallel loop takes no nested tuples. For the lanes to vectorise, the loop must not call
libm: the model is compiled with the float64 polynomial ``sin`` and ``cos`` of
:mod:`logmppi_gym.lane_math`.
"""

from __future__ import annotations

import numba
import numpy as np

import logmppi_gym.lane_math as lane_math
from logmppi_gym.envs.cartpole.cost import build_swing_up_cost
from logmppi_gym.models.cartpole import build
from logmppi_gym.numba_cache import follow_sources

_jit = numba.njit(fastmath=True, error_model="numpy", cache=True)
# Inlined by numba itself: left to LLVM, the step stays a call and the lane loop scalar.
_inline = numba.njit(fastmath=True, error_model="numpy", cache=True, inline="always")
# The namespace the kernel compiles the model with (numba resolves a module's attributes when
# it compiles).
PolynomialMath = lane_math


_, _step = build(PolynomialMath, _inline)
_q = build_swing_up_cost(PolynomialMath, _inline)


@_jit
def start(context, count):
    """The lanes of a block of ``count`` samples at ``x0``: x, x_dot, theta, theta_dot and the
    summed running cost, ``(count,)`` float64 each."""
    return (np.full(count, context[0]), np.full(count, context[1]),
            np.full(count, context[2]), np.full(count, context[3]), np.zeros(count))  # fmt: skip


@_jit
def advance(context, lanes, u, count):
    """One step of each lane with the forces ``u[0]`` [N], adding its cost (Eq. 10)."""
    constants = (context[4], context[5], context[6], context[7], context[8])
    weights = (context[9], context[10], context[11], context[12])
    x, x_dot, theta, theta_dot, total = lanes
    force = u[0]
    for b in range(count):
        xb, vb, tb, wb = _step(x[b], x_dot[b], theta[b], theta_dot[b], force[b], constants)
        x[b], x_dot[b], theta[b], theta_dot[b] = xb, vb, tb, wb
        total[b] += _q(xb, vb, tb, wb, weights)


@_jit
def finish(context, lanes, count):
    """Each lane's ``sum_k q(x_k)`` ``(count,)``: the swing-up has no terminal cost."""
    return lanes[4]


@_jit
def time_step(context):
    return context[8]


follow_sources(__name__)
