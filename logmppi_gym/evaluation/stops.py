"""Why robots stop: the controller's state where a failed navigation run came to rest.

A stopped episode is replayed from its record (same env, world seed, agent and controller seed,
so the same steps) to its last step, where the controller's last iteration is inspected with
every sampled rollout kept: the effective sample size, the share of rollouts that touch an
occupied cell, what the best rollout does, and whether an obstacle lies on the straight line to
the goal. ``stop_figure`` draws one stop with its rollouts over the costmap.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from logmppi_gym.agents import make_agent
from logmppi_gym.agents.config import MPPIConfig
from logmppi_gym.agents.presets import preset
from logmppi_gym.envs.rl import task_of
from logmppi_gym.evaluation.report import Report


def replay(record: dict[str, Any], render: bool = False) -> tuple[gym.Env, Any, dict[str, Any]]:
    """Replay ``record``'s episode to its last step with all rollouts kept in the plan.

    Returns the env (at the last step, the plan attached), the agent and the last ``info``.
    ``ValueError`` when the replay leaves the recorded path (other code, or another machine's
    floating point), since the diagnosis would then describe another run.
    """
    import logmppi_gym  # noqa: F401  (registers the env ids)

    kwargs = dict(record["env_kwargs"])
    env = gym.make(record["env_id"], render_mode="rgb_array" if render else None, **kwargs)
    obs, info = env.reset(seed=record["seed"])
    settings = {**preset(task_of(env), record["agent"]), **record["agent_kwargs"]}
    samples = MPPIConfig(**settings).num_samples
    agent = make_agent(record["agent"], env, seed=record["seed"], num_plot_rollouts=samples,
                       **record["agent_kwargs"])  # fmt: skip
    path = record["path"]  # the pose after steps 1, 11, 21, ...
    for step in range(record["steps"]):
        obs, _, terminated, truncated, info = env.step(agent.act(obs))
        if step % 10 == 0 and step // 10 < len(path):
            recorded = np.array(path[step // 10])
            if np.hypot(*(obs["pose"][:2] - recorded)) > 0.01:
                raise ValueError(
                    f"the replay of seed {record['seed']} ({record['agent']}, "
                    f"{record['group']}) left the recorded path at step {step + 1}: "
                    f"{obs['pose'][:2]} against {recorded}"
                )
        if terminated or truncated:
            break
    env.unwrapped.attach_plan(agent.plan)
    return env, agent, info


def diagnose(record: dict[str, Any]) -> dict[str, Any]:
    """Where and why one stopped run stopped (a dict of plain numbers)."""
    env, agent, _ = replay(record)
    u = env.unwrapped
    plan = agent.plan
    crash_cost = u.cost.collision_cost * u.robot.dt  # one colliding step of one rollout
    costs = np.asarray(plan.sample_costs, dtype=np.float64)
    # The plan keeps every sample; its first entry is the best one, in place of sample 0.
    colliding = float(np.mean(costs >= crash_cost))
    controls = np.asarray(plan.sample_controls)
    best = controls[0]
    # Rollouts that go somewhere (mean speed over 0.3 m/s) without touching an occupied cell:
    # how many there are, and how much more than the best rollout the cheapest of them costs.
    moving_free = (np.mean(controls[:, :, 0], axis=1) > 0.3) & (costs < crash_cost)
    detour = float(costs[moving_free].min() - costs.min()) if moving_free.any() else math.inf
    goal = np.asarray(u.mission.goals[u.goal_index][:2])
    pose = np.asarray(u.pose)
    env.close()
    return {
        "group": record["group"],
        "agent": record["agent"],
        "seed": record["seed"],
        "outcome": record["outcome"],
        "from_start_m": float(np.hypot(*(pose[:2] - np.asarray(u.mission.start[:2])))),
        "to_goal_m": float(np.hypot(*(goal - pose[:2]))),
        "ess": float(plan.ess),
        "samples": int(costs.size),
        "colliding_share": colliding,
        "best_collides": bool(costs.min() >= crash_cost),
        "best_mean_speed_mps": float(np.mean(np.abs(best[:, 0]))),
        "best_travel_m": float(np.sum(best[:, 0]) * u.robot.dt),
        "moving_free_share": float(np.mean(moving_free)),
        "moving_free_extra_cost": detour,
        "obstacle_toward_goal_m": _free_run(u.local_costmap(), pose[:2], goal),
    }


def _free_run(costmap: Any, start: np.ndarray, goal: np.ndarray, step: float = 0.025) -> float:
    """How far [m] the robot's centre can go from ``start`` straight toward ``goal`` before it
    meets a cell with cost > 0 (inflation included) on ``costmap``; ``inf`` when the line leaves
    the window first."""
    direction = (goal - start) / max(float(np.hypot(*(goal - start))), 1e-9)
    h, w = costmap.data.shape
    s = 0.0
    while True:
        row, col = costmap.cell_of(start + s * direction)
        if not (0 <= row < h and 0 <= col < w):
            return math.inf
        value = costmap.data[row, col]
        if 0 < value < 255:
            return s
        s += step


def stop_figure(record: dict[str, Any], path: str | Path, view: float = 8.0) -> None:
    """One stop: the robot where it rested, its costmap and every sampled rollout of the last
    iteration, weighted (the env's own viewer, ``view`` m across)."""
    from matplotlib.image import imsave

    from logmppi_gym.envs.navigation.viewer import NavigationViewer

    env, _, _ = replay(record, render=True)
    env.unwrapped._viewer = NavigationViewer(view=view)
    frame = env.render()
    env.close()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    imsave(path, frame)


def stops_table(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown, one line per diagnosed stop, then the medians per group and agent."""
    lines = [
        "| group | agent | seed | from start [m] | to goal [m] | ESS | rollouts colliding | "
        "best rollout collides | best rollout's mean speed [m/s] | moving and free rollouts | "
        "their cheapest, over the best | free run toward goal [m] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['group']} | {r['agent']} | {r['seed']} | {r['from_start_m']:.1f} | "
            f"{r['to_goal_m']:.1f} | {r['ess']:.1f} | {100 * r['colliding_share']:.0f} % | "
            f"{'yes' if r['best_collides'] else 'no'} | {r['best_mean_speed_mps']:.3f} | "
            f"{100 * r['moving_free_share']:.1f} % | {r['moving_free_extra_cost']:.3g} | "
            f"{r['obstacle_toward_goal_m']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def summary_table(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown, per group and agent: medians of the stops' distance from the start, ESS and
    share of colliding rollouts, and how many stops had a best rollout that collides or that
    stands still (mean speed under 0.05 m/s)."""
    lines = [
        "| group | agent | stops | from start [m], median | ESS, median | rollouts colliding, "
        "median | best rollout collides | best rollout stands still | no moving rollout is "
        "free |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    keys = list(dict.fromkeys((r["group"], r["agent"]) for r in rows))
    for grp, agent in keys:
        rs = [r for r in rows if (r["group"], r["agent"]) == (grp, agent)]
        n = len(rs)
        still = sum(r["best_mean_speed_mps"] < 0.05 for r in rs)
        lines.append(
            f"| {grp} | {agent} | {n} | {np.median([r['from_start_m'] for r in rs]):.1f} | "
            f"{np.median([r['ess'] for r in rs]):.1f} | "
            f"{100 * np.median([r['colliding_share'] for r in rs]):.0f} % | "
            f"{sum(r['best_collides'] for r in rs)}/{n} | {still}/{n} | "
            f"{sum(r['moving_free_share'] == 0 for r in rs)}/{n} |"
        )
    return "\n".join(lines) + "\n"


def report(
    records_path: str | Path,
    groups: Sequence[str] | None = None,
    limit: int = 5,
    out_dir: str | Path | None = None,
    command: str = "",
) -> Report:
    """Diagnose the first ``limit`` stopped runs (timeout or stalled, by seed) of each group and
    agent in ``records_path`` (only ``groups`` when given): ``stops.md`` (a summary and a row
    per stop) and a picture of the first stop of each, in ``out_dir`` (default: beside the
    records, ``stops/``). ``ValueError`` when there is no such file or no stopped run."""
    from logmppi_gym.evaluation.records import read_records

    path = Path(records_path)
    if not path.is_file():
        raise ValueError(f"--records must be an episodes.jsonl file, got {str(records_path)!r}")
    records = [r for r in read_records(path) if r["outcome"] in ("timeout", "stalled")]
    if groups:
        wanted = set(groups)
        records = [r for r in records if r["group"] in wanted]
    if not records:
        raise ValueError(f"no stopped runs (timeout or stalled) in {path} for these groups")
    out = Path(out_dir or path.parent / "stops")
    out.mkdir(parents=True, exist_ok=True)
    cells: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        cells.setdefault((r["group"], r["agent"]), []).append(r)
    rows, figures = [], []
    for (grp, agent), rs in cells.items():
        chosen = sorted(rs, key=lambda r: r["seed"])[:limit]
        rows += [diagnose(r) for r in chosen]
        name = f"stop_{grp.replace('/', '_')}_{agent}_seed{chosen[0]['seed']}.png"
        stop_figure(chosen[0], out / name)
        figures.append(out / name)
    table = stops_table(rows)
    summary = summary_table(rows)
    (out / "stops.md").write_text(
        f"# Why robots stop\n\nMade by `{command}`, from `{path}`: each stopped run "
        "replayed to its last step, where its controller's last iteration is read with every "
        f"rollout kept.\n\n{summary}\n{table}"
    )
    return Report(summary, [out / "stops.md", *figures])
