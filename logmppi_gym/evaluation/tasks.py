"""Agents on the seeded tasks of one env, written up: ``logmppi-gym evaluate`` and ``compare``.

Task ``i`` is seed ``base_seed + i`` for every agent (the env draws its world, the agent its
noise from it), so all agents meet the same tasks; records are resumable as every run's
(:func:`~logmppi_gym.evaluation.runner.run_specs`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from logmppi_gym.evaluation.report import Report
from logmppi_gym.evaluation.runner import run_specs, specs_for


def evaluate(
    env_id: str,
    agents: Sequence[str],
    tasks: int,
    out_dir: str | Path,
    base_seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    group: str = "",
    command: str = "",
    progress: bool = True,
    **executor: Any,
) -> Report:
    """Every agent on tasks ``0..tasks-1``; ``table.md`` with the navigation metrics where the
    records have paths, else the episode metrics. ``group`` labels the records (default the
    env id)."""
    from logmppi_gym.evaluation.report import episode_table, navigation_table

    specs = specs_for(env_id, list(agents), tasks, base_seed, env_kwargs or {},
                      group=group or env_id)  # fmt: skip
    out = Path(out_dir)
    records = run_specs(specs, out / "episodes.jsonl", progress=progress, **executor)
    navigation = all(r.get("path_length_m") is not None for r in records)
    table = (navigation_table if navigation else episode_table)(records)
    (out / "table.md").write_text(f"Made by `{command}`.\n\n{table}")
    return Report(table, [out / "table.md", out / "episodes.jsonl"])


def compare(
    env_id: str,
    agents: Sequence[str],
    tasks: int,
    out_dir: str | Path,
    base_seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    command: str = "",
    progress: bool = True,
    **executor: Any,
) -> Report:
    """Controllers and trained models (``ALGO:PATH``) on the same tasks: ``table.md`` (success
    with 95 % intervals, collisions, stops, return, ms per action, the navigation metrics) and
    ``success.png``. ``ValueError`` naming an agent whose model path does not exist."""
    from logmppi_gym.evaluation.report import compare_table, navigation_success_figure

    for name in agents:
        _, sep, path = name.partition(":")
        if sep and not Path(path).exists():
            raise ValueError(f"--agents: no trained model at {path!r} (in {name!r})")
    specs = specs_for(env_id, list(agents), tasks, base_seed, env_kwargs or {}, group=env_id)
    out = Path(out_dir)
    records = run_specs(specs, out / "episodes.jsonl", progress=progress, **executor)
    table = compare_table(records)
    (out / "table.md").write_text(f"Made by `{command}`.\n\n{table}")
    navigation_success_figure(records, {}, out / "success.png")
    return Report(table, [out / "table.md", out / "success.png", out / "episodes.jsonl"])
