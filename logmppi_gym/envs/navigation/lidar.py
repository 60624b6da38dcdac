"""A planar lidar: the paper's Velodyne VLP-16 flattened to one ring, cast against the world.

Beams leave the robot's centre at evenly spaced angles of the body frame. Each returns the
distance to the first disc or box it meets in ``[min_range, max_range]``; a beam that meets
nothing there (or meets something nearer than ``min_range``, which a real scanner drops) reads
``max_range`` and is a *no return*. Static obstacles are looked up through a uniform grid of
buckets (:class:`SpatialIndex`), so a scan tests only the obstacles near the robot whatever the
forest's size; moving discs (pedestrians) are tested every scan without an index.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from logmppi_gym.checks import check_non_negative, check_positive, is_int
from logmppi_gym.envs.navigation.worlds import World
from logmppi_gym.numba_cache import follow_sources

# The authors' simulated VLP-16 (velodyne_description VLP-16.urdf.xacro as their Jackal mounts it):
# Gaussian range noise of 0.008 m; 1875 samples per turn, 0.4-20 m, 20 Hz.
VLP16_RANGE_NOISE = 0.008


@dataclass(frozen=True)
class LidarConfig:
    """The scanner (Sec. IV-C and V: a VLP-16, 360 deg at 0.1-0.4 deg, flattened to one ring).

    The authors simulated theirs with 1875 beams, 0.4-20 m, 0.008 m noise, at 20 Hz. Returns
    beyond the costmap's 8 m are never marked, and in a forest such a scanner almost always
    returns from some tree past the 6 m raytrace range, so its beams clear up to 6 m; here a
    beam reads to ``max_range`` (8 m) and one with no return clears as far
    (``CostmapConfig.clear_no_return``), which costs less to cast and marks the same.

    Attributes:
        beams: beams per scan (1800: a full circle at 0.2 deg).
        fov: field of view [rad], centred on the heading (``2 pi``: all around).
        min_range: nearer hits are dropped [m] (0.1).
        max_range: [m]; ``None``: the costmap's ``obstacle_range`` (8 m, the authors' costmap).
        range_noise_std: standard deviation of Gaussian noise on each return [m] (0: none),
            drawn from the env's ``np_random``; noisy returns stay in ``[min_range, max_range]``.
        scan_every: a scan every this many control steps (1: at 50 Hz).
    """

    beams: int = 1800
    fov: float = 2.0 * math.pi
    min_range: float = 0.1
    max_range: float | None = None
    range_noise_std: float = 0.0
    scan_every: int = 1

    def __post_init__(self) -> None:
        if not (is_int(self.beams) and self.beams >= 1):
            raise ValueError(f"beams must be an integer >= 1, got {self.beams!r}")
        check_positive("fov", self.fov, "rad")
        if not self.fov <= 2.0 * math.pi:
            raise ValueError(f"fov must be in (0, 2 pi] rad, got {self.fov}")
        check_non_negative("min_range", self.min_range, "m")
        if self.max_range is not None:
            check_positive("max_range", self.max_range, "m")
            self.check_ranges(self.max_range)
        check_non_negative("range_noise_std", self.range_noise_std, "m")
        if not (is_int(self.scan_every) and self.scan_every >= 1):
            raise ValueError(f"scan_every must be an integer >= 1, got {self.scan_every!r}")

    def check_ranges(self, max_range: float) -> float:
        """``max_range`` [m] once checked against ``min_range``."""
        if not self.min_range < max_range:
            raise ValueError(f"max_range ({max_range} m) must be > min_range "
                             f"({self.min_range} m)")  # fmt: skip
        return max_range

    def beam_angles(self) -> np.ndarray:
        """``(beams,)`` float64 beam angles in the body frame [rad]: a full circle starts at
        ``-pi``; a narrower ``fov`` spans ``[-fov / 2, fov / 2]``."""
        if self.fov >= 2.0 * math.pi:
            return -math.pi + np.arange(self.beams) * (2.0 * math.pi / self.beams)
        if self.beams == 1:
            return np.zeros(1)
        return np.linspace(-self.fov / 2, self.fov / 2, self.beams)


class SpatialIndex:
    """A uniform grid of buckets over a world's static obstacles (discs, then boxes by
    number), each bucket listing the obstacles whose bounding square overlaps it (CSR)."""

    def __init__(self, world: World, bucket: float = 1.0) -> None:
        check_positive("bucket", bucket, "m")
        self.bucket = float(bucket)
        boxes = world.boxes
        reach_box = np.hypot(boxes[:, 2], boxes[:, 3])
        centers = np.vstack([world.centers, boxes[:, :2]])
        reach = np.concatenate([world.radii, reach_box])
        if len(centers):
            lo = (centers - reach[:, None]).min(axis=0)
            hi = (centers + reach[:, None]).max(axis=0)
        else:
            lo, hi = np.zeros(2), np.ones(2)
        self.origin = np.floor(lo / bucket) * bucket
        self.shape = tuple(int(n) for n in np.ceil((hi - self.origin) / bucket).astype(int) + 1)
        lists: list[list[int]] = [[] for _ in range(self.shape[0] * self.shape[1])]
        nx = self.shape[0]
        for k, (c, r) in enumerate(zip(centers, reach, strict=True)):
            i0, j0 = np.floor((c - r - self.origin) / bucket).astype(int)
            i1, j1 = np.floor((c + r - self.origin) / bucket).astype(int)
            for j in range(j0, j1 + 1):
                for i in range(i0, i1 + 1):
                    lists[j * nx + i].append(k)
        self.start = np.zeros(len(lists) + 1, dtype=np.int64)
        self.start[1:] = np.cumsum([len(b) for b in lists])
        self.items = np.array([k for b in lists for k in b], dtype=np.int64)
        self.num_discs = len(world.radii)


# No moving obstacles: the ray caster's empty arrays, made once.
_NO_CENTERS = np.zeros((0, 2))
_NO_RADII = np.zeros(0)


class Lidar:
    """Casts :class:`LidarConfig`'s beams in a :class:`World`; :meth:`bind` once per world."""

    def __init__(self, config: LidarConfig, max_range: float) -> None:
        self.config = config
        self.max_range = config.check_ranges(float(max_range))
        self.angles = config.beam_angles()
        # The beams' unit vectors in the sensor frame: a scan turns them by the heading (four
        # products a beam) instead of calling cos and sin for each beam.
        self._cos = np.cos(self.angles)
        self._sin = np.sin(self.angles)
        self.directions = (self._cos, self._sin)  # of the last scan; heading 0 before one
        self._index: SpatialIndex | None = None

    def bind(self, world: World) -> None:
        """Index ``world``'s static obstacles for the scans that follow (a fixed forest is the
        same world at every reset: its index is kept, so a bound world must not change)."""
        if self._index is None or world is not self._world:
            self._index = SpatialIndex(world)
        self._world = world
        self._seen = np.zeros(len(world.radii) + len(world.boxes), dtype=np.int64)
        self._scans = 0

    def scan(
        self,
        pose: tuple[float, float, float],
        rng: np.random.Generator | None = None,
        moving_centers: np.ndarray | None = None,
        moving_radii: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One scan from ``pose`` (x, y [m], heading [rad]).

        Returns:
            ranges ``(beams,)`` float64 [m] (``max_range`` for no return) and hits
            ``(beams,)`` bool (a return). The beams' world directions are then
            :attr:`directions`.
        """
        if self._index is None:
            raise RuntimeError("Lidar.scan before bind(world)")
        idx, world = self._index, self._world
        self._scans += 1
        beams = len(self.angles)
        ranges = np.empty(beams, dtype=np.float64)
        self.directions = (np.empty(beams), np.empty(beams))
        _cast(
            float(pose[0]), float(pose[1]), float(pose[2]), self.angles, self._cos, self._sin,
            *self.directions,
            self.config.fov >= 2.0 * math.pi, self.config.min_range,
            self.max_range, world.centers, world.radii, world.boxes, idx.origin, idx.bucket,
            idx.shape[0], idx.shape[1], idx.start, idx.items, self._seen, self._scans,
            _NO_CENTERS if moving_centers is None else np.asarray(moving_centers, np.float64),
            _NO_RADII if moving_radii is None else np.asarray(moving_radii, np.float64),
            ranges,
        )  # fmt: skip
        hits = ranges < self.max_range
        std = self.config.range_noise_std
        if std > 0 and rng is not None:
            noisy = ranges + rng.normal(0.0, std, ranges.shape)
            np.clip(noisy, self.config.min_range, self.max_range, out=noisy)
            ranges = np.where(hits, noisy, ranges)
        return ranges, hits


@numba.njit(cache=True)
def _ray_disc(px, py, c, s, cx, cy, r):
    """Distance along the unit ray ``(c, s)`` from ``(px, py)`` to a disc; inf when missed,
    0 when starting inside."""
    dx = cx - px
    dy = cy - py
    b = dx * c + dy * s
    d2 = dx * dx + dy * dy
    if d2 <= r * r:
        return 0.0
    if b <= 0.0:
        return np.inf
    perp2 = d2 - b * b
    if perp2 >= r * r:
        return np.inf
    return b - math.sqrt(r * r - perp2)


@numba.njit(cache=True)
def _ray_box(px, py, c, s, box):
    """Distance along the unit ray ``(c, s)`` to an oriented box (slab test in its frame)."""
    cb = math.cos(box[4])
    sb = math.sin(box[4])
    ox = (px - box[0]) * cb + (py - box[1]) * sb
    oy = -(px - box[0]) * sb + (py - box[1]) * cb
    dx = c * cb + s * sb
    dy = -c * sb + s * cb
    t0, t1 = -np.inf, np.inf
    for o, d, h in ((ox, dx, box[2]), (oy, dy, box[3])):
        if abs(d) < 1e-12:
            if abs(o) > h:
                return np.inf
        else:
            a = (-h - o) / d
            b = (h - o) / d
            if a > b:
                a, b = b, a
            t0 = max(t0, a)
            t1 = min(t1, b)
    if t0 > t1 or t1 < 0.0:
        return np.inf
    return max(t0, 0.0)


@numba.njit(cache=True)
def _beam_span(phi, alpha, heading, first, step, beams, full):
    """First and last beam (unwrapped indices) whose angle may lie in ``phi +- alpha``, one beam
    of margin each side."""
    if step == 0.0:
        return 0, beams - 1
    rel = phi - heading
    rel -= 2.0 * math.pi * math.floor((rel + math.pi) / (2.0 * math.pi))
    lo = math.ceil((rel - alpha - first) / step) - 1
    hi = math.floor((rel + alpha - first) / step) + 1
    if full:
        if hi - lo >= beams:
            return 0, beams - 1
        return lo, hi
    return max(lo, 0), min(hi, beams - 1)


@numba.njit(cache=True)
def _cast(px, py, heading, angles, cos_a, sin_a, cos_b, sin_b, full, min_range, max_range,
          centers, radii, boxes, origin, bucket, nx, ny, start, items, seen, stamp,
          moving_centers, moving_radii, out):  # fmt: skip
    """Fill ``out`` with each beam's range, the beams at ``angles`` (their unit vectors
    ``(cos_a, sin_a)``) from ``heading``, and ``(cos_b, sin_b)`` with their world directions:
    gather the static obstacles of the buckets within ``max_range`` once (each once, by
    ``seen``), then test each obstacle against only the beams its bearing interval covers
    (``full``: the beams are a full circle, and wrap)."""
    beams = angles.shape[0]
    first = angles[0]
    step = (angles[-1] - angles[0]) / (beams - 1) if beams > 1 else 0.0
    ch = math.cos(heading)
    sh = math.sin(heading)
    for b in range(beams):
        cos_b[b] = ch * cos_a[b] - sh * sin_a[b]
        sin_b[b] = sh * cos_a[b] + ch * sin_a[b]
        out[b] = np.inf
    i0 = max(math.floor((px - max_range - origin[0]) / bucket), 0)
    i1 = min(math.floor((px + max_range - origin[0]) / bucket), nx - 1)
    j0 = max(math.floor((py - max_range - origin[1]) / bucket), 0)
    j1 = min(math.floor((py + max_range - origin[1]) / bucket), ny - 1)
    num_discs = radii.shape[0]
    num_static = seen.shape[0]
    near = np.empty(num_static + moving_radii.shape[0], np.int64)
    count = 0
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            b = j * nx + i
            for q in range(start[b], start[b + 1]):
                k = items[q]
                if seen[k] != stamp:
                    seen[k] = stamp
                    near[count] = k
                    count += 1
    for k in range(moving_radii.shape[0]):
        near[count] = num_static + k
        count += 1
    for q in range(count):
        k = near[q]
        is_box = num_discs <= k < num_static
        if is_box:
            box = boxes[k - num_discs]
            cx, cy = box[0], box[1]
            reach = math.sqrt(box[2] * box[2] + box[3] * box[3])
        elif k < num_discs:
            cx, cy, reach = centers[k, 0], centers[k, 1], radii[k]
        else:
            m = k - num_static
            cx, cy, reach = moving_centers[m, 0], moving_centers[m, 1], moving_radii[m]
        dx = cx - px
        dy = cy - py
        d = math.sqrt(dx * dx + dy * dy)
        if d - reach >= max_range:
            continue
        if d <= reach:  # the sensor may be inside the bounding circle: every beam
            lo, hi = 0, beams - 1
        else:
            lo, hi = _beam_span(math.atan2(dy, dx), math.asin(reach / d), heading, first, step,
                                beams, full)  # fmt: skip
        for u in range(lo, hi + 1):
            b = u % beams
            if is_box:
                t = _ray_box(px, py, cos_b[b], sin_b[b], box)
            else:
                t = _ray_disc(px, py, cos_b[b], sin_b[b], cx, cy, reach)
            if t < out[b]:
                out[b] = t
    for b in range(beams):
        if not (min_range <= out[b] < max_range):
            out[b] = max_range


follow_sources(__name__)
