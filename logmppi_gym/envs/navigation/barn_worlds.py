"""The BARN challenge's 300 static Jackal worlds: reading their Gazebo files, and the compact
copy of them that ships with the package.

BARN (Benchmark for Autonomous Robot Navigation; ``Daffan/the-barn-challenge`` on GitHub, MIT
licence, Copyright (c) 2022 Zifan Xu) gives each world as a Gazebo SDF file
(``jackal_helper/worlds/BARN/world_<i>.world``) of unit cylinders of radius 0.075 m on a
0.15 m grid of 30 columns by 64 rows, and a reference path through it in grid cells
(``path_files/path_<i>.npy``). A cylinder whose 8 neighbours are all occupied is left out of
the file (nothing could reach or see it); :func:`filled` puts those cells back.

The package keeps the 300 worlds as one text file (``data/barn_worlds.txt``: per world the
file's occupancy as hex bits and the reference path's cells), written by :func:`write_barn_data`
from a checkout of the challenge's repository and read by :func:`barn_record`::

    python -m logmppi_gym.envs.navigation.barn_worlds path/to/the-barn-challenge
"""

from __future__ import annotations

import functools
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import IO

import numpy as np
from scipy import ndimage

# The grid of every BARN world file: cylinders of this radius [m], centres this far apart [m],
# column c at x = -0.075 - 0.15 c and row r at y = 0.075 + 0.15 r (c < 30, r < 64).
CYLINDER_RADIUS = 0.075
GRID_SPACING = 2 * CYLINDER_RADIUS
GRID_SHAPE = (64, 30)  # rows (along +y), columns (along -x)
GRID_ORIGIN = (-CYLINDER_RADIUS, CYLINDER_RADIUS)  # centre of cell (row 0, column 0) [m]
NUM_WORLDS = 300
# run.py: the static worlds' start (x, y [m], yaw [rad]) and the goal, 10 m ahead in +y.
START = (-2.25, 3.0, 1.57)
GOAL = (-2.25, 13.0)

DATA_FILE = "barn_worlds.txt"
SOURCE = "https://github.com/Daffan/the-barn-challenge"
NOTICE = """\
The BARN challenge's static worlds (jackal_helper/worlds/BARN/world_<i>.world) and reference
paths (jackal_helper/worlds/BARN/path_files/path_<i>.npy), from {source}, as read by
logmppi_gym.envs.navigation.barn_worlds. One line per world: its index; its cylinders as
{rows} x {cols} occupancy bits (row r at y = {y0} + {d} r m, column c at x = {x0} - {d} c m),
row-major, packed (numpy.packbits) and written as hex; the reference path's grid cells as
"x,y" pairs, in the file's order.

MIT License

Copyright (c) 2022 Zifan Xu

Permission is hereby granted, free of charge, to any person obtaining a copy
of this software and associated documentation files (the "Software"), to deal
in the Software without restriction, including without limitation the rights
to use, copy, modify, merge, publish, distribute, sublicense, and/or sell
copies of the Software, and to permit persons to whom the Software is
furnished to do so, subject to the following conditions:

The above copyright notice and this permission notice shall be included in all
copies or substantial portions of the Software.

THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR
IMPLIED, INCLUDING BUT NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY,
FITNESS FOR A PARTICULAR PURPOSE AND NONINFRINGEMENT. IN NO EVENT SHALL THE
AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER
LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM,
OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE
SOFTWARE.
"""


def read_barn_world(source: str | Path | IO[bytes]) -> np.ndarray:
    """The cylinders of a BARN Gazebo world file: ``(K, 3)`` float64 rows of x, y, radius [m],
    in the file's order (the world's models; the ground plane left out).

    Raises ``ValueError`` for a model (other than the ground plane) without a pose or whose
    collision is not a cylinder, or one turned out of the upright.
    """
    root = ET.parse(source).getroot()
    world = root.find("world")
    if world is None:
        raise ValueError(f"{source}: no <world> element")
    rows = []
    for model in world.findall("model"):
        name = model.get("name")
        if name == "ground_plane":
            continue
        pose = model.findtext("pose")
        radius = model.findtext("link/collision/geometry/cylinder/radius")
        if pose is None or radius is None:
            raise ValueError(f"{source}: model {name!r} has no pose or is not a cylinder")
        values = [float(v) for v in pose.split()]
        if len(values) != 6 or any(values[3:5]):
            raise ValueError(f"{source}: model {name!r} has pose {pose!r}; an upright "
                             "cylinder's is 'x y z 0 0 yaw'")  # fmt: skip
        rows.append((values[0], values[1], float(radius)))
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


