"""``sin`` and ``cos`` for lane kernels: float64 polynomials (Cody-Waite reduction to
``|r| <= pi/4``, then Taylor series to the 13th and 14th power) that numba inlines, so that a
loop over lanes can vectorise, where a call of libm's keeps it scalar (this numba has no SVML).
Within 5e-14 of ``math``'s for ``|x| <= 1e3`` rad, 1e-16 near 0.

Use them in the lane loops of a task's kernels (:mod:`logmppi_gym.agents.fused`), or pass the
module as the ``xp`` of a model written against ``xp.sin`` and ``xp.cos`` (numba resolves a
module's attributes when it compiles), as the cartpole kernels do.

This module depends on neither ``envs`` nor ``agents``: both use it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from logmppi_gym.numba_cache import follow_sources

# Inlined by numba itself: left to LLVM, a call stays a call and the lane loop scalar.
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
def sin(x: float) -> float:
    """``sin x``, within 5e-14 of ``math.sin`` for ``|x| <= 1e3`` (1e-16 near 0)."""
    q, s, c = _quadrant_sin_cos(x)
    odd = q - 2.0 * np.floor(q * 0.5)  # 1.0 in quadrants 1 and 3
    value = odd * c + (1.0 - odd) * s
    return value * (1.0 - 2.0 * np.floor(q * 0.5))


@_inline
def cos(x: float) -> float:
    """``cos x``, within 5e-14 of ``math.cos`` for ``|x| <= 1e3`` (1e-16 near 0)."""
    q, s, c = _quadrant_sin_cos(x)
    odd = q - 2.0 * np.floor(q * 0.5)
    value = odd * s + (1.0 - odd) * c
    return value * (1.0 - 2.0 * np.floor((q + 1.0) * 0.5 - 2.0 * np.floor((q + 1.0) * 0.25)))


follow_sources(__name__)
