"""Occupancy costmaps with costmap_2d's cost values and inflation.

Cells hold ``uint8`` costs: 0 free, 1-252 inflated, 253 inscribed, 254 lethal, 255 unknown.
Row ``i``, column ``j`` covers world ``[ox + j r, ox + (j + 1) r) x [oy + i r, oy + (i + 1) r)``:
rows grow with ``y``, columns with ``x`` (costmap_2d's layout).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np

from logmppi_gym.checks import check_positive
from logmppi_gym.numba_cache import follow_sources

FREE = 0
INSCRIBED = 253
LETHAL = 254
NO_INFORMATION = 255
MAX_INFLATED = 252
_ONE_BYTES = np.uint64(0x0101010101010101)
_HIGH_BITS = np.uint64(0x8080808080808080)
_LETHAL_BYTES = np.uint64(0x0101010101010101 * LETHAL)


@dataclass
class Costmap:
    """A grid of costs.

    Attributes:
        data: ``(H, W)`` uint8 costs.
        origin: ``(2,)`` world position [m] of the lower-left corner of cell ``(0, 0)``.
        resolution: cell side [m].
    """

    data: np.ndarray
    origin: np.ndarray
    resolution: float

    def __post_init__(self) -> None:
        self.data = np.asarray(self.data)
        if self.data.ndim != 2 or self.data.dtype != np.uint8:
            raise ValueError(
                f"costmap data must be (H, W) uint8, got {self.data.shape} {self.data.dtype}"
            )
        self.origin = np.asarray(self.origin, dtype=np.float64).reshape(2)
        check_positive("costmap resolution", self.resolution, "m")
        self.resolution = float(self.resolution)

    @property
    def shape(self) -> tuple[int, int]:
        return self.data.shape  # type: ignore[return-value]

    def cell_of(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(rows, cols)`` int arrays of the cells containing points ``(..., 2)`` [m]."""
        g = (np.asarray(xy, dtype=np.float64) - self.origin) / self.resolution
        return np.floor(g[..., 1]).astype(np.int64), np.floor(g[..., 0]).astype(np.int64)

    def values_at(self, xy: np.ndarray, outside: int) -> np.ndarray:
        """int64 costs of the cells under points ``(..., 2)`` [m]; ``outside`` for points off the
        map."""
        rows, cols = self.cell_of(xy)
        height, width = self.shape
        on = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
        values = np.full(rows.shape, outside, np.int64)
        values[on] = self.data[rows[on], cols[on]]
        return values


@dataclass(frozen=True)
class Inflation:
    """costmap_2d's InflationLayer parameters.

    Attributes:
        resolution: cell side [m].
        inscribed_radius: the footprint's inscribed radius [m].
        inflation_radius: [m]; as in costmap_2d, cells up to ``ceil(inflation_radius /
            resolution)`` cells from an obstacle cell are inflated (5 cells, 0.25 m, at the
            authors' 0.23 m and 0.05 m).
        cost_scaling_factor: the decay rate ``k`` [1/m].
    """

    resolution: float
    inscribed_radius: float
    inflation_radius: float
    cost_scaling_factor: float

    def __post_init__(self) -> None:
        check_positive("costmap resolution", self.resolution, "m")
        if not 0 <= self.inscribed_radius <= self.inflation_radius:
            raise ValueError(
                f"inflation_radius {self.inflation_radius} must be >= inscribed_radius "
                f"{self.inscribed_radius} >= 0"
            )
        check_positive("cost_scaling_factor", self.cost_scaling_factor, "1/m")

    @property
    def cell_radius(self) -> int:
        """costmap_2d's ``cellDistance(inflation_radius)``: the radius rounded up to cells."""
        return max(math.ceil(self.inflation_radius / self.resolution), 0)

    def cost(self, distance_cells: np.ndarray) -> np.ndarray:
        """costmap_2d's ``computeCost`` by distance to the nearest obstacle cell in cells
        (between cell centres): 254 at 0, 253 while ``d res <= inscribed_radius``, then
        ``252 exp(-k (d res - inscribed_radius))`` truncated, up to :attr:`cell_radius` cells;
        0 beyond. uint8 of ``distance_cells``' shape."""
        d = np.asarray(distance_cells, dtype=np.float64)
        metres = d * self.resolution
        decay = np.floor(
            MAX_INFLATED * np.exp(-self.cost_scaling_factor * (metres - self.inscribed_radius))
        )
        cost = np.where(d <= self.cell_radius, decay, 0.0)
        cost = np.where(metres <= self.inscribed_radius, INSCRIBED, cost)
        cost = np.where(d == 0.0, LETHAL, cost)
        return cost.astype(np.uint8)

    @functools.cached_property
    def distance_bins(self) -> tuple[np.ndarray, np.ndarray]:
        """costmap_2d's distance cache as bins: a ``(c + 2, c + 2)`` int64 table giving, for a cell
        ``(|d row|, |d col|)`` from its source obstacle cell, the index of its distance among
        the distinct distances up to :attr:`cell_radius` ``c`` (-1 beyond), and each bin's cost
        (uint8)."""
        c = self.cell_radius
        d = np.hypot(*np.mgrid[0 : c + 2, 0 : c + 2])
        values = np.unique(d[d <= c])
        index = np.where(d <= c, np.searchsorted(values, d), -1).astype(np.int64)
        return index, self.cost(values)


