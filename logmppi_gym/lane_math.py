"""``sin`` and ``cos`` for lane kernels, in the argument's precision: polynomials (Cody-Waite
reduction to ``|r| <= pi/4``, then Taylor series) that numba inlines, so that a loop over lanes
can vectorise, where a call of libm's keeps it scalar (this numba has no SVML).

- float32 argument: computed in float32 (series to the 9th and 10th power), so that a float32
  loop stays float32 and twice as wide; within 1.5e-7 of ``math``'s for ``|x| <= 1e4`` rad.
- any other real: float64 (to the 13th and 14th power); within 5e-14 for ``|x| <= 1e3`` rad,
  1e-16 near 0.

Use them in the lane loops of a task's kernels (:mod:`logmppi_gym.agents.fused`), or pass the
module as the ``xp`` of a model written against ``xp.sin`` and ``xp.cos`` (numba resolves a
module's attributes when it compiles), as the cartpole kernels do. Called from Python they
compute the same polynomials.

This module depends on neither ``envs`` nor ``agents``: both use it.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types
from numba.extending import overload

from logmppi_gym.numba_cache import follow_sources

# Inlined by numba itself: left to LLVM, a call stays a call and the lane loop scalar.
_inline = numba.njit(fastmath=True, error_model="numpy", cache=True, inline="always")
_TWO_OVER_PI = 2.0 / math.pi
# pi / 2 in two parts (Cody-Waite): n * _PIO2_HI is exact for |n| < 2^20.
_PIO2_HI = 1.5707963267341256
_PIO2_LO = 6.077100506506192e-11


@_inline
def _quadrant_sin_cos64(x: float) -> tuple[float, float, float]:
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
def _sin64(x: float) -> float:
    """float64 ``sin x``, within 5e-14 of ``math.sin`` for ``|x| <= 1e3`` (1e-16 near 0)."""
    q, s, c = _quadrant_sin_cos64(x)
    odd = q - 2.0 * np.floor(q * 0.5)  # 1.0 in quadrants 1 and 3
    value = odd * c + (1.0 - odd) * s
    return value * (1.0 - 2.0 * np.floor(q * 0.5))


@_inline
def _cos64(x: float) -> float:
    """float64 ``cos x``, within 5e-14 of ``math.cos`` for ``|x| <= 1e3`` (1e-16 near 0)."""
    q, s, c = _quadrant_sin_cos64(x)
    odd = q - 2.0 * np.floor(q * 0.5)
    value = odd * s + (1.0 - odd) * c
    return value * (1.0 - 2.0 * np.floor((q + 1.0) * 0.5 - 2.0 * np.floor((q + 1.0) * 0.25)))


# float32: every constant a float32 (a Python float would promote the arithmetic to float64);
# pi / 2 in three parts (cephes' sinf), the first two exact in n * part for |n| < 2^13.
_F32 = np.float32
_ONE32, _HALF32, _TWO32, _FOUR32, _QUARTER32 = _F32(1), _F32(0.5), _F32(2), _F32(4), _F32(0.25)
_TWO_OVER_PI32 = _F32(2.0 / math.pi)
_PIO2_1_32, _PIO2_2_32 = _F32(1.5703125), _F32(4.837512969970703125e-4)
_PIO2_3_32 = _F32(7.54978995489188216e-8)
_S3, _S5, _S7, _S9 = (_F32(1 / math.factorial(k)) for k in (3, 5, 7, 9))
_C4, _C6, _C8, _C10 = (_F32(1 / math.factorial(k)) for k in (4, 6, 8, 10))


@_inline
def _quadrant_sin_cos32(x):
    """float32 ``(q, sin r, cos r)`` with ``x = q pi/2 + r``, ``|r| <= pi/4``."""
    n = np.floor(x * _TWO_OVER_PI32 + _HALF32)
    # The lanes' fastmath lets LLVM factor n * a + n * b into n * (a + b), which undoes the
    # split (2.8e-5 off at 1e3 rad); the same integer through int32 is a factor it cannot see.
    m = np.float32(np.int32(n))
    r = ((x - n * _PIO2_1_32) - m * _PIO2_2_32) - m * _PIO2_3_32
    q = n - _FOUR32 * np.floor(n * _QUARTER32)
    r2 = r * r
    s = r * (_ONE32 - r2 * (_S3 - r2 * (_S5 - r2 * (_S7 - r2 * _S9))))
    c = _ONE32 - r2 * (_HALF32 - r2 * (_C4 - r2 * (_C6 - r2 * (_C8 - r2 * _C10))))
    return q, s, c


@_inline
def _sin32(x):
    """float32 ``sin x``, within 1.5e-7 of ``math.sin`` for ``|x| <= 1e4``."""
    q, s, c = _quadrant_sin_cos32(x)
    odd = q - _TWO32 * np.floor(q * _HALF32)
    value = odd * c + (_ONE32 - odd) * s
    return value * (_ONE32 - _TWO32 * np.floor(q * _HALF32))


@_inline
def _cos32(x):
    """float32 ``cos x``, within 1.5e-7 of ``math.cos`` for ``|x| <= 1e4``."""
    q, s, c = _quadrant_sin_cos32(x)
    odd = q - _TWO32 * np.floor(q * _HALF32)
    value = odd * s + (_ONE32 - odd) * c
    k = q + _ONE32
    return value * (_ONE32 - _TWO32 * np.floor(k * _HALF32 - _TWO32 * np.floor(k * _QUARTER32)))


def sin(x: float) -> float:
    """``sin x`` [rad] in ``x``'s precision (float32 stays float32)."""
    return np.float32(_sin32(x)) if isinstance(x, np.float32) else _sin64(x)


def cos(x: float) -> float:
    """``cos x`` [rad] in ``x``'s precision (float32 stays float32)."""
    return np.float32(_cos32(x)) if isinstance(x, np.float32) else _cos64(x)


def _by_precision(single, double):
    """The overload of a compiled call: ``single`` for a float32 argument, ``double`` for any
    other real."""

    def typer(x):
        if isinstance(x, types.Float) and x.bitwidth == 32:
            return lambda x: single(x)
        if isinstance(x, (types.Float, types.Integer, types.Boolean)):
            return lambda x: double(x)
        return None

    return typer


_options = {"fastmath": True, "error_model": "numpy"}
overload(sin, inline="always", jit_options=_options)(_by_precision(_sin32, _sin64))
overload(cos, inline="always", jit_options=_options)(_by_precision(_cos32, _cos64))

follow_sources(__name__)
