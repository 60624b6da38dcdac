"""Sweeps of two controller settings: a grid (or random points) x seeded tasks x schemes.

``logmppi-gym sweep --env ID --agents mppi,log-mppi --grid lambda_=0.01:10:log:8
noise_sigma=0.0004:0.16:log:8 --tasks N`` runs every scheme at every point of the grid on tasks
``0..N-1`` (world seed ``i``, the same at every point), resumable like every run, and draws one
heat map of the success rate (and one of the mean path length of the successes) per scheme,
side by side. ``--random K`` draws K points log- or linearly uniform in the same ranges instead
(seeded), each on its own task as the paper's Scenario 1 does when ``--tasks 1``; random points
are then pooled into COUNT bins per axis (equal in log or linear scale), and the table and heat
maps show each bin's rate over the points that fell in it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from logmppi_gym.evaluation.report import Report, group, wilson_interval
from logmppi_gym.evaluation.runner import EpisodeSpec

_AXIS = re.compile(r"^(\w+)=([^:]+):([^:]+):(log|lin):(\d+)$")


@dataclass(frozen=True)
class Axis:
    """One swept setting: ``name`` from ``low`` to ``high`` in ``count`` steps, log- or
    linearly spaced (``NAME=LOW:HIGH:log|lin:COUNT`` on the command line)."""

    name: str
    low: float
    high: float
    scale: str
    count: int

    @classmethod
    def parse(cls, text: str) -> Axis:
        m = _AXIS.match(text.strip())
        if m is None:
            raise ValueError(
                f"a grid axis is NAME=LOW:HIGH:log|lin:COUNT (e.g. lambda_=0.01:10:log:8), got "
                f"{text!r}"
            )
        name, low, high, scale, count = m.groups()
        try:
            axis = cls(name, float(low), float(high), scale, int(count))
        except ValueError:
            raise ValueError(f"LOW and HIGH of a grid axis must be numbers, got {text!r}") from None
        if not (math.isfinite(axis.low) and math.isfinite(axis.high) and axis.low < axis.high):
            raise ValueError(f"a grid axis needs finite LOW < HIGH, got {text!r}")
        if axis.scale == "log" and axis.low <= 0:
            raise ValueError(f"a log axis needs LOW > 0, got {text!r}")
        if axis.count < 1:
            raise ValueError(f"a grid axis needs COUNT >= 1, got {text!r}")
        return axis

    def values(self) -> list[float]:
        """The grid's values, rounded to 6 significant digits (so that records match)."""
        if self.count == 1:
            raw = [self.low]
        elif self.scale == "log":
            raw = np.geomspace(self.low, self.high, self.count).tolist()
        else:
            raw = np.linspace(self.low, self.high, self.count).tolist()
        return [float(f"{v:.6g}") for v in raw]

    def edges(self) -> np.ndarray:
        """The ``count + 1`` edges of the axis's bins, equal in its scale."""
        space = np.geomspace if self.scale == "log" else np.linspace
        return space(self.low, self.high, self.count + 1)

    def bin(self, value: float) -> int:
        """The bin (``0..count-1``) that ``value`` falls in; ``high`` is in the last bin."""
        if not self.low <= value <= self.high:
            raise ValueError(
                f"{self.name} = {value!r} is outside the axis's range [{self.low}, {self.high}]"
            )
        return min(int(np.searchsorted(self.edges(), value, side="right")) - 1, self.count - 1)

    def bin_label(self, index: int) -> str:
        """``"lo-hi"`` of bin ``index``."""
        e = self.edges()
        return f"{e[index]:.3g}-{e[index + 1]:.3g}"

    def draw(self, rng: np.random.Generator) -> float:
        """One value uniform (log-uniform on a log axis) in ``[low, high]``."""
        if self.scale == "log":
            v = math.exp(rng.uniform(math.log(self.low), math.log(self.high)))
        else:
            v = rng.uniform(self.low, self.high)
        return float(f"{v:.6g}")


def points(axes: Sequence[Axis], random: int | None = None, seed: int = 0) -> list[tuple]:
    """The swept points: every grid combination, or ``random`` seeded random points; an
    integer setting's values as ``int``."""
    if len(axes) != 2:
        raise ValueError(f"a sweep has two axes, got {len(axes)}")
    if axes[0].name == axes[1].name:
        raise ValueError(f"the two axes must differ, both are {axes[0].name!r}")
    if random is None:
        pts = [(a, b) for a in axes[0].values() for b in axes[1].values()]
    else:
        if random < 1:
            raise ValueError(f"random must be >= 1, got {random}")
        rng = np.random.default_rng(seed)
        pts = [(axes[0].draw(rng), axes[1].draw(rng)) for _ in range(random)]
    return [(_setting(axes[0].name, a), _setting(axes[1].name, b)) for a, b in pts]


