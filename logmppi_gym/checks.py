"""Checks of settings, shared by every config class: a bad value raises ``ValueError`` naming
the parameter, the value and what is allowed. Numbers may be Python or numpy scalars; a bool is
not a number here (``True`` for a step size is a mistake, not a 1)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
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


def settings_of(name: str, kind: type, value: Any) -> Any:
    """``value`` as a ``kind`` dataclass: ``None`` its defaults, an instance as it is, or a
    mapping of its fields (as JSON kwargs give); ``name`` is the argument's, for errors."""
    if value is None:
        return kind()
    if isinstance(value, kind):
        return value
    if isinstance(value, Mapping):
        known = {f.name for f in dataclasses.fields(kind)}
        unknown = sorted(set(value) - known)
        if unknown:
            raise ValueError(f"{name} has unknown field(s) {unknown}; allowed: "
                             f"{sorted(known)}")  # fmt: skip
        return kind(**value)
    raise ValueError(f"{name} must be a {kind.__name__} or a mapping, got {value!r}")
