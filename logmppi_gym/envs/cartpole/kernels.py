"""The cartpole rollout as a lane task (numba): the model's and the cost's own source, compiled.

The controller's fused driver (:mod:`logmppi_gym.agents.fused`) steps a block of samples
together, so the innermost loop runs over samples in SIMD lanes; the context is the flat tuple
of 13 floats ``x0 + constants + weights`` (the state, :attr:`~logmppi_gym.models.cartpole.
CartPoleParams.constants`, :attr:`~logmppi_gym.envs.cartpole.cost.SwingUpCost.weights`):
numba's parallel loop takes no nested tuples. For the lanes to vectorise, the loop must not call
libm: the model is compiled with :data:`PolynomialMath`, whose ``sin`` and ``cos`` are float64
polynomials (within 5e-14 of ``math``'s for ``|theta| <= 1e3`` rad, 1e-16 near 0).
"""

from __future__ import annotations

import math
import types

import numba
import numpy as np

from logmppi_gym.envs.cartpole.cost import build_swing_up_cost
from logmppi_gym.models.cartpole import build
from logmppi_gym.numba_cache import follow_sources

_jit = numba.njit(fastmath=True, error_model="numpy", cache=True)
# Inlined by numba itself: left to LLVM, the step stays a call and the lane loop scalar.
_inline = numba.njit(fastmath=True, error_model="numpy", cache=True, inline="always")
_TWO_OVER_PI = 2.0 / math.pi
# pi / 2 in two parts (Cody-Waite): n * _PIO2_HI is exact for |n| < 2^20.
_PIO2_HI = 1.5707963267341256
_PIO2_LO = 6.077100506506192e-11


@_inline
def _quadrant_sin_cos(x: float) -> tuple[float, float, float]:
    """``(q, sin r, cos r)`` with ``x = q pi/2 + r``, ``|r| <= pi/4``, ``q`` in {0, 1, 2, 3}."""
    n = np.floor(x * _TWO_OVER_PI + 0.5)
    r = (x - n * _PIO2_HI) - n * _PIO2_LO
    q = n - 4.0 * np.floor(n * 0.25)
    r2 = r * r
    s = r * (
        1.0
        - r2
        * (
            1 / 6
            - r2
            * (
                1 / 120
                - r2 * (1 / 5040 - r2 * (1 / 362880 - r2 * (1 / 39916800 - r2 * (1 / 6227020800))))
            )
        )
    )
    c = 1.0 - r2 * (
        0.5
        - r2
        * (
            1 / 24
            - r2
            * (
                1 / 720
                - r2 * (1 / 40320 - r2 * (1 / 3628800 - r2 * (1 / 479001600 - r2 / 87178291200)))
            )
        )
    )
    return q, s, c


@_inline
def _sin(x: float) -> float:
    q, s, c = _quadrant_sin_cos(x)
    odd = q - 2.0 * np.floor(q * 0.5)  # 1.0 in quadrants 1 and 3
    value = odd * c + (1.0 - odd) * s
    return value * (1.0 - 2.0 * np.floor(q * 0.5))


@_inline
def _cos(x: float) -> float:
    q, s, c = _quadrant_sin_cos(x)
    odd = q - 2.0 * np.floor(q * 0.5)
    value = odd * s + (1.0 - odd) * c
    return value * (1.0 - 2.0 * np.floor((q + 1.0) * 0.5 - 2.0 * np.floor((q + 1.0) * 0.25)))


# The namespace the kernel compiles the model with (a module, as numba resolves module
# attributes at compile time).
PolynomialMath = types.ModuleType("polynomial_math", "sin and cos as float64 polynomials")
PolynomialMath.sin = _sin
PolynomialMath.cos = _cos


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