@functools.cache
def _integer_settings() -> frozenset[str]:
    """The ``MPPIConfig`` fields that take an ``int`` (``num_samples``, ``horizon``, ...)."""
    from logmppi_gym.agents.config import MPPIConfig

    return frozenset(
        f.name for f in dataclasses.fields(MPPIConfig) if str(f.type).split(" |")[0] == "int"
    )


def _setting(name: str, value: float) -> float | int:
    """``value`` as the controller setting ``name`` takes it: an integer field gets an ``int``,
    and ``ValueError`` when the axis gives a fraction."""
    if name not in _integer_settings():
        return value
    if not float(value).is_integer():
        raise ValueError(
            f"{name} is an integer setting, but its axis gives {value!r}: choose LOW, HIGH and "
            "COUNT whose points are whole numbers (e.g. num_samples=250:1000:lin:4)"
        )
    return int(value)


def specs(env_id: str, agents: Sequence[str], axes: Sequence[Axis], tasks: int,
          random: int | None = None, env_kwargs: dict[str, Any] | None = None,
          base_seed: int = 0) -> list[EpisodeSpec]:  # fmt: skip
    """Every agent at every point on tasks ``0..tasks-1`` (world seed ``base_seed + i``; with
    ``random``, point ``k`` is also shifted to its own tasks ``k * tasks + i``), point-major
    within each task so that an early stop has covered the grid evenly."""
    if tasks < 1:
        raise ValueError(f"tasks must be >= 1, got {tasks}")
    pts = points(axes, random)
    out = []
    for i in range(tasks):
        for k, (a, b) in enumerate(pts):
            seed = base_seed + (k * tasks + i if random is not None else i)
            settings = {axes[0].name: a, axes[1].name: b}
            out += [EpisodeSpec(env_id, seed, agent, dict(env_kwargs or {}), dict(settings),
                                "sweep") for agent in agents]  # fmt: skip
    return out


def table(records: Sequence[dict[str, Any]], axes: Sequence[Axis], binned: bool = False) -> str:
    """Markdown, one row per point (per bin with ``binned``): each agent's successes of tasks
    with the 95 % interval and the mean path length of its successes."""
    x, y = axes[0].name, axes[1].name
    agents = list(dict.fromkeys(r["agent"] for r in records))
    head = f"| {x} | {y} | " + " | ".join(f"{a} success [95 %] | {a} l_av [m]" for a in agents)
    lines = [head + " |", "|---|---|" + "---|---|" * len(agents)]
    cells = _cells(records, axes, binned)
    for (a, b), by_agent in sorted(cells.items()):
        if binned:
            row = f"| {axes[0].bin_label(a)} | {axes[1].bin_label(b)} |"
        else:
            row = f"| {a:g} | {b:g} |"
        for agent in agents:
            rs = by_agent.get(agent, [])
            s, n = sum(r["is_success"] for r in rs), len(rs)
            lo, hi = wilson_interval(s, n)
            ls = [r["path_length_m"] for r in rs if r["is_success"] and r["path_length_m"]]
            l_av = f"{np.mean(ls):.2f}" if ls else "-"
            row += f" {s}/{n} [{100 * lo:.0f}, {100 * hi:.0f} %] | {l_av} |"
        lines.append(row)
    return "\n".join(lines) + "\n"


def _cells(
    records: Sequence[dict[str, Any]], axes: Sequence[Axis], binned: bool = False
) -> dict[tuple, dict]:
    """Records by point (by pair of bin indices with ``binned``), then by agent."""
    x, y = axes[0].name, axes[1].name
    out: dict[tuple, dict[str, list]] = {}
    for r in records:
        a, b = r["agent_kwargs"][x], r["agent_kwargs"][y]
        key = (axes[0].bin(a), axes[1].bin(b)) if binned else (a, b)
        out.setdefault(key, {}).setdefault(r["agent"], []).append(r)
    return out


