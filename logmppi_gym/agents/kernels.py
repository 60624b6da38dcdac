"""The controller's CPU kernels (numba), samples last: draw, perturb, clamp and cost the
controls of all samples in one pass (for problems that roll out a given control array), the
importance weights, and the weighted update, whole or combined from the blocks of the fused
driver (:mod:`logmppi_gym.agents.fused`). The noise and the per-block pieces are in
:mod:`logmppi_gym.agents.fused.sample_kernels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from logmppi_gym.agents.fused.sample_kernels import (
    WEIGHT_FLOOR,
    gaussian_pairs,
    lognormal_factors,
    perturb_block,
    perturb_shaped_block,
    scratch_buffers,
)
from logmppi_gym.numba_cache import follow_sources
from logmppi_gym.planning import Perturbations


@numba.njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def sample_perturbations(
    p: Perturbations, e_out: np.ndarray, v_out: np.ndarray, cost_out: np.ndarray
) -> None:
    """Draw and apply the perturbations of one iteration by the recipe ``p``
    (:class:`logmppi_gym.planning.Perturbations`; its ``control_constant`` and ``lambda_`` are
    not used here; ``p.block`` samples per parallel task, the draws do not depend on it).

    Args:
        p: the recipe; its fields are named first, as the fused driver does
            (:func:`logmppi_gym.agents.fused.template.sampled_cost` says why).
        e_out, v_out: ``(N * m, M)`` the perturbations the update averages and the controls.
        cost_out: ``(M,)`` ``sum_k sum_j (r_quad_j e^2 + R_j U e)`` (no ``dt``, no constant
            term).
    """
    key, nominal, nln, std = p.key, p.nominal, p.nln, p.std
    mu_ln, std_ln, low, high = p.mu_ln, p.std_ln, p.low, p.high
    fold_low, fold_high, r_diag, r_quad = p.fold_low, p.fold_high, p.r_diag, p.r_quad
    clip, noise_free, block = p.clip, p.noise_free, p.block
    num_samples = e_out.shape[1]
    num_blocks = (num_samples + block - 1) // block
    for index in numba.prange(num_blocks):
        first = index * block
        count = min(block, num_samples - first)
        acc = np.zeros(block, e_out.dtype)
        if p.poles.shape[1] > 0 or p.knot_matrix.shape[1] > 0:
            perturb_shaped_block(p, num_samples, first, count, scratch_buffers(block), e_out,
                                   v_out, first, acc)  # fmt: skip
        else:
            perturb_block(key, nominal, nln, std, mu_ln, std_ln, low, high, fold_low,
                          fold_high, r_diag, r_quad, clip, noise_free, num_samples, first,
                          count, scratch_buffers(block), e_out, v_out, first, acc)  # fmt: skip
        for b in range(count):
            cost_out[first + b] = acc[b]


def standard_noise(key: np.uint64, nln: bool, mu_ln: np.ndarray, std_ln: np.ndarray,
                   block: int, out: np.ndarray) -> None:  # fmt: skip
    """The unscaled noise :func:`sample_perturbations` draws, into ``out`` ``(N * m, M)``
    float32: standard normals (Gaussian) or ``z_n exp(mu_ln + std_ln z_ln)`` (NLN), for tests
    and for the reference path to consume the very same draws. (It is that kernel with unit
    scale, no bounds and no noise-free sample.)"""
    dim = len(mu_ln)
    big = np.full(dim, np.finfo(np.float32).max, np.float32)
    zeros = np.zeros(dim, np.float32)
    recipe = Perturbations(
        key=np.uint64(key), nominal=np.zeros(out.shape[0], np.float32), nln=bool(nln),
        std=np.ones(dim, np.float32), mu_ln=np.asarray(mu_ln, np.float32),
        std_ln=np.asarray(std_ln, np.float32), low=-big, high=big, fold_low=-big, fold_high=big,
        r_diag=zeros, r_quad=zeros,
        clip=False, noise_free=False, control_constant=0.0, lambda_=1.0, block=int(block),
        poles=np.zeros((dim, 0), np.float32), zeros=np.zeros((dim, 0), np.float32),
        gain=np.ones(dim, np.float32), start=np.zeros((dim, 0, 0), np.float32),
        knot_matrix=np.zeros((0, 0), np.float32),
    )  # fmt: skip
    sample_perturbations(recipe, out, np.empty_like(out), np.empty(out.shape[1], np.float32))


@numba.njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def nln_factors(key: np.uint64, block: int, mu_ln: np.ndarray, std_ln: np.ndarray,
                normal_out: np.ndarray, factor_out: np.ndarray) -> None:  # fmt: skip
    """NLN's two factors, unscaled, each on its own, into ``normal_out`` and ``factor_out``
    ``(R, M)`` float32 (rows of the flattened ``(N, m)``, samples last): from the pair
    ``r M + b`` of ``key`` for row ``r`` and sample ``b``, its cosine half ``z_n`` and
    ``exp(mu_ln + std_ln z_ln)`` of its sine half, as the kernels compute them, ``block``
    samples per parallel task."""
    rows, num_samples = normal_out.shape
    dim = mu_ln.shape[0]
    for index in numba.prange((num_samples + block - 1) // block):
        first = index * block
        count = min(block, num_samples - first)
        z_cos, z_sin, bits, low_bits, expo = scratch_buffers(block)
        for r in range(rows):
            pair = np.uint64(r) * np.uint64(num_samples) + np.uint64(first)
            gaussian_pairs(key, pair, count, z_cos, z_sin, bits, low_bits, expo)
            lognormal_factors(z_sin, mu_ln[r % dim], std_ln[r % dim], count, bits)
            normal_out[r, first : first + count] = z_cos[:count]
            factor_out[r, first : first + count] = z_sin[:count]


@numba.njit(fastmath=False, cache=True)
def importance_weights_into(costs: np.ndarray, lambda_: float, out: np.ndarray) -> tuple:
    """Normalised weights ``exp(-(S - min S) / lambda)`` into ``out`` ``(M,)`` float64, as
    :func:`~logmppi_gym.agents.backends.importance_weights` (NaN and +inf count as the largest
    finite cost; weights at or below ``exp(WEIGHT_FLOOR)`` before normalising are 0); returns
    ``(ess, index of the best sample)``. Strict IEEE arithmetic here: the NaN handling is the
    point, and the weights are the formula's evaluated in sample order, to the bit."""
    big = np.finfo(np.float64).max
    lowest = big
    best = 0
    for i in range(costs.shape[0]):
        c = np.float64(costs[i])
        if not c <= big:  # NaN or +inf
            c = big
        elif c < -big:
            c = -big
        out[i] = c
        if c < lowest:
            lowest, best = c, i
    total = 0.0
    for i in range(out.shape[0]):
        exponent = -(out[i] - lowest) / lambda_
        # Worth nothing next to the best one's 1, and near float64's smallest normal it would
        # make the update's products subnormal (WEIGHT_FLOOR).
        out[i] = math.exp(exponent) if exponent > WEIGHT_FLOOR else 0.0
        total += out[i]
    squares = 0.0
    for i in range(out.shape[0]):
        out[i] /= total
        squares += out[i] * out[i]
    return 1.0 / squares, best