def inflate_layer(obstacles: np.ndarray, inflation: Inflation, out: np.ndarray) -> None:
    """The master costmap ``out`` from an obstacle layer ``obstacles`` (both ``(H, W)`` uint8
    of 0, 254 or 255), as costmap_2d's InflationLayer computes it: a wavefront from every lethal
    cell (in row-major order), cells taken in order of their distance to the obstacle cell they
    were reached from (first come first served within one distance), each costed by that
    distance, spreading to its 4 neighbours up to :attr:`Inflation.cell_radius`; the larger of
    the old and new cost is kept, and an unknown cell takes a cost only from 253 up (without
    ``inflate_unknown``). A cell whose nearest obstacle cell's wave was cut off by another's
    can end up less inflated than its Euclidean distance says, as in costmap_2d."""
    if max(obstacles.shape) > 0xFFFF:
        raise ValueError(f"costmap shape must be at most 65535 cells a side, got {obstacles.shape}")
    if out.shape != obstacles.shape or out.dtype != np.uint8 or not out.flags.c_contiguous:
        raise ValueError(
            f"out must be a C-contiguous uint8 array of the layer's shape {obstacles.shape}, got "
            f"{out.shape} {out.dtype}{'' if out.flags.c_contiguous else ', not C-contiguous'}"
        )
    index, costs = inflation.distance_bins
    obstacles = np.ascontiguousarray(obstacles)
    flat = obstacles.reshape(-1)
    # The layer as 8-byte words, which the search for lethal cells skips when none of their
    # bytes is one (most of a costmap is free or unknown).
    words = flat[: flat.size - flat.size % 8].view(np.uint64)
    lethal = int(np.count_nonzero(flat == LETHAL))
    capacity = 8 * lethal + 1024
    # A bin's queue can outgrow a guess: then again with twice the room (rare; a queue that
    # grew inside the kernel's loop made every iteration several times slower).
    while not _wavefront(obstacles, words, index, costs, out, capacity):
        capacity *= 2


@numba.njit(cache=True)
def _has_lethal_byte(word):
    """Whether any byte of the uint64 ``word`` is 254: ``x = word ^ 0xFE..FE`` has a zero byte
    then, which ``(x - 0x01..01) & ~x & 0x80..80`` tells exactly (a borrow can flag more bytes
    after the first zero one, never a word without one)."""
    x = word ^ _LETHAL_BYTES
    return ((x - _ONE_BYTES) & ~x & _HIGH_BITS) != np.uint64(0)


@numba.njit(cache=True)
def _wavefront(obstacles, words, index, costs, out, capacity):
    """``False`` when a bin needs more than ``capacity`` entries (``out`` is then unfinished).
    ``words``: the first ``8 * len(words)`` cells of ``obstacles`` (C order) as uint64."""
    height, width = obstacles.shape
    flat = obstacles.reshape(-1)
    out_flat = out.reshape(-1)
    for i in range(flat.shape[0]):  # 1-D: numba's 2-D `out[:] = obstacles` is over 10x slower
        out_flat[i] = flat[i]
    bins = costs.shape[0]
    # One FIFO array per distance bin, rows of ``queue``; an entry packs (row, col, source row,
    # source col) in 16 bits each. Entries only ever go to the bin being read or a later one, so
    # each bin is read front to back once.
    count = np.zeros(bins, np.int64)
    queue = np.empty((bins, capacity), np.int64)
    cells = flat.shape[0]
    tail = 8 * words.shape[0]
    for q in range(words.shape[0] + cells - tail):  # the words, then the cells after them
        if q < words.shape[0]:
            if not _has_lethal_byte(words[q]):
                continue
            first, last = 8 * q, 8 * q + 8
        else:
            first = tail + q - words.shape[0]
            last = first + 1
        for i in range(first, last):  # row-major order, as costmap_2d seeds its wave
            if flat[i] == LETHAL:
                if count[0] == capacity:
                    return False
                r, c = i // width, i % width
                queue[0, count[0]] = (r << 48) | (c << 32) | (r << 16) | c
                count[0] += 1
    if count[0] == 0:
        return True
    seen = np.zeros((height, width), np.bool_)
    mask = np.int64(0xFFFF)
    for b in range(bins):
        q = 0
        while q < count[b]:
            entry = queue[b, q]
            q += 1
            row = (entry >> 48) & mask
            col = (entry >> 32) & mask
            if seen[row, col]:
                continue
            seen[row, col] = True
            srow = (entry >> 16) & mask
            scol = entry & mask
            new = costs[index[abs(row - srow), abs(col - scol)]]
            old = out[row, col]
            if old == NO_INFORMATION:
                if new >= INSCRIBED:
                    out[row, col] = new
            elif new > old:
                out[row, col] = new
            # costmap_2d's order: left, below, right, above.
            for k in range(4):
                nr, nc = row, col
                if k == 0:
                    nc = col - 1
                elif k == 1:
                    nr = row - 1
                elif k == 2:
                    nc = col + 1
                else:
                    nr = row + 1
                if nr < 0 or nr >= height or nc < 0 or nc >= width or seen[nr, nc]:
                    continue
                nb = index[abs(nr - srow), abs(nc - scol)]
                # Beyond the radius, or a bin already passed (never read again in costmap_2d's
                # ordered map either).
                if nb < b:
                    continue
                if count[nb] == capacity:
                    return False
                queue[nb, count[nb]] = (nr << 48) | (nc << 32) | (srow << 16) | scol
                count[nb] += 1
    return True


