"""Episode metrics."""

from __future__ import annotations

import numpy as np

from logmppi_gym.envs.cartpole import SwingUpTolerance, upright_error

__all__ = ["SwingUpTolerance", "swing_up_metrics", "upright_error"]


def swing_up_metrics(
    x: np.ndarray, theta: np.ndarray, dt: float, tol: SwingUpTolerance | None = None
) -> dict[str, float | bool | None]:
    """Metrics of one episode from ``x`` and ``theta`` ``(T,)`` sampled every ``dt`` [s]
    (index 0 is the start state).

    Returns:
        ``converged``: the tolerance holds at the end; ``convergence_time_s``: first time after
        which it holds to the end (``None`` when not converged); ``final_abs_x_m``;
        ``final_abs_theta_error_rad``; ``overshoot_rad``: the largest excursion past the upright
        angle in the direction of the swing, after the pole first reaches it (0 if it never
        passes it; ``None`` if it never gets there).
    """
    tol = tol or SwingUpTolerance()
    x = np.asarray(x, dtype=np.float64)
    theta = np.asarray(theta, dtype=np.float64)
    err = upright_error(theta)
    inside = tol.holds(x, theta)
    converged = bool(inside[-1])
    if converged:
        outside = np.flatnonzero(~inside)
        first = 0 if outside.size == 0 else outside[-1] + 1
        t_conv: float | None = float(first * dt)
    else:
        t_conv = None
    # Overshoot: find the upright angle (pi + 2 pi k) the pole first reaches, then measure how far
    # it goes past it in the swing's direction.
    reached = np.flatnonzero(np.abs(err) < tol.theta)
    if reached.size == 0:
        overshoot: float | None = None
    else:
        i = reached[0]
        target = theta[i] - err[i]
        direction = np.sign(target - theta[0]) or 1.0
        overshoot = float(max(0.0, np.max(direction * (theta[i:] - target))))
    return {
        "converged": converged,
        "convergence_time_s": t_conv,
        "final_abs_x_m": float(abs(x[-1])),
        "final_abs_theta_error_rad": float(abs(err[-1])),
        "overshoot_rad": overshoot,
    }
