"""Cartpole with a point mass at the pole tip (Williams 2017 / MPPI-Generic), one implementation
for the env (Python floats, ``math``), the controller's torch path (batched tensors) and its
numba kernel (the same source compiled by :func:`build`).

State ``[x, x_dot, theta, theta_dot]`` in [m, m/s, rad, rad/s]; ``theta = 0`` hangs down,
``theta = pi`` is upright. Control: horizontal force on the cart [N].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from types import ModuleType
from typing import Any


@dataclass(frozen=True)
class CartPoleParams:
    """Physical constants. The paper gives l = 1 m and Williams' model; the masses are not stated
    in the paper: we take MPPI-Generic's defaults (1 kg each). The force bound is our choice."""

    cart_mass: float = 1.0  # [kg], MPPI-Generic default
    pole_mass: float = 1.0  # [kg], point mass at the tip, MPPI-Generic default
    pole_length: float = 1.0  # [m], Sec. IV-A1
    gravity: float = 9.81  # [m/s^2]
    max_force: float = 10.0  # [N], not in the paper: our choice, documented in the env
    dt: float = 0.02  # [s], 50 Hz control, Sec. IV-A1

    @property
    def constants(self) -> tuple[float, float, float, float, float]:
        """``(m_c, m_p, l, g, dt)``, the form the compiled functions take."""
        return (self.cart_mass, self.pole_mass, self.pole_length, self.gravity, self.dt)


CARTPOLE = CartPoleParams()


def build(xp: ModuleType, decorate: Callable[[Callable], Callable] = lambda f: f) -> tuple:
    """``(accelerations, step)`` written with ``xp``'s ``sin``/``cos`` (``math``, ``numpy`` or
    ``torch``) and wrapped by ``decorate`` (``numba.njit`` for kernels). Both take the constants
    tuple :attr:`CartPoleParams.constants` last.

    ``x_ddot = (F + m_p sin th (l thd^2 + g cos th)) / (m_c + m_p sin^2 th)``,
    ``th_ddot = (-F cos th - m_p l thd^2 cos th sin th - (m_c + m_p) g sin th) /
    (l (m_c + m_p sin^2 th))``. The step is classical Runge-Kutta (RK4) with the force held:
    cheaper schemes are not faithful at the paper's 50 Hz (over 12 s of free swinging from
    theta = 2 rad, semi-implicit Euler loses 7 J of the pole's 4 J; RK4 under 1 mJ).
    """

    def accelerations(theta: Any, theta_dot: Any, force: Any, c: tuple) -> tuple[Any, Any]:
        m_c, m_p, length, g, _ = c
        s = xp.sin(theta)
        co = xp.cos(theta)
        denom = m_c + m_p * s * s
        x_ddot = (force + m_p * s * (length * theta_dot * theta_dot + g * co)) / denom
        theta_ddot = (
            -force * co - m_p * length * theta_dot * theta_dot * co * s - (m_c + m_p) * g * s
        ) / (length * denom)
        return x_ddot, theta_ddot

    accelerations = decorate(accelerations)

    def step(x: Any, x_dot: Any, theta: Any, theta_dot: Any, force: Any, c: tuple) -> tuple:
        h = c[4]
        a1, b1 = accelerations(theta, theta_dot, force, c)
        v2, w2 = x_dot + 0.5 * h * a1, theta_dot + 0.5 * h * b1
        a2, b2 = accelerations(theta + 0.5 * h * theta_dot, w2, force, c)
        v3, w3 = x_dot + 0.5 * h * a2, theta_dot + 0.5 * h * b2
        a3, b3 = accelerations(theta + 0.5 * h * w2, w3, force, c)
        v4, w4 = x_dot + h * a3, theta_dot + h * b3
        a4, b4 = accelerations(theta + h * w3, w4, force, c)
        return (
            x + h / 6.0 * (x_dot + 2.0 * v2 + 2.0 * v3 + v4),
            x_dot + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
            theta + h / 6.0 * (theta_dot + 2.0 * w2 + 2.0 * w3 + w4),
            theta_dot + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
        )

    return accelerations, decorate(step)


@cache
def _built(xp: ModuleType) -> tuple:
    return build(xp)


def accelerations(
    theta: Any, theta_dot: Any, force: Any, p: CartPoleParams, xp: ModuleType = math
) -> tuple[Any, Any]:
    """``(x_ddot, theta_ddot)`` for scalars (``xp=math``) or arrays/tensors (numpy/torch)."""
    return _built(xp)[0](theta, theta_dot, force, p.constants)


def step(
    x: Any,
    x_dot: Any,
    theta: Any,
    theta_dot: Any,
    force: Any,
    p: CartPoleParams,
    xp: ModuleType = math,
) -> tuple[Any, Any, Any, Any]:
    """One RK4 step of ``p.dt`` (see :func:`build`)."""
    return _built(xp)[1](x, x_dot, theta, theta_dot, force, p.constants)


def energy(x_dot: Any, theta: Any, theta_dot: Any, p: CartPoleParams, xp: ModuleType = math) -> Any:
    """Total mechanical energy [J], potential zero at the pivot height."""
    # Tip position relative to the cart: (l sin th, -l cos th).
    tip_vx = x_dot + p.pole_length * theta_dot * xp.cos(theta)
    tip_vy = p.pole_length * theta_dot * xp.sin(theta)
    kinetic = 0.5 * p.cart_mass * x_dot**2 + 0.5 * p.pole_mass * (tip_vx**2 + tip_vy**2)
    return kinetic - p.pole_mass * p.gravity * p.pole_length * xp.cos(theta)
