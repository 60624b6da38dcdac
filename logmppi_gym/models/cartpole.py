"""Cartpole with a point mass at the pole tip (Williams 2017 / MPPI-Generic), one implementation
for the env (Python floats, ``math``) and the controller (batched torch tensors).

State ``[x, x_dot, theta, theta_dot]`` in [m, m/s, rad, rad/s]; ``theta = 0`` hangs down,
``theta = pi`` is upright. Control: horizontal force on the cart [N].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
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


CARTPOLE = CartPoleParams()


def accelerations(
    theta: Any, theta_dot: Any, force: Any, p: CartPoleParams, xp: ModuleType = math
) -> tuple[Any, Any]:
    """``(x_ddot, theta_ddot)`` for scalars (``xp=math``) or tensors/arrays (``xp=torch``/numpy).

    ``x_ddot = (F + m_p sin th (l thd^2 + g cos th)) / (m_c + m_p sin^2 th)``,
    ``th_ddot = (-F cos th - m_p l thd^2 cos th sin th - (m_c + m_p) g sin th) / (l (m_c + m_p
    sin^2 th))``.
    """
    s = xp.sin(theta)
    c = xp.cos(theta)
    denom = p.cart_mass + p.pole_mass * s * s
    x_ddot = (force + p.pole_mass * s * (p.pole_length * theta_dot * theta_dot + p.gravity * c)) / (
        denom
    )
    theta_ddot = (
        -force * c
        - p.pole_mass * p.pole_length * theta_dot * theta_dot * c * s
        - (p.cart_mass + p.pole_mass) * p.gravity * s
    ) / (p.pole_length * denom)
    return x_ddot, theta_ddot


def step(
    x: Any,
    x_dot: Any,
    theta: Any,
    theta_dot: Any,
    force: Any,
    p: CartPoleParams,
    xp: ModuleType = math,
) -> tuple[Any, Any, Any, Any]:
    """One semi-implicit Euler step of ``p.dt``: velocities first, then positions with the new
    velocities. Symplectic, so the unforced pendulum's energy oscillates instead of drifting."""
    x_ddot, theta_ddot = accelerations(theta, theta_dot, force, p, xp)
    x_dot = x_dot + p.dt * x_ddot
    theta_dot = theta_dot + p.dt * theta_ddot
    return x + p.dt * x_dot, x_dot, theta + p.dt * theta_dot, theta_dot


def energy(x_dot: Any, theta: Any, theta_dot: Any, p: CartPoleParams, xp: ModuleType = math) -> Any:
    """Total mechanical energy [J], potential zero at the pivot height."""
    # Tip position relative to the cart: (l sin th, -l cos th).
    tip_vx = x_dot + p.pole_length * theta_dot * xp.cos(theta)
    tip_vy = p.pole_length * theta_dot * xp.sin(theta)
    kinetic = 0.5 * p.cart_mass * x_dot**2 + 0.5 * p.pole_mass * (tip_vx**2 + tip_vy**2)
    return kinetic - p.pole_mass * p.gravity * p.pole_length * xp.cos(theta)
