"""Fused CPU kernel of the controller's per-sample work (numba): draw the noise, perturb, clamp
and cost the controls in one pass, samples last.

Layout: perturbations and controls are ``(N, m, M)`` (horizon, channel, sample), so that the
innermost loops run over samples in SIMD lanes, and the problem's rollout kernel and the update
``sum_i w_i e_i`` read contiguous rows.

Noise. A counter-based generator: the pair of standard normals number ``c`` of an iteration is
Box-Muller of the 64 bits ``splitmix64(key + c * golden)`` (the SplitMix64 stream from ``key``,
Steele et al. 2014), so any sample can be drawn alone and the draws do not depend on the number
of threads or on the blocking. Gaussian noise takes one pair for the rows ``2q`` and ``2q + 1``
of a sample (rows are the flattened ``(N, m)``); NLN takes one pair per element: the cosine half
is the normal factor, the sine half the exponent of the log-normal factor. The log, sine,
cosine and exp are float32 polynomials (errors below 4e-7), and the uniforms have 24 and 22
bits, so the normals are cut off at 5.9 standard deviations (probability 4e-9).

Why a numba kernel: numba's default error model checks every division for zero, which keeps
LLVM from vectorising the loop; ``error_model="numpy"`` lifts that, and then this generator
draws 1.25 M normals about 4x faster than ``torch.randn`` on two cores here.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_LOW32 = np.uint64(0xFFFFFFFF)
_MANTISSA = np.uint32(0x7FFFFF)
_ONE_BITS = np.uint32(0x3F800000)
_MASK64 = (1 << 64) - 1
_LN2 = math.log(2.0)
_LOG2E = 1.0 / _LN2
_jit = numba.njit(fastmath=True, error_model="numpy", cache=True)
_f32 = np.float32


@_jit
def mix64(z: np.uint64) -> np.uint64:
    """The SplitMix64 output function (a bijection of 64-bit words)."""
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@_jit
def _iteration_key(seed: np.uint64, iteration: np.uint64) -> np.uint64:
    return mix64(seed ^ mix64(iteration * _GOLDEN + np.uint64(1)))


def iteration_key(seed: int, iteration: int) -> np.uint64:
    """The generator key of iteration ``iteration`` of a controller seeded with ``seed``
    (both taken modulo 2^64)."""
    # numba returns a Python int; the kernels want it typed as uint64 again.
    return np.uint64(_iteration_key(np.uint64(seed & _MASK64), np.uint64(iteration & _MASK64)))


@_jit
def _gaussian_pairs(key, first, count, cos_out, sin_out, bits, low_bits, expo):
    """Fill ``cos_out[:count]``, ``sin_out[:count]`` with the pairs ``first .. first + count``.

    ``bits``, ``low_bits`` (uint32) and ``expo`` (float32) are scratch of at least ``count``.
    Written as separate simple loops so that each one vectorises.
    """
    as_float = bits.view(np.float32)
    for b in range(count):
        z = mix64(key + (first + np.uint64(b)) * _GOLDEN)
        # u1 = (k + 1/2) 2^-24 in (0, 1); k + 1/2 is stored as a float to read its exponent.
        as_float[b] = _f32(np.uint32(z >> np.uint64(40))) + _f32(0.5)
        low_bits[b] = np.uint32(z & _LOW32)
    for b in range(count):
        word = bits[b]
        expo[b] = _f32(np.int32(word >> np.uint32(23)) - 127)
        bits[b] = (word & _MANTISSA) | _ONE_BITS  # the mantissa, as a float in [1, 2)
    for b in range(count):
        mant = as_float[b]
        big = _f32(mant > _f32(1.4142135))
        mant = mant * (_f32(1.0) - _f32(0.5) * big)
        t = (mant - _f32(1.0)) / (mant + _f32(1.0))
        t2 = t * t
        log_mant = (
            _f32(2.0)
            * t
            * (
                _f32(1.0)
                + t2 * (_f32(1 / 3) + t2 * (_f32(1 / 5) + t2 * (_f32(1 / 7) + t2 * _f32(1 / 9))))
            )
        )
        log_u = log_mant + (expo[b] + big - _f32(24.0)) * _f32(_LN2)
        radius = np.sqrt(_f32(-2.0) * log_u)
        word = low_bits[b]
        # Angle: a in [0, pi/2) from 22 bits; two more bits pick the quadrant by signs.
        a = _f32(word >> np.uint32(10)) * _f32(math.pi / 2 / 4194304.0)
        a2 = a * a
        sin_a = a * (
            _f32(1.0)
            - a2
            * (
                _f32(1 / 6)
                - a2
                * (
                    _f32(1 / 120)
                    - a2 * (_f32(1 / 5040) - a2 * (_f32(1 / 362880) - a2 * _f32(1 / 39916800)))
                )
            )
        )
        cos_a = _f32(1.0) - a2 * (
            _f32(0.5)
            - a2
            * (
                _f32(1 / 24)
                - a2
                * (
                    _f32(1 / 720)
                    - a2 * (_f32(1 / 40320) - a2 * (_f32(1 / 3628800) - a2 * _f32(1 / 479001600)))
                )
            )
        )
        sign_c = _f32(1.0) - _f32(2.0) * _f32(word & np.uint32(1))
        sign_s = _f32(1.0) - _f32(2.0) * _f32((word >> np.uint32(1)) & np.uint32(1))
        cos_out[b] = sign_c * radius * cos_a
        sin_out[b] = sign_s * radius * sin_a


@_jit
def _exp_inplace(values, count, bits):
    """``values[:count] = exp(values[:count])`` in float32 (relative error < 2e-7); ``bits``
    (uint32) is scratch. Arguments beyond +-87 saturate at float32's range."""
    scale = bits.view(np.float32)
    for b in range(count):
        y = min(max(values[b] * _f32(_LOG2E), _f32(-126.0)), _f32(126.0))
        n = np.floor(y + _f32(0.5))
        f = (y - n) * _f32(_LN2)  # exp(f), |f| <= ln2 / 2
        values[b] = _f32(1.0) + f * (
            _f32(1.0)
            + f
            * (
                _f32(1 / 2)
                + f
                * (
                    _f32(1 / 6)
                    + f
                    * (
                        _f32(1 / 24)
                        + f * (_f32(1 / 120) + f * (_f32(1 / 720) + f * _f32(1 / 5040)))
                    )
                )
            )
        )
        bits[b] = np.uint32(np.int32(n) + 127) << np.uint32(23)
    for b in range(count):
        values[b] *= scale[b]


