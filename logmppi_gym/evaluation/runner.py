"""Agents x tasks on seeded episodes, in worker processes, one JSON line per finished episode.

Task ``i`` of a run uses seed ``base_seed + i`` for both the env (``reset(seed=...)``, which draws
the world) and the agent (``agent.reset(seed=...)``), so every scheme meets the same worlds.
"""

from __future__ import annotations

import contextlib
import functools
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from logmppi_gym.evaluation.episode import play
from logmppi_gym.evaluation.executors import BACKENDS, EXECUTORS, set_thread_counts
from logmppi_gym.evaluation.provenance import code_version
from logmppi_gym.evaluation.records import RecordWriter, canonical_json, pending, read_records

# A pedestrian closer than this to the robot's disc counts as close [m].
CLOSE_GAP = 0.5


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode to run: an env, its seed, and an agent with overrides."""

    env_id: str
    seed: int
    agent: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    agent_kwargs: dict[str, Any] = field(default_factory=dict)
    group: str = ""  # a label (e.g. the scenario) stored with the record

    @property
    def key(self) -> tuple:
        """What makes an episode the same episode: env id, its kwargs, agent, its kwargs, seed
        and group (a record made with other settings is another episode)."""
        return episode_key(self.env_id, self.env_kwargs, self.agent, self.agent_kwargs,
                           self.seed, self.group)  # fmt: skip

    @property
    def label(self) -> str:
        """The episode in a few words, for messages."""
        return f"{self.agent} seed {self.seed} ({self.group or self.env_id})"

    def settings(self) -> dict[str, Any] | None:
        """The controller's full settings for this episode (:func:`controller_settings`)."""
        return _settings_of(self.env_id, canonical_json(self.env_kwargs), self.agent,
                            canonical_json(self.agent_kwargs))  # fmt: skip


@functools.lru_cache(maxsize=256)
def _settings_of(env_id: str, env_kwargs: str, agent: str, agent_kwargs: str) -> Any:
    import json

    import gymnasium as gym

    import logmppi_gym  # noqa: F401  (registers the env ids)

    env = gym.make(env_id, **json.loads(env_kwargs))
    try:
        return controller_settings(env, agent, json.loads(agent_kwargs))
    finally:
        env.close()


def controller_settings(env: Any, agent: str, overrides: dict[str, Any]) -> dict[str, Any] | None:
    """Every :class:`~logmppi_gym.agents.MPPIConfig` field that ``make_agent(agent, env,
    **overrides)`` gives an MPPI agent (the task's preset and the overrides), as plain JSON
    values; ``None`` for a trained model. Records keep it, so that a run resumed after a preset
    changed does not take the old episodes for its own (:func:`run_specs` refuses)."""
    from logmppi_gym.agents.config import MPPIConfig
    from logmppi_gym.agents.presets import preset
    from logmppi_gym.envs.rl import task_of

    if ":" in agent:
        return None
    return config_settings(MPPIConfig(**{**preset(task_of(env), agent), **overrides}))


def config_settings(config: Any) -> dict[str, Any] | None:
    """The fields of an :class:`~logmppi_gym.agents.MPPIConfig` as plain JSON values (what a
    record keeps); ``None`` for anything else (a trained model's agent has none)."""
    import dataclasses
    import json

    from logmppi_gym.agents.config import MPPIConfig

    if not isinstance(config, MPPIConfig):
        return None
    return json.loads(canonical_json(dataclasses.asdict(config)))


def with_overrides(
    specs: Sequence[EpisodeSpec],
    env_kwargs: dict[str, Any] | None = None,
    agent_kwargs: dict[str, Any] | None = None,
) -> list[EpisodeSpec]:
    """The specs with ``env_kwargs`` and ``agent_kwargs`` over each one's own."""
    env_kwargs, agent_kwargs = dict(env_kwargs or {}), dict(agent_kwargs or {})
    return [EpisodeSpec(s.env_id, s.seed, s.agent, {**s.env_kwargs, **env_kwargs},
                        {**s.agent_kwargs, **agent_kwargs}, s.group) for s in specs]  # fmt: skip


def episode_key(
    env_id: str,
    env_kwargs: dict[str, Any],
    agent: str,
    agent_kwargs: dict[str, Any],
    seed: int,
    group: str,
) -> tuple:
    """The key of an episode; kwargs compared as canonical JSON, as a record stores them."""
    return (env_id, canonical_json(env_kwargs), agent, canonical_json(agent_kwargs), seed, group)


def record_key(record: dict[str, Any]) -> tuple:
    """The :func:`episode_key` of a record."""
    return episode_key(record["env_id"], record["env_kwargs"], record["agent"],
                       record["agent_kwargs"], record["seed"], record["group"])  # fmt: skip


