"""Temporally correlated noise: white noise through a recursive filter along the horizon, or a
few knots interpolated over it (:func:`knot_matrix`).

A sampler that correlates its noise over time (coloured ``1/f^beta`` noise, AR(1) /
Ornstein-Uhlenbeck noise) draws the same white standard normals ``z_t`` as the Gaussian one and
passes each sample's sequence, channel by channel, through ``K`` first-order sections in a
cascade. Section ``i`` (transposed direct form II, one state ``s_i`` per lane):

    y_t = x_t + s_i,    s_i <- a_i y_t - b_i x_t,

that is ``y_t = a_i y_{t-1} + x_t - b_i x_{t-1}``, a pole at ``a_i`` and a zero at ``b_i``; the
first section's input is ``z_t``, the last one's output times ``gain`` is the noise (unit
variance). The filter starts in its stationary state, drawn from ``K`` further normals
(``start @ w``, ``start`` the Cholesky factor of the states' stationary covariance), so every
step of the horizon has the same variance. It costs three flops per section and element and
keeps ``K`` numbers per sample and channel, which is what lets the fused driver shape its noise
row by row without an ``(M, N, m)`` array.

Coloured noise (Kasdin 1995; pink noise for exploration, Eberhard et al., ICLR 2023): a power
spectral density ``S(f) ~ f^-beta`` between the horizon's lowest frequency ``1/N`` and a
quarter of the sampling rate is made of interleaved real poles and zeros, log-spaced (the
pole-zero approximation of a fractional integrator, as Keshner 1982 describes it): each pole
turns the slope down by 2 until its zero turns it back, so a zero ``r^(gamma/2)`` above its pole
in a ladder of ratio ``r`` gives a mean slope of ``-gamma``. The ladder runs from half the
lowest frequency to the sampling rate, two sections per decade; ``gamma`` is solved for so that
the least-squares slope of ``log S`` over ``log f`` on the horizon's frequencies up to 1/4 is
``-beta`` exactly. Above 1/4 every such filter flattens (a real filter's spectrum has zero
slope at the Nyquist frequency): the FFT generators (``colorednoise``, MPPI-Generic) keep the
slope there, at the price of the whole sequence at once.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.optimize

# Sections per decade of the coloured ladder: at 2 the log-spectrum stays within 0.09 of its
# line on the fitted band for beta <= 2 and horizons of 250-500 steps, a ripple that 3 or 4 a
# decade do not lower (docs/samplers.md).
SECTIONS_PER_DECADE = 2
# The fitted band's top [cycles per step]: above it the recursive spectrum flattens.
FITTED_BAND_TOP = 0.25


class RecursiveNoiseFilter(NamedTuple):
    """The sections of each channel's filter (channels with fewer sections padded with
    ``a = b = 0``, which pass their input through).

    Shapes: ``poles``, ``zeros`` ``(m, K)``; ``gain`` ``(m,)``; ``start`` ``(m, K, K)``, lower
    triangular, float64.
    """

    poles: np.ndarray
    zeros: np.ndarray
    gain: np.ndarray
    start: np.ndarray

    @property
    def sections(self) -> int:
        """``K``, the sections per channel."""
        return self.poles.shape[1]

    def apply(self, white: np.ndarray, start_normals: np.ndarray) -> np.ndarray:
        """The filtered noise ``(N, m, M)`` of white normals ``white`` ``(N, m, M)`` from the
        stationary start drawn by ``start_normals`` ``(m, K, M)`` (float64; the reference the
        kernels and the torch path are tested against)."""
        white = np.asarray(white, dtype=np.float64)
        state = np.einsum("jkl,jlb->jkb", self.start, start_normals)
        out = np.empty_like(white)
        for t in range(white.shape[0]):
            x = white[t]
            for i in range(self.sections):
                y = x + state[:, i]
                state[:, i] = self.poles[:, i, None] * y - self.zeros[:, i, None] * x
                x = y
            out[t] = self.gain[:, None] * x
        return out

    def spectrum(self, frequencies: np.ndarray) -> np.ndarray:
        """``(m, F)`` the power spectral density of each channel's output at ``frequencies``
        ``(F,)`` [cycles per step] (unit-variance white input, times ``gain^2``)."""
        z = np.exp(-2j * np.pi * np.asarray(frequencies, dtype=np.float64))
        h = np.ones((self.poles.shape[0], z.size), complex)
        for i in range(self.sections):
            h *= (1 - self.zeros[:, i, None] * z) / (1 - self.poles[:, i, None] * z)
        return (self.gain[:, None] ** 2) * np.abs(h) ** 2


def _stationary(poles: np.ndarray, zeros: np.ndarray) -> tuple[float, np.ndarray]:
    """The output variance of one channel's sections from a unit white input at stationarity,
    and the Cholesky factor of the states' stationary covariance."""
    k = poles.size
    if k == 0:
        return 1.0, np.zeros((0, 0))

    def step(state: np.ndarray, x: float) -> tuple[np.ndarray, float]:
        state = state.copy()
        for i in range(k):
            y = x + state[i]
            state[i] = poles[i] * y - zeros[i] * x
            x = y
        return state, x

    # The state-space form s' = A s + B z, y = C s + D z, read off the sections.
    a, c = np.zeros((k, k)), np.zeros(k)
    for i in range(k):
        a[:, i], c[i] = step(np.eye(k)[i], 0.0)
    b, d = step(np.zeros(k), 1.0)
    cov = scipy.linalg.solve_discrete_lyapunov(a, np.outer(b, b))
    cov = 0.5 * (cov + cov.T)
    variance = float(c @ cov @ c + d * d)
    # A pole-zero pair that cancels leaves a direction of no variance: keep the factor real.
    values, vectors = np.linalg.eigh(cov)
    root = vectors * np.sqrt(np.clip(values, 0.0, None))
    factor = np.linalg.qr(root.T, mode="r")
    factor = factor.T * np.sign(np.diag(factor) + (np.diag(factor) == 0))
    return variance, factor


