"""BARN results as the challenge reports them: its published runs, its averaging (per world,
then over worlds, as its ``report_test.py``), our rows beside them, and the figures.

A run is a dict with ``world``, ``success``, ``collision``, ``timeout`` (bools) and ``time_s``;
the score is recomputed from the time with both clips
(:func:`~logmppi_gym.envs.navigation.barn.barn_score`), for our runs and the published ones.
"""

from __future__ import annotations

import functools
import itertools
import warnings
from collections import defaultdict
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy import ndimage
from scipy.spatial import cKDTree

from logmppi_gym.envs.navigation import barn
from logmppi_gym.envs.navigation.barn import GRID_BOUNDS, SCORE_CLIP, SCORE_CLIP_2022, barn_score
from logmppi_gym.envs.navigation.barn_worlds import CYLINDER_RADIUS, GOAL, START, barn_record
from logmppi_gym.models.unicycle import JACKAL

DWA_FILE = "barn_dwa_out.txt"
DWA_SOURCE = "Daffan/the-barn-challenge, res/dwa_out.txt (500 runs)"
# The challenge README's DWA line (report_test.py on its runs): time, metric, success,
# collision, timeout.
DWA_README = {"time_s": 33.4715, "score_2022": 0.1693, "success": 0.88, "collision": 0.048,
              "timeout": 0.072}  # fmt: skip
# Resamples of the worlds for the 95 % intervals, with this generator seed.
BOOTSTRAP = 2000
BOOTSTRAP_SEED = 0
# The per-world means of a summary, each a rate or a score of every run.
MEANS = ("success", "collision", "timeout", "score", "score_2022")


def optimal_time(world: int) -> float:
    """The world's optimal time [s]: its reference path (start and goal added) at 2 m/s."""
    return barn.optimal_time(barn_record(world))


@functools.lru_cache(maxsize=512)
def passage_clearance(world: int, resolution: float = 0.02) -> float:
    """The world's narrowest passage, as the widest way through it allows: the largest
    clearance ``c`` [m] (a centre's distance to the nearest cylinder's edge) such that the
    centres with at least ``c`` connect the start to the goal (4-connected on a grid of
    ``resolution`` [m]). A disc of radius ``r`` fits through where ``c > r``; the paper's
    crash rule (no footprint point on an inflated cell) asks for about ``c >= 0.22 + 0.25``."""
    record = barn_record(world)
    x0, y0, x1, _ = GRID_BOUNDS
    xs = np.arange(x0 - 1.0, x1 + 1.0, resolution)
    ys = np.arange(y0 - 0.5, GOAL[1] + 0.5, resolution)
    gx, gy = np.meshgrid(xs, ys)
    distance, _ = cKDTree(record.cylinders()).query(np.column_stack([gx.ravel(), gy.ravel()]))
    clearance = (distance - CYLINDER_RADIUS).reshape(gx.shape)

    def cell(point: tuple[float, ...]) -> tuple[int, int]:
        return round((point[1] - ys[0]) / resolution), round((point[0] - xs[0]) / resolution)

    start, goal = cell(START), cell(GOAL)
    lo, hi = 0.0, float(min(clearance[start], clearance[goal]))
    for _ in range(16):  # bisection to well under the grid's resolution
        mid = (lo + hi) / 2
        labels, _ = ndimage.label(clearance >= mid)
        if labels[start] and labels[start] == labels[goal]:
            lo = mid
        else:
            hi = mid
    return lo


def published_dwa() -> list[dict[str, Any]]:
    """The challenge's published DWA runs (``res/dwa_out.txt``, shipped with the package)."""
    path = resources.files("logmppi_gym.evaluation").joinpath("data", DWA_FILE)
    runs = []
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        world, success, collision, timeout, time_s, _ = line.split()
        runs.append({"world": int(world), "success": success == "1",
                     "collision": collision == "1", "timeout": timeout == "1",
                     "time_s": float(time_s)})  # fmt: skip
    return runs