def occupancy_of(cylinders: np.ndarray) -> np.ndarray:
    """``GRID_SHAPE`` bool: the grid cells holding ``(K, 3)`` cylinders (x, y, radius [m]).

    Raises ``ValueError`` for a cylinder not of :data:`CYLINDER_RADIUS`, off the grid's points
    (by more than 1 um) or outside it, or two in one cell."""
    cylinders = np.asarray(cylinders, dtype=np.float64).reshape(-1, 3)
    if np.any(np.abs(cylinders[:, 2] - CYLINDER_RADIUS) > 1e-9):
        raise ValueError(f"every BARN cylinder has radius {CYLINDER_RADIUS} m, got "
                         f"{sorted(set(cylinders[:, 2]))}")  # fmt: skip
    col = (GRID_ORIGIN[0] - cylinders[:, 0]) / GRID_SPACING
    row = (cylinders[:, 1] - GRID_ORIGIN[1]) / GRID_SPACING
    c, r = np.rint(col).astype(np.int64), np.rint(row).astype(np.int64)
    off = (np.abs(col - c) > 1e-6 / GRID_SPACING) | (np.abs(row - r) > 1e-6 / GRID_SPACING)
    off |= (r < 0) | (r >= GRID_SHAPE[0]) | (c < 0) | (c >= GRID_SHAPE[1])
    if off.any():
        x, y = cylinders[np.flatnonzero(off)[0], :2]
        raise ValueError(f"a cylinder at ({x}, {y}) m is not on the BARN grid (x = -0.075 - "
                         f"0.15 c, y = 0.075 + 0.15 r, c < {GRID_SHAPE[1]}, r < "
                         f"{GRID_SHAPE[0]})")  # fmt: skip
    grid = np.zeros(GRID_SHAPE, dtype=bool)
    grid[r, c] = True
    if grid.sum() != len(cylinders):
        raise ValueError("two cylinders stand in one BARN grid cell")
    return grid


def filled(occupancy: np.ndarray) -> np.ndarray:
    """The world's whole occupancy from a file's: the file's cells and every cell it encloses
    (no 8-connected way to the grid's edge through free cells), which is where the cylinders
    left out of the file stand (the cells whose 8 neighbours are all occupied)."""
    grid = np.asarray(occupancy, dtype=bool)
    padded = np.pad(grid, 1)  # free all around: the open sides count as outside
    return ndimage.binary_fill_holes(padded, structure=np.ones((3, 3)))[1:-1, 1:-1]


def interior(occupancy: np.ndarray) -> np.ndarray:
    """Occupied cells whose 8 neighbours are all occupied (off the grid counts as free)."""
    grid = np.asarray(occupancy, dtype=bool)
    return ndimage.binary_erosion(grid, structure=np.ones((3, 3)), border_value=0)


def cell_centers(occupancy: np.ndarray) -> np.ndarray:
    """``(K, 2)`` float64 world positions [m] of the occupied cells, row-major."""
    r, c = np.nonzero(occupancy)
    return np.column_stack([GRID_ORIGIN[0] - GRID_SPACING * c, GRID_ORIGIN[1] + GRID_SPACING * r])


def path_to_world(cells: np.ndarray) -> np.ndarray:
    """A reference path's ``(P, 2)`` grid cells as world positions [m], as the challenge's
    ``run.py`` maps them (``path_coord_to_gazebo_coord``)."""
    cells = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
    x = cells[:, 0] * GRID_SPACING - CYLINDER_RADIUS - 30 * GRID_SPACING
    y = cells[:, 1] * GRID_SPACING + CYLINDER_RADIUS + 5.0
    return np.column_stack([x, y])