def episode_outcome(info: dict[str, Any], terminated: bool = False) -> str:
    """How an episode ended, from its last ``info``: ``"success"`` (``info["is_success"]``),
    ``"collision"`` (``info["collision"]``), ``"stalled"`` (``info["stalled"]``: truncated
    early, the robot stuck), else ``"terminated"`` or ``"timeout"`` (truncated). Envs without
    those keys (the cartpole) end terminated or by timeout."""
    if info.get("is_success"):
        return "success"
    if info.get("collision"):
        return "collision"
    if info.get("stalled"):
        return "stalled"
    return "terminated" if terminated else "timeout"


def run_episode(spec: EpisodeSpec) -> dict[str, Any]:
    """Run one episode with a ``make_agent`` agent and return its record."""
    import gymnasium as gym

    import logmppi_gym  # noqa: F401  (registers the env ids in a fresh worker)
    from logmppi_gym.agents import make_agent

    env = gym.make(spec.env_id, **spec.env_kwargs)
    obs, info = env.reset(seed=spec.seed)
    agent = make_agent(spec.agent, env, seed=spec.seed, **spec.agent_kwargs)
    settings = config_settings(getattr(agent, "config", None))
    speeds, iter_ms, xy, gaps, episode_return = [], [], [], [], 0.0
    start = time.perf_counter()
    for step in play(env, agent, obs):
        iter_ms.append(step.controller_ms)
        episode_return += step.reward
        if "speed" in step.info:  # the signed linear velocity: a robot may drive backwards
            speeds.append(abs(float(step.info["speed"])))
        if "nearest_pedestrian_m" in step.info:
            gaps.append(float(step.info["nearest_pedestrian_m"]))
        if isinstance(step.obs, dict) and "pose" in step.obs:
            xy.append([round(float(step.obs["pose"][0]), 3), round(float(step.obs["pose"][1]), 3)])
    info = step.info
    mission = getattr(env.unwrapped, "mission", None)
    dt = getattr(getattr(env.unwrapped, "robot", None), "dt", None)
    env.close()
    path_length = info.get("path_length")
    return {
        "group": spec.group,
        "env_id": spec.env_id,
        "env_kwargs": spec.env_kwargs,
        "agent": spec.agent,
        "agent_kwargs": spec.agent_kwargs,
        "settings": settings,
        "seed": spec.seed,
        "outcome": episode_outcome(info, step.terminated),
        "is_success": bool(info.get("is_success", False)),
        "goals_reached": int(info["goals_reached"]) if "goals_reached" in info else None,
        "route_goals": [list(g) for g in mission.goals] if mission is not None else None,
        "steps": len(iter_ms),
        "sim_time_s": len(iter_ms) * dt if dt is not None else None,
        "return": episode_return,
        "path_length_m": float(path_length) if path_length is not None else None,
        "mean_speed_mps": float(np.mean(speeds)) if speeds else None,
        "speed_std_mps": float(np.std(speeds)) if speeds else None,
        # Moving people (PedestrianCorridor-v0): the closest the robot came, and how long
        # [s] it spent within 0.5 m of one (gaps between discs).
        "pedestrian_min_gap_m": float(np.min(gaps)) if gaps else None,
        "pedestrian_close_s": float(np.sum(np.array(gaps) < CLOSE_GAP) * dt) if gaps else None,
        # A task's own figures of the episode, from its last info (BARN-v0: the score).
        "task_metrics": info.get("task_metrics"),
        "controller_ms_median": float(np.median(iter_ms)),
        "controller_ms_mean": float(np.mean(iter_ms)),
        "controller_ms_std": float(np.std(iter_ms)),
        "controller_ms_p95": float(np.percentile(iter_ms, 95)),
        "wall_s": time.perf_counter() - start,
        "threads": kernel_threads(),
        "code": code_version(),
        "path": xy[::10],
    }


def kernel_threads() -> int:
    """The kernels' (numba's) thread count; results do not depend on it (recorded for the
    timings)."""
    import numba

    return numba.get_num_threads()


class SettingsChanged(ValueError):
    """Records that a run would reuse were made with other controller settings."""


class EpisodesFailed(RuntimeError):
    """Episodes that raised twice (first try and retry); every other episode was run and
    written. ``failures`` holds ``(spec, exception)`` pairs."""

    def __init__(self, failures: list[tuple[EpisodeSpec, BaseException]]) -> None:
        self.failures = failures
        first = failures[0][1]
        names = ", ".join(s.label for s, _ in failures)
        super().__init__(f"{len(failures)} episode(s) failed twice and were not written: "
                         f"{names}; the first error: {first!r}")  # fmt: skip


