"""Worlds of circular obstacles and the generators that draw them (through ``np_random`` only)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from logmppi_gym.checks import check_positive
from logmppi_gym.numba_cache import follow_sources


@dataclass
class World:
    """Static obstacles in a rectangle: discs (trees, posts) and oriented boxes (walls, boxes).

    Attributes:
        centers: ``(K, 2)`` disc centres [m].
        radii: ``(K,)`` disc radii [m].
        bounds: ``(x_min, y_min, x_max, y_max)`` of the area the obstacles were drawn in [m].
        boxes: ``(B, 5)`` boxes: centre x, y [m], half length, half width [m], yaw [rad].
        meta: what the generator wants to record (spacing, density, ...).
    """

    centers: np.ndarray
    radii: np.ndarray
    bounds: tuple[float, float, float, float]
    meta: dict = field(default_factory=dict)
    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))

    def __post_init__(self) -> None:
        self.centers = np.asarray(self.centers, dtype=np.float64).reshape(-1, 2)
        self.radii = np.asarray(self.radii, dtype=np.float64).reshape(-1)
        self.boxes = np.asarray(self.boxes, dtype=np.float64).reshape(-1, 5)
        if self.radii.shape[0] != self.centers.shape[0]:
            raise ValueError(f"{self.centers.shape[0]} centres but {self.radii.shape[0]} radii")
        if np.any(self.boxes[:, 2:4] <= 0):
            raise ValueError("box half length and half width must be > 0 m")

    @property
    def num_obstacles(self) -> int:
        return int(self.radii.shape[0] + self.boxes.shape[0])

    def collides(self, position: tuple[float, float], radius: float) -> bool:
        """Exact test: does a disc of ``radius`` [m] at ``position`` touch or overlap any
        obstacle? (Contact counts: a footprint at exactly its radius from an edge collides.)"""
        return footprint_hits_circles(position, radius, self.centers, self.radii) or (
            footprint_hits_boxes(position, radius, self.boxes)
        )

    def without(self, keep_clear: tuple[tuple[tuple[float, float], float], ...]) -> World:
        """This world less the discs whose edge reaches within ``r`` [m] of each ``((x, y), r)``
        (boxes are kept); the same world when none does."""
        keep = _clear_of(self.centers, self.radii, keep_clear)
        if keep.all():
            return self
        return World(self.centers[keep], self.radii[keep], self.bounds, dict(self.meta),
                     self.boxes)  # fmt: skip


def footprint_hits_circles(
    position: tuple[float, float], radius: float, centers: np.ndarray, radii: np.ndarray
) -> bool:
    """Exact test: does a disc of ``radius`` at ``position`` touch or overlap any disc
    ``(K, 2)``, ``(K,)``?"""
    if len(radii) == 0:
        return False
    d2 = (centers[:, 0] - position[0]) ** 2 + (centers[:, 1] - position[1]) ** 2
    return bool(np.any(d2 <= (radii + radius) ** 2))


def footprint_hits_boxes(position: tuple[float, float], radius: float, boxes: np.ndarray) -> bool:
    """Exact test: does a disc of ``radius`` at ``position`` touch or overlap any box
    ``(B, 5)``?"""
    if len(boxes) == 0:
        return False
    dx, dy = position[0] - boxes[:, 0], position[1] - boxes[:, 1]
    c, s = np.cos(boxes[:, 4]), np.sin(boxes[:, 4])
    # The point's distance to each box, in the box's frame.
    along = np.maximum(np.abs(dx * c + dy * s) - boxes[:, 2], 0.0)
    across = np.maximum(np.abs(-dx * s + dy * c) - boxes[:, 3], 0.0)
    return bool(np.any(along**2 + across**2 <= radius * radius))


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


# How a Table I obstacle is shaped (PoissonForestGenerator.obstacle_model).
OBSTACLE_MODELS = ("disc", "cell")


@dataclass(frozen=True)
class PoissonForestGenerator:
    """Table I worlds: obstacles by Poisson-disk sampling with a minimum centre distance.

    Attributes:
        bounds: area of the obstacles [m]; the paper's worlds are 50 m x 50 m.
        obstacle_spacing: minimum distance between obstacle centres [m] (1.5, 2 or 3 in Table I).
        obstacle_radius: radius of every obstacle [m] with ``obstacle_model="disc"``. The paper
            does not give it; 0.25 m is our choice (a 0.5 m trunk or post).
        obstacle_model: ``"disc"``: discs of ``obstacle_radius``; ``"cell"``: each obstacle is
            the one grid cell of side ``cell_size`` its centre falls in (a disc of radius
            ``cell_size / 2`` at the cell's centre), for the map and the crash check alike. The
            authors' controller turns each Gazebo obstacle into one cell (``map2grid`` in their
            ``mppi_control/scripts/mppi_control/utils.py``) and the paper's Fig. 6a plots those
            cells as dots; the size of the Gazebo objects themselves is not published.
        cell_size: the grid's cell side [m] for ``"cell"`` (the costmap's 0.05 m); cells are
            aligned with multiples of it, as the known map's grid is.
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
    obstacle_model: str = "disc"
    cell_size: float = 0.05

    def __post_init__(self) -> None:
        check_positive("obstacle_spacing", self.obstacle_spacing, "m")
        if self.obstacle_model not in OBSTACLE_MODELS:
            raise ValueError(
                f"obstacle_model must be one of {OBSTACLE_MODELS}, got {self.obstacle_model!r}"
            )
        check_positive("cell_size", self.cell_size, "m")
        if (
            self.obstacle_model == "disc"
            and not 0 < self.obstacle_radius < self.obstacle_spacing / 2
        ):
            raise ValueError(
                f"obstacle_radius must be in (0, obstacle_spacing / 2) = (0, "
                f"{self.obstacle_spacing / 2}) m, got {self.obstacle_radius}"
            )

    def __call__(self, rng: np.random.Generator) -> World:
        centers = poisson_disk(rng, self.bounds, self.obstacle_spacing)
        radius = self.obstacle_radius
        if self.obstacle_model == "cell":
            cell = self.cell_size
            centers = (np.floor(centers / cell) + 0.5) * cell
            radius = cell / 2
        centers = centers[_clear_of(centers, np.full(len(centers), radius), self.keep_clear)]
        radii = np.full(len(centers), radius)
        return World(centers, radii, self.bounds, {"obstacle_spacing": self.obstacle_spacing})