def heat_maps(
    records: Sequence[dict[str, Any]], axes: Sequence[Axis], path: str | Path, binned: bool = False
) -> None:
    """Success rate (top) and mean path length of the successes (bottom) over the two swept
    settings, one column per agent on the same axes. With ``binned`` (random points), each cell
    is a bin of the axes, written with its number of tasks, and the points are drawn as dots."""
    agents = list(group(records, "agent"))
    cells = _cells(records, axes, binned)
    fig = Figure(figsize=(4.6 * len(agents) + 1.2, 8.0), dpi=100)
    FigureCanvasAgg(fig)
    axs = fig.subplots(2, len(agents), squeeze=False)
    if binned:
        xs, ys = list(range(axes[0].count)), list(range(axes[1].count))
    else:
        xs = sorted({k[0] for k in cells})
        ys = sorted({k[1] for k in cells})
    for j, agent in enumerate(agents):
        for i, (label, cmap) in enumerate((("success rate", "viridis"), ("l_av [m]", "magma"))):
            ax = axs[i, j]
            img = np.full((len(ys), len(xs)), np.nan)
            counts = np.zeros((len(ys), len(xs)), dtype=int)
            for (a, b), by_agent in cells.items():
                rs = by_agent.get(agent, [])
                if not rs:
                    continue
                counts[ys.index(b), xs.index(a)] = len(rs)
                if i == 0:
                    img[ys.index(b), xs.index(a)] = np.mean([r["is_success"] for r in rs])
                else:
                    ls = [r["path_length_m"] for r in rs
                          if r["is_success"] and r["path_length_m"]]  # fmt: skip
                    img[ys.index(b), xs.index(a)] = np.mean(ls) if ls else np.nan
            vmin, vmax = (0.0, 1.0) if i == 0 else (None, None)
            if binned:
                ex, ey = axes[0].edges(), axes[1].edges()
                im = ax.pcolormesh(ex, ey, np.ma.masked_invalid(img), cmap=cmap, vmin=vmin,
                                   vmax=vmax)  # fmt: skip
                for (xi, yi), n in np.ndenumerate(counts.T):
                    if n:
                        cx = _centre(ex[xi], ex[xi + 1], axes[0].scale)
                        cy = _centre(ey[yi], ey[yi + 1], axes[1].scale)
                        ax.text(cx, cy, f"n={n}", ha="center", va="center", fontsize=7,
                                bbox={"fc": "white", "alpha": 0.6, "lw": 0, "pad": 1})  # fmt: skip
                pts = [(r["agent_kwargs"][axes[0].name], r["agent_kwargs"][axes[1].name])
                       for r in records if r["agent"] == agent]  # fmt: skip
                ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=4, c="k", alpha=0.5)
                for axis, a in zip(("x", "y"), axes, strict=True):
                    if a.scale == "log":
                        getattr(ax, f"set_{axis}scale")("log")
            else:
                im = ax.imshow(img, origin="lower", cmap=cmap, vmin=vmin, vmax=vmax,
                               aspect="auto")  # fmt: skip
                ax.set_xticks(range(len(xs)), [f"{v:.3g}" for v in xs], rotation=60,
                              fontsize=7)  # fmt: skip
                ax.set_yticks(range(len(ys)), [f"{v:.3g}" for v in ys], fontsize=7)
            fig.colorbar(im, ax=ax, label=label)
            ax.set_xlabel(axes[0].name)
            ax.set_ylabel(axes[1].name)
            ax.set_title(f"{agent}: {label}", fontsize=10)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


def _centre(lo: float, hi: float, scale: str) -> float:
    return math.sqrt(lo * hi) if scale == "log" else 0.5 * (lo + hi)


def run(
    env_id: str,
    agents: Sequence[str],
    axes: Sequence[Axis],
    tasks: int,
    out_dir: str | Path,
    random: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    base_seed: int = 0,
    command: str = "",
    progress: bool = True,
    **executor: Any,
) -> Report:
    """The sweep (:func:`specs`), then ``table.md`` and ``heat_maps.png`` (random points pooled
    into bins)."""
    from logmppi_gym.evaluation.runner import run_specs

    todo = specs(env_id, agents, axes, tasks, random, env_kwargs, base_seed=base_seed)
    out = Path(out_dir)
    records = run_specs(todo, out / "episodes.jsonl", progress=progress, **executor)
    binned = random is not None
    text = table(records, axes, binned)
    (out / "table.md").write_text(f"Made by `{command}`.\n\n{text}")
    heat_maps(records, axes, out / "heat_maps.png", binned)
    return Report(text, [out / "table.md", out / "heat_maps.png", out / "episodes.jsonl"])
