"""Table I as the authors ran it: each way their setup differs from ours, alone and together.

Our Table I setup differs from the authors' code in four places, and our worlds may differ from
theirs at the start (``VARIANTS`` names the source of each). The ablation runs both schemes on
the same seeded worlds of scenarios 2 and 3 (1.5 m and 2 m spacing) with each change alone, the
four code changes together (``authors``), all five together and none, so that the table says
which change moves the success rate, and whether any moves log-MPPI relative to MPPI.

Every cell ends a stuck episode early (``STALL``): in our Table I runs (300 episodes) no robot
that moved less than 0.25 m in 10 s ever moved on (none went more than 5 cm further), and no
successful run had such a window, so the rule changes no outcome and saves the 80 s a stuck
robot would wait for the timeout.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from logmppi_gym.envs.navigation.scenarios import TABLE1
from logmppi_gym.envs.navigation.scenarios import TABLE1_AGENTS as AGENTS
from logmppi_gym.envs.navigation.scenarios import TABLE1_ENV_ID as ENV_ID
from logmppi_gym.evaluation.report import AGENT_COLORS, Report, group, pooled_speed, wilson_interval
from logmppi_gym.evaluation.runner import EpisodeSpec, run_specs

# End a stuck episode: less than 0.25 m moved in the last 10 s (see the module docstring).
STALL: dict[str, float] = {"stall_timeout": 10.0, "stall_distance": 0.25}
SCENARIOS = ("scenario2", "scenario3")


@dataclass(frozen=True)
class Variant:
    """One setup: env and controller overrides of ours, and where they come from."""

    env_kwargs: dict[str, Any] = field(default_factory=dict)
    agent_kwargs: dict[str, Any] = field(default_factory=dict)
    source: str = ""


_CELL = {"obstacle_model": "cell"}
_CLAMP = {"overflow_scale": 0.6}
_HORIZON = {"horizon": 300}
_WINDOW = {"costmap_config": {"window": 12.0}}
_START = {"start_clear_radius": 2.0}

VARIANTS: dict[str, Variant] = {
    "ours": Variant(source="0.25 m discs, plain clamping, t_p = 5 s, a 17 m window, 1 m clear"),
    "cell": Variant(_CELL, source="one cell per obstacle (map2grid, utils.py; Fig. 6a's dots)"),
    "clamp-0.6": Variant(agent_kwargs=_CLAMP,
                         source="a sample over a limit -> 0.6 x the limit (jackal.py ctrl_scale)"),
    # The window follows the horizon (lookahead), so that the longer horizon is not cut short.
    "horizon-6s": Variant({"costmap_config": {"lookahead": 6.0}}, _HORIZON,
                          source="time_horizon: 6 (mppi_params_sim.yaml)"),
    "window-12m": Variant(_WINDOW, source="a 240 x 240 local costmap at 0.05 m, off it free "
                          "(costmap_size, mppi_params_sim.yaml)"),
    "start-2m": Variant(_START, source="no obstacle within 2 m of the start (ours: 1 m; the "
                        "authors' worlds are not published)"),
    "authors": Variant({**_CELL, **_WINDOW}, {**_CLAMP, **_HORIZON},
                       source="the four from the authors' code together"),
    "authors+start-2m": Variant({**_CELL, **_WINDOW, **_START}, {**_CLAMP, **_HORIZON},
                                source="all five together"),
}  # fmt: skip


def variant(name: str) -> Variant:
    """The named :data:`VARIANTS` entry; ``ValueError`` naming the choices otherwise."""
    try:
        return VARIANTS[name]
    except KeyError:
        raise ValueError(f"variant must be one of {list(VARIANTS)}, got {name!r}") from None


def specs(
    tasks: int,
    variants: Sequence[str] = tuple(VARIANTS),
    scenarios: Sequence[str] = SCENARIOS,
    base_seed: int = 0,
) -> list[EpisodeSpec]:
    """Both agents x variants x scenarios on tasks ``0..tasks-1`` (world seed ``base_seed +
    i``, the same in every cell), ordered task by task so that a run stopped early has covered
    every cell about equally. Groups are ``"scenario/variant"``."""
    if tasks < 1:
        raise ValueError(f"tasks must be >= 1, got {tasks}")
    for name in scenarios:
        if name not in TABLE1:
            raise ValueError(f"scenario must be one of {sorted(TABLE1)}, got {name!r}")
    chosen = [(name, variant(name)) for name in variants]
    out = []
    for i in range(tasks):
        for scenario in scenarios:
            for name, v in chosen:
                env_kwargs = {**TABLE1[scenario], **v.env_kwargs, **STALL}
                out += [EpisodeSpec(ENV_ID, base_seed + i, a, env_kwargs, dict(v.agent_kwargs),
                                    f"{scenario}/{name}") for a in AGENTS]  # fmt: skip
    return out


def run(
    out_dir: str | Path,
    tasks: int = 25,
    workers: int = 1,
    variants: Sequence[str] = tuple(VARIANTS),
    progress: bool = True,
    backend: str | None = None,
    address: str | None = None,
) -> list[dict[str, Any]]:
    """Run (or resume) the ablation; records go to ``out_dir/episodes.jsonl``."""
    todo = specs(tasks, variants)
    return run_specs(todo, Path(out_dir) / "episodes.jsonl", workers=workers, progress=progress,
                     backend=backend, address=address)  # fmt: skip


def _order(group_name: str) -> tuple[str, int, str]:
    """Sort key of a ``"scenario/variant"`` group: scenario, then the variants' table order."""
    scenario, _, var = group_name.partition("/")
    names = list(VARIANTS)
    return scenario, names.index(var) if var in names else len(names), var


