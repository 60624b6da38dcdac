"""Checks of settings, shared by every config class: a bad value raises ``ValueError`` naming
the parameter, the value and what is allowed. Numbers may be Python or numpy scalars; a bool is
not a number here (``True`` for a step size is a mistake, not a 1)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def is_int(value: Any) -> bool:
    """A Python or numpy integer, not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def is_number(value: Any) -> bool:
    """A Python or numpy real scalar, not a bool."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def check_finite(name: str, value: Any) -> None:
    """``value`` is a finite number."""
    if not (is_number(value) and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")


def check_positive(name: str, value: Any, unit: str = "") -> None:
    """``value`` is a finite number > 0 (``unit`` for the message)."""
    if not (is_number(value) and 0 < value < math.inf):
        raise ValueError(f"{name} must be a finite number > 0{' ' + unit if unit else ''}, "
                         f"got {value!r}")  # fmt: skip


def check_non_negative(name: str, value: Any, unit: str = "") -> None:
    """``value`` is a finite number >= 0 (``unit`` for the message)."""
    if not (is_number(value) and 0 <= value < math.inf):
        raise ValueError(f"{name} must be a finite number >= 0{' ' + unit if unit else ''}, "
                         f"got {value!r}")  # fmt: skip