def run_specs(
    specs: Sequence[Any],
    out_path: str | Path,
    workers: int = 1,
    threads_per_worker: int | None = None,
    progress: bool = True,
    episode_fn: Callable[[EpisodeSpec], dict[str, Any]] = run_episode,
    backend: str | None = None,
    address: str | None = None,
    key_of_record: Callable[[dict[str, Any]], tuple] = record_key,
) -> list[dict[str, Any]]:
    """Run the specs not yet recorded in ``out_path`` and return every matching record.

    Args:
        specs: the episodes: :class:`EpisodeSpec`, or any picklable object with the ``key``,
            ``label`` and ``settings()`` of one (with ``episode_fn`` and ``key_of_record`` to
            match).
        out_path: the JSON-lines file of records; each finished episode is appended at once,
            so an interrupted run resumes where it stopped. A record of the same episode made
            with other controller settings (a preset changed since) is an error, not reused.
        workers: episodes at a time.
        threads_per_worker: torch and numba threads per episode (default ``cpu_count //
            workers``); records do not depend on it.
        progress: a progress bar.
        episode_fn: runs one episode (tests replace it).
        backend: ``"serial"`` (this process), ``"process"`` (a local pool of ``workers``
            processes) or ``"ray"`` (``address`` joins a cluster, else a local Ray); default
            serial for one worker, else the pool. The same seeds give the same records on all.
        address: the Ray cluster's address.
        key_of_record: a record's key, equal to its spec's ``key``.

    An episode that raises is tried once more (a crashed worker's episodes too) while the
    others go on; one that fails twice is reported by :class:`EpisodesFailed` at the end.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    backend = backend or ("serial" if workers == 1 else "process")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    by_key: dict[tuple, EpisodeSpec] = {}
    for spec in specs:
        if spec.key in by_key:
            raise ValueError(f"the same episode is listed twice: {spec}")
        by_key[spec.key] = spec
    out_path = Path(out_path)
    done = read_records(out_path)
    _check_settings(by_key, done, key_of_record, out_path)
    todo = [by_key[k] for k in pending(by_key, done, key_of_record)]
    threads = threads_per_worker or max((os.cpu_count() or 1) // workers, 1)
    executor = EXECUTORS[backend]
    bar = tqdm(total=len(todo), desc="episodes", disable=not progress)
    failures: list[tuple[EpisodeSpec, BaseException]] = []
    with RecordWriter(out_path) as writer, _thread_counts_restored():
        if backend == "serial":
            set_thread_counts(threads)
        for _ in range(2):  # the first try, then one retry of what failed
            batch, failures = todo, []
            for spec, result in executor(batch, episode_fn, workers=workers, threads=threads,
                                         address=address):  # fmt: skip
                if isinstance(result, BaseException):
                    failures.append((spec, result))
                    continue
                writer.write(result)
                bar.update()
            todo = [spec for spec, _ in failures]
            if not todo:
                break
    bar.close()
    if failures:
        raise EpisodesFailed(failures)
    return [r for r in read_records(out_path) if key_of_record(r) in by_key]


def _check_settings(
    by_key: dict[tuple, Any],
    done: list[dict[str, Any]],
    key_of_record: Callable[[dict[str, Any]], tuple],
    path: Path,
) -> None:
    """:class:`SettingsChanged` when a record that a spec would reuse names other controller
    settings than the spec now gets (records without settings are older and not checked)."""
    for record in done:
        spec = by_key.get(key_of_record(record))
        if spec is None or record.get("settings") is None:
            continue
        now, then = spec.settings(), record["settings"]
        if now is None or now == then:
            continue
        fields = sorted(k for k in set(now) | set(then) if now.get(k) != then.get(k))
        changed = ", ".join(f"{k}: {then.get(k)!r} -> {now.get(k)!r}" for k in fields)
        raise SettingsChanged(
            f"{path} has {spec.label} made with other controller settings than it gets now "
            f"({changed}); resuming would mix the two. Write to another folder, or remove those "
            "records."
        )


@contextlib.contextmanager
def _thread_counts_restored() -> Iterator[None]:
    """Run in this process with its own torch and numba thread counts put back afterwards, so
    that a serial run does not change them for the caller."""
    import numba
    import torch

    before = torch.get_num_threads(), numba.get_num_threads()
    try:
        yield
    finally:
        torch.set_num_threads(before[0])
        numba.set_num_threads(before[1])


def specs_for(
    env_id: str,
    agents: Sequence[str],
    tasks: int,
    base_seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
    agent_kwargs: dict[str, dict[str, Any]] | None = None,
    group: str = "",
) -> list[EpisodeSpec]:
    """Every agent on tasks ``0..tasks-1`` (seeds ``base_seed + i``), task-major order."""
    if tasks < 1:
        raise ValueError(f"tasks must be >= 1, got {tasks}")
    if len(set(agents)) != len(agents):
        raise ValueError(f"agents must be distinct, got {list(agents)}")
    return [
        EpisodeSpec(
            env_id,
            base_seed + i,
            a,
            dict(env_kwargs or {}),
            dict((agent_kwargs or {}).get(a, {})),
            group,
        )
        for i in range(tasks)
        for a in agents
    ]
