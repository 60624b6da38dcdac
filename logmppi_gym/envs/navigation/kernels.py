"""Fused CPU kernel for the navigation rollout cost (numba).

One pass per sample: unicycle Euler steps, quadratic goal cost and the footprint lookup. The
heading's cosine and sine are carried from step to step (the heading that moves the robot in
step ``k + 1`` is the one its footprint is checked with after step ``k``). Samples run in
parallel threads. The torch path in :mod:`logmppi_gym.envs.navigation.problem` computes the same
cost and is the reference.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_TWO_PI = 2.0 * math.pi


@numba.njit(parallel=True, fastmath=True, cache=True)
def navigation_cost(
    x0: float,
    y0: float,
    th0: float,
    controls: np.ndarray,
    dt: float,
    goal_x: float,
    goal_y: float,
    heading_target: float,
    q_xy: float,
    q_theta: float,
    mask: np.ndarray,
    height: int,
    width: int,
    origin_x: float,
    origin_y: float,
    resolution: float,
    footprint_radius: float,
    collision_cost: float,
    out: np.ndarray,
) -> None:
    """Write ``dt * sum_{k=1..N} q(x_k)`` of each rollout of ``controls`` ``(M, N, 2)`` into
    ``out`` ``(M,)``. ``mask`` is the flattened ``(H + 2, W + 2)`` occupancy with a free border."""
    num_samples, horizon, _ = controls.shape
    inv_res = 1.0 / resolution
    r_cells = footprint_radius * inv_res
    padded_w = width + 2
    max_col = width + 1.0
    max_row = height + 1.0
    for m in numba.prange(num_samples):
        x = x0
        y = y0
        th = th0
        c = math.cos(th)
        s = math.sin(th)
        total = 0.0
        for k in range(horizon):
            v = controls[m, k, 0]
            x += dt * v * c
            y += dt * v * s
            delta = dt * controls[m, k, 1]
            th += delta
            if -0.1 < delta < 0.1:
                # Rotate (cos, sin) by delta with its Taylor series (truncation < 1e-12 per step
                # at |delta| < 0.1) instead of calling libm twice: 1.5x faster kernel here.
                d2 = delta * delta
                cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0)))
                sd = delta * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0))))
                c, s = c * cd - s * sd, s * cd + c * sd
            else:
                c = math.cos(th)
                s = math.sin(th)
            dx = x - goal_x
            dy = y - goal_y
            d = th - heading_target
            d -= _TWO_PI * math.floor((d + math.pi) / _TWO_PI)
            step = q_xy * (dx * dx + dy * dy) + q_theta * d * d
            # Footprint points ahead, behind, left and right at footprint_radius, in cells.
            a = c * r_cells
            b = s * r_cells
            gx = (x - origin_x) * inv_res + 1.0
            gy = (y - origin_y) * inv_res + 1.0
            hit = 0
            for point in range(4):
                if point == 0:
                    fx, fy = gx + a, gy + b
                elif point == 1:
                    fx, fy = gx - a, gy - b
                elif point == 2:
                    fx, fy = gx - b, gy + a
                else:
                    fx, fy = gx + b, gy - a
                fx = min(max(fx, 0.0), max_col)
                fy = min(max(fy, 0.0), max_row)
                hit |= mask[int(fy) * padded_w + int(fx)]
            if hit:
                step += collision_cost
            total += step
        out[m] = total * dt
