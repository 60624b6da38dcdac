"""Numba kernel of the cartpole rollout cost: the model's and the cost's own source, compiled."""

from __future__ import annotations

import math

import numba
import numpy as np

from logmppi_gym.envs.cartpole_swingup import build_swing_up_cost
from logmppi_gym.models.cartpole import build

_, _step = build(math, numba.njit(fastmath=True, cache=True))
_q = build_swing_up_cost(math, numba.njit(fastmath=True, cache=True))


@numba.njit(parallel=True, fastmath=True, cache=True)
def swing_up_cost(
    x0: tuple, controls: np.ndarray, constants: tuple, weights: tuple, out: np.ndarray
) -> None:
    """Write ``dt * sum_{k=1..N} q(x_k)`` of each force sequence ``controls`` ``(M, N, 1)`` from
    ``x0`` into ``out`` ``(M,)``."""
    num_samples, horizon, _ = controls.shape
    dt = constants[4]
    for m in numba.prange(num_samples):
        x, x_dot, theta, theta_dot = x0
        total = 0.0
        for k in range(horizon):
            x, x_dot, theta, theta_dot = _step(
                x, x_dot, theta, theta_dot, controls[m, k, 0], constants
            )
            total += _q(x, x_dot, theta, theta_dot, weights)
        out[m] = total * dt
