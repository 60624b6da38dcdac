"""Worlds of circular obstacles and the generators that draw them (through ``np_random`` only)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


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
    ``min_distance``, packed until no more fit (``attempts`` candidates per active point)."""
    if not min_distance > 0:
        raise ValueError(f"min_distance must be > 0 m, got {min_distance}")
    x0, y0, x1, y1 = bounds
    cell = min_distance / math.sqrt(2.0)
    nx, ny = math.ceil((x1 - x0) / cell), math.ceil((y1 - y0) / cell)
    grid = -np.ones((ny, nx), dtype=np.int64)
    points: list[tuple[float, float]] = []

    def fits(p: tuple[float, float]) -> bool:
        if not (x0 <= p[0] < x1 and y0 <= p[1] < y1):
            return False
        gx, gy = int((p[0] - x0) / cell), int((p[1] - y0) / cell)
        for j in range(max(gy - 2, 0), min(gy + 3, ny)):
            for i in range(max(gx - 2, 0), min(gx + 3, nx)):
                k = grid[j, i]
                if (
                    k >= 0
                    and (points[k][0] - p[0]) ** 2 + (points[k][1] - p[1]) ** 2 < min_distance**2
                ):
                    return False
        return True

    def add(p: tuple[float, float]) -> None:
        grid[int((p[1] - y0) / cell), int((p[0] - x0) / cell)] = len(points)
        points.append(p)
        active.append(len(points) - 1)

    active: list[int] = []
    add((float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))))
    while active:
        idx = int(rng.integers(len(active)))
        px, py = points[active[idx]]
        radius = rng.uniform(min_distance, 2 * min_distance, size=attempts)
        angle = rng.uniform(0.0, 2 * math.pi, size=attempts)
        for r, a in zip(radius, angle, strict=True):
            cand = (px + r * math.cos(a), py + r * math.sin(a))
            if fits(cand):
                add(cand)
                break
        else:
            active[idx] = active[-1]
            active.pop()
    return np.array(points, dtype=np.float64).reshape(-1, 2)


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
        if not self.obstacle_spacing > 0:
            raise ValueError(f"obstacle_spacing must be > 0 m, got {self.obstacle_spacing}")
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
