"""What the robot observes of its world: a window of the known map, or a lidar-built costmap.

A sensor turns the world (the truth) into the costmap the controller reads; the controller never
sees the world. ``"known"`` rasterises and inflates the whole map once per world and shows the
robot-centred window of it; ``"lidar"`` scans (:mod:`.lidar`) and builds a
:class:`~logmppi_gym.envs.navigation.rolling.RollingCostmap`, so obstacles appear only once seen,
moving ones included.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from logmppi_gym.checks import check_non_negative, check_positive
from logmppi_gym.envs.navigation.costmap import (
    Costmap,
    Inflation,
    inflate,
    rasterize_boxes,
    rasterize_circles,
)
from logmppi_gym.envs.navigation.lidar import Lidar, LidarConfig
from logmppi_gym.envs.navigation.rolling import RollingCostmap
from logmppi_gym.envs.navigation.worlds import World

SENSORS = ("known", "lidar")
# The paper's local costmap: 240 x 240 cells at 0.05 m (Sec. IV-C, [code] local costmap).
LIDAR_WINDOW = 12.0
# Rounding room for update steps counted in floats: 58 steps x 0.02 s x 25 Hz is 28.999999999999996.
_RATE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class CostmapConfig:
    """The costmap the robot observes (costmap_2d conventions).

    Attributes:
        resolution: cell side [m] (0.05, the paper's local costmap).
        window: side of the robot-centred square window [m]. ``None``: with the known map, every
            obstacle a horizon of ``lookahead`` at ``v_des`` can reach is inside,
            ``2 (lookahead v_des + 1)``; with the lidar, 12 m (240 cells, Sec. IV-C). The
            authors' controller reads 12 m with the map known too (``costmap_size: 240`` in
            their ``mppi_params_sim.yaml``); cells off the window are free for the controller.
        lookahead: that horizon [s] (the controller's t_p = 5 s, Sec. IV-B1).
        inscribed_radius: the footprint's inscribed radius [m]; ``None``: the robot's
            ``footprint_radius`` (0.22 m, the authors' footprint).
        inflation_radius: [m], 0.23 as in the authors' costmap parameters.
        cost_scaling_factor: costmap_2d's decay rate ``k`` [1/m] (its default, 10).
        obstacle_range: lidar returns within this are marked [m] (8, [code]).
        raytrace_range: lidar beams clear free space up to this [m] (6, [code]).
        track_unknown_space: unseen cells are 255 (unknown), not 0 (free), in the lidar costmap.
        clear_no_return: a lidar beam with no return clears up to ``raytrace_range``.
        update_frequency: costmap_2d's ``update_frequency`` [Hz] for the lidar costmap: at this
            rate, at most once per control step, the window rolls to the robot and the latest
            scan is cleared, marked and inflated; in between the robot observes the same
            costmap (the authors' 20 Hz: at 50 Hz control, updates 3, 2, 3, 2 steps apart).
            ``None``: at every control step. The known map has no update rate.
    """

    resolution: float = 0.05
    window: float | None = None
    lookahead: float = 5.0  # t_p, Sec. IV-B1
    inscribed_radius: float | None = None
    inflation_radius: float = 0.23  # [code] costmap parameters
    cost_scaling_factor: float = 10.0
    obstacle_range: float = 8.0  # [code] costmap parameters
    raytrace_range: float = 6.0  # [code] costmap parameters
    track_unknown_space: bool = True
    clear_no_return: bool = True
    update_frequency: float | None = None  # None: every step; [code] local costmap: 20 Hz

    def __post_init__(self) -> None:
        check_positive("resolution", self.resolution, "m")
        if self.window is not None:
            check_positive("window", self.window, "m")
        check_positive("lookahead", self.lookahead, "s")
        check_non_negative("inflation_radius", self.inflation_radius, "m")
        if self.inscribed_radius is not None:
            check_non_negative("inscribed_radius", self.inscribed_radius, "m")
            self.inscribed(self.inscribed_radius)
        check_positive("cost_scaling_factor", self.cost_scaling_factor, "1/m")
        check_positive("obstacle_range", self.obstacle_range, "m")
        check_positive("raytrace_range", self.raytrace_range, "m")
        if self.update_frequency is not None:
            check_positive("update_frequency", self.update_frequency, "Hz")
        for name in ("track_unknown_space", "clear_no_return"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")

    def inscribed(self, footprint_radius: float) -> float:
        """The inscribed radius [m]: ``inscribed_radius``, or a robot's ``footprint_radius``
        [m] when that is ``None``; it must not exceed the inflation radius."""
        if self.inscribed_radius is None:
            r, source = footprint_radius, "the robot's footprint_radius"
        else:
            r, source = self.inscribed_radius, "inscribed_radius"
        if not r <= self.inflation_radius:
            raise ValueError(
                f"inflation_radius must be >= the inscribed radius ({r} m, {source}), got "
                f"{self.inflation_radius}"
            )
        return r

    def inflation(self, footprint_radius: float) -> Inflation:
        """The inflation layer for a robot of ``footprint_radius`` [m]."""
        return Inflation(self.resolution, self.inscribed(footprint_radius),
                         self.inflation_radius, self.cost_scaling_factor)  # fmt: skip

    def window_cells(self, v_des: float, sensor: str = "known") -> int:
        """Side of the window [cells] at desired speed ``v_des`` [m/s] for ``sensor``."""
        if self.window is not None:
            side = self.window
        elif sensor == "lidar":
            side = LIDAR_WINDOW
        else:
            side = 2.0 * (self.lookahead * v_des + 1.0)
        return math.ceil(side / self.resolution)


def rasterize(world: World, shape: tuple[int, int], origin: np.ndarray, res: float) -> np.ndarray:
    """``(H, W)`` bool: cells whose centre lies inside any of ``world``'s obstacles."""
    return rasterize_circles(world.centers, world.radii, shape, origin, res) | rasterize_boxes(
        world.boxes, shape, origin, res
    )


class KnownMapSensor:
    """The known map: the whole world rasterised and inflated at each reset, observed as the
    robot-centred window (snapped to the map's grid), with moving obstacles' current discs."""

    name = "known"

    def __init__(self, config: CostmapConfig, inflation: Inflation, cells: int) -> None:
        if config.update_frequency is not None:
            raise ValueError(
                f"update_frequency={config.update_frequency!r} is the lidar costmap's update "
                "rate; costmap='known' shows the map as it is (pass update_frequency=None, or "
                "costmap='lidar')"
            )
        self.config, self.inflation, self.cells = config, inflation, cells

    def spaces(self) -> dict[str, spaces.Space]:
        return {}

    def reset(self, world: World, pose: tuple[float, float, float], points: np.ndarray,
              rng: np.random.Generator) -> None:  # fmt: skip
        """Build the global map over ``world.bounds`` and ``points`` ``(K, 2)`` (start and
        goals), with room for a window around each."""
        res = self.config.resolution
        x0, y0, x1, y1 = world.bounds
        margin = self.cells * res / 2 + 1.0
        lo = np.minimum([x0, y0], points.min(axis=0)) - margin
        hi = np.maximum([x1, y1], points.max(axis=0)) + margin
        # Snap the origin to the grid so every window is a plain slice of the global map.
        origin = np.floor(lo / res) * res
        shape = tuple(int(v) for v in np.ceil((hi - origin) / res)[::-1])
        self._lethal = rasterize(world, shape, origin, res)
        self.global_costmap = Costmap(inflate(self._lethal, self.inflation), origin, res)
        self._moving: tuple[np.ndarray, np.ndarray] | None = None

    def sense(self, world: World, pose: tuple[float, float, float], rng: np.random.Generator,
              step: int, moving: tuple[np.ndarray, np.ndarray] | None = None) -> None:  # fmt: skip
        """Keep the moving obstacles' discs, which the map shows where they are now."""
        self._moving = moving

    def costmap(self, pose: tuple[float, float, float]) -> Costmap:
        gm = self.global_costmap
        n = self.cells
        row, col = gm.cell_of(np.array(pose[:2]))
        r0, c0 = int(row) - n // 2, int(col) - n // 2
        origin = gm.origin + np.array([c0, r0]) * gm.resolution
        if self._moving is None:
            return Costmap(_window(gm.data, r0, c0, n, n), origin, gm.resolution)
        # Moving discs: inflate the window again with them, from a margin of the inflation's
        # reach so that obstacles just outside still inflate into it.
        m = self.inflation.cell_radius
        lethal = _window(self._lethal, r0 - m, c0 - m, n + 2 * m, n + 2 * m)
        lethal |= rasterize_circles(*self._moving, lethal.shape, origin - m * gm.resolution,
                                    gm.resolution)  # fmt: skip
        data = inflate(lethal, self.inflation)[m : m + n, m : m + n]
        return Costmap(np.ascontiguousarray(data), origin, gm.resolution)

    def observation(self) -> dict[str, np.ndarray]:
        return {}


def _window(grid: np.ndarray, r0: int, c0: int, rows: int, cols: int) -> np.ndarray:
    """A copy of ``grid[r0 : r0 + rows, c0 : c0 + cols]``, zeros where it lies off the grid."""
    h, w = grid.shape
    out = np.zeros((rows, cols), dtype=grid.dtype)
    rs, cs = max(r0, 0), max(c0, 0)
    re, ce = min(r0 + rows, h), min(c0 + cols, w)
    if rs < re and cs < ce:
        out[rs - r0 : re - r0, cs - c0 : ce - c0] = grid[rs:re, cs:ce]
    return out


class LidarSensor:
    """A :class:`~logmppi_gym.envs.navigation.lidar.Lidar` at the robot's centre feeding a
    :class:`~logmppi_gym.envs.navigation.rolling.RollingCostmap`; adds ``"scan"`` to the
    observation."""

    name = "lidar"

    def __init__(
        self, config: CostmapConfig, inflation: Inflation, cells: int, lidar: LidarConfig,
        dt: float,
    ) -> None:  # fmt: skip
        rate = config.update_frequency
        if rate is not None and rate * dt > 1.0 + _RATE_TOLERANCE:
            raise ValueError(
                f"update_frequency must be at most the control rate 1/dt = {1.0 / dt:g} Hz (the "
                f"costmap updates at most once per step), got {rate!r}; None: every step"
            )
        self.config = config
        self.dt = float(dt)
        max_range = lidar.max_range if lidar.max_range is not None else config.obstacle_range
        self.lidar = Lidar(lidar, max_range)
        self.rolling = RollingCostmap(cells, inflation, config.obstacle_range,
                                      config.raytrace_range, config.track_unknown_space,
                                      config.clear_no_return)  # fmt: skip
        self.ranges = np.full(len(self.lidar.angles), self.lidar.max_range)
        self.hits = np.zeros(len(self.lidar.angles), dtype=bool)
        self._unapplied = False  # a scan the costmap has not taken in yet

    def spaces(self) -> dict[str, spaces.Space]:
        n = len(self.lidar.angles)
        return {"scan": spaces.Box(0.0, self.lidar.max_range, (n,), np.float32)}

    def reset(self, world: World, pose: tuple[float, float, float], points: np.ndarray,
              rng: np.random.Generator) -> None:  # fmt: skip
        self.lidar.bind(world)
        self.rolling.reset(pose[:2])
        self.scan_pose = pose
        self._unapplied = False

    def sense(self, world: World, pose: tuple[float, float, float], rng: np.random.Generator,
              step: int, moving: tuple[np.ndarray, np.ndarray] | None = None) -> None:  # fmt: skip
        """On a scan step, scan; on an update step (:meth:`updates_at`), roll the window to
        ``pose`` and clear, mark and inflate the latest scan (costmap_2d keeps only the
        latest observation of a source), or, with no new scan, inflate again if the window
        moved."""
        if step % self.lidar.config.scan_every == 0:
            centers, radii = moving if moving is not None else (None, None)
            self.ranges, self.hits = self.lidar.scan(pose, rng, centers, radii)
            self.scan_pose = pose
            self._unapplied = True
        if not self.updates_at(step):
            return
        moved = self.rolling.move_to(pose[:2])
        if self._unapplied:
            self.rolling.update_along(self.scan_pose[:2], self.lidar.directions, self.ranges,
                                      self.hits)  # fmt: skip
            self._unapplied = False
        elif moved:
            self.rolling.inflate()

    def updates_at(self, step: int) -> bool:
        """Whether the costmap updates at control step ``step`` (0 at reset): at every step
        without ``update_frequency``, else at the steps in which ``step dt f`` passes a whole
        number."""
        rate = self.config.update_frequency
        if rate is None or step == 0:
            return True
        now, before = step * self.dt * rate, (step - 1) * self.dt * rate
        return math.floor(now + _RATE_TOLERANCE) > math.floor(before + _RATE_TOLERANCE)

    def costmap(self, pose: tuple[float, float, float]) -> Costmap:
        return self.rolling.costmap()

    def hit_points(self) -> np.ndarray:
        """``(K, 2)`` world positions [m] of the last scan's returns (for the viewer)."""
        pose = self.scan_pose
        a = pose[2] + self.lidar.angles[self.hits]
        r = self.ranges[self.hits]
        return np.column_stack([pose[0] + r * np.cos(a), pose[1] + r * np.sin(a)])

    def observation(self) -> dict[str, np.ndarray]:
        return {"scan": self.ranges.astype(np.float32)}


def make_sensor(name: str, config: CostmapConfig, inflation: Inflation, cells: int,
                lidar: LidarConfig | None, dt: float) -> Any:  # fmt: skip
    """The sensor called ``name`` (one of :data:`SENSORS`) of a robot stepped every ``dt``
    [s]."""
    if name == "known":
        if lidar is not None:
            raise ValueError("lidar settings were given but costmap='known' has no lidar; "
                             "pass costmap='lidar'")  # fmt: skip
        return KnownMapSensor(config, inflation, cells)
    if name == "lidar":
        return LidarSensor(config, inflation, cells, lidar if lidar is not None else LidarConfig(),
                           dt)  # fmt: skip
    raise ValueError(f"costmap must be one of {SENSORS}, got {name!r}")
