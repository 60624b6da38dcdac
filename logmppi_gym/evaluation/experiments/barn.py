"""The BARN challenge on BARN-v0: our stacks on the challenge's worlds, scored as it scores, beside
its published DWA runs (beyond the paper).

Trial ``t`` of every world uses seed ``t`` for the lidar's noise and the controller. The
episodes end as the challenge's do (a collision, the goal within 1 m, 100 s on run.py's
clock) or once the robot has stalled (less than 0.25 m in 10 s; counted as a timeout, which
the run would have ended in). The stacks run at their presets' settings for the navigation
task, chosen once and never per world; their rows name them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from logmppi_gym.checks import is_int
from logmppi_gym.envs.navigation.barn import TEST_WORLDS, TRAIN_WORLDS
from logmppi_gym.envs.navigation.barn_worlds import NUM_WORLDS
from logmppi_gym.evaluation.report import Report
from logmppi_gym.evaluation.runner import EpisodeSpec, run_specs, with_overrides

ENV_ID = "logmppi_gym/BARN-v0"
AGENTS = ("mppi", "log-mppi")
TRIALS = 3
# An evaluation setting: a robot that has moved less than 0.25 m in 10 s ends as a timeout.
STALL = {"stall_timeout": 10.0}
SETTINGS = {
    "mppi": "the paper's MPPI (Sec. IV-B1)",
    "log-mppi": "the paper's log-MPPI (Sec. IV-B1)",
}


def stack_settings(agent: str, env_kwargs: dict[str, Any], agent_kwargs: dict[str, Any]) -> str:
    """The table's words for a stack: the controller, its cost (goal-only, or the path critics
    of ``cost={"guidance": "path"}``), the costmap and the overrides."""
    cost = env_kwargs.get("cost") or {}
    guided = (cost.get("guidance") if isinstance(cost, dict) else cost.guidance) == "path"
    words = [SETTINGS.get(agent, "preset"),
             "global path and Nav2's critics" if guided else "goal-only cost", "lidar costmap",
             "v_des 1 m/s"]  # fmt: skip
    others = {k: v for k, v in env_kwargs.items() if k not in ("cost", "stall_timeout")}
    if others:
        words.append(f"env overrides {others}")
    if agent_kwargs:
        words.append(f"overrides {agent_kwargs}")
    return ", ".join(words)


def world_ids(worlds: str | Sequence[int]) -> tuple[int, ...]:
    """``"test"`` (0, 6, ..., 294), ``"train"`` (the other 250), ``"all"``, a comma list
    (``"0,6,12"``) or indices."""
    if isinstance(worlds, str):
        named = {"test": TEST_WORLDS, "train": TRAIN_WORLDS, "all": tuple(range(NUM_WORLDS))}
        if worlds in named:
            return named[worlds]
        try:
            worlds = [int(v) for v in worlds.split(",")]
        except ValueError:
            raise ValueError(f"worlds must be test, train, all or indices like 0,6,12; got "
                             f"{worlds!r}") from None  # fmt: skip
    ids = tuple(worlds)
    bad = [i for i in ids if not (is_int(i) and 0 <= i < NUM_WORLDS)]
    if not ids or bad or len(set(ids)) != len(ids):
        raise ValueError(f"worlds must be distinct indices in 0-{NUM_WORLDS - 1}, got "
                         f"{list(ids)}")  # fmt: skip
    return ids


def specs(worlds: str | Sequence[int] = "test", trials: int = TRIALS,
          agents: Sequence[str] = AGENTS) -> list[EpisodeSpec]:  # fmt: skip
    """Every agent on every world, ``trials`` times, trial by trial across the worlds (a run
    stopped early has covered the worlds evenly)."""
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    if not agents or len(set(agents)) != len(agents):
        raise ValueError(f"agents must be distinct and at least one, got {list(agents)}")
    return [
        EpisodeSpec(ENV_ID, t, a, {"world": w, **STALL}, {}, "barn")
        for t in range(trials)
        for w in world_ids(worlds)
        for a in agents
    ]


def reproduce(
    out_dir: str | Path,
    worlds: str | Sequence[int] = "test",
    trials: int = TRIALS,
    agents: Sequence[str] = AGENTS,
    env_kwargs: dict[str, Any] | None = None,
    agent_kwargs: dict[str, Any] | None = None,
    command: str = "",
    progress: bool = True,
    **executor: Any,
) -> Report:
    """Run :func:`specs` (with overrides of every episode's settings) and write ``table.md``,
    ``success_by_difficulty.png`` and ``failures.png`` beside the records."""
    from logmppi_gym.evaluation.barn_results import (
        DWA_SOURCE,
        barn_table,
        clearance_table,
        failures_figure,
        published_dwa,
        readme_row,
        runs_of,
        success_by_difficulty_figure,
        summary,
    )

    env_kwargs, agent_kwargs = dict(env_kwargs or {}), dict(agent_kwargs or {})
    todo = with_overrides(specs(worlds, trials, agents), env_kwargs, agent_kwargs)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    records = run_specs(todo, out / "episodes.jsonl", progress=progress, **executor)
    ran = sorted({int(r["env_kwargs"]["world"]) for r in records})
    dwa = [run for run in published_dwa() if run["world"] in ran]
    rows, stacks = [], []
    for agent in agents:
        mine = runs_of([r for r in records if r["agent"] == agent])
        if mine:
            rows.append((agent, stack_settings(agent, env_kwargs, agent_kwargs), summary(mine)))
            stacks.append((agent, mine))
    if dwa:
        rows.append(("DWA (published runs)", "move_base defaults", summary(dwa)))
        stacks.append(("DWA (published runs)", dwa))
    text = barn_table(rows)
    if set(ran) == set(TEST_WORLDS):
        text += readme_row()
    text += (
        "\nSuccess by the world's narrowest passage (the clearance of the widest way through):\n\n"
    )
    text += clearance_table(stacks)
    overrides = f" Env overrides: `{env_kwargs}`." if env_kwargs else ""
    (out / "table.md").write_text(
        "# BARN (the challenge's static worlds)\n\n"
        f"Made by `{command}`. {len(ran)} worlds. Rates and scores are averaged per world, then "
        "over worlds (the challenge's report_test.py), with 95 % intervals from resampling the "
        "worlds; time: the mean over worlds of the successful runs' mean time. Scores are "
        "recomputed from the times for every row. Published DWA runs: "
        f"{DWA_SOURCE}, the same worlds.{overrides}\n\n{text}"
    )
    success_by_difficulty_figure(stacks, out / "success_by_difficulty.png")
    failures_figure(records, out / "failures.png")
    made = [out / "table.md", out / "success_by_difficulty.png", out / "failures.png",
            out / "episodes.jsonl"]  # fmt: skip
    return Report(text, made)
