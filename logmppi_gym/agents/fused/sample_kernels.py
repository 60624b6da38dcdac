"""numba building blocks of the controller's per-sample work: the counter-based noise, the
perturbation of a block of samples, and a block's share of the weighted update. The controller's
own kernels (:mod:`logmppi_gym.agents.kernels`) and the fused driver
(:mod:`logmppi_gym.agents.fused.template`) are made of them.

Layout: perturbations and controls are ``(N, m, M)`` (horizon, channel, sample), so that the
innermost loops run over samples in SIMD lanes.

Noise. A counter-based generator: the pair of standard normals number ``c`` of an iteration is
Box-Muller of the 64 bits ``splitmix64(key + c * golden)`` (the SplitMix64 stream from ``key``,
Steele et al. 2014), so any sample can be drawn alone and the draws do not depend on the number
of threads or on the blocking. Gaussian noise takes one pair for the rows ``2q`` and ``2q + 1``
of a sample (rows are the flattened ``(N, m)``); NLN takes one pair per element: the cosine half
is the normal factor, the sine half the exponent of the log-normal factor. The log, sine,
cosine and exp are float32 polynomials (errors below 4e-7; the exp's relative error grows by up
to 1.2e-7 per unit of its argument), and the uniforms have 24 and 22 bits, so the normals are cut
off at 5.89 standard deviations (probability 4e-9).

Why numba: its default error model checks every division for zero, which keeps LLVM from
vectorising the loops; ``error_model="numpy"`` lifts that, and then this generator draws normals
several times faster than ``torch.randn`` (docs/lab-notes.md).

The kernels that use these building blocks recompile after an edit here by themselves
(:mod:`logmppi_gym.numba_cache`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np

from logmppi_gym.numba_cache import follow_sources
from logmppi_gym.numba_target import target_has

if TYPE_CHECKING:
    from logmppi_gym.planning import Perturbations

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_LOW32 = np.uint64(0xFFFFFFFF)
_MANTISSA = np.uint32(0x7FFFFF)
_ONE_BITS = np.uint32(0x3F800000)
_MASK64 = (1 << 64) - 1
# The 64-bit multipliers as 32-bit halves, for the vectorised mixing (_mixed_counters).
_MIX1_HI, _MIX1_LO = np.uint32(int(_MIX1) >> 32), np.uint32(int(_MIX1) & 0xFFFFFFFF)
_MIX2_HI, _MIX2_LO = np.uint32(int(_MIX2) >> 32), np.uint32(int(_MIX2) & 0xFFFFFFFF)
_u32 = np.uint32
# AVX-512DQ multiplies 64-bit lanes (vpmullq): there the words are mixed whole
# (:func:`_mixed_words`, 0.41 against 0.59 ns a pair on the AMD EPYC host), elsewhere in 32-bit
# halves (:func:`_mixed_counters`). The same bits either way.
_WHOLE_WORDS = target_has("avx512dq")
_LN2 = math.log(2.0)
_LOG2E = 1.0 / _LN2
# Importance weights exp(-(S - min S) / lambda) at or below exp(WEIGHT_FLOOR) are set to 0: next
# to the best sample's 1 they are below float64's resolution by ~250 orders of magnitude, and
# products of a weight near float64's smallest normal (exp(-708)) with a perturbation are
# subnormal, which is slow: a block's weighted sum (640 samples x 500 rows, one thread) took
# 36 us with no weight in exp(-708 .. -700), 92 us with 8 and 173 us with 31 (log-MPPI's
# spread-out costs put 31 of 2500 samples there in one ClutteredNav iteration; MPPI's none).
WEIGHT_FLOOR = -600.0
_jit = numba.njit(fastmath=True, error_model="numpy", cache=True)
_f32 = np.float32


def mix64(z: int) -> int:
    """The SplitMix64 output function (a bijection of 64-bit words), on Python integers."""
    z = ((z ^ (z >> 30)) * int(_MIX1)) & _MASK64
    z = ((z ^ (z >> 27)) * int(_MIX2)) & _MASK64
    return z ^ (z >> 31)


def iteration_key(seed: int, iteration: int) -> np.uint64:
    """The generator key of iteration ``iteration`` of a controller seeded with ``seed``
    (both taken modulo 2^64): ``mix64(seed ^ mix64(iteration golden + 1))``."""
    mixed = mix64((int(iteration) * int(_GOLDEN) + 1) & _MASK64)
    return np.uint64(mix64((int(seed) & _MASK64) ^ mixed))


@_jit
def _times_halves(hi, lo, m_hi, m_lo):
    """``(hi, lo) * (m_hi, m_lo)`` modulo 2^64, each 64-bit word as two uint32 halves."""
    wide = np.uint64(lo) * np.uint64(m_lo)
    low = _u32(wide & _LOW32)
    high = _u32(_u32(wide >> np.uint64(32)) + _u32(hi * m_lo) + _u32(lo * m_hi))
    return high, low


@_jit
def _mixed_counters(key, first, count, high, low, u1_bits, low_bits):
    """``u1_bits[b]`` (the top 24 bits of ``mix64(key + (first + b) golden)``, plus 1/2, as a
    float32's bits) and ``low_bits[b]`` (its low 32 bits) for ``b < count``; ``high`` and
    ``low`` (uint32) are scratch.

    :func:`mix64` with each word as two uint32 halves, the same bits: x86 has no vector 64 x
    64-bit multiply below AVX-512, and LLVM's emulation of it took a third longer than these
    halves (docs/lab-notes.md). A function of its own: written inside
    :func:`gaussian_pairs`, on views of its scratch, or with the xor-shift as a helper taking
    the shift as an argument, the loop ran slower than the 64-bit one."""
    as_float = u1_bits.view(np.float32)
    for b in range(count):
        z = key + (first + np.uint64(b)) * _GOLDEN
        high[b] = _u32(z >> np.uint64(32))
        low[b] = _u32(z & _LOW32)
    for b in range(count):
        hi, lo = high[b], low[b]
        # z ^= z >> 30; z *= MIX1; z ^= z >> 27; z *= MIX2; z ^= z >> 31
        lo = _u32(lo ^ ((lo >> _u32(30)) | _u32(hi << _u32(2))))
        hi = _u32(hi ^ (hi >> _u32(30)))
        hi, lo = _times_halves(hi, lo, _MIX1_HI, _MIX1_LO)
        lo = _u32(lo ^ ((lo >> _u32(27)) | _u32(hi << _u32(5))))
        hi = _u32(hi ^ (hi >> _u32(27)))
        hi, lo = _times_halves(hi, lo, _MIX2_HI, _MIX2_LO)
        lo = _u32(lo ^ ((lo >> _u32(31)) | _u32(hi << _u32(1))))
        # (The high half's own last xor-shift, hi ^= hi >> 31, changes only its bit 0, which
        # u1 leaves out.)
        # u1 = fl32(k + 1/2) 2^-24 from the top 24 bits k, in (0, 1]: k + 1/2 is stored as a
        # float32 to read its exponent, and from k = 2^23 on it rounds to an even integer
        # (k = 2^24 - 1 gives u1 = 1, a normal of 0).
        as_float[b] = _f32(hi >> _u32(8)) + _f32(0.5)
        low_bits[b] = lo


@_jit
def _mixed_words(key, first, count, u1_bits, low_bits):
    """:func:`_mixed_counters` on whole 64-bit words, for targets with vector 64 x 64-bit
    multiplies (no scratch)."""
    as_float = u1_bits.view(np.float32)
    for b in range(count):
        z = key + (first + np.uint64(b)) * _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * _MIX1
        z = (z ^ (z >> np.uint64(27))) * _MIX2
        z ^= z >> np.uint64(31)
        as_float[b] = _f32(_u32(z >> np.uint64(40))) + _f32(0.5)  # the top 24 bits, as there
        low_bits[b] = _u32(z & _LOW32)


@_jit
def gaussian_pairs(key, first, count, cos_out, sin_out, bits, low_bits, expo):
    """Fill ``cos_out[:count]``, ``sin_out[:count]`` with the pairs ``first .. first + count``.

    ``bits``, ``low_bits`` (uint32) and ``expo`` (float32) are scratch of at least ``count``.
    Written as separate simple loops so that each one vectorises.
    """
    if _WHOLE_WORDS:
        _mixed_words(key, first, count, bits, low_bits)
    else:
        _mixed_counters(key, first, count, cos_out.view(np.uint32), sin_out.view(np.uint32),
                        bits, low_bits)  # fmt: skip
    as_float = bits.view(np.float32)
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
        # (numba shifts a uint32 in 64 bits; narrowed again, the loop skips a widening.)
        a = _f32(_u32(word >> _u32(10))) * _f32(math.pi / 2 / 4194304.0)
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
        sign_s = _f32(1.0) - _f32(2.0) * _f32(_u32(word >> _u32(1)) & _u32(1))
        cos_out[b] = sign_c * radius * cos_a
        sin_out[b] = sign_s * radius * sin_a


@_jit
def _exp_inplace(values, count, bits):
    """``values[:count] = exp(values[:count])`` in float32, to a relative error below
    ``1.3e-7 + 2^-23 |x|`` (the last term from rounding ``log2(e)`` and ``x log2(e)`` to float32);
    from ``|x| >= 126 ln 2`` (87.34) on, the result is ``2^126`` or ``2^-126`` (float32's
    smallest normal). ``bits`` (uint32) is scratch."""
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
def scratch_buffers(block: int) -> tuple[np.ndarray, ...]:
    """Per-task buffers of :func:`standard_rows`: ``(z_cos, z_sin, bits, low_bits, expo)``."""
    return (
        np.empty(block, np.float32),
        np.empty(block, np.float32),
        np.empty(block, np.uint32),
        np.empty(block, np.uint32),
        np.empty(block, np.float32),
    )


@_jit
def standard_rows(key: np.uint64, q: int, num_samples: int, first: int, count: int, nln: bool,
                  mu_ln: np.ndarray, std_ln: np.ndarray, scratch: tuple) -> None:  # fmt: skip
    """Unscaled noise of samples ``first .. first + count`` into ``scratch[0]`` (and
    ``scratch[1]``): NLN, row ``q``: ``z_n exp(mu_ln + std_ln z_ln)``; Gaussian, rows ``2q`` and
    ``2q + 1``: the two halves of the Box-Muller pairs."""
    z_cos, z_sin, bits, low_bits, expo = scratch
    pair = np.uint64(q) * np.uint64(num_samples) + np.uint64(first)
    gaussian_pairs(key, pair, count, z_cos, z_sin, bits, low_bits, expo)
    if nln:
        j = q % mu_ln.shape[0]
        times_lognormal(z_cos, z_sin, mu_ln[j], std_ln[j], count, bits)


@_jit
def lognormal_factors(z_ln: np.ndarray, mu: float, sl: float, count: int,
                      bits: np.ndarray) -> None:  # fmt: skip
    """``z_ln[:count] = exp(mu + sl z_ln[:count])``: NLN's log-normal factors from their
    exponents' standard normals, in place (``bits`` (uint32) is scratch)."""
    mu, sl = _f32(mu), _f32(sl)
    for b in range(count):
        z_ln[b] = mu + sl * z_ln[b]
    _exp_inplace(z_ln, count, bits)


@_jit
def times_lognormal(z: np.ndarray, z_ln: np.ndarray, mu: float, sl: float, count: int,
                    bits: np.ndarray) -> None:  # fmt: skip
    """``z[:count] *= exp(mu + sl z_ln[:count])``, NLN's log-normal factor (``z_ln`` is
    overwritten with it; :func:`lognormal_factors`)."""
    lognormal_factors(z_ln, mu, sl, count, bits)
    for b in range(count):
        z[b] *= z_ln[b]


@_jit
def draw_latent(key: np.uint64, first_row: int, num_samples: int, first: int, count: int,
                nln: bool, out: np.ndarray, scratch: tuple) -> None:  # fmt: skip
    """Standard normals of samples ``first .. first + count`` into ``out`` ``(m, L, >= count)``:
    ``out[j, l]`` is row ``first_row + l m + j``, drawn as the sampler draws its rows: the
    Gaussian pairs' halves (``nln`` false), or NLN's pair per row, its cosine half. The noise
    filter's start (the rows after the horizon's) and the knots (from row 0) are drawn so."""
    dim, latent = out.shape[0], out.shape[1]
    z_cos, z_sin, bits, low_bits, expo = scratch
    for l in range(latent):  # noqa: E741  (the latent index, as in the formulas)
        for j in range(dim):
            row = first_row + l * dim + j
            q = row if nln else row // 2
            pair = np.uint64(q) * np.uint64(num_samples) + np.uint64(first)
            gaussian_pairs(key, pair, count, z_cos, z_sin, bits, low_bits, expo)
            w = z_sin if not nln and row % 2 == 1 else z_cos
            target = out[j, l]
            for b in range(count):
                target[b] = w[b]


@_jit
def filter_start(key: np.uint64, horizon_rows: int, num_samples: int, first: int, count: int,
                 nln: bool, start: np.ndarray, state: np.ndarray,
                 scratch: tuple) -> None:  # fmt: skip
    """The noise filter's stationary start for samples ``first .. first + count`` into
    ``state`` ``(m, K, >= count)``: ``state[j, k] = sum_l start[j, k, l] w_l`` with ``w_l`` the
    standard normal of row ``horizon_rows + l m + j`` (the rows after the horizon's;
    :func:`draw_latent`; :mod:`logmppi_gym.agents.noise_filters`)."""
    dim, sections = start.shape[0], start.shape[1]
    w = np.empty((dim, sections, count), state.dtype)
    draw_latent(key, horizon_rows, num_samples, first, count, nln, w, scratch)
    for j in range(dim):
        for k in range(sections):
            s = state[j, k]
            for b in range(count):
                s[b] = 0.0
            for l in range(k + 1):  # noqa: E741
                c = start[j, k, l]
                wl = w[j, l]
                for b in range(count):
                    s[b] += c * wl[b]


@_jit
def shape_start(key: np.uint64, horizon_rows: int, num_samples: int, first: int, count: int,
                nln: bool, start: np.ndarray, filter_state: np.ndarray, knots: np.ndarray,
                scratch: tuple) -> None:  # fmt: skip
    """What a block of shaped noise draws before its first row: the noise filter's stationary
    start into ``filter_state`` (``start`` of ``K > 0`` sections, :func:`filter_start`) or the
    knots' normals into ``knots`` (``(m, K, >= count)`` with ``K > 0``, from row 0)."""
    if start.shape[1] > 0:
        filter_start(key, horizon_rows, num_samples, first, count, nln, start, filter_state,
                     scratch)  # fmt: skip
    if knots.shape[1] > 0:
        draw_latent(key, 0, num_samples, first, count, False, knots, scratch)


@_jit
def filtered_nln_row(key: np.uint64, row: int, num_samples: int, first: int, count: int,
                     mu_ln: np.ndarray, std_ln: np.ndarray, poles: np.ndarray,
                     zeros: np.ndarray, gain: np.ndarray, state: np.ndarray, scratch: tuple,
                     out: np.ndarray) -> None:  # fmt: skip
    """Row ``row``'s unscaled noise of a filtered NLN sampler into ``out[:count]``: its pair
    per row, the normal half through the filter (``state`` advances), times the log-normal
    factor of the other half."""
    z_cos, z_sin, bits, low_bits, expo = scratch
    j = row % mu_ln.shape[0]
    pair = np.uint64(row) * np.uint64(num_samples) + np.uint64(first)
    gaussian_pairs(key, pair, count, z_cos, z_sin, bits, low_bits, expo)
    filter_lanes(z_cos, j, poles, zeros, gain, state, count, out)
    times_lognormal(out, z_sin, mu_ln[j], std_ln[j], count, bits)


@_jit
def knot_lanes(knots: np.ndarray, j: int, weights: np.ndarray, count: int,
               out: np.ndarray) -> None:  # fmt: skip
    """``out[:count] = sum_k weights[k] knots[j, k]``: one step of channel ``j``'s noise from
    its knots ``knots`` ``(m, K, >= count)`` (a row of the knot matrix)."""
    for b in range(count):
        out[b] = 0.0
    for k in range(weights.shape[0]):
        w = weights[k]
        if w != 0.0:
            kn = knots[j, k]
            for b in range(count):
                out[b] += w * kn[b]


@_jit
def filter_lanes(z: np.ndarray, j: int, poles: np.ndarray, zeros: np.ndarray, gain: np.ndarray,
                 state: np.ndarray, count: int, out: np.ndarray) -> None:  # fmt: skip
    """``out[:count]``: the white ``z`` of channel ``j`` through its sections, one step (``y =
    x + s_i``, ``s_i = a_i y - b_i x``), times its gain; ``state`` ``(m, K, >= count)``
    advances."""
    for b in range(count):
        out[b] = z[b]
    for i in range(poles.shape[1]):
        a, q = poles[j, i], zeros[j, i]
        s = state[j, i]
        for b in range(count):
            x = out[b]
            y = x + s[b]
            s[b] = a * y - q * x
            out[b] = y
    g = gain[j]
    for b in range(count):
        out[b] *= g


@_jit
def perturb_lanes(z: np.ndarray, row: int, first: int, count: int, nominal: np.ndarray,
                  std: np.ndarray, low: np.ndarray, high: np.ndarray, fold_low: np.ndarray,
                  fold_high: np.ndarray, r_diag: np.ndarray, r_quad: np.ndarray, clip: bool,
                  noise_free: bool, e_row: np.ndarray, v_row: np.ndarray,
                  acc: np.ndarray) -> None:  # fmt: skip
    """Row ``row`` of the flattened ``(N, m)`` for samples ``first .. first + count`` from their
    noise ``z``: ``e = std z``, ``v = U + e`` with a ``v`` above ``high`` set to ``fold_high``
    and one below ``low`` to ``fold_low`` (the bounds themselves: clamping), ``e = v - U`` when
    clipping, into ``e_row`` and ``v_row`` ``(>= count,)``, and the control cost
    ``(r_quad e + R U) e`` added into ``acc``. With ``noise_free``, sample 0 (when in range)
    gets no noise."""
    j = row % std.shape[0]
    u = nominal[row]
    s, lo, hi, flo, fhi = std[j], low[j], high[j], fold_low[j], fold_high[j]
    rq, ru = r_quad[j], r_diag[j] * u
    if noise_free and first == 0:
        z[0] = 0.0  # then v = bound(U), and e = bound(U) - U when clipping, else 0
    for b in range(count):
        d = s * z[b]
        v = u + d
        v = fhi if v > hi else (flo if v < lo else v)
        if clip:
            d = v - u
        e_row[b] = d
        v_row[b] = v
        acc[b] += (rq * d + ru) * d


@_jit
def noise_free_sample(nominal: np.ndarray, low: np.ndarray, high: np.ndarray,
                      fold_low: np.ndarray, fold_high: np.ndarray, r_diag: np.ndarray,
                      r_quad: np.ndarray, clip: bool, e_out: np.ndarray, v_out: np.ndarray,
                      column: int, acc: np.ndarray) -> None:  # fmt: skip
    """Sample 0 without noise, in column ``column`` of ``e_out`` and ``v_out``: ``e = 0``
    (``bound(U) - U`` when clipping), ``v = bound(U)``, its control cost, summed in float64,
    into ``acc[0]``."""
    rows, dim = e_out.shape[0], r_diag.shape[0]
    total = 0.0
    for row in range(rows):
        j = row % dim
        u = nominal[row]
        v = fold_high[j] if u > high[j] else (fold_low[j] if u < low[j] else u)
        d = v - u if clip else u - u
        e_out[row, column] = d
        v_out[row, column] = v
        total += (r_quad[j] * d + r_diag[j] * u) * d
    acc[0] = total


@_jit
def perturb_block(key: np.uint64, nominal: np.ndarray, nln: bool, std: np.ndarray,
                  mu_ln: np.ndarray, std_ln: np.ndarray, low: np.ndarray, high: np.ndarray,
                  fold_low: np.ndarray, fold_high: np.ndarray, r_diag: np.ndarray,
                  r_quad: np.ndarray, clip: bool, noise_free: bool,
                  num_samples: int, first: int, count: int, scratch: tuple, e_out: np.ndarray,
                  v_out: np.ndarray, column: int, acc: np.ndarray) -> None:  # fmt: skip
    """Draw and apply all rows of samples ``first .. first + count``, the recipe's fields first
    (:class:`logmppi_gym.planning.Perturbations`): perturbations into ``e_out`` and controls
    into ``v_out`` (``(N m, .)``, columns ``column .. column + count``; slices of whole rows
    keep numba's contiguous layout, which a block of columns would not), control costs into
    ``acc`` (:func:`perturb_lanes`). With ``noise_free``, sample 0 (when in the block) gets
    ``e = 0`` (``clamp(U) - U`` when clipping), its cost summed in float64."""
    rows = e_out.shape[0]
    step = 1 if nln else 2
    last = column + count
    for q in range((rows + step - 1) // step):
        standard_rows(key, q, num_samples, first, count, nln, mu_ln, std_ln, scratch)
        row = q if nln else 2 * q
        perturb_lanes(scratch[0], row, first, count, nominal, std, low, high, fold_low,
                      fold_high, r_diag, r_quad, clip, False, e_out[row, column:last],
                      v_out[row, column:last], acc)  # fmt: skip
        if not nln and row + 1 < rows:
            perturb_lanes(scratch[1], row + 1, first, count, nominal, std, low, high,
                          fold_low, fold_high, r_diag, r_quad, clip, False, e_out[row +
                          1, column:last], v_out[row + 1, column:last], acc)  # fmt: skip
    if noise_free and first == 0:
        noise_free_sample(nominal, low, high, fold_low, fold_high, r_diag, r_quad, clip,
                          e_out, v_out, column, acc)  # fmt: skip


@_jit
def perturb_shaped_block(p: Perturbations, num_samples: int, first: int, count: int,
                         scratch: tuple, e_out: np.ndarray, v_out: np.ndarray, column: int,
                         acc: np.ndarray) -> None:  # fmt: skip
    """:func:`perturb_block` for a recipe whose noise has a shape over the horizon: a noise
    filter (``p.poles`` of ``K > 0`` sections; each row's white noise through it, the NLN
    product's normal factor only, from the filter's stationary start) or knots
    (``p.knot_matrix`` of ``K > 0`` knots; each step a combination of the knots' normals)."""
    key, nominal, nln, std = p.key, p.nominal, p.nln, p.std
    mu_ln, std_ln, low, high = p.mu_ln, p.std_ln, p.low, p.high
    fold_low, fold_high, r_diag, r_quad = p.fold_low, p.fold_high, p.r_diag, p.r_quad
    poles, zeros, gain, start = p.poles, p.zeros, p.gain, p.start
    knot_matrix = p.knot_matrix
    clip, noise_free = p.clip, p.noise_free
    rows, dim = e_out.shape[0], std.shape[0]
    z_cos, z_sin = scratch[0], scratch[1]
    state = np.empty((dim, poles.shape[1], count), e_out.dtype)
    knots = np.empty((dim, knot_matrix.shape[1], count), e_out.dtype)
    shape_start(key, rows, num_samples, first, count, nln, start, state, knots, scratch)
    shaped = np.empty(count, e_out.dtype)
    last = column + count
    for row in range(rows):
        j = row % dim
        if knot_matrix.shape[1] > 0:
            knot_lanes(knots, j, knot_matrix[row // dim], count, shaped)
        elif nln:
            filtered_nln_row(key, row, num_samples, first, count, mu_ln, std_ln, poles, zeros,
                             gain, state, scratch, shaped)  # fmt: skip
        else:
            if row % 2 == 0:
                standard_rows(key, row // 2, num_samples, first, count, False, mu_ln, std_ln,
                              scratch)  # fmt: skip
            filter_lanes(z_cos if row % 2 == 0 else z_sin, j, poles, zeros, gain, state, count,
                         shaped)  # fmt: skip
        perturb_lanes(shaped, row, first, count, nominal, std, low, high, fold_low, fold_high,
                      r_diag, r_quad, clip, False, e_out[row, column:last],
                      v_out[row, column:last], acc)  # fmt: skip
    if noise_free and first == 0:
        noise_free_sample(nominal, low, high, fold_low, fold_high, r_diag, r_quad, clip,
                          e_out, v_out, column, acc)  # fmt: skip


@numba.njit(fastmath=False, cache=True)
def block_update(costs: np.ndarray, e_block: np.ndarray, count: int, lambda_: float, index: int,
                 shifts: np.ndarray, norms: np.ndarray, sums: np.ndarray) -> None:  # fmt: skip
    """Block ``index``'s share of the update, from its ``count`` total costs ``costs`` and
    perturbations ``e_block`` ``(R, >= count)``: ``shifts[index]`` its lowest cost,
    ``norms[index] = sum_b w_b`` and ``sums[index, r] = sum_b w_b e_block[r, b]`` with
    ``w_b = exp(-(S_b - shift) / lambda)``, costs and weights as in
    :func:`~logmppi_gym.agents.kernels.importance_weights_into` (NaN and +inf count as the
    largest finite cost; weights at or below ``exp(WEIGHT_FLOOR)`` are 0). Strict IEEE here, for
    the NaNs; so the weights and their norm are those of the formula evaluated in sample order,
    to the bit (the weighted rows are summed in any order)."""
    big = np.finfo(np.float64).max
    weights = np.empty(count, np.float64)
    lowest = big
    for b in range(count):
        c = np.float64(costs[b])
        if not c <= big:
            c = big
        elif c < -big:
            c = -big
        weights[b] = c
        lowest = min(lowest, c)
    total = 0.0
    for b in range(count):
        exponent = -(weights[b] - lowest) / lambda_
        weights[b] = math.exp(exponent) if exponent > WEIGHT_FLOOR else 0.0
        total += weights[b]
    shifts[index] = lowest
    norms[index] = total
    _weighted_rows(e_block, weights, count, sums[index])


@_jit
def _weighted_rows(rows, weights, count, out):
    """``out[r] = sum_b weights[b] rows[r, b]`` over ``b < count``, in float64 (fastmath: the
    sum may be reordered, which lets it vectorise)."""
    for r in range(rows.shape[0]):
        row = rows[r]
        acc = 0.0
        for b in range(count):
            acc += weights[b] * row[b]
        out[r] = acc


@_jit  # the flags of the passes it repeats: fastmath contracts u + s z into one FMA
def sample_controls(p: Perturbations, num_samples: int, samples: np.ndarray,
                    v_out: np.ndarray) -> None:  # fmt: skip
    """The controls ``v_out`` ``(K, N * m)`` of the samples ``samples`` ``(K,)`` of an
    iteration of ``num_samples`` samples drawn by the recipe ``p``
    (:class:`logmppi_gym.planning.Perturbations`), drawn again: the values the pass over all
    samples gave them, to the last bit or two (the fused driver keeps no controls). The
    samples may come in any order and repeat; runs of ascending consecutive sample numbers are
    drawn together, in lanes."""
    key, nominal, nln, std = p.key, p.nominal, p.nln, p.std
    mu_ln, std_ln, low, high = p.mu_ln, p.std_ln, p.low, p.high
    fold_low, fold_high, r_diag, r_quad = p.fold_low, p.fold_high, p.r_diag, p.r_quad
    clip, noise_free = p.clip, p.noise_free
    rows = v_out.shape[1]
    count = samples.shape[0]
    start = 0
    while start < count:
        stop = start + 1
        while stop < count and samples[stop] == samples[stop - 1] + 1:
            stop += 1
        run = stop - start
        e = np.empty((rows, run), v_out.dtype)
        v = np.empty((rows, run), v_out.dtype)
        if p.poles.shape[1] > 0 or p.knot_matrix.shape[1] > 0:
            perturb_shaped_block(p, num_samples, samples[start], run, scratch_buffers(run), e,
                                 v, 0, np.zeros(run, v_out.dtype))  # fmt: skip
        else:
            perturb_block(key, nominal, nln, std, mu_ln, std_ln, low, high, fold_low,
                          fold_high, r_diag, r_quad, clip, noise_free, num_samples,
                          samples[start], run, scratch_buffers(run), e, v, 0, np.zeros(run,
                          v_out.dtype))  # fmt: skip
        for b in range(run):
            v_out[start + b] = v[:, b]
        start = stop


follow_sources(__name__)
