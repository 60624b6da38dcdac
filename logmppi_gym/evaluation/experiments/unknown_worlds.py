"""The paper's Tables II and III: MPPI vs log-MPPI in unknown forests and an indoor room, with
the lidar-built costmap.

The paper ran 10 trials per scheme in one fixed forest of each kind (and its one real room).
Trial ``i`` uses seed ``i`` for the env (sensor noise) and the controller. Table II runs in the
authors' own two forests (``forest="authors"``); ``forests=K`` runs the trials in generated
forests 0..K-1 instead (``forest_seed``), which the paper did not do: 10 trials in one world say
little about a scheme. Table III's room is fixed by ``room_seed``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from logmppi_gym.envs.navigation.forest import ROUTES
from logmppi_gym.evaluation.report import Report
from logmppi_gym.evaluation.runner import EpisodeSpec, run_specs, with_overrides

AGENTS = ("mppi", "log-mppi")
FOREST_ID = "logmppi_gym/ForestNav-v0"
INDOOR_ID = "logmppi_gym/IndoorNav-v0"


def table2_specs(trials: int = 10, forests: int | None = None,
                 routes: Sequence[str] = tuple(ROUTES)) -> list[EpisodeSpec]:  # fmt: skip
    """Trials of each route in the authors' forest (``forests=None``) or in generated forests
    ``0..forests-1``, trial by trial across the routes."""
    _check_counts(trials=trials)
    if forests is not None:
        _check_counts(forests=forests)
    for route in routes:
        if route not in ROUTES:
            raise ValueError(f"route must be one of {sorted(ROUTES)}, got {route!r}")
    out = []
    worlds = (
        [{"forest": "authors"}] if forests is None else [{"forest_seed": k} for k in range(forests)]
    )
    for i in range(trials):
        for k, world in enumerate(worlds):
            for route in routes:
                # A generated forest is named, so that its trials never join the authors'.
                label = route if forests is None else f"{route} forest {k}"
                kwargs = {"route": route, **world}
                out += [EpisodeSpec(FOREST_ID, i, a, dict(kwargs), {}, label) for a in AGENTS]
    return out


def table3_specs(trials: int = 10, rooms: int = 1) -> list[EpisodeSpec]:
    """Trials of the indoor route in rooms ``0..rooms-1``."""
    _check_counts(trials=trials, rooms=rooms)
    label = "indoor" if rooms == 1 else "indoor room {}"
    return [
        EpisodeSpec(INDOOR_ID, i, a, {"room_seed": k}, {}, label.format(k))
        for i in range(trials)
        for k in range(rooms)
        for a in AGENTS
    ]


def _check_counts(**counts: int) -> None:
    for name, value in counts.items():
        if value < 1:
            raise ValueError(f"{name} must be >= 1, got {value}")


def reproduce(
    table: str,
    out_dir: str | Path,
    trials: int = 10,
    worlds: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    agent_kwargs: dict[str, Any] | None = None,
    command: str = "",
    progress: bool = True,
    **executor: Any,
) -> Report:
    """Table II (``table="table2"``: both routes in the authors' forests, or in generated
    forests ``0..worlds-1``) or III (``"table3"``: rooms ``0..worlds-1``, room 0 for ``None``),
    ``trials`` per scheme, with overrides of every episode's settings; writes ``table.md``
    beside the paper's and ``paths.png``."""
    from logmppi_gym.evaluation.experiments.paper import TABLE2_PAPER, TABLE3_PAPER
    from logmppi_gym.evaluation.report import route_paths_figure, route_table

    if table == "table2":
        specs = table2_specs(trials, worlds)
        title, paper = "Table II: unknown forests, lidar costmap", TABLE2_PAPER
    elif table == "table3":
        specs = table3_specs(trials, 1 if worlds is None else worlds)
        title, paper = "Table III: indoor cluttered room (simulated), lidar costmap", TABLE3_PAPER
    else:
        raise ValueError(f"table must be 'table2' or 'table3', got {table!r}")
    specs = with_overrides(specs, env_kwargs, agent_kwargs)
    out = Path(out_dir)
    records = run_specs(specs, out / "episodes.jsonl", progress=progress, **executor)
    text = route_table(records)
    (out / "table.md").write_text(
        f"# {title}\n\nMade by `{command}`.\n\n{text}\nThe paper's:\n\n{paper}"
    )
    route_paths_figure(records, out / "paths.png")
    return Report(text, [out / "table.md", out / "paths.png", out / "episodes.jsonl"])
