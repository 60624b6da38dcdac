"""The authors' Gazebo forests: reading a forest_gen world file, and the two forests of the
paper's Table II that ship with the package.

The authors' Table II ran in two Gazebo worlds made with ETH's forest_gen
(`IhabMohamed/log-MPPI_ros`, ``jackal_gazebo/worlds/forest0.world``: Forest #1, 250 trees;
``forest1.world``: Forest #2, 500 trees). Each tree is a link of one static model: a pose and
one of six meshes (``models_low_res/Tree1-6.dae``) scaled uniformly. The package keeps the
two forests as tables of those numbers (``data/table2_forest*.csv``: x, y [m], mesh number,
scale), read off the world files by :func:`read_gazebo_forest`; the authors' repository is
MIT-licensed (Copyright (c) 2022 Ihab S. Mohamed).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import numpy as np

from logmppi_gym.envs.navigation.worlds import FOREST_BOUNDS, TREE_TRUNK_RADII, World

# route -> the table of the authors' forest it ran in (Sec. IV-C, Table II).
AUTHORS_FORESTS = {"forest1": "table2_forest1.csv", "forest2": "table2_forest2.csv"}
_MESH = re.compile(r"Tree(\d+)\.dae$")


def read_gazebo_forest(path: str | Path) -> np.ndarray:
    """The trees of a forest_gen Gazebo world file: ``(K, 4)`` float64 rows of x, y [m], the
    tree mesh's number (1-6, ``Tree<n>.dae``) and its scale, in the file's order.

    Raises ``ValueError`` for a link without a pose or a collision mesh, whose mesh is not one
    of the six trees, or whose scale is not uniform (the trunk radii are known for uniform
    scales only).
    """
    root = ET.parse(path).getroot()
    rows = []
    for link in root.iter("link"):
        pose = link.findtext("pose")
        uri = link.findtext("collision/geometry/mesh/uri")
        scale = link.findtext("collision/geometry/mesh/scale")
        if pose is None or uri is None:
            raise ValueError(f"{path}: link {link.get('name')!r} has no pose or no mesh")
        match = _MESH.search(uri.strip())
        if match is None or not 1 <= int(match.group(1)) <= len(TREE_TRUNK_RADII):
            raise ValueError(f"{path}: link {link.get('name')!r} has mesh {uri.strip()!r}, "
                             f"not one of Tree1-{len(TREE_TRUNK_RADII)}.dae")  # fmt: skip
        factors = [float(v) for v in (scale or "1 1 1").split()]
        if len(set(factors)) != 1:
            raise ValueError(f"{path}: link {link.get('name')!r} has scale {scale!r}; only "
                             "uniform scales are known")  # fmt: skip
        x, y = (float(v) for v in pose.split()[:2])
        rows.append((x, y, float(match.group(1)), factors[0]))
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def forest_world(trees: np.ndarray, bounds: tuple[float, float, float, float] = FOREST_BOUNDS,
                 meta: dict | None = None) -> World:  # fmt: skip
    """A :class:`World` of discs from ``(K, 4)`` tree rows (x, y, mesh number, scale): each
    trunk is its mesh's radius (:data:`TREE_TRUNK_RADII`) times its scale."""
    trees = np.asarray(trees, dtype=np.float64).reshape(-1, 4)
    model = trees[:, 2].astype(np.int64)
    if np.any(model != trees[:, 2]) or np.any((model < 1) | (model > len(TREE_TRUNK_RADII))):
        raise ValueError(f"tree mesh numbers must be integers in 1-{len(TREE_TRUNK_RADII)}")
    radii = np.asarray(TREE_TRUNK_RADII)[model - 1] * trees[:, 3]
    return World(trees[:, :2], radii, bounds, dict(meta or {}))


def authors_forest(route: str) -> World:
    """The forest the authors ran ``route`` in (``"forest1"``: 250 trees, ``"forest2"``: 500),
    as shipped in the package."""
    if route not in AUTHORS_FORESTS:
        raise ValueError(f"route must be one of {sorted(AUTHORS_FORESTS)}, got {route!r}")
    name = AUTHORS_FORESTS[route]
    with resources.files("logmppi_gym.envs.navigation").joinpath("data", name).open() as f:
        trees = np.loadtxt(f, delimiter=",", comments="#", ndmin=2)
    area = (FOREST_BOUNDS[2] - FOREST_BOUNDS[0]) * (FOREST_BOUNDS[3] - FOREST_BOUNDS[1])
    return forest_world(trees, meta={"forest": f"authors ({name})", "density": len(trees) / area})


__all__ = [
    "AUTHORS_FORESTS",
    "FOREST_BOUNDS",
    "authors_forest",
    "forest_world",
    "read_gazebo_forest",
]
