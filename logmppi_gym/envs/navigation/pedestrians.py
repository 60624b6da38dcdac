"""A crowd of pedestrians by the social force model, as PedSim simulates it.

Each pedestrian is a disc driven toward its next waypoint (Helbing and Molnár 1995), repelled
by the others with the extended model's anisotropic interaction of Moussaïd et al. (2009, as in
libpedsim and pysocialforce), by walls, and optionally by the robot, which it treats as one more
walker. Forces per pedestrian ``i`` [m/s^2]:

- desired: ``k_d (v0_i e_i - v_i) / tau``, ``e_i`` the unit vector to its waypoint;
- social, for every other walker ``j`` at ``d = p_j - p_i``: the interaction vector
  ``D = lambda (v_i - v_j) + d / |d|`` of direction ``t`` and length ``|D|``, ``B = gamma |D|``,
  ``theta`` the angle from ``d`` to ``t``, and
  ``k_s [exp(-|d| / B - (n' B theta)^2) t - sign(theta) exp(-|d| / B - (n B theta)^2) t_left]``
  with ``t_left`` ``t`` turned by +90 deg (pysocialforce's ``SocialForce``, with its
  ``-sign(theta)`` convention);
- the nearest wall, when closer than ``wall_threshold`` to the disc's edge (``s``): ``k_w
  exp(-s / sigma)`` along the wall's normal, away from it (PedSim's obstacle force).

Velocities are integrated with the env's step and capped at ``max_speed``; a disc that would
cross a wall is held at the wall (walls are solid), so no pedestrian ever leaves the corridor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from logmppi_gym.checks import check_non_negative, check_positive
from logmppi_gym.numba_cache import follow_sources


@dataclass(frozen=True)
class SocialForceParams:
    """Social force parameters: PedSim's and pysocialforce's defaults.

    Attributes:
        radius: pedestrian disc radius [m] (0.3; pysocialforce's agent_radius is 0.35).
        tau: relaxation time of the desired force [s] (0.5).
        desired_factor: ``k_d`` (1.0).
        social_factor: ``k_s`` (5.1), lambda_importance (2.0), gamma (0.35), n (2), n_prime (3):
            the Moussaïd interaction.
        wall_factor: ``k_w`` (10.0), wall_sigma (0.2 m), wall_threshold (3.0 m).
        goal_threshold: a waypoint counts as reached within this [m] (0.2).
    """

    radius: float = 0.3
    tau: float = 0.5
    desired_factor: float = 1.0
    social_factor: float = 5.1
    lambda_importance: float = 2.0
    gamma: float = 0.35
    n: float = 2.0
    n_prime: float = 3.0
    wall_factor: float = 10.0
    wall_sigma: float = 0.2
    wall_threshold: float = 3.0
    goal_threshold: float = 0.2

    def __post_init__(self) -> None:
        for name in ("radius", "tau", "gamma", "wall_sigma", "wall_threshold", "goal_threshold"):
            check_positive(name, getattr(self, name), "")
        for name in ("desired_factor", "social_factor", "lambda_importance", "n", "n_prime",
                     "wall_factor"):  # fmt: skip
            check_non_negative(name, getattr(self, name))

    def vector(self) -> np.ndarray:
        """The parameters in the order the kernel reads them."""
        return np.array([self.radius, self.tau, self.desired_factor, self.social_factor,
                         self.lambda_importance, self.gamma, self.n, self.n_prime,
                         self.wall_factor, self.wall_sigma, self.wall_threshold,
                         self.goal_threshold])  # fmt: skip


class Crowd:
    """Pedestrians walking back and forth between two waypoints each, inside axis-aligned
    rectangular bounds (the corridor's inner walls).

    Args:
        positions: ``(K, 2)`` start positions [m].
        waypoints: ``(K, 2, 2)`` each pedestrian's two lane ends [m]; it walks to the second
            first, then back and forth.
        desired_speeds: ``(K,)`` [m/s].
        max_speed: speed cap [m/s].
        bounds: ``(x_min, y_min, x_max, y_max)`` of the walkable area inside the walls [m].
        params: the social force parameters.
    """

    def __init__(
        self,
        positions: np.ndarray,
        waypoints: np.ndarray,
        desired_speeds: np.ndarray,
        max_speed: float,
        bounds: tuple[float, float, float, float],
        params: SocialForceParams | None = None,
    ) -> None:
        self.params = params or SocialForceParams()
        self.positions = np.array(positions, dtype=np.float64).reshape(-1, 2)
        k = len(self.positions)
        self.waypoints = np.array(waypoints, dtype=np.float64).reshape(k, 2, 2)
        self.desired_speeds = np.array(desired_speeds, dtype=np.float64).reshape(k)
        check_positive("max_speed", max_speed, "m/s")
        if np.any(self.desired_speeds <= 0) or np.any(self.desired_speeds > max_speed):
            raise ValueError(
                f"desired speeds must be in (0, max_speed = {max_speed}] m/s, got "
                f"{self.desired_speeds.tolist()}"
            )
        self.max_speed = float(max_speed)
        self.bounds = np.array(bounds, dtype=np.float64)
        self.velocities = np.zeros((k, 2))
        self.target = np.ones(k, dtype=np.int64)  # index of the waypoint walked to
        self._params = self.params.vector()

    @property
    def size(self) -> int:
        return len(self.positions)

    @property
    def radii(self) -> np.ndarray:
        """``(K,)`` disc radii [m]."""
        return np.full(self.size, self.params.radius)

    def step(self, dt: float, robot: np.ndarray | None = None) -> None:
        """Advance ``dt`` [s]; ``robot`` ``(4,)`` (x, y, vx, vy) [m, m/s] is a walker the
        pedestrians avoid, ``None`` makes them blind to it."""
        others = np.zeros((0, 4)) if robot is None else np.asarray(robot, np.float64).reshape(1, 4)
        _step(self.positions, self.velocities, self.waypoints, self.target, self.desired_speeds,
              self.max_speed, self.bounds, others, self._params, float(dt))  # fmt: skip

    def forces(self, robot: np.ndarray | None = None) -> np.ndarray:
        """``(K, 2)`` the total force on each pedestrian now [m/s^2] (for tests and plots)."""
        others = np.zeros((0, 4)) if robot is None else np.asarray(robot, np.float64).reshape(1, 4)
        out = np.zeros((self.size, 2))
        _forces(self.positions, self.velocities, self.waypoints, self.target,
                self.desired_speeds, self.bounds, others, self._params, out)  # fmt: skip
        return out


@numba.njit(cache=True)
def _social(px, py, vx, vy, qx, qy, ux, uy, lam, gamma, n, n_prime):
    """The Moussaïd interaction on a walker at ``p`` with velocity ``v`` from one at ``q`` with
    ``u``."""
    dx = qx - px
    dy = qy - py
    dist = math.sqrt(dx * dx + dy * dy)
    if dist < 1e-9:
        return 0.0, 0.0
    ex = dx / dist
    ey = dy / dist
    ix = lam * (vx - ux) + ex
    iy = lam * (vy - uy) + ey
    length = math.sqrt(ix * ix + iy * iy)
    if length < 1e-9:
        return 0.0, 0.0
    tx = ix / length
    ty = iy / length
    theta = math.atan2(ty, tx) - math.atan2(ey, ex)
    # Wrapped to (-pi, pi], as libpedsim's angleTo.
    if theta > math.pi:
        theta -= 2.0 * math.pi
    elif theta <= -math.pi:
        theta += 2.0 * math.pi
    b = gamma * length
    along = math.exp(-dist / b - (n_prime * b * theta) ** 2)
    sign = 1.0 if theta > 0 else (-1.0 if theta < 0 else 0.0)
    turn = -sign * math.exp(-dist / b - (n * b * theta) ** 2)
    return along * tx + turn * (-ty), along * ty + turn * tx


@numba.njit(cache=True)
def _forces(pos, vel, waypoints, target, speeds, bounds, others, params, out):
    radius, tau, k_d, k_s, lam, gamma, n, n_prime, k_w, sigma, threshold, goal_tol = params
    count = pos.shape[0]
    for i in range(count):
        gx = waypoints[i, target[i], 0] - pos[i, 0]
        gy = waypoints[i, target[i], 1] - pos[i, 1]
        d = math.sqrt(gx * gx + gy * gy)
        if d > goal_tol:
            fx = k_d * (speeds[i] * gx / d - vel[i, 0]) / tau
            fy = k_d * (speeds[i] * gy / d - vel[i, 1]) / tau
        else:
            fx = -k_d * vel[i, 0] / tau
            fy = -k_d * vel[i, 1] / tau
        sx = 0.0
        sy = 0.0
        px, py, vx, vy = pos[i, 0], pos[i, 1], vel[i, 0], vel[i, 1]
        for j in range(count):
            if j != i:
                ax, ay = _social(px, py, vx, vy, pos[j, 0], pos[j, 1], vel[j, 0], vel[j, 1],
                                 lam, gamma, n, n_prime)  # fmt: skip
                sx += ax
                sy += ay
        for j in range(others.shape[0]):
            o = others[j]
            ax, ay = _social(px, py, vx, vy, o[0], o[1], o[2], o[3], lam, gamma, n, n_prime)
            sx += ax
            sy += ay
        # pysocialforce's social force points from the other walker's side: its sum enters with
        # a minus sign (a repulsion).
        fx -= k_s * sx
        fy -= k_s * sy
        # The nearest wall (PedSim's obstacle force): a side of the bounds, distance to the
        # disc's edge.
        s, nx_, ny_ = pos[i, 0] - bounds[0], 1.0, 0.0
        if pos[i, 1] - bounds[1] < s:
            s, nx_, ny_ = pos[i, 1] - bounds[1], 0.0, 1.0
        if bounds[2] - pos[i, 0] < s:
            s, nx_, ny_ = bounds[2] - pos[i, 0], -1.0, 0.0
        if bounds[3] - pos[i, 1] < s:
            s, nx_, ny_ = bounds[3] - pos[i, 1], 0.0, -1.0
        s -= radius
        if s < threshold:
            mag = k_w * math.exp(-max(s, 0.0) / sigma)
            fx += mag * nx_
            fy += mag * ny_
        out[i, 0] = fx
        out[i, 1] = fy


@numba.njit(cache=True)
def _step(pos, vel, waypoints, target, speeds, max_speed, bounds, others, params, dt):
    radius, goal_tol = params[0], params[11]
    count = pos.shape[0]
    force = np.zeros((count, 2))
    _forces(pos, vel, waypoints, target, speeds, bounds, others, params, force)
    for i in range(count):
        vx = vel[i, 0] + dt * force[i, 0]
        vy = vel[i, 1] + dt * force[i, 1]
        speed = math.sqrt(vx * vx + vy * vy)
        if speed > max_speed:
            vx *= max_speed / speed
            vy *= max_speed / speed
        x = pos[i, 0] + dt * vx
        y = pos[i, 1] + dt * vy
        # Solid walls: a disc stops at a wall, its velocity into the wall removed.
        if x < bounds[0] + radius:
            x, vx = bounds[0] + radius, max(vx, 0.0)
        if x > bounds[2] - radius:
            x, vx = bounds[2] - radius, min(vx, 0.0)
        if y < bounds[1] + radius:
            y, vy = bounds[1] + radius, max(vy, 0.0)
        if y > bounds[3] - radius:
            y, vy = bounds[3] - radius, min(vy, 0.0)
        pos[i, 0], pos[i, 1] = x, y
        vel[i, 0], vel[i, 1] = vx, vy
        gx = waypoints[i, target[i], 0] - x
        gy = waypoints[i, target[i], 1] - y
        if gx * gx + gy * gy <= goal_tol * goal_tol:
            target[i] = 1 - target[i]


follow_sources(__name__)