@_jit
def _scratch(block):
    """Per-task buffers of :func:`_standard_rows`: ``(z_cos, z_sin, bits, low_bits, expo)``."""
    return (
        np.empty(block, np.float32),
        np.empty(block, np.float32),
        np.empty(block, np.uint32),
        np.empty(block, np.uint32),
        np.empty(block, np.float32),
    )


@_jit
def _standard_rows(key, q, num_samples, first, count, nln, mu_ln, std_ln, scratch):
    """Unscaled noise of samples ``first .. first + count`` into ``scratch[0]`` (and
    ``scratch[1]``): NLN, row ``q``: ``z_n exp(mu_ln + std_ln z_ln)``; Gaussian, rows ``2q`` and
    ``2q + 1``: the two halves of the Box-Muller pairs."""
    z_cos, z_sin, bits, low_bits, expo = scratch
    pair = np.uint64(q) * np.uint64(num_samples) + np.uint64(first)
    _gaussian_pairs(key, pair, count, z_cos, z_sin, bits, low_bits, expo)
    if nln:
        j = q % mu_ln.shape[0]
        mu, sl = _f32(mu_ln[j]), _f32(std_ln[j])
        for b in range(count):
            z_sin[b] = mu + sl * z_sin[b]
        _exp_inplace(z_sin, count, bits)
        for b in range(count):
            z_cos[b] *= z_sin[b]


@_jit
def _perturb_row(z, row, first, count, nominal, std, low, high, r_diag, r_quad, clip, e_out,
                 v_out, acc):  # fmt: skip
    """Row ``row`` of the flattened ``(N, m)`` for samples ``first .. first + count``:
    ``e = std z``, ``v = clamp(U + e)``, ``e = v - U`` when clipping, control cost into ``acc``."""
    j = row % std.shape[0]
    u = nominal[row]
    s, lo, hi = std[j], low[j], high[j]
    rq, ru = r_quad[j], r_diag[j] * u
    e_row = e_out[row, first : first + count]
    v_row = v_out[row, first : first + count]
    for b in range(count):
        d = s * z[b]
        v = min(max(u + d, lo), hi)
        if clip:
            d = v - u
        e_row[b] = d
        v_row[b] = v
        acc[b] += (rq * d + ru) * d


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
        scratch = _scratch(block)
        acc = np.zeros(block, e_out.dtype)
        for q in range((rows + step - 1) // step):
            _standard_rows(key, q, num_samples, first, count, nln, mu_ln, std_ln, scratch)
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
    cost; weights below ``exp(-708)`` before normalising are 0); returns ``(ess, index of the
    best sample)``. Strict IEEE arithmetic here: the NaN handling is the point."""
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
        # Below exp(-708) a weight is subnormal: worth nothing next to the best one's 1, and
        # subnormal arithmetic would make the update ~10x slower.
        out[i] = math.exp(exponent) if exponent > -708.0 else 0.0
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