def _clear_of(
    points: np.ndarray, reach: np.ndarray, keep_clear: tuple[tuple[tuple[float, float], float], ...]
) -> np.ndarray:
    """Bool ``(K,)``: obstacles at ``points`` whose edge (``reach`` [m] from the centre) is more
    than each ``((x, y), r)`` disc's ``r`` from its centre."""
    keep = np.ones(len(points), dtype=bool)
    for (cx, cy), r in keep_clear:
        keep &= np.hypot(points[:, 0] - cx, points[:, 1] - cy) > r + reach
    return keep


# Trunk radii [m] of the authors' six Gazebo tree meshes (models_low_res/Tree1-6.dae) at 0.6 m
# above the ground, unscaled, measured from the meshes; the costmap sees trunks between 0.3 and
# 0.7 m (min/max_obstacle_height of their obstacle layer).
TREE_TRUNK_RADII = (0.32, 0.32, 0.27, 0.36, 0.20, 0.36)
# The Table II forests: 50 m x 50 m centred on the origin (Sec. IV-C; the authors' README).
FOREST_BOUNDS = (-25.0, -25.0, 25.0, 25.0)


@dataclass(frozen=True)
class ForestGenerator:
    """Table II forests: trees uniform at random in ``bounds`` (no minimum spacing, as the
    authors' Gazebo forests), ``density`` trees per m^2, each one of the authors' tree models
    scaled as theirs.

    Attributes:
        bounds: the forest's area [m]; the paper's are 50 m x 50 m (centred on the origin here).
        density: trees per m^2: 0.1 (Forest #1, 250 trees) or 0.2 (Forest #2, 500 trees).
        trunk_radii: unscaled trunk radius of each tree model [m], one drawn uniformly per tree
            (:data:`TREE_TRUNK_RADII`).
        scale: ``(min, max)`` of the uniform scale of each tree (0.3-1 in the authors' world
            files): trunks of 0.06-0.36 m.
        keep_clear: ``((x, y), r)`` discs kept free of trees, measured to the trunk's edge (the
            goal poses, 1 m).
    """

    bounds: tuple[float, float, float, float] = FOREST_BOUNDS
    density: float = 0.1
    trunk_radii: tuple[float, ...] = TREE_TRUNK_RADII
    scale: tuple[float, float] = (0.3, 1.0)
    keep_clear: tuple[tuple[tuple[float, float], float], ...] = ()

    def __post_init__(self) -> None:
        check_positive("density", self.density, "trees/m^2")
        if len(self.trunk_radii) == 0:
            raise ValueError("trunk_radii must hold at least one radius")
        for r in self.trunk_radii:
            check_positive("trunk_radii entry", r, "m")
        lo, hi = self.scale
        if not 0 < lo <= hi:
            raise ValueError(f"scale must be (min, max) with 0 < min <= max, got {self.scale}")
        x0, y0, x1, y1 = self.bounds
        if not (x1 > x0 and y1 > y0):
            raise ValueError(f"bounds must be (x_min, y_min, x_max, y_max), got {self.bounds}")

    @property
    def num_trees(self) -> int:
        """Trees drawn before the clear areas are cut out: ``density`` x area, rounded."""
        x0, y0, x1, y1 = self.bounds
        return round(self.density * (x1 - x0) * (y1 - y0))

    def __call__(self, rng: np.random.Generator) -> World:
        x0, y0, x1, y1 = self.bounds
        n = self.num_trees
        centers = np.column_stack([rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)])
        model = rng.integers(len(self.trunk_radii), size=n)
        radii = np.asarray(self.trunk_radii)[model] * rng.uniform(*self.scale, n)
        keep = _clear_of(centers, radii, self.keep_clear)
        return World(centers[keep], radii[keep], self.bounds, {"density": self.density})