def _cell(records: Sequence[dict[str, Any]]) -> tuple[int, int, str, str]:
    succ = [r for r in records if r["is_success"]]
    n = len(records)
    lo, hi = wilson_interval(len(succ), n)
    rate = f"{100 * len(succ) / n:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"
    l_av = f"{np.mean([r['path_length_m'] for r in succ]):.2f}" if succ else "-"
    return len(succ), n, rate, f"{pooled_speed(succ)} | {l_av}"


def table(records: Sequence[dict[str, Any]]) -> str:
    """Markdown: per scenario and variant, each scheme's S_R with its 95 % Wilson interval,
    v_av (mean +- std of the speed over the steps of its successful runs) and l_av (mean path
    length of its successful runs), how the failures ended, and log-MPPI's successes minus
    MPPI's on the same worlds."""
    lines = [
        "| scenario | variant | MPPI S_R [95 %] | log-MPPI S_R [95 %] | MPPI v_av [m/s] | "
        "MPPI l_av [m] | log-MPPI v_av [m/s] | log-MPPI l_av [m] | failures MPPI / log-MPPI "
        "(collision, stopped) | log - MPPI |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, rs in sorted(group(records, "group").items(), key=lambda kv: _order(kv[0])):
        scenario, var = name.split("/", 1)
        by_agent = group(rs, "agent")
        cells, fails, wins = [], [], {}
        for agent in AGENTS:
            ar = by_agent.get(agent, [])
            if not ar:
                cells.append(("-", "- | -"))
                fails.append("-")
                continue
            s, n, rate, rest = _cell(ar)
            cells.append((f"{rate} ({s}/{n})", rest))
            crash = sum(r["outcome"] == "collision" for r in ar)
            stopped = sum(r["outcome"] in ("timeout", "stalled") for r in ar)
            fails.append(f"{crash}, {stopped}")
            wins[agent] = {r["seed"]: r["is_success"] for r in ar}
        seeds = set(wins.get("mppi", {})) & set(wins.get("log-mppi", {}))
        diff = sum(int(wins["log-mppi"][s]) - int(wins["mppi"][s]) for s in seeds)
        lines.append(
            f"| {scenario} | {var} | {cells[0][0]} | {cells[1][0]} | {cells[0][1]} | "
            f"{cells[1][1]} | {fails[0]} / {fails[1]} | {diff:+d} of {len(seeds)} |"
        )
    return "\n".join(lines) + "\n"


def figure(records: Sequence[dict[str, Any]], path: str | Path) -> None:
    """Success rate with 95 % Wilson intervals per variant, one panel per scenario, both
    schemes side by side."""
    by_group = group(records, "group")
    scenarios = sorted({g.split("/", 1)[0] for g in by_group})
    variants = sorted({g.split("/", 1)[1] for g in by_group}, key=lambda v: _order(f"/{v}")[1])
    fig = Figure(figsize=(5.2 * len(scenarios), 0.5 * len(variants) + 1.9), dpi=100)
    FigureCanvasAgg(fig)
    for k, scenario in enumerate(scenarios):
        ax = fig.add_subplot(1, len(scenarios), k + 1)
        for a, agent in enumerate(AGENTS):
            for v, var in enumerate(variants):
                runs = [r for r in by_group.get(f"{scenario}/{var}", []) if r["agent"] == agent]
                if not runs:
                    continue
                s, n = sum(r["is_success"] for r in runs), len(runs)
                lo, hi = wilson_interval(s, n)
                y = v + (0.15 if a else -0.15)
                ax.errorbar(100 * s / n, y, xerr=[[100 * (s / n - lo)], [100 * (hi - s / n)]],
                            fmt="o", color=AGENT_COLORS.get(agent), capsize=3,
                            label=agent if v == 0 else None)  # fmt: skip
        ax.set_yticks(range(len(variants)), variants, fontsize=9)
        ax.invert_yaxis()
        ax.set_xlim(-2, 102)
        ax.set_xlabel("success rate [%], 95 % Wilson interval")
        spacing = TABLE1[scenario]["obstacle_spacing"]
        ax.set_title(f"{scenario} ({spacing} m spacing)", fontsize=10)
        ax.grid(axis="x", alpha=0.3)
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=9)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.94))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


def reproduce(
    out_dir: str | Path,
    tasks: int = 25,
    variants: Sequence[str] | None = None,
    command: str = "",
    progress: bool = True,
    **executor: Any,
) -> Report:
    """:func:`run`, then ``table.md`` (with each variant's source) and ``success_rates.png``."""
    out = Path(out_dir)
    names = list(variants or VARIANTS)
    records = run(out, tasks, variants=names, progress=progress, **executor)
    text = table(records)
    sources = "\n".join(f"- `{n}`: {VARIANTS[n].source}" for n in names)
    (out / "table.md").write_text(
        f"# Table I as the authors ran it: an ablation\n\nMade by `{command}`.\n\n"
        f"Variants (each changes ours in one place, `authors` in the four its code "
        f"shows):\n\n{sources}\n\n"
        "Every episode ends early once the robot has moved less than 0.25 m in 10 s "
        "(`stall_timeout`), counted with the timeouts as *stopped*.\n\n" + text
    )
    figure(records, out / "success_rates.png")
    return Report(text, [out / "table.md", out / "success_rates.png", out / "episodes.jsonl"])