@dataclass(frozen=True)
class BarnRecord:
    """One BARN world as the package keeps it.

    Attributes:
        index: 0-299.
        occupancy: ``GRID_SHAPE`` bool, the cylinders in its file.
        path_cells: ``(P, 2)`` int64, the reference path's grid cells (``path_<i>.npy``).
    """

    index: int
    occupancy: np.ndarray
    path_cells: np.ndarray

    def cylinders(self) -> np.ndarray:
        """``(K, 2)`` centres [m] of every cylinder of the world, the file's and those it leaves
        out (:func:`filled`)."""
        return cell_centers(filled(self.occupancy))

    def reference_path(self) -> np.ndarray:
        """``(P + 2, 2)`` [m]: the start, the reference path, the goal (as ``run.py``)."""
        return np.vstack([START[:2], path_to_world(self.path_cells), GOAL])

    def reference_length(self) -> float:
        """The reference path's length [m], start and goal added, as ``run.py`` sums it."""
        return float(np.hypot(*np.diff(self.reference_path(), axis=0).T).sum())


def encode(record: BarnRecord) -> str:
    """A record as one line of the data file."""
    bits = np.packbits(record.occupancy.reshape(-1)).tobytes().hex()
    path = " ".join(f"{x},{y}" for x, y in record.path_cells)
    return f"{record.index} {bits} {path}"


def decode(line: str) -> BarnRecord:
    """A data file's line as a record."""
    index, bits, *path = line.split()
    size = GRID_SHAPE[0] * GRID_SHAPE[1]
    occupancy = np.unpackbits(np.frombuffer(bytes.fromhex(bits), dtype=np.uint8))[:size]
    cells = np.array([[int(v) for v in p.split(",")] for p in path], dtype=np.int64)
    return BarnRecord(int(index), occupancy.reshape(GRID_SHAPE).astype(bool),
                      cells.reshape(-1, 2))  # fmt: skip


def record_from_files(index: int, world_file: str | Path | IO[bytes],
                      path_file: str | Path | IO[bytes]) -> BarnRecord:  # fmt: skip
    """World ``index`` from its world file and its ``path_<i>.npy``."""
    cells = np.load(path_file).astype(np.int64).reshape(-1, 2)
    return BarnRecord(index, occupancy_of(read_barn_world(world_file)), cells)


def write_barn_data(repo: str | Path, out: str | Path) -> None:
    """Write the data file ``out`` from a checkout ``repo`` of the challenge's repository."""
    base = Path(repo) / "jackal_helper" / "worlds" / "BARN"
    lines = []
    for i in range(NUM_WORLDS):
        record = record_from_files(i, base / f"world_{i}.world",
                                   base / "path_files" / f"path_{i}.npy")  # fmt: skip
        lines.append(encode(record))
    notice = NOTICE.format(source=SOURCE, rows=GRID_SHAPE[0], cols=GRID_SHAPE[1],
                           y0=GRID_ORIGIN[1], x0=GRID_ORIGIN[0], d=GRID_SPACING)  # fmt: skip
    header = "".join(f"# {line}".rstrip() + "\n" for line in notice.splitlines())
    Path(out).write_text(header + "\n".join(lines) + "\n")


@functools.lru_cache(maxsize=1)
def _records() -> tuple[BarnRecord, ...]:
    text = resources.files("logmppi_gym.envs.navigation").joinpath("data", DATA_FILE).read_text()
    records = tuple(decode(line) for line in text.splitlines() if line and line[0] != "#")
    if [r.index for r in records] != list(range(NUM_WORLDS)):
        raise RuntimeError(f"the package's {DATA_FILE} does not hold worlds 0-{NUM_WORLDS - 1}")
    return records


def barn_record(index: int) -> BarnRecord:
    """BARN world ``index`` (0-299) as shipped with the package."""
    if isinstance(index, bool) or not isinstance(index, int | np.integer):
        raise ValueError(f"world must be an integer in 0-{NUM_WORLDS - 1}, got {index!r}")
    if not 0 <= index < NUM_WORLDS:
        raise ValueError(f"world must be in 0-{NUM_WORLDS - 1}, got {index}")
    return _records()[int(index)]


__all__ = [
    "GOAL",
    "NUM_WORLDS",
    "START",
    "BarnRecord",
    "barn_record",
    "filled",
    "interior",
    "occupancy_of",
    "read_barn_world",
    "record_from_files",
    "write_barn_data",
]

if __name__ == "__main__":  # pragma: no cover - the data file's recipe
    if len(sys.argv) != 2:
        sys.exit("usage: python -m logmppi_gym.envs.navigation.barn_worlds BARN_REPO_DIR")
    target = Path(__file__).parent / "data" / DATA_FILE
    write_barn_data(sys.argv[1], target)
    print(f"wrote {target}")