@dataclass(frozen=True)
class IndoorRoomGenerator:
    """Table III's room: boxes placed by Poisson-disk sampling in ``area``, at least ``box_gap``
    of free floor between any two, inside four walls ``wall_margin`` outside it.

    Attributes:
        area: where the boxes stand [m]: the paper's 7 m x 5.5 m room.
        box_gap: the least free distance between two boxes [m], between the circles around
            them: their centres are at least ``box_gap + sqrt(2) * box_side[1]`` apart. The
            paper's obstacles "were, on average, 1.3 m apart" (Sec. V), read as the floor
            between neighbours (its robot passed between them; the authors' crash rule, no
            footprint point at 0.22 m on an inflated cell, which reaches 0.23 m from a box,
            needs 0.94 m). At 0.9 m the nearest neighbour's gap between the circles is 1.30 m
            on average over rooms 0-19, with 10.2 boxes a room (room 0: 10).
        box_side: ``(min, max)`` side of the square boxes [m], uniform (our choice; the paper
            gives none); yaw uniform.
        wall_margin: the walls stand this far outside ``area`` [m], so that goals on its edge
            (G2 at (7, 5.1)) leave the robot room.
        wall_thickness: [m].
        keep_clear: ``((x, y), r)`` discs kept free of boxes (the goals), to the box's corner.
    """

    area: tuple[float, float, float, float] = (0.0, 0.0, 7.0, 5.5)
    box_gap: float = 0.9  # a mean gap of 1.3 m, Sec. V
    box_side: tuple[float, float] = (0.3, 0.5)
    wall_margin: float = 0.8
    wall_thickness: float = 0.1
    keep_clear: tuple[tuple[tuple[float, float], float], ...] = ()

    def __post_init__(self) -> None:
        check_positive("box_gap", self.box_gap, "m")
        lo, hi = self.box_side
        if not 0 < lo <= hi:
            raise ValueError(f"box_side must be (min, max) with 0 < min <= max, got "
                             f"{self.box_side}")  # fmt: skip
        check_positive("wall_margin", self.wall_margin, "m")
        check_positive("wall_thickness", self.wall_thickness, "m")

    @property
    def center_spacing(self) -> float:
        """The least distance between box centres [m] that leaves ``box_gap`` between the
        circles around the largest boxes."""
        return self.box_gap + math.sqrt(2.0) * self.box_side[1]

    def walls(self) -> np.ndarray:
        """The four walls as boxes ``(4, 5)``, their inner faces ``wall_margin`` outside
        ``area``."""
        x0, y0, x1, y1 = self.area
        m, t = self.wall_margin, self.wall_thickness / 2
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        hx, hy = (x1 - x0) / 2 + m + 2 * t, (y1 - y0) / 2 + m + 2 * t
        return np.array([[cx, y0 - m - t, hx, t, 0.0], [cx, y1 + m + t, hx, t, 0.0],
                         [x0 - m - t, cy, hy, t, math.pi / 2],
                         [x1 + m + t, cy, hy, t, math.pi / 2]])  # fmt: skip

    def __call__(self, rng: np.random.Generator) -> World:
        centers = poisson_disk(rng, self.area, self.center_spacing)
        n = len(centers)
        half = rng.uniform(*self.box_side, n) / 2
        yaw = rng.uniform(0.0, math.pi / 2, n)
        keep = _clear_of(centers, half * math.sqrt(2.0), self.keep_clear)
        boxes = np.column_stack([centers, half, half, yaw])[keep]
        x0, y0, x1, y1 = self.area
        m = self.wall_margin + self.wall_thickness
        bounds = (x0 - m, y0 - m, x1 + m, y1 + m)
        return World(np.zeros((0, 2)), np.zeros(0), bounds, {"box_gap": self.box_gap},
                     boxes=np.vstack([self.walls(), boxes]))  # fmt: skip


follow_sources(__name__)
