"""Worlds of circular obstacles and the generators that draw them (through ``np_random`` only)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from logmppi_gym.checks import check_positive


@dataclass
class World:
    """Circular obstacles in a rectangle.

    Attributes:
        centers: ``(K, 2)`` obstacle centres [m].
        radii: ``(K,)`` obstacle radii [m].
        bounds: ``(x_min, y_min, x_max, y_max)`` of the area the obstacles were drawn in [m].
    """

    centers: np.ndarray
    radii: np.ndarray
    bounds: tuple[float, float, float, float]
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.centers = np.asarray(self.centers, dtype=np.float64).reshape(-1, 2)
        self.radii = np.asarray(self.radii, dtype=np.float64).reshape(-1)
        if self.radii.shape[0] != self.centers.shape[0]:
            raise ValueError(f"{self.centers.shape[0]} centres but {self.radii.shape[0]} radii")

    @property
    def num_obstacles(self) -> int:
        return int(self.radii.shape[0])


def poisson_disk(
    rng: np.random.Generator,
    bounds: tuple[float, float, float, float],
    min_distance: float,
    attempts: int = 30,
) -> np.ndarray:
    """Bridson's Poisson-disk sampling: points ``(K, 2)`` in ``bounds`` no two closer than
    ``min_distance``, packed until no more fit (``attempts`` candidates per active point).

    The random draws stay in numpy, in the order of the plain algorithm, so that a world
    depends on the generator's state only; the candidates' tests run in numba (in Python they
    were half of a ClutteredNav reset)."""
    check_positive("min_distance", min_distance, "m")
    x0, y0, x1, y1 = bounds
    cell = min_distance / math.sqrt(2.0)
    nx, ny = math.ceil((x1 - x0) / cell), math.ceil((y1 - y0) / cell)
    grid = -np.ones((ny, nx), dtype=np.int64)
    # At most one point per grid cell: the capacity never runs out.
    points = np.empty((nx * ny + 1, 2), dtype=np.float64)
    count = 0
    area = np.array([x0, y0, x1, y1, cell, min_distance])

    active: list[int] = []
    first = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)))
    _add(points, grid, count, first[0], first[1], area)
    active.append(count)
    count += 1
    while active:
        idx = int(rng.integers(len(active)))
        k = active[idx]
        radius = rng.uniform(min_distance, 2 * min_distance, size=attempts)
        angle = rng.uniform(0.0, 2 * math.pi, size=attempts)
        if _first_fit(points[k, 0], points[k, 1], radius, angle, points, grid, count, area):
            active.append(count)
            count += 1
        else:
            active[idx] = active[-1]
            active.pop()
    return points[:count].copy()


@numba.njit(cache=True)
def _add(points, grid, count, px, py, area):
    """Store point number ``count`` and mark its grid cell."""
    x0, y0, cell = area[0], area[1], area[4]
    points[count, 0] = px
    points[count, 1] = py
    grid[int((py - y0) / cell), int((px - x0) / cell)] = count


@numba.njit(cache=True)
def _first_fit(px, py, radius, angle, points, grid, count, area):
    """Add the first candidate ``(px + r cos a, py + r sin a)`` that lies in the area and is
    at least the minimum distance from every point so far; ``False`` when none fits."""
    x0, y0, x1, y1, cell, min_distance = area[0], area[1], area[2], area[3], area[4], area[5]
    ny, nx = grid.shape
    for c in range(radius.shape[0]):
        qx = px + radius[c] * math.cos(angle[c])
        qy = py + radius[c] * math.sin(angle[c])
        if not (x0 <= qx < x1 and y0 <= qy < y1):
            continue
        gx, gy = int((qx - x0) / cell), int((qy - y0) / cell)
        fits = True
        for j in range(max(gy - 2, 0), min(gy + 3, ny)):
            for i in range(max(gx - 2, 0), min(gx + 3, nx)):
                k = grid[j, i]
                if k >= 0:
                    dx, dy = points[k, 0] - qx, points[k, 1] - qy
                    if dx * dx + dy * dy < min_distance * min_distance:
                        fits = False
        if fits:
            _add(points, grid, count, qx, qy, area)
            return True
    return False


@dataclass(frozen=True)
class PoissonForestGenerator:
    """Table I worlds: obstacles by Poisson-disk sampling with a minimum centre distance.

    Attributes:
        bounds: area of the obstacles [m]; the paper's worlds are 50 m x 50 m.
        obstacle_spacing: minimum distance between obstacle centres [m] (1.5, 2 or 3 in Table I).
        obstacle_radius: radius of every obstacle [m]. The paper does not give it; 0.25 m is our
            choice (a 0.5 m trunk or post).
        keep_clear: ``((x, y), r)`` discs kept free of obstacles (start and goal, by default
            1 m around (0, 0) and (50, 50)), measured to the obstacle's edge.
    """

    bounds: tuple[float, float, float, float] = (0.0, 0.0, 50.0, 50.0)
    obstacle_spacing: float = 2.0
    obstacle_radius: float = 0.25
    keep_clear: tuple[tuple[tuple[float, float], float], ...] = (
        ((0.0, 0.0), 1.0),
        ((50.0, 50.0), 1.0),
    )

    def __post_init__(self) -> None:
        check_positive("obstacle_spacing", self.obstacle_spacing, "m")
        if not 0 < self.obstacle_radius < self.obstacle_spacing / 2:
            raise ValueError(
                f"obstacle_radius must be in (0, obstacle_spacing / 2) = (0, "
                f"{self.obstacle_spacing / 2}) m, got {self.obstacle_radius}"
            )

    def __call__(self, rng: np.random.Generator) -> World:
        centers = poisson_disk(rng, self.bounds, self.obstacle_spacing)
        keep = np.ones(len(centers), dtype=bool)
        for (cx, cy), r in self.keep_clear:
            keep &= np.hypot(centers[:, 0] - cx, centers[:, 1] - cy) > r + self.obstacle_radius
        centers = centers[keep]
        radii = np.full(len(centers), self.obstacle_radius)
        return World(centers, radii, self.bounds, {"obstacle_spacing": self.obstacle_spacing})
