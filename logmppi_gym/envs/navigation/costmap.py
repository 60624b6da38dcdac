"""Occupancy costmaps with costmap_2d's cost values and inflation.

Cells hold ``uint8`` costs: 0 free, 1-252 inflated, 253 inscribed, 254 lethal, 255 unknown.
Row ``i``, column ``j`` covers world ``[ox + j r, ox + (j + 1) r) x [oy + i r, oy + (i + 1) r)``:
rows grow with ``y``, columns with ``x`` (costmap_2d's layout).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.ndimage

from logmppi_gym.checks import check_positive

FREE = 0
INSCRIBED = 253
LETHAL = 254
NO_INFORMATION = 255
MAX_INFLATED = 252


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


def inflation_cost(
    distance: np.ndarray,
    inscribed_radius: float,
    inflation_radius: float,
    cost_scaling_factor: float,
) -> np.ndarray:
    """costmap_2d's inflation of one obstacle cell, by distance ``d`` [m] to it:
    254 at ``d = 0``, 253 for ``d <= inscribed_radius``, ``252 exp(-k (d - r_inscribed))`` up to
    ``inflation_radius``, 0 beyond. Returns uint8 of ``distance``'s shape."""
    d = np.asarray(distance, dtype=np.float64)
    decay = np.floor(MAX_INFLATED * np.exp(-cost_scaling_factor * (d - inscribed_radius)))
    cost = np.where(d <= inflation_radius, decay, 0.0)
    cost = np.where(d <= inscribed_radius, INSCRIBED, cost)
    cost = np.where(d == 0.0, LETHAL, cost)
    return cost.astype(np.uint8)


def inflate(
    lethal: np.ndarray,
    resolution: float,
    inscribed_radius: float,
    inflation_radius: float,
    cost_scaling_factor: float,
) -> np.ndarray:
    """Inflate a boolean ``(H, W)`` lethal mask into costs with :func:`inflation_cost`, using the
    Euclidean distance between cell centres (as costmap_2d's inflation layer)."""
    if inflation_radius < inscribed_radius:
        raise ValueError(
            f"inflation_radius {inflation_radius} must be >= inscribed_radius {inscribed_radius}"
        )
    lethal = np.asarray(lethal, dtype=bool)
    if not lethal.any():
        return np.zeros(lethal.shape, dtype=np.uint8)
    distance = scipy.ndimage.distance_transform_edt(~lethal) * resolution
    return inflation_cost(distance, inscribed_radius, inflation_radius, cost_scaling_factor)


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
    h, w = shape
    for (cx, cy), r in zip(centers, radii, strict=True):
        c0 = max(int(np.floor((cx - r - origin[0]) / resolution)), 0)
        c1 = min(int(np.ceil((cx + r - origin[0]) / resolution)) + 1, w)
        r0 = max(int(np.floor((cy - r - origin[1]) / resolution)), 0)
        r1 = min(int(np.ceil((cy + r - origin[1]) / resolution)) + 1, h)
        if c0 >= c1 or r0 >= r1:
            continue
        xs = origin[0] + (np.arange(c0, c1) + 0.5) * resolution
        ys = origin[1] + (np.arange(r0, r1) + 0.5) * resolution
        inside = (xs[None, :] - cx) ** 2 + (ys[:, None] - cy) ** 2 <= r * r
        mask[r0:r1, c0:c1] |= inside
    return mask
