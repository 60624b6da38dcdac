"""The paper's Table I: MPPI vs log-MPPI in random known-map cluttered worlds."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from logmppi_gym.envs.navigation.scenarios import TABLE1, TABLE1_AGENTS, TABLE1_ENV_ID
from logmppi_gym.evaluation.experiments.ablation import STALL
from logmppi_gym.evaluation.experiments.ablation import variant as named_variant
from logmppi_gym.evaluation.report import Report
from logmppi_gym.evaluation.runner import EpisodeSpec, run_specs, with_overrides
from logmppi_gym.evaluation.sweep import Axis

ENV_ID = TABLE1_ENV_ID
AGENTS = TABLE1_AGENTS
# Scenario 1 ranges (Sec. IV-B2): lambda in [0.01, 10], Sigma_u in [0.0004, 0.16].
SWEEP_LAMBDA = (0.01, 10.0)
SWEEP_SIGMA = (0.0004, 0.16)
# Scenario 1's points pooled for its heat map: 4 bins per axis, 6 tasks per bin on average at
# the paper's 100 tasks.
SCENARIO1_AXES = (
    Axis("lambda_", *SWEEP_LAMBDA, "log", 4),
    Axis("noise_sigma", *SWEEP_SIGMA, "log", 4),
)


def sweep_settings(task: int) -> dict[str, float]:
    """Scenario 1's (lambda, Sigma) for one task, log-uniform in the paper's ranges, seeded by
    the task index. The same value is MPPI's Sigma_u and log-MPPI's Sigma_n (the paper does not
    say which variance it swept for log-MPPI)."""
    rng = np.random.default_rng(10_000 + task)
    lam = float(np.exp(rng.uniform(*np.log(SWEEP_LAMBDA))))
    sigma = float(np.exp(rng.uniform(*np.log(SWEEP_SIGMA))))
    return {"lambda_": round(lam, 5), "noise_sigma": round(sigma, 6)}


def specs(scenarios: Sequence[str], tasks: int, base_seed: int = 0) -> list[EpisodeSpec]:
    """Episodes of each scenario; task ``i`` is world seed ``base_seed + i`` for both agents.

    Ordered task by task across the scenarios, so a run stopped early has covered every
    scenario about equally.
    """
    for name in scenarios:
        if name not in TABLE1:
            raise ValueError(f"scenario must be one of {sorted(TABLE1)}, got {name!r}")
    if tasks < 1:
        raise ValueError(f"tasks must be >= 1, got {tasks}")
    out: list[EpisodeSpec] = []
    for i in range(tasks):
        for name in scenarios:
            sweep = sweep_settings(i) if name == "scenario1" else {}
            out += [EpisodeSpec(ENV_ID, base_seed + i, a, dict(TABLE1[name]), dict(sweep), name)
                    for a in AGENTS]  # fmt: skip
    return out


def run(
    out_dir: str | Path,
    scenarios: Sequence[str] = ("scenario2", "scenario3", "scenario4"),
    tasks: int = 50,
    workers: int = 1,
    progress: bool = True,
    agent_kwargs: dict[str, Any] | None = None,
    variant: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    backend: str | None = None,
    address: str | None = None,
    base_seed: int = 0,
) -> list[dict[str, Any]]:
    """Run (or resume) the scenarios on world seeds ``base_seed`` .. ``base_seed + tasks - 1``
    (0: the evaluation worlds; the training worlds of any tuning are 1000 and up); records go
    to ``out_dir/episodes.jsonl``. ``variant``
    names a setup of :data:`~logmppi_gym.evaluation.experiments.ablation.VARIANTS` (e.g.
    ``"authors"``), run with the ablation's early end of stuck episodes; ``None``: ours, to the
    time limit. ``env_kwargs`` and ``agent_kwargs`` override the scenario's and the variant's
    settings."""
    todo = specs(scenarios, tasks, base_seed)
    env_kwargs = dict(env_kwargs or {})
    agent_kwargs = dict(agent_kwargs or {})
    if variant is not None:
        v = named_variant(variant)
        env_kwargs = {**v.env_kwargs, **STALL, **env_kwargs}
        agent_kwargs = {**v.agent_kwargs, **agent_kwargs}
    todo = with_overrides(todo, env_kwargs, agent_kwargs)
    return run_specs(todo, Path(out_dir) / "episodes.jsonl", workers=workers, progress=progress,
                     backend=backend, address=address)  # fmt: skip


def reproduce(
    out_dir: str | Path,
    scenarios: Sequence[str] = ("scenario2", "scenario3", "scenario4"),
    tasks: int = 50,
    variant: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    agent_kwargs: dict[str, Any] | None = None,
    command: str = "",
    progress: bool = True,
    base_seed: int = 0,
    **executor: Any,
) -> Report:
    """:func:`run`, then ``table.md`` (ours beside the paper's), ``success_rates.png``, the
    paths of three worlds of scenarios 2 and 3, and Scenario 1 as a sweep (``scenario1_bins.md``,
    ``heat_maps.png``). ``command`` is named in the table as what made it; ``executor``:
    ``workers``, ``backend``, ``address`` of :func:`~logmppi_gym.evaluation.runner.run_specs`."""
    from logmppi_gym.evaluation.experiments.paper import TABLE1_PAPER
    from logmppi_gym.evaluation.report import (
        navigation_paths_figure,
        navigation_success_figure,
        navigation_table,
    )

    out = Path(out_dir)
    records = run(out, scenarios, tasks, progress=progress, agent_kwargs=agent_kwargs,
                  variant=variant, env_kwargs=env_kwargs, base_seed=base_seed,
                  **executor)  # fmt: skip
    table = navigation_table(records)
    paper = "\n".join(
        f"| {name} | {p['tasks']} | {p['mppi']} | {p['log-mppi']} |"
        for name, p in TABLE1_PAPER.items()
        if name in scenarios
    )
    (out / "table.md").write_text(
        f"# Table I: known-map cluttered worlds\n\nMade by `{command}`.\n\n{table}\n"
        "The paper's (Table I):\n\n| scenario | tasks | MPPI | log-MPPI |\n|---|---|---|---|\n"
        f"{paper}\n"
    )
    made = [out / "table.md", out / "episodes.jsonl", out / "success_rates.png"]
    navigation_success_figure(records, TABLE1_PAPER, made[-1])
    if "scenario1" in scenarios:
        made += _scenario1_sweep(records, out, command)
    for name in ("scenario2", "scenario3"):
        if name in scenarios:
            made.append(out / f"paths_{name}.png")
            navigation_paths_figure(
                records, made[-1], name, seeds=tuple(base_seed + i for i in range(min(3, tasks)))
            )
    return Report(table, made)


def _scenario1_sweep(records: list[dict], out: Path, command: str) -> list[Path]:
    """Scenario 1 as a sweep: its random (lambda, Sigma) pooled into bins, a table and heat maps."""
    from logmppi_gym.evaluation import sweep

    s1 = [r for r in records if r["group"] == "scenario1"]
    made = [out / "scenario1_bins.md", out / "heat_maps.png"]
    made[0].write_text(
        f"# Scenario 1 by (lambda, Sigma) bin\n\nMade by `{command}`; each task has its own "
        "world and its own point, pooled here into bins equal in log scale.\n\n"
        + sweep.table(s1, SCENARIO1_AXES, binned=True)
    )
    sweep.heat_maps(s1, SCENARIO1_AXES, made[1], binned=True)
    return made
