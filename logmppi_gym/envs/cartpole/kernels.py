"""Numba kernel of the cartpole rollout cost: the model's and the cost's own source, compiled.

Samples last: a parallel task steps a block of samples together, so the innermost loop runs over
samples in SIMD lanes. For that the loop must not call libm: the model is compiled with
:data:`PolynomialMath`, whose ``sin`` and ``cos`` are float64 polynomials (within 5e-14 of
``math``'s for ``|theta| <= 1e3`` rad, 1e-16 near 0) instead of libm calls.
"""

from __future__ import annotations

import math
import types

import numba
import numpy as np

from logmppi_gym.envs.cartpole.cost import build_swing_up_cost
from logmppi_gym.models.cartpole import build
from logmppi_gym.numba_cache import follow_sources
from logmppi_gym.planning import BlockUpdates, Perturbations
from logmppi_gym.sample_kernels import block_update, perturb_lanes, scratch_buffers, standard_rows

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
def _block_cost(x0, controls, first, count, constants, weights, out):
    """Costs of samples ``first .. first + count`` into ``out[:count]``."""
    x = np.full(count, x0[0])
    x_dot = np.full(count, x0[1])
    theta = np.full(count, x0[2])
    theta_dot = np.full(count, x0[3])
    total = np.zeros(count)
    for k in range(controls.shape[0]):
        force = controls[k, first : first + count]
        for b in range(count):
            xb, vb, tb, wb = _step(x[b], x_dot[b], theta[b], theta_dot[b], force[b], constants)
            x[b], x_dot[b], theta[b], theta_dot[b] = xb, vb, tb, wb
            total[b] += _q(xb, vb, tb, wb, weights)
    for b in range(count):
        out[b] = total[b] * constants[4]


@numba.njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def swing_up_cost(
    x0: tuple, controls: np.ndarray, constants: tuple, weights: tuple, block: int, out: np.ndarray
) -> None:
    """Write ``dt * sum_{k=1..N} q(x_k)`` of each force sequence into ``out`` ``(M,)``.

    Args:
        x0: ``(x, x_dot, theta, theta_dot)`` start state.
        controls: ``(N, M)`` forces [N], samples last.
        constants: :attr:`~logmppi_gym.models.cartpole.CartPoleParams.constants`.
        weights: :attr:`~logmppi_gym.envs.cartpole.cost.SwingUpCost.weights`.
        block: samples per parallel task.
        out: ``(M,)`` costs.
    """
    num_samples = controls.shape[1]
    num_blocks = (num_samples + block - 1) // block
    for index in numba.prange(num_blocks):
        first = index * block
        count = min(block, num_samples - first)
        _block_cost(x0, controls, first, count, constants, weights, out[first : first + count])


@numba.njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def swing_up_sampled_cost(
    x0: tuple, constants: tuple, weights: tuple, p: Perturbations, out: BlockUpdates
) -> None:
    """Draw, perturb, roll out and weigh the force sequences by the recipe ``p`` in one pass
    per block, into ``out`` (as :func:`logmppi_gym.envs.navigation.kernels.
    navigation_sampled_cost`, which says why the fields are named first; ``x0`` to ``weights``
    as :func:`swing_up_cost`). One force per step: a Gaussian pair serves two steps, its cosine
    half the even one."""
    key, nominal, nln, std, mu_ln, std_ln, low, high = p[:8]
    fold_low, fold_high, r_diag, r_quad, clip = p[8:13]
    noise_free, control_constant, lambda_, block = p[13:]
    cost_out, shifts, norms, sums = out
    num_samples = cost_out.shape[0]
    horizon = nominal.shape[0]
    dt = constants[4]
    num_blocks = (num_samples + block - 1) // block
    for index in numba.prange(num_blocks):
        first = index * block
        count = min(block, num_samples - first)
        scratch = scratch_buffers(block)
        force = np.empty(block, cost_out.dtype)
        e_block = np.empty((horizon, block), cost_out.dtype)
        acc = np.zeros(block, cost_out.dtype)
        x = np.full(count, x0[0])
        x_dot = np.full(count, x0[1])
        theta = np.full(count, x0[2])
        theta_dot = np.full(count, x0[3])
        total = np.zeros(count)
        for k in range(horizon):
            if nln:
                standard_rows(key, k, num_samples, first, count, nln, mu_ln, std_ln, scratch)
            elif k % 2 == 0:
                standard_rows(key, k // 2, num_samples, first, count, nln, mu_ln, std_ln,
                              scratch)  # fmt: skip
            z = scratch[1] if not nln and k % 2 == 1 else scratch[0]
            perturb_lanes(z, k, first, count, nominal, std, low, high, fold_low,
                          fold_high, r_diag, r_quad, clip, noise_free, e_block[k],
                          force, acc)  # fmt: skip
            for b in range(count):
                xb, vb, tb, wb = _step(x[b], x_dot[b], theta[b], theta_dot[b], force[b],
                                       constants)  # fmt: skip
                x[b], x_dot[b], theta[b], theta_dot[b] = xb, vb, tb, wb
                total[b] += _q(xb, vb, tb, wb, weights)
        costs = cost_out[first : first + count]
        for b in range(count):
            costs[b] = (total[b] + acc[b] + control_constant) * dt
        block_update(costs, e_block, count, lambda_, index, shifts, norms, sums)


follow_sources(__name__)
