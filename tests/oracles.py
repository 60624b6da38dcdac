"""Independent references for the tests, written apart from the package's kernels: ports of ROS
costmap_2d's rules (plain Python, costmap_2d's own data structures) and the counter noise's
documented recipe in Python integers and libm."""

from __future__ import annotations

import bisect
import math

import numpy as np

LETHAL, INSCRIBED, UNKNOWN, FREE = 254, 253, 255, 0


def costmap2d_compute_cost(distance_cells: float, resolution: float, inscribed: float,
                           k: float) -> int:  # fmt: skip
    """``InflationLayer::computeCost``: the cost of a cell ``distance_cells`` from an obstacle."""
    if distance_cells == 0:
        return LETHAL
    if distance_cells * resolution <= inscribed:
        return INSCRIBED
    return int(252 * math.exp(-k * (distance_cells * resolution - inscribed)))


def costmap2d_inflate(
    master: np.ndarray, resolution: float, inscribed: float, inflation_radius: float, k: float
) -> np.ndarray:
    """``InflationLayer::updateCosts`` over the whole grid: an ordered map from distance to the
    cells queued at it (lethal cells in row-major order at 0), each cell costed from the source
    it is first popped with, its 4 neighbours (left, below, right, above) queued at their
    distance to that source up to ``cellDistance(inflation_radius)``; keys before the
    iterator are never visited."""
    h, w = master.shape
    out = master.copy()
    cell_radius = int(max(0.0, math.ceil(inflation_radius / resolution)))
    seen = np.zeros((h, w), bool)
    bins = {0.0: [(r, c, r, c) for r in range(h) for c in range(w) if master[r, c] == LETHAL]}
    keys = [0.0]
    pos = 0
    while pos < len(keys):
        queue = bins[keys[pos]]
        i = 0
        while i < len(queue):
            r, c, sr, sc = queue[i]
            i += 1
            if seen[r, c]:
                continue
            seen[r, c] = True
            cost = costmap2d_compute_cost(math.hypot(r - sr, c - sc), resolution, inscribed, k)
            old = out[r, c]
            if old == UNKNOWN:
                if cost >= INSCRIBED:
                    out[r, c] = cost
            else:
                out[r, c] = max(old, cost)
            for nr, nc in ((r, c - 1), (r - 1, c), (r, c + 1), (r + 1, c)):
                if 0 <= nr < h and 0 <= nc < w and not seen[nr, nc]:
                    d = math.hypot(nr - sr, nc - sc)
                    if d > cell_radius:
                        continue
                    if d not in bins:
                        at = bisect.bisect_left(keys, d)
                        keys.insert(at, d)
                        bins[d] = []
                        if at <= pos:
                            pos += 1
                    bins[d].append((nr, nc, sr, sc))
        pos += 1
    return out


def costmap2d_raytrace(x0: int, y0: int, x1: int, y1: int, max_length: int) -> list[tuple]:
    """``Costmap2D::raytraceLine`` with ``bresenham2D``: the (column, row) cells it visits."""
    dx, dy = x1 - x0, y1 - y0
    abs_dx, abs_dy = abs(dx), abs(dy)
    off_x = 1 if dx > 0 else -1
    off_y = 1 if dy > 0 else -1
    dist = math.hypot(dx, dy)
    scale = 1.0 if dist == 0.0 else min(1.0, max_length / dist)
    cells = []
    x, y = x0, y0
    if abs_dx >= abs_dy:
        error = abs_dx // 2
        for _ in range(min(int(scale * abs_dx), abs_dx)):
            cells.append((x, y))
            x += off_x
            error += abs_dy
            if error >= abs_dx:
                y += off_y
                error -= abs_dx
    else:
        error = abs_dy // 2
        for _ in range(min(int(scale * abs_dy), abs_dy)):
            cells.append((x, y))
            y += off_y
            error += abs_dx
            if error >= abs_dy:
                x += off_x
                error -= abs_dy
    cells.append((x, y))
    return cells


def ray_range(px: float, py: float, angle: float, centers, radii, boxes, max_range: float) -> float:
    """The nearest hit of a ray with discs (the quadratic's smaller root) and oriented boxes
    (their four edges as segments), or ``max_range`` when none is nearer; a start inside an
    obstacle is a hit at 0."""
    d = np.array([math.cos(angle), math.sin(angle)])
    p = np.array([px, py])
    best = math.inf
    for (cx, cy), r in zip(centers, radii, strict=True):
        f = p - (cx, cy)
        b = float(f @ d)
        disc = b * b - (float(f @ f) - r * r)
        if float(f @ f) <= r * r:
            return 0.0
        if disc >= 0:
            t = -b - math.sqrt(disc)
            if t >= 0:
                best = min(best, t)
    for bx, by, hl, hw, yaw in boxes:
        u, v = np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])
        corners = [np.array([bx, by]) + su * hl * u + sv * hw * v
                   for su, sv in ((1, 1), (-1, 1), (-1, -1), (1, -1))]  # fmt: skip
        rel = p - (bx, by)
        if abs(rel @ u) <= hl and abs(rel @ v) <= hw:
            return 0.0
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            e = b - a
            den = d[0] * e[1] - d[1] * e[0]
            if abs(den) < 1e-15:
                continue
            w = a - p
            t = (w[0] * e[1] - w[1] * e[0]) / den
            s = (w[0] * d[1] - w[1] * d[0]) / den
            if t >= 0 and 0 <= s <= 1:
                best = min(best, t)
    return best if best < max_range else max_range


def costmap2d_clip_endpoint(ox, oy, wx, wy, origin_x, origin_y, end_x, end_y):
    """``ObstacleLayer::raytraceFreespace``'s pull-back of a beam's end point onto the map."""
    a, b = wx - ox, wy - oy
    if wx < origin_x:
        t = (origin_x - ox) / a
        wx, wy = origin_x, oy + b * t
    if wy < origin_y:
        t = (origin_y - oy) / b
        wx, wy = ox + a * t, origin_y
    if wx > end_x:
        t = (end_x - ox) / a
        wx, wy = end_x - 0.001, oy + b * t
    if wy > end_y:
        t = (end_y - oy) / b
        wx, wy = ox + a * t, end_y - 0.001
    return wx, wy


MASK64 = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15


def splitmix64_output(z: int) -> int:
    """SplitMix64's output function (Steele et al. 2014) in Python integers."""
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
    return z ^ (z >> 31)


def splitmix64_box_muller(key: int, counter: int) -> tuple[float, float]:
    """The documented pair number ``counter`` in Python integers and libm: SplitMix64's output
    of ``key + counter * golden``; u1 from its top 24 bits, the angle from bits 10-31 and its
    quadrant from bits 0 and 1 (the module docstring's recipe)."""
    z = splitmix64_output((key + counter * GOLDEN) & MASK64)
    # k + 1/2 as the float32 the kernel stores (from k = 2^23 on, rounded to an even integer).
    radius = math.sqrt(-2.0 * math.log(float(np.float32((z >> 40) + 0.5)) / 2**24))
    low = z & 0xFFFFFFFF
    angle = (low >> 10) * (math.pi / 2) / 2**22
    sign_c = -1.0 if low & 1 else 1.0
    sign_s = -1.0 if low & 2 else 1.0
    return sign_c * radius * math.cos(angle), sign_s * radius * math.sin(angle)
