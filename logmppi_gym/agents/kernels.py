"""The controller's CPU kernels (numba), samples last: draw, perturb, clamp and cost the
controls of all samples in one pass (for problems that roll out a given control array), the
importance weights, and the weighted update, whole or combined from the blocks of a problem
that drew its samples in its own kernel. The noise and the per-block pieces are in
:mod:`logmppi_gym.sample_kernels`, which the problems' kernels use too.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from logmppi_gym.sample_kernels import WEIGHT_FLOOR, _perturb_row, scratch_buffers, standard_rows


@numba.njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def sample_perturbations(
    key: np.uint64,
    nominal: np.ndarray,
    nln: bool,
    std: np.ndarray,
    mu_ln: np.ndarray,
    std_ln: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    r_diag: np.ndarray,
    r_quad: np.ndarray,
    clip: bool,
    noise_free_sample: bool,
    block: int,
    e_out: np.ndarray,
    v_out: np.ndarray,
    cost_out: np.ndarray,
) -> None:
    """Draw and apply the perturbations of one iteration.

    Args:
        key: the iteration's generator key (:func:`iteration_key`).
        nominal: ``(N * m,)`` the flattened nominal sequence ``U``.
        nln: NLN noise (``std`` is then ``sigma_n``) instead of Gaussian (``std`` per channel).
        std, mu_ln, std_ln, low, high, r_diag: ``(m,)`` per-channel constants, in the dtype of
            ``e_out``.
        r_quad: ``(m,)`` ``R_j (1 - 1/nu) / 2``.
        clip: ``e = clamp(U + du) - U`` instead of ``e = du``.
        noise_free_sample: sample 0 gets ``e = 0`` (``clamp(U) - U`` when clipping).
        block: samples per parallel task (:func:`logmppi_gym.planning.sample_block_size`);
            the draws do not depend on it.
        e_out, v_out: ``(N * m, M)`` the perturbations the update averages and the controls.
        cost_out: ``(M,)`` ``sum_k sum_j (r_quad_j e^2 + R_j U e)`` (no ``dt``, no constant
            term).
    """
    rows, num_samples = e_out.shape
    dim = std.shape[0]
    step = 1 if nln else 2
    num_blocks = (num_samples + block - 1) // block
    for index in numba.prange(num_blocks):
        first = index * block
        count = min(block, num_samples - first)
        scratch = scratch_buffers(block)
        acc = np.zeros(block, e_out.dtype)
        for q in range((rows + step - 1) // step):
            standard_rows(key, q, num_samples, first, count, nln, mu_ln, std_ln, scratch)
            row = q if nln else 2 * q
            _perturb_row(scratch[0], row, first, count, nominal, std, low, high, r_diag, r_quad,
                         clip, e_out, v_out, acc)  # fmt: skip
            if not nln and row + 1 < rows:
                _perturb_row(scratch[1], row + 1, first, count, nominal, std, low, high, r_diag,
                             r_quad, clip, e_out, v_out, acc)  # fmt: skip
        for b in range(count):
            cost_out[first + b] = acc[b]
        if noise_free_sample and first == 0:
            # du = 0; with clipping e = clamp(U) - U, as the reference path has it.
            total = 0.0
            for row in range(rows):
                j = row % dim
                u = nominal[row]
                v = min(max(u, low[j]), high[j])
                d = v - u if clip else u - u
                e_out[row, 0] = d
                v_out[row, 0] = v
                total += (r_quad[j] * d + r_diag[j] * u) * d
            cost_out[0] = total


def standard_noise(key: np.uint64, nln: bool, mu_ln: np.ndarray, std_ln: np.ndarray,
                   block: int, out: np.ndarray) -> None:  # fmt: skip
    """The unscaled noise :func:`sample_perturbations` draws, into ``out`` ``(N * m, M)``
    float32: standard normals (Gaussian) or ``z_n exp(mu_ln + std_ln z_ln)`` (NLN), for tests
    and for the reference path to consume the very same draws. (It is that kernel with unit
    scale, no bounds and no noise-free sample.)"""
    dim = len(mu_ln)
    big = np.full(dim, np.finfo(np.float32).max, np.float32)
    zeros = np.zeros(dim, np.float32)
    sample_perturbations(
        key, np.zeros(out.shape[0], np.float32), nln, np.ones(dim, np.float32),
        np.asarray(mu_ln, np.float32), np.asarray(std_ln, np.float32), -big, big, zeros, zeros,
        False, False, block, out, np.empty_like(out), np.empty(out.shape[1], np.float32),
    )  # fmt: skip


@numba.njit(fastmath=False, cache=True)
def importance_weights_into(costs: np.ndarray, lambda_: float, out: np.ndarray) -> tuple:
    """Normalised weights ``exp(-(S - min S) / lambda)`` into ``out`` ``(M,)`` float64, as
    :func:`logmppi_gym.agents.mppi.importance_weights` (NaN and +inf count as the largest finite
    cost; weights below ``exp(WEIGHT_FLOOR)`` before normalising are 0); returns ``(ess, index
    of the best sample)``. Strict IEEE arithmetic here: the NaN handling is the point."""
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
def combine_block_updates(shifts, norms, sums, lambda_, out):
    """``out`` ``(R,)`` = ``sum_i w_i e_i`` with normalised weights, from the blocks' shares
    (:func:`logmppi_gym.sample_kernels.block_update`): block ``j`` weighed its samples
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