def inflate(lethal: np.ndarray, inflation: Inflation) -> np.ndarray:
    """Inflate a boolean ``(H, W)`` lethal mask into costs (:func:`inflate_layer` over a layer
    with no unknown cells)."""
    obstacles = np.where(np.asarray(lethal, dtype=bool), LETHAL, FREE).astype(np.uint8)
    out = np.empty_like(obstacles)
    inflate_layer(obstacles, inflation, out)
    return out


def rasterize_circles(
    centers: np.ndarray,
    radii: np.ndarray,
    shape: tuple[int, int],
    origin: np.ndarray,
    resolution: float,
) -> np.ndarray:
    """``(H, W)`` bool: cells whose centre lies inside any circle ``(K, 2)``, ``(K,)`` [m]."""
    mask = np.zeros(shape, dtype=bool)
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    if len(radii) != len(centers):
        raise ValueError(f"radii: one per circle, got {len(radii)} for {len(centers)} centers")
    for (cx, cy), r in zip(centers, radii, strict=True):
        near = _cells_near(cx, cy, r, shape, origin, resolution)
        if near is None:
            continue
        rows, cols, dx, dy = near
        mask[rows, cols] |= dx[None, :] ** 2 + dy[:, None] ** 2 <= r * r
    return mask


def _cells_near(
    cx: float,
    cy: float,
    reach: float,
    shape: tuple[int, int],
    origin: np.ndarray,
    resolution: float,
) -> tuple[slice, slice, np.ndarray, np.ndarray] | None:
    """The grid's rows and columns within ``reach`` [m] of ``(cx, cy)`` along each axis, and the
    offsets [m] of their cell centres from it (columns, rows); ``None`` when none lie there."""
    h, w = shape
    c0 = max(int(np.floor((cx - reach - origin[0]) / resolution)), 0)
    c1 = min(int(np.ceil((cx + reach - origin[0]) / resolution)) + 1, w)
    r0 = max(int(np.floor((cy - reach - origin[1]) / resolution)), 0)
    r1 = min(int(np.ceil((cy + reach - origin[1]) / resolution)) + 1, h)
    if c0 >= c1 or r0 >= r1:
        return None
    dx = origin[0] + (np.arange(c0, c1) + 0.5) * resolution - cx
    dy = origin[1] + (np.arange(r0, r1) + 0.5) * resolution - cy
    return slice(r0, r1), slice(c0, c1), dx, dy


def rasterize_boxes(
    boxes: np.ndarray, shape: tuple[int, int], origin: np.ndarray, resolution: float
) -> np.ndarray:
    """``(H, W)`` bool: cells whose centre lies inside any box ``(B, 5)``: centre x, y [m],
    half length, half width [m], yaw [rad]."""
    mask = np.zeros(shape, dtype=bool)
    for cx, cy, hl, hw, yaw in np.asarray(boxes, dtype=np.float64).reshape(-1, 5):
        near = _cells_near(cx, cy, math.hypot(hl, hw), shape, origin, resolution)
        if near is None:
            continue
        rows, cols, dx, dy = near
        c, s = math.cos(yaw), math.sin(yaw)
        along = dx[None, :] * c + dy[:, None] * s
        across = -dx[None, :] * s + dy[:, None] * c
        mask[rows, cols] |= (np.abs(along) <= hl) & (np.abs(across) <= hw)
    return mask


follow_sources(__name__)
