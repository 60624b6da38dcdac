"""The swing-up's running cost (Eq. 10) and when the pole counts as up."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import torch

from logmppi_gym.checks import check_positive


def build_swing_up_cost(xp: Any, decorate: Any = lambda f: f) -> Any:
    """``q(x, x_dot, theta, theta_dot, w)`` with ``w = (w_x, w_theta, w_thd, w_xd)``, written
    with ``xp.cos`` (``math``, ``torch``) and wrapped by ``decorate`` (``numba.njit``)."""

    def q(x: Any, x_dot: Any, theta: Any, theta_dot: Any, w: tuple) -> Any:
        up = 1.0 + xp.cos(theta)
        return w[0] * x * x + w[1] * up * up + w[2] * theta_dot * theta_dot + w[3] * x_dot * x_dot

    return decorate(q)


_COST = {"math": build_swing_up_cost(math), "torch": build_swing_up_cost(torch)}


@dataclass(frozen=True)
class SwingUpCost:
    """Running cost ``q = w_x x^2 + w_theta (1 + cos theta)^2 + w_thd thd^2 + w_xd xd^2``
    (Sec. IV-A1, Eq. 10)."""

    w_x: float = 10.0
    w_theta: float = 1000.0
    w_theta_dot: float = 2.0
    w_x_dot: float = 2.0

    @property
    def weights(self) -> tuple[float, float, float, float]:
        return (self.w_x, self.w_theta, self.w_theta_dot, self.w_x_dot)

    def __call__(self, x: Any, x_dot: Any, theta: Any, theta_dot: Any, xp: Any = math) -> Any:
        return _COST[xp.__name__](x, x_dot, theta, theta_dot, self.weights)


SWING_UP_COST = SwingUpCost()


def upright_error(theta: Any) -> Any:
    """``theta - pi`` wrapped to ``[-pi, pi)`` [rad], for a float or an array (floor modulo in
    both: a float stays a Python float, which keeps the env's step cheap)."""
    return theta % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class SwingUpTolerance:
    """When the pole counts as up: ``|x| < x`` [m] and ``|theta - pi| < theta`` [rad] (angle
    wrapped). Chosen before any run, not fitted to the paper's numbers; the env's
    ``info["is_success"]`` and the experiment's convergence use the same one."""

    x: float = 0.05
    theta: float = 0.05

    def __post_init__(self) -> None:
        check_positive("tolerance x", self.x, "m")
        check_positive("tolerance theta", self.theta, "rad")

    def holds(self, x: Any, theta: Any) -> Any:
        """Whether (each) ``x`` [m], ``theta`` [rad] is within the tolerance: a bool for floats,
        a bool array for arrays."""
        return (abs(x) < self.x) & (abs(upright_error(theta)) < self.theta)
