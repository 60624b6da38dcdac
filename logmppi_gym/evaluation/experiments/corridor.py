"""The pedestrian corridor (the paper's Corridor #1, Sec. IV-C): MPPI vs log-MPPI among walking
people, at the paper's crowd and over a sweep of crowd size and walking speed beyond it.

Episode ``i`` of a group uses seed ``i`` for the crowd, the sensor noise and the controller, so
both schemes meet the same people.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from logmppi_gym.evaluation.report import Report
from logmppi_gym.evaluation.runner import EpisodeSpec, run_specs, with_overrides

ENV_ID = "logmppi_gym/PedestrianCorridor-v0"
AGENTS = ("mppi", "log-mppi")
# Beyond the paper (8 pedestrians, 0.3 m/s): crowd sizes and speeds [m/s].
SWEEP_PEDESTRIANS = (4, 8, 16)
SWEEP_SPEEDS = (0.3, 0.6, 1.0)
PAPER = (8, 0.3)  # Corridor #1: 8 pedestrians at most 0.3 m/s


def group_name(num_pedestrians: int, max_speed: float) -> str:
    """The records' group of a crowd: ``"8 peds, 0.3 m/s"``."""
    return f"{num_pedestrians} peds, {max_speed:g} m/s"


def specs(seeds: int = 50, sweep_seeds: int = 20) -> list[EpisodeSpec]:
    """The paper's crowd on ``seeds`` seeds and every other sweep cell on ``sweep_seeds`` seeds,
    seed by seed across the cells, so that a run stopped early has covered every cell about
    equally."""
    for name, value in (("seeds", seeds), ("sweep_seeds", sweep_seeds)):
        if value < 0:
            raise ValueError(f"{name} must be >= 0, got {value}")
    count = {(n, v): sweep_seeds for n in SWEEP_PEDESTRIANS for v in SWEEP_SPEEDS}
    count[PAPER] = max(seeds, sweep_seeds)
    return [
        EpisodeSpec(ENV_ID, i, a, {"num_pedestrians": n, "max_speed": v}, {}, group_name(n, v))
        for i in range(max(count.values()))
        for (n, v), k in count.items()
        if i < k
        for a in AGENTS
    ]


def reproduce(
    out_dir: str | Path,
    seeds: int = 50,
    sweep_seeds: int = 20,
    gif_every: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    agent_kwargs: dict[str, Any] | None = None,
    command: str = "",
    progress: bool = True,
    **executor: Any,
) -> Report:
    """The paper's crowd and the sweep (:func:`specs`) with overrides of every episode's
    settings; writes ``table.md``, ``rates.png`` and, with ``gif_every > 0``, a GIF per scheme
    of seed 0 of the paper's crowd (a frame every ``gif_every`` steps, in real time)."""
    from logmppi_gym.evaluation.report import corridor_figure, corridor_table

    env_kwargs, agent_kwargs = dict(env_kwargs or {}), dict(agent_kwargs or {})
    todo = with_overrides(specs(seeds, sweep_seeds), env_kwargs, agent_kwargs)
    out = Path(out_dir)
    records = run_specs(todo, out / "episodes.jsonl", progress=progress, **executor)
    text = corridor_table(records)
    (out / "table.md").write_text(
        "# Pedestrian corridor (the paper's Corridor #1, Sec. IV-C, and a sweep beyond it)\n\n"
        f"Made by `{command}`. The paper gives no table for this scenario.\n\n{text}"
    )
    corridor_figure(records, out / "rates.png")
    made = [out / "table.md", out / "rates.png", out / "episodes.jsonl"]
    if gif_every:
        from logmppi_gym.evaluation.demo import run_scheme, save_gif

        for scheme in AGENTS:
            run = run_scheme(scheme, 0, env_kwargs, gif_every, ENV_ID, **agent_kwargs)
            made.append(out / f"{scheme}.gif")
            save_gif(run["frames"], made[-1], fps=max(round(1 / (run["dt"] * gif_every)), 1))
    return Report(text, made)