@numba.njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def weighted_sum(rows: np.ndarray, weights: np.ndarray, out: np.ndarray) -> None:
    """``out[r] = sum_i weights[i] rows[r, i]`` for ``rows`` ``(R, M)``, accumulated in float64.

    (Multiplying float32 rows by weights cast to float32 would make the many tiny weights
    subnormal, which is ~10x slower on x86 and loses them anyway.)
    """
    for r in numba.prange(rows.shape[0]):
        row = rows[r]
        total = 0.0
        for i in range(row.shape[0]):
            total += weights[i] * row[i]
        out[r] = total


@numba.njit(fastmath=False, cache=True)
def combine_block_updates(shifts: np.ndarray, norms: np.ndarray, sums: np.ndarray, lambda_: float,
                          out: np.ndarray) -> None:  # fmt: skip
    """``out`` ``(R,)`` = ``sum_i w_i e_i`` with normalised weights, from the blocks' shares
    (:func:`logmppi_gym.agents.fused.sample_kernels.block_update`): block ``j`` weighed its samples
    relative to its own lowest cost ``shifts[j]``; here the blocks are rescaled to the lowest
    of all, ``exp(-(shift_j - min shift) / lambda)``, which is the single-pass result up to
    rounding."""
    lowest = np.inf
    for j in range(shifts.shape[0]):
        lowest = min(lowest, shifts[j])
    scales = np.empty(shifts.shape[0], np.float64)
    total = 0.0
    for j in range(shifts.shape[0]):
        exponent = -(shifts[j] - lowest) / lambda_
        scales[j] = math.exp(exponent) if exponent > WEIGHT_FLOOR else 0.0
        total += scales[j] * norms[j]
    for r in range(out.shape[0]):
        acc = 0.0
        for j in range(shifts.shape[0]):
            acc += scales[j] * sums[j, r]
        out[r] = acc / total


# Reassociation lets the band's sums vectorise; no `nnan`, so that a NaN stays NaN through the
# clamp, as in torch.clamp.
@numba.njit(fastmath={"reassoc", "contract"}, cache=True)
def update_nominal(nominal: np.ndarray, update: np.ndarray, first: np.ndarray,
                   band: np.ndarray, low: np.ndarray, high: np.ndarray) -> None:  # fmt: skip
    """The controller's new sequence in place: ``nominal`` ``(N, m)`` =
    ``clamp(S (nominal + update), low, high)``, with the smoothing matrix ``S`` ``(N, N)`` given
    as its band (:func:`~logmppi_gym.agents.smoothing.band_of`: ``first`` ``(N,)``, ``band``
    ``(N, W)`` float64; ``W = 1`` with ones is no smoothing) and the bounds ``(m,)``. The sums
    are in float64, then rounded to ``nominal``'s dtype."""
    horizon, dim = nominal.shape
    width = band.shape[1]
    summed = np.empty((dim, horizon), np.float64)  # channels first: the sums read rows
    for k in range(horizon):
        for j in range(dim):
            summed[j, k] = nominal[k, j] + update[k, j]
    for i in range(horizon):
        f = first[i]
        for j in range(dim):
            acc = 0.0
            for k in range(width):
                acc += band[i, k] * summed[j, f + k]
            nominal[i, j] = acc
            value = nominal[i, j]
            if value > high[j]:
                nominal[i, j] = high[j]
            elif value < low[j]:
                nominal[i, j] = low[j]


follow_sources(__name__)