def _build(poles: list[np.ndarray], zeros: list[np.ndarray]) -> RecursiveNoiseFilter:
    k = max(p.size for p in poles)
    m = len(poles)
    a, b = np.zeros((m, k)), np.zeros((m, k))
    gain, start = np.ones(m), np.zeros((m, k, k))
    for j, (p, q) in enumerate(zip(poles, zeros, strict=True)):
        a[j, : p.size], b[j, : q.size] = p, q
        variance, factor = _stationary(p, q)
        gain[j] = 1.0 / math.sqrt(variance)
        start[j, : p.size, : p.size] = factor
    return RecursiveNoiseFilter(a, b, gain, start)


def _ladder(beta: float, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """The poles and zeros of the coloured ladder for exponent ``beta`` in ``(0, 2]``."""
    low, high = 0.5 / horizon, 1.0
    count = max(1, math.ceil(SECTIONS_PER_DECADE * math.log10(high / low)))
    ratio = (high / low) ** (1.0 / count)
    pole_f = low * ratio ** np.arange(count)
    fitted = np.arange(1, horizon // 2 + 1) / horizon
    fitted = np.log(fitted[fitted <= FITTED_BAND_TOP])

    def slope(gamma: float) -> float:
        zeros = np.exp(-2 * np.pi * pole_f * ratio ** (gamma / 2))
        z = np.exp(-2j * np.pi * np.exp(fitted))
        h = np.ones(z.size, complex)
        for p, q in zip(np.exp(-2 * np.pi * pole_f), zeros, strict=True):
            h *= (1 - q * z) / (1 - p * z)
        return float(np.polyfit(fitted, np.log(np.abs(h) ** 2), 1)[0])

    gamma = scipy.optimize.brentq(lambda g: slope(g) + beta, 0.0, 4.0, xtol=1e-10)
    return np.exp(-2 * np.pi * pole_f), np.exp(-2 * np.pi * pole_f * ratio ** (gamma / 2))


def coloured_filter(beta: np.ndarray, horizon: int) -> RecursiveNoiseFilter:
    """The filter of coloured noise with spectrum ``~ f^-beta[j]`` on channel ``j`` over a
    horizon of ``horizon`` steps; ``beta`` ``(m,)`` in ``[0, 2]`` (0: white, 1: pink, 2: red)."""
    beta = np.asarray(beta, dtype=np.float64).reshape(-1)
    if not np.all((beta >= 0) & (beta <= 2)):
        raise ValueError(f"noise_beta must be in [0, 2] per channel, got {beta.tolist()}")
    if horizon < 4:
        raise ValueError(f"coloured noise needs a horizon of at least 4 steps, got {horizon}")
    ladders = [_ladder(float(b), horizon) if b > 0 else (np.zeros(0), np.zeros(0)) for b in beta]
    return _build([p for p, _ in ladders], [q for _, q in ladders])


def ar1_filter(correlation: np.ndarray) -> RecursiveNoiseFilter:
    """The filter of AR(1) noise ``x_t = c x_{t-1} + sqrt(1 - c^2) z_t`` with correlation
    ``c[j]`` ``(m,)`` in ``[0, 1)`` from one step to the next on channel ``j`` (the
    Ornstein-Uhlenbeck process sampled every ``dt``: ``c = exp(-dt / tau)``)."""
    c = np.asarray(correlation, dtype=np.float64).reshape(-1)
    if not np.all((c >= 0) & (c < 1)):
        raise ValueError(f"the step correlation must be in [0, 1) per channel, got {c.tolist()}")
    return _build([np.array([v]) for v in c], [np.zeros(1) for _ in c])


KNOT_INTERPOLATIONS = ("linear", "cubic")


class KnotInterpolation(NamedTuple):
    """Noise drawn at a few knots and interpolated over the horizon: ``matrix`` ``(N, K)``
    float64, step ``t``'s noise ``sum_k matrix[t, k] w_k`` of the knots' standard normals
    ``w`` (:func:`knot_matrix`)."""

    matrix: np.ndarray

    @property
    def knots(self) -> int:
        """``K``, the knots per channel."""
        return self.matrix.shape[1]


def knot_matrix(knots: int, horizon: int, interpolation: str = "cubic") -> np.ndarray:
    """``(N, K)``: each step's noise as a combination of ``K = knots`` knot values spread evenly
    over the horizon (the first at step 0, the last at step ``N - 1``), interpolated linearly or
    by Catmull-Rom cubics (``"cubic"``: through the knots, the end knots repeated beyond the
    ends); each row scaled to unit norm, so that every step of noise drawn from independent
    standard normal knots has unit variance (between knots an interpolation of independent
    values has less: ``(1 - f)^2 + f^2`` halfway along a linear piece)."""
    if not (isinstance(knots, int | np.integer) and 2 <= knots <= horizon):
        raise ValueError(f"noise_knots must be an integer in [2, horizon = {horizon}], got "
                         f"{knots!r}")  # fmt: skip
    if interpolation not in KNOT_INTERPOLATIONS:
        raise ValueError(f"noise_interpolation must be one of {KNOT_INTERPOLATIONS}, got "
                         f"{interpolation!r}")  # fmt: skip
    weights = np.zeros((horizon, knots))
    position = np.arange(horizon) * (knots - 1) / max(horizon - 1, 1)
    piece = np.minimum(np.floor(position).astype(np.int64), knots - 2)
    f = position - piece
    if interpolation == "linear":
        taps = ((0, 1.0 - f), (1, f))
    else:
        taps = ((-1, (-f + 2 * f**2 - f**3) / 2), (0, (2 - 5 * f**2 + 3 * f**3) / 2),
                (1, (f + 4 * f**2 - 3 * f**3) / 2), (2, (-(f**2) + f**3) / 2))  # fmt: skip
    rows = np.arange(horizon)
    for offset, w in taps:
        np.add.at(weights, (rows, np.clip(piece + offset, 0, knots - 1)), w)
    return weights / np.linalg.norm(weights, axis=1, keepdims=True)