def runs_of(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Our episode records as runs: a stalled run ends as a timeout would (the challenge has
    no other way to end a run that does not move on)."""
    runs = []
    for r in records:
        metrics = r.get("task_metrics") or {}
        if "barn_time_s" not in metrics:
            raise ValueError(f"record of {r.get('agent')} seed {r.get('seed')} has no BARN "
                             "metrics (task_metrics); is it a BARN-v0 episode?")  # fmt: skip
        runs.append({"world": int(r["env_kwargs"]["world"]), "success": r["outcome"] == "success",
                     "collision": r["outcome"] == "collision",
                     "timeout": r["outcome"] in ("timeout", "stalled"),
                     "time_s": float(metrics["barn_time_s"])})  # fmt: skip
    return runs


def with_scores(runs: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The runs with ``score`` (run.py's clip) and ``score_2022`` (the 2022-2023 clip)."""
    out = []
    for run in runs:
        ot = optimal_time(run["world"])
        out.append({**run, "score": barn_score(run["success"], run["time_s"], ot, SCORE_CLIP),
                    "score_2022": barn_score(run["success"], run["time_s"], ot,
                                             SCORE_CLIP_2022)})  # fmt: skip
    return out


def per_world(runs: Sequence[dict[str, Any]]) -> dict[int, dict[str, float | None]]:
    """Per world: the mean of each rate and score over its runs, and the mean time of its
    successful runs (``None`` without one)."""
    by_world: dict[int, list[dict[str, Any]]] = defaultdict(list)
    for run in with_scores(runs):
        by_world[run["world"]].append(run)
    out = {}
    for world, rs in sorted(by_world.items()):
        times = [r["time_s"] for r in rs if r["success"]]
        out[world] = {k: float(np.mean([r[k] for r in rs])) for k in MEANS}
        out[world]["time_s"] = float(np.mean(times)) if times else None
        out[world]["runs"] = len(rs)
    return out


def summary(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """``report_test.py``'s figures: each rate and score averaged per world, then over worlds;
    the mean time over the worlds with a success; with 95 % intervals from resampling the
    worlds (:data:`BOOTSTRAP` times)."""
    worlds = per_world(runs)
    if not worlds:
        raise ValueError("no runs to summarise")
    table = {k: np.array([w[k] for w in worlds.values()], dtype=float) for k in MEANS}
    times = np.array([np.nan if w["time_s"] is None else w["time_s"] for w in worlds.values()])
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    picks = rng.integers(len(worlds), size=(BOOTSTRAP, len(worlds)))
    out: dict[str, Any] = {"worlds": len(worlds),
                           "runs": int(sum(w["runs"] for w in worlds.values()))}  # fmt: skip
    for k, values in {**table, "time_s": times}.items():
        mean = float(np.nanmean(values)) if np.isfinite(values).any() else None
        with warnings.catch_warnings():  # a resample of worlds without a success has no time
            warnings.simplefilter("ignore", RuntimeWarning)
            boot = np.nanmean(values[picks], axis=1) if mean is not None else None
        out[k] = mean
        out[f"{k}_ci"] = (
            None if boot is None or not np.isfinite(boot).any()
            else tuple(float(v) for v in np.nanpercentile(boot, [2.5, 97.5]))
        )  # fmt: skip
    return out


def _cell(s: dict[str, Any], key: str, digits: int = 3) -> str:
    if s.get(key) is None:
        return "-"
    ci = s.get(f"{key}_ci")
    text = f"{s[key]:.{digits}f}"
    return text if ci is None else f"{text} [{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]"


def barn_table(rows: Sequence[tuple[str, str, dict[str, Any]]]) -> str:
    """A Markdown table of ``(name, settings, summary)`` rows."""
    lines = [
        "| stack | settings | worlds x runs | success | collision | timeout | time [s] | "
        "score (2, 8) | score (4, 8) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, settings, s in rows:
        lines.append(
            f"| {name} | {settings} | {s['worlds']} x {s['runs'] // max(s['worlds'], 1)} | "
            f"{_cell(s, 'success')} | {_cell(s, 'collision')} | {_cell(s, 'timeout')} | "
            f"{_cell(s, 'time_s', 1)} | {_cell(s, 'score')} | {_cell(s, 'score_2022')} |"
        )
    return "\n".join(lines) + "\n"


def readme_row() -> str:
    """The challenge README's DWA line, as a table row (its own runs, no intervals)."""
    r = DWA_README
    return (f"| DWA (challenge README) | move_base defaults | 50 x 10 | {r['success']:.3f} | "
            f"{r['collision']:.3f} | {r['timeout']:.3f} | {r['time_s']:.1f} | - | "
            f"{r['score_2022']:.3f} |\n")  # fmt: skip


# Edges [m] of the passage-clearance bins of the difficulty figure: the narrowest passages of
# the protocol worlds are 5 free cells (0.375 m), 6 (0.45 m), 7 (0.525 m) and wider.
CLEARANCE_BINS = (0.3, 0.4, 0.47, 0.55, 1.6)
# The clearance the paper's crash rule needs: its footprint points at 0.22 m, off the inflated
# cells, which reach 5 cells (0.25 m) past a cylinder's lethal cells.
CRASH_RULE_CLEARANCE = 0.22 + 0.25


def clearance_table(stacks: Sequence[tuple[str, Sequence[dict[str, Any]]]]) -> str:
    """Success per stack in the worlds whose narrowest passage is below and at or above the
    paper's crash rule's clearance (:data:`CRASH_RULE_CLEARANCE`)."""
    cut = CRASH_RULE_CLEARANCE
    lines = [f"| stack | success, passage < {cut:.2f} m | success, passage >= {cut:.2f} m |",
             "|---|---|---|"]  # fmt: skip
    for name, runs in stacks:
        rates = per_world(runs)
        cells = []
        for narrow in (True, False):
            ws = [w for w in rates if (passage_clearance(w) < cut) == narrow]
            mean = np.mean([rates[w]["success"] for w in ws]) if ws else float("nan")
            cells.append(f"{mean:.3f} ({len(ws)} worlds)")
        lines.append(f"| {name} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines) + "\n"


def success_by_difficulty_figure(
    stacks: Sequence[tuple[str, Sequence[dict[str, Any]]]], path: str | Path
) -> None:
    """Success rate against the worlds' narrowest passage (:func:`passage_clearance`, in
    :data:`CLEARANCE_BINS`), with the robot's disc and the paper's crash rule marked."""
    edges = np.asarray(CLEARANCE_BINS)
    fig = Figure(figsize=(6.4, 3.8))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for name, runs in stacks:
        rates = per_world(runs)
        clearance = {w: passage_clearance(w) for w in rates}
        xs, ys = [], []
        for lo, hi in itertools.pairwise(edges):
            members = [w for w, c in clearance.items() if lo <= c < hi]
            if members:
                xs.append((lo + hi) / 2 if hi < 1.0 else lo + 0.1)
                ys.append(np.mean([rates[w]["success"] for w in members]))
        ax.plot(xs, ys, marker="o", label=name)
    for x, text in ((JACKAL.footprint_radius, "the 0.22 m disc"),
                    (CRASH_RULE_CLEARANCE, "the crash rule")):  # fmt: skip
        ax.axvline(x, color="grey", ls=":", lw=1)
        ax.text(x + 0.005, 0.02, text, fontsize=7, color="grey", rotation=90, va="bottom")
    ax.set_xlabel("narrowest passage: clearance of the widest way through [m] (binned)")
    ax.set_ylabel("success rate")
    ax.set_xlim(0.2, 0.8)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def failures_figure(records: Sequence[dict[str, Any]], path: str | Path, count: int = 4) -> None:
    """The first ``count`` failed runs (by world): each world's cylinders, the reference path,
    and the robot's path to where it ended."""
    failed = sorted((r for r in records if r["outcome"] != "success"),
                    key=lambda r: (r["env_kwargs"]["world"], r["agent"], r["seed"]))  # fmt: skip
    seen, picked = set(), []
    for r in failed:
        if r["env_kwargs"]["world"] not in seen:
            seen.add(r["env_kwargs"]["world"])
            picked.append(r)
        if len(picked) == count:
            break
    if not picked:
        return
    fig = Figure(figsize=(2.6 * len(picked), 5.2))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(picked), squeeze=False)
    for ax, r in zip(axes[0], picked, strict=True):
        record = barn_record(int(r["env_kwargs"]["world"]))
        c = record.cylinders()
        ax.scatter(c[:, 0], c[:, 1], s=4, c="k", marker="s")
        ref = record.reference_path()
        ax.plot(ref[:, 0], ref[:, 1], "--", c="tab:green", lw=1, label="reference path")
        xy = np.asarray(r["path"], dtype=float).reshape(-1, 2)
        ax.plot(xy[:, 0], xy[:, 1], c="tab:red", lw=1.2, label="robot")
        ax.plot(xy[-1:, 0], xy[-1:, 1], "x", c="tab:red", ms=8)
        ax.set_title(f"world {record.index}: {r['agent']}\n{r['outcome']}", fontsize=8)
        ax.set_aspect("equal")
        ax.set_xlim(-5.5, 1.0)
        ax.set_ylim(0.0, 14.0)
        ax.tick_params(labelsize=7)
    axes[0][0].legend(fontsize=6, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


__all__ = [
    "CLEARANCE_BINS",
    "CRASH_RULE_CLEARANCE",
    "DWA_README",
    "barn_table",
    "clearance_table",
    "failures_figure",
    "optimal_time",
    "passage_clearance",
    "per_world",
    "published_dwa",
    "runs_of",
    "success_by_difficulty_figure",
    "summary",
    "with_scores",
]
