"""``logmppi-gym demo``: MPPI and log-MPPI on the same cluttered world, a table, a figure in the
look of the paper's Fig. 6 (paths over the obstacles, speed over time) and an animated GIF."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PatchCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from PIL import Image

from logmppi_gym.agents import make_agent
from logmppi_gym.checks import is_int
from logmppi_gym.evaluation.episode import play
from logmppi_gym.evaluation.runner import episode_outcome

ENV_ID = "logmppi_gym/ClutteredNav-v0"


def run_scheme(
    scheme: str,
    seed: int,
    env_kwargs: dict[str, Any],
    frame_every: int,
    env_id: str = ENV_ID,
    **overrides: Any,
) -> dict[str, Any]:
    """One episode of ``env_id``; keeps the path, the speeds and every ``frame_every``-th
    rendered frame."""
    env = gym.make(env_id, render_mode="rgb_array" if frame_every else None, **env_kwargs)
    obs, info = env.reset(seed=seed)
    agent = make_agent(scheme, env, seed=seed, **overrides)
    path, speeds, frames, ms = [tuple(obs["pose"][:2])], [], [], []
    start = time.perf_counter()
    for step in play(env, agent, obs):
        ms.append(step.controller_ms)
        path.append(tuple(step.obs["pose"][:2]))
        speeds.append(float(step.info["speed"]))
        if frame_every and len(speeds) % frame_every == 0:
            env.unwrapped.attach_plan(agent.plan)
            frames.append(env.render())
    info = step.info
    world = env.unwrapped.world
    env.close()
    outcome = episode_outcome(info)
    return {
        "scheme": scheme,
        "outcome": outcome,
        "path": np.array(path),
        "speeds": np.array(speeds),
        "frames": frames,
        "world": world,
        "dt": env.unwrapped.robot.dt,
        "path_length": float(info["path_length"]),
        "controller_ms": float(np.median(ms)),
        "wall_s": time.perf_counter() - start,
    }


def table(runs: list[dict[str, Any]]) -> str:
    """The runs as Markdown: outcome, path length [m], speed [m/s] mean +- std, time [s] and the
    controller's median iteration [ms]."""
    lines = [
        "| scheme | outcome | path length [m] | speed [m/s] | time [s] | controller ms, median |",
        "|---|---|---|---|---|---|",
    ]
    for r in runs:
        v = r["speeds"]
        lines.append(
            f"| {r['scheme']} | {r['outcome']} | {r['path_length']:.2f} | "
            f"{v.mean():.2f} ± {v.std():.2f} | {len(v) * r['dt']:.1f} | {r['controller_ms']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def trajectories_figure(runs: list[dict[str, Any]], path: str | Path) -> None:
    """Paths over the obstacles (left) and v(t) of each scheme (right), as Fig. 6."""
    fig = Figure(figsize=(12, 5.5), dpi=100)
    FigureCanvasAgg(fig)
    ax_map = fig.add_subplot(1, 2, 1)
    world = runs[0]["world"]
    ax_map.add_collection(PatchCollection(
        [Circle(c, r) for c, r in zip(world.centers, world.radii, strict=True)], color="tab:red"
    ))  # fmt: skip
    for r in runs:
        ax_map.plot(r["path"][:, 0], r["path"][:, 1], lw=1.5,
                    label=f"{r['scheme']} ({r['path_length']:.1f} m, {r['outcome']})")  # fmt: skip
    ax_map.set_aspect("equal")
    ax_map.set_xlabel("x [m]")
    ax_map.set_ylabel("y [m]")
    ax_map.legend(loc="upper left", fontsize=8)
    for i, r in enumerate(runs):
        ax = fig.add_subplot(len(runs), 2, 2 * i + 2)
        t = np.arange(len(r["speeds"])) * r["dt"]
        ax.plot(t, r["speeds"], lw=1)
        ax.set_ylabel(f"v [m/s], {r['scheme']}")
        ax.set_title(f"v_av = {r['speeds'].mean():.2f} m/s", fontsize=9)
    ax.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path)


def save_gif(frames: list[np.ndarray], path: str | Path, fps: int) -> None:
    """An animated GIF of the frames at their own size (600 px for the navigation viewer: its
    labels stay legible, which a half-size copy's are not)."""
    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)


def run(
    out_dir: str | Path,
    seed: int = 0,
    frame_every: int = 25,
    agent_overrides: dict[str, Any] | None = None,
    **env_kwargs: Any,
) -> list[dict]:
    """Both schemes on world ``seed``; writes ``fig6.png``, ``<scheme>.gif`` and
    ``table.md`` to ``out_dir`` and returns the runs."""
    if not (is_int(frame_every) and frame_every >= 0):
        raise ValueError(f"frame_every must be an integer >= 0 (0: no GIF), got {frame_every!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    overrides = agent_overrides or {}
    runs = [run_scheme(s, seed, env_kwargs, frame_every, **overrides) for s in ("mppi", "log-mppi")]
    (out / "table.md").write_text(table(runs))
    trajectories_figure(runs, out / "fig6.png")
    for r in runs:
        if r["frames"]:
            # Real time: one frame per frame_every control steps of dt.
            save_gif(
                r["frames"],
                out / f"{r['scheme']}.gif",
                fps=max(round(1 / (r["dt"] * frame_every)), 1),
            )
    return runs
