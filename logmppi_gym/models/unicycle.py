"""Unicycle (differential-drive) kinematics, Eq. 11 of the paper, with explicit Euler at ``dt``.

``x_{k+1} = x_k + dt v_k cos th_k``, ``y_{k+1} = y_k + dt v_k sin th_k``,
``th_{k+1} = th_k + dt w_k``. State ``[x, y, theta]`` [m, m, rad]; control ``[v, w]``
[m/s, rad/s]. The env steps one pose with :func:`step`; the controller rolls out a batch in
closed form with :func:`rollout` (cumulative sums, no loop over time). Both give the same poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import torch

from logmppi_gym.checks import check_positive


@dataclass(frozen=True)
class DiffDriveParams:
    """A differential-drive robot: the Jackal of the paper (limits from the authors' code).

    The authors' controller checks 4 points at 0.22 m from the centre, ahead, behind, left and
    right (``footprint`` 0.22 [code]); the body is taken as the disc through them.
    """

    v_max: float = 2.0  # [m/s], Jackal limit [code]
    w_max: float = 1.5  # [rad/s], Jackal limit [code]
    # The authors' kinematics clamp v to [-v_max, v_max]: the robot may back up.
    allow_reverse: bool = True
    footprint_radius: float = 0.22  # [m], [code]
    dt: float = 0.02  # [s], 50 Hz, Sec. IV-B1

    def __post_init__(self) -> None:
        for name, unit in (("v_max", "m/s"), ("w_max", "rad/s"), ("footprint_radius", "m"),
                           ("dt", "s")):  # fmt: skip
            check_positive(name, getattr(self, name), unit)


JACKAL = DiffDriveParams()


def wrap_angle(a: Any) -> Any:
    """``a`` [rad] (a number, array or tensor) wrapped to ``[-pi, pi)``."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def step(
    x: float, y: float, theta: float, v: float, w: float, dt: float
) -> tuple[float, float, float]:
    """One Euler step of one pose (Python floats)."""
    return x + dt * v * math.cos(theta), y + dt * v * math.sin(theta), theta + dt * w


def rollout_components(
    x0: torch.Tensor, controls: torch.Tensor, dt: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Poses along each control sequence, one contiguous tensor per coordinate.

    Args:
        x0: ``(3,)`` start pose.
        controls: ``(M, N, 2)`` ``[v, w]``.
        dt: step [s].

    Returns:
        ``(xs, ys, thetas)``, each ``(M, N + 1)``; column 0 is ``x0``.
    """
    m, n, _ = controls.shape
    kw = {"device": controls.device, "dtype": controls.dtype}
    xs, ys, ths = (torch.empty((m, n + 1), **kw) for _ in range(3))
    v = controls[..., 0]
    ths[:, 0] = x0[2]
    torch.cumsum(controls[..., 1], dim=1, out=ths[:, 1:])
    ths[:, 1:].mul_(dt).add_(x0[2])
    heading = ths[:, :-1]  # th_k moves the robot in step k
    for out, trig, start in ((xs, torch.cos, x0[0]), (ys, torch.sin, x0[1])):
        out[:, 0] = start
        torch.cumsum(trig(heading).mul_(v), dim=1, out=out[:, 1:])
        out[:, 1:].mul_(dt).add_(start)
    return xs, ys, ths


def rollout(x0: torch.Tensor, controls: torch.Tensor, dt: float) -> torch.Tensor:
    """``(M, N + 1, 3)`` poses along each ``(M, N, 2)`` control sequence from ``x0`` ``(3,)``."""
    return torch.stack(rollout_components(x0, controls, dt), dim=-1)
