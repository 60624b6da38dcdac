"""Controller benchmark: one JSON line per case (``logmppi-gym bench``, ``benchmarks/``)."""

from __future__ import annotations

import dataclasses
import gc
import itertools
import json
import math
import os
import resource
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import torch

from logmppi_gym.agents.config import MPPIConfig
from logmppi_gym.agents.controller import MPPIController
from logmppi_gym.agents.presets import preset
from logmppi_gym.envs.cartpole import CartPoleProblem
from logmppi_gym.envs.navigation.costmap import Costmap, Inflation, inflate, rasterize_circles
from logmppi_gym.envs.navigation.global_path import plan_path
from logmppi_gym.envs.navigation.problem import NavigationCost, NavigationProblem
from logmppi_gym.evaluation.runner import kernel_threads


def paper_costmap(seed: int = 0, size: int = 240, resolution: float = 0.05) -> Costmap:
    """A robot-centred 12 m x 12 m costmap (the paper's local costmap size) with random trees."""
    rng = np.random.default_rng(seed)
    half = size * resolution / 2
    centers = rng.uniform(-half, half, size=(30, 2))
    centers = centers[np.linalg.norm(centers, axis=1) > 1.0]  # keep the robot's spot clear
    radii = rng.uniform(0.1, 0.4, size=len(centers))
    origin = np.array([-half, -half])
    lethal = rasterize_circles(centers, radii, (size, size), origin, resolution)
    return Costmap(inflate(lethal, Inflation(resolution, 0.22, 0.5, 10.0)), origin, resolution)


def lidar_observation(steps: int = 100) -> dict[str, np.ndarray]:
    """An observation of ForestNav-v0 (forest2) after ``steps`` steps of a gentle curve: the
    rolling lidar costmap, partly seen."""
    import gymnasium as gym

    import logmppi_gym  # noqa: F401

    env = gym.make("logmppi_gym/ForestNav-v0", route="forest2")
    obs, _ = env.reset(seed=0)
    for _ in range(steps):
        obs, _, terminated, truncated, _ = env.step(np.array([0.5, 0.3], np.float32))
        if terminated or truncated:
            raise RuntimeError("the benchmark's lidar drive ended early; pick other steps")
    env.close()
    return obs


def _nav_obs(costmap: Costmap) -> dict[str, np.ndarray]:
    return {
        "pose": np.zeros(3),
        "goal": np.array([50.0, 50.0, 0.0]),
        "costmap": costmap.data[None],
        "costmap_origin": costmap.origin,
        "costmap_resolution": np.array([costmap.resolution]),
    }


def _config(task: str, scheme: str, samples: int, horizon: int, device: str) -> MPPIConfig:
    """The preset at ``samples`` x ``horizon``; its smoothing window cut to the longest odd
    window that fits the horizon (49 at N = 50), reported as ``sg_window`` in the records."""
    cfg = {**preset(task, scheme), "num_samples": samples, "horizon": horizon}
    cfg["sg_window"] = min(cfg["sg_window"], horizon - (1 - horizon % 2))
    return MPPIConfig(**cfg, device=device)


class Case:
    """One benchmark problem: the task, its observation, and the controllers to time on it.

    ``path="fast"`` is the built-in task (fused kernels on the CPU); ``"generic"`` is the same
    task given only as torch step functions (:func:`~logmppi_gym.bench.peers.
    generic_problem`), which is what pytorch-mppi gets too; ``"lidar"`` is the fast path on an
    observation of ForestNav-v0 (forest2, 0.2 trees/m^2) after 100 steps: the lidar-built
    rolling costmap instead of a drawn one; ``"user"`` is the task as a user writes it in numba
    lane kernels (:mod:`~logmppi_gym.bench.user_task`), run by the fused driver; ``"path"`` is the
    fast path under the path critics (``NavigationCost(guidance="path")``) on the drawn costmap,
    its global path planned once; ``"coloured"`` and ``"ou"`` are the fast path with the
    sampler of noise correlated over the horizon, at its default setting (MPPI ``"coloured"``,
    log-MPPI ``"coloured-nln"``, and so on; ``"knots"``: the knots sampler, which has no NLN
    form, with each scheme's other settings; docs/samplers.md).
    """

    def __init__(self, task: str, samples: int, horizon: int, path: str = "fast") -> None:
        self.task, self.samples, self.horizon, self.path = task, samples, horizon, path
        if task == "navigation":
            cost = NavigationCost(guidance="path") if path == "path" else None
            self.problem: Any = NavigationProblem(v_des=1.5, cost=cost)
            self.obs: Any = lidar_observation() if path == "lidar" else _nav_obs(paper_costmap())
        else:
            self.problem = CartPoleProblem()
            self.obs = np.zeros(4, dtype=np.float32)
        # Also sets the costmap and goal that the generic step functions read.
        self.state = self.problem.update(self.obs).float()

    def controller(self, scheme: str, device: str) -> MPPIController:
        from logmppi_gym.bench.peers import generic_problem
        from logmppi_gym.bench.user_task import user_problem

        if self.path == "generic":
            problem = generic_problem(self.problem)
        elif self.path == "user":
            problem = user_problem(self.problem)
        else:
            problem = self.problem
        cfg = _config(self.task, scheme, self.samples, self.horizon, device)
        if self.path in CORRELATED_PATHS:
            nln = "-nln" if cfg.sampler == "nln" and self.path != "knots" else ""
            cfg = dataclasses.replace(cfg, sampler=f"{self.path}{nln}")
        return MPPIController(problem, cfg, seed=0)

    def pytorch_mppi(self, device: str = "cpu") -> Callable[[], Any] | None:
        """pytorch-mppi's MPPI on this problem on ``device`` (call after :meth:`controller`
        for the same device, which binds the problem there), or ``None`` without the
        ``bench`` extra."""
        from logmppi_gym.agents.sampling import GaussianSampler
        from logmppi_gym.bench.peers import pytorch_mppi_controller

        cfg = _config(self.task, "mppi", self.samples, self.horizon, device)
        covariance = GaussianSampler(cfg.noise_sigma, self.problem.control_dim).covariance
        try:
            peer = pytorch_mppi_controller(
                self.problem, covariance, self.samples, self.horizon, cfg.lambda_, device
            )
        except ImportError:
            return None
        state = self.state.to(device)
        return lambda: peer.command(state)


def _buffers_mb(controller: MPPIController) -> float:
    """Memory the controller keeps between iterations [MB]: its tensors and arrays (also those
    in tuples, such as the per-block sums) and the problem's map."""

    def nbytes(value: Any) -> int:
        if isinstance(value, torch.Tensor):
            return value.numel() * value.element_size()
        if isinstance(value, np.ndarray):
            return value.nbytes
        if isinstance(value, tuple):
            return sum(nbytes(v) for v in value)
        return 0

    total = sum(nbytes(v) for v in vars(controller).values())
    mask = getattr(controller.problem, "_mask_np", None)
    return round((total + (mask.nbytes if mask is not None else 0)) / 2**20, 3)


CORRELATED_PATHS = ("coloured", "ou", "knots")
# name -> (task, M, N, path)
CASES: dict[str, tuple[str, int, int, str]] = {
    "nav-paper": ("navigation", 2500, 250, "fast"),
    "cartpole-paper": ("cartpole-swingup", 1000, 100, "fast"),
    "nav-paper-generic": ("navigation", 2500, 250, "generic"),
    "nav-lidar": ("navigation", 2500, 250, "lidar"),
    # nav-paper with the path critics: run with nav-paper for the ratio of the two.
    "nav-path": ("navigation", 2500, 250, "path"),
    # nav-paper with noise correlated over the horizon: run with nav-paper for the ratios.
    "nav-coloured": ("navigation", 2500, 250, "coloured"),
    "nav-ou": ("navigation", 2500, 250, "ou"),
    "nav-knots": ("navigation", 2500, 250, "knots"),
    "user-numba-task": ("navigation", 2500, 250, "user"),
    "cartpole-paper-generic": ("cartpole-swingup", 1000, 100, "generic"),
}
SCALING_SAMPLES = (256, 1024, 2500, 8192, 16384)
SCALING_HORIZONS = (50, 100, 250)


def _env_step_case(env_id: str, action: np.ndarray, **kwargs: Any) -> Callable[[], Any]:
    """A closure stepping ``env_id`` 1000 times with a fixed action (resetting as needed)."""
    import gymnasium as gym

    import logmppi_gym  # noqa: F401

    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)

    def run() -> None:
        for _ in range(1000):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset(seed=0)

    return run


def _lidar_step_case(env_id: str, action: np.ndarray, **kwargs: Any) -> Callable[[], Any]:
    """A closure making one step of a lidar env (its world, scan, costmap update and collision
    check), with a fixed action (resetting if the episode ends)."""
    import gymnasium as gym

    import logmppi_gym  # noqa: F401

    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)

    def run() -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset(seed=0)

    return run


def _render_case(env_id: str, action: np.ndarray, **kwargs: Any) -> Callable[[], Any]:
    """A closure that steps once and renders one ``rgb_array`` frame."""
    import gymnasium as gym

    import logmppi_gym  # noqa: F401

    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    env.reset(seed=0)

    def run() -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset(seed=0)
        env.render()

    return run


def _planner_case(goal: tuple[float, float], scipy: bool = False) -> Callable[[], Any]:
    """A closure planning on the drawn 240 x 240 costmap from its centre to ``goal`` [m] (the
    centre at (0, 0)); ``scipy``: SciPy's Dijkstra from the start instead, its graph built from
    the costmap at each call as a planner must when the costmap changes."""
    costmap = paper_costmap()
    start, target = np.zeros(2), np.asarray(goal, dtype=np.float64)
    if not scipy:
        return lambda: plan_path(costmap, start, target)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    from logmppi_gym.envs.navigation.costmap import INSCRIBED

    h, w = costmap.shape
    first = (h // 2) * w + w // 2

    def run() -> Any:
        data = costmap.data.astype(np.float64)
        weight = np.where(costmap.data >= INSCRIBED, np.inf, 50.0 + 0.8 * data)
        index = np.arange(h * w).reshape(h, w)
        rows, cols, costs = [], [], []
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):  # each pair of 8-neighbours once
            c0, c1 = max(0, -dc), w - max(0, dc)
            a = index[0 : h - dr, c0:c1]
            b = index[dr:h, c0 + dc : c1 + dc]
            step = math.hypot(dr, dc)
            for u, v in ((a, b), (b, a)):  # a move costs the weight of the cell it enters
                cost = weight.ravel()[v.ravel()] * step
                keep = np.isfinite(cost)
                rows.append(u.ravel()[keep])
                cols.append(v.ravel()[keep])
                costs.append(cost[keep])
        graph = coo_matrix((np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))),
                           shape=(h * w, h * w)).tocsr()  # fmt: skip
        return dijkstra(graph, indices=first, return_predecessors=True)

    return run


# Env throughput (ms per 1000 steps) and frame time, without a controller.
ENV_CASES: dict[str, Callable[[], Callable[[], Any]]] = {
    "env-nav-1000-steps": lambda: _env_step_case(
        "logmppi_gym/ClutteredNav-v0", np.array([0.2, 0.5], np.float32)
    ),
    "env-cartpole-1000-steps": lambda: _env_step_case(
        "logmppi_gym/CartPoleSwingUp-v0", np.array([1.0], np.float32)
    ),
    # ForestNav-v0 in the 0.2 trees/m^2 forest, driving a slow curve.
    "lidar-step": lambda: _lidar_step_case(
        "logmppi_gym/ForestNav-v0", np.array([0.5, 0.3], np.float32), route="forest2"
    ),
    # The corridor at its defaults: the crowd, the scan, the costmap; the robot waits.
    "corridor-step": lambda: _lidar_step_case(
        "logmppi_gym/PedestrianCorridor-v0", np.array([0.0, 0.0], np.float32)
    ),
    # BARN-v0's world 0 (UST-10 scan, costmap, collision), creeping from the start to the
    # cylinders (a reset when it reaches them).
    "barn-step": lambda: _lidar_step_case(
        "logmppi_gym/BARN-v0", np.array([0.2, 0.0], np.float32), world=0
    ),
    # The global planner on the drawn 240 x 240 costmap (the paper's 12 m window at 0.05 m):
    # 5.5 m ahead through the trees, and 20 m ahead, off the map; SciPy's Dijkstra beside it.
    "global-path": lambda: _planner_case((0.0, 5.5)),
    "global-path-off-map": lambda: _planner_case((0.0, 20.0)),
    "global-path-scipy": lambda: _planner_case((0.0, 5.5), scipy=True),
    "render-nav": lambda: _render_case(
        "logmppi_gym/ClutteredNav-v0", np.array([0.2, 0.5], np.float32)
    ),
    "render-cartpole": lambda: _render_case(
        "logmppi_gym/CartPoleSwingUp-v0", np.array([1.0], np.float32)
    ),
    "render-forest": lambda: _render_case(
        "logmppi_gym/ForestNav-v0", np.array([0.5, 0.3], np.float32)
    ),
}


# name -> (env id, steps, env kwargs): the controller inside an episode, where the state, the
# costmap and the spread of the costs change from step to step (a fixed observation cannot show
# data-dependent costs such as subnormal arithmetic in the weights).
EPISODE_CASES: dict[str, tuple[str, int, dict[str, Any]]] = {
    "nav-episode": ("logmppi_gym/ClutteredNav-v0", 300, {}),
    # Table II's Forest #1 at the paper's size: sensing, costmap and controller, per step.
    "forest-episode": ("logmppi_gym/ForestNav-v0", 500, {}),
    # BARN-v0's world 0 with the lidar: the episode's real-time factor with a controller.
    "barn-episode": ("logmppi_gym/BARN-v0", 500, {"world": 0}),
    # The same with the authors' costmap update rate (local_costmap_params.yaml: 20 Hz).
    "forest-episode-20hz": (
        "logmppi_gym/ForestNav-v0",
        500,
        {"costmap_config": {"update_frequency": 20.0}},
    ),
}


def episode_record(
    name: str, scheme: str, warmup: int, device: str, seed: int = 1
) -> dict[str, Any]:
    """Run ``scheme`` for the case's steps of one seeded episode (restarting the episode if it
    ends) and report the median and p95 of the controller's own iteration times after
    ``warmup`` steps, and the wall time of whole steps (act and env step) with the real-time
    factors it gives (simulated time over wall time: of the median step, and of all the
    steps)."""
    import gymnasium as gym

    import logmppi_gym  # noqa: F401
    from logmppi_gym.agents import make_agent
    from logmppi_gym.evaluation.episode import play

    env_id, steps, kwargs = EPISODE_CASES[name]
    env = gym.make(env_id, **kwargs)
    obs, _ = env.reset(seed=seed)
    agent = make_agent(scheme, env, seed=seed, device=device)
    times: list[float] = []
    walls: list[float] = []
    while len(times) < warmup + steps:  # the same episode again if it ends first
        episode = itertools.islice(play(env, agent, obs), warmup + steps - len(times))
        last = time.perf_counter()
        for step in episode:
            now = time.perf_counter()
            times.append(step.controller_ms)
            walls.append((now - last) * 1e3)
            last = now
        obs, _ = env.reset(seed=seed)
        agent.reset(seed=seed)
    env.close()
    cfg = agent.controller.config
    return {
        "case": name,
        "env_id": env_id,
        "env_kwargs": kwargs,
        "scheme": scheme,
        "M": cfg.num_samples,
        "N": cfg.horizon,
        "device": device,
        "threads": kernel_threads(),
        "torch_threads": torch.get_num_threads(),
        "steps": steps,
        **_stats(times[warmup:]),
        "step_wall_ms_median": round(statistics.median(walls[warmup:]), 3),
        "steps_per_s": round(1e3 / statistics.median(walls[warmup:]), 1),
        "real_time_factor": round(
            env.unwrapped.robot.dt * 1e3 / statistics.median(walls[warmup:]), 2
        ),
        # Simulated over wall time of all the steps: where steps differ in kind (a costmap that
        # updates every few steps) the median step is one kind only.
        "real_time_factor_overall": round(
            env.unwrapped.robot.dt * 1e3 * steps / sum(walls[warmup:]), 2
        ),
    }


# The soak: long single-process runs whose memory must stay flat (not in the default cases).
SOAK_ENVS = ("logmppi_gym/ClutteredNav-v0", "logmppi_gym/ForestNav-v0",
             "logmppi_gym/IndoorNav-v0", "logmppi_gym/PedestrianCorridor-v0")  # fmt: skip


def rss_mb() -> float:
    """This process's resident set size [MB] (Linux ``/proc``; else the peak, from
    ``resource``)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def release_free_memory() -> bool:
    """Collect garbage and hand the C allocator's free memory back to the OS (glibc's
    ``malloc_trim``; a no-op elsewhere). True when it could trim."""
    gc.collect()
    try:
        import ctypes

        return bool(ctypes.CDLL("libc.so.6").malloc_trim(0))
    except (OSError, AttributeError):
        return False


def soak_record(env_id: str, scheme: str = "log-mppi", steps: int = 10_000,
                seed: int = 0) -> dict[str, Any]:  # fmt: skip
    """``steps`` env steps of ``scheme`` on ``env_id`` in this process, episodes restarting
    (next seed) when they end: the RSS after the first 1000 steps (the warm-up: compilation,
    buffers, the first world) and at the end, and the growth per 1000 steps between them.

    Both readings follow :func:`release_free_memory`: a new world's costmap arrays (a few MB
    each on the 75 m worlds) come and go, and glibc keeps the freed space as its own (RSS grew
    ~0.5-1 MB per ClutteredNav-v0 reset with no live object added, and fell below the start
    after a trim), which is reuse, not a leak. ``rss_end_untrimmed_mb`` is the RSS before it."""
    import gymnasium as gym

    from logmppi_gym.agents import make_agent

    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    agent = make_agent(scheme, env, seed=seed)
    episodes, start_rss, t0 = 1, None, time.perf_counter()
    warm = min(1000, steps // 2)
    for k in range(steps):
        if k == warm:
            release_free_memory()
            start_rss = rss_mb()
        obs, _, terminated, truncated, _ = env.step(agent.act(obs))
        if terminated or truncated:
            seed += 1
            episodes += 1
            obs, _ = env.reset(seed=seed)
            agent.reset(seed=seed)
    gc.collect()
    untrimmed = rss_mb()
    release_free_memory()
    end_rss = rss_mb()
    env.close()
    per_1000 = (end_rss - start_rss) / ((steps - warm) / 1000)
    return {"case": "soak", "env": env_id, "scheme": scheme, "steps": steps,
            "episodes": episodes, "rss_start_mb": round(start_rss, 1),
            "rss_end_mb": round(end_rss, 1), "rss_end_untrimmed_mb": round(untrimmed, 1),
            "growth_mb_per_1000_steps": round(per_1000, 3),
            "wall_s": round(time.perf_counter() - t0, 1)}  # fmt: skip


def time_call(fn: Callable[[], Any], repeats: int, warmup: int, device: str) -> list[float]:
    """Wall times [ms] of ``repeats`` calls after ``warmup`` calls."""
    return time_calls([fn], repeats, warmup, device)[0]


def time_calls(
    fns: list[Callable[[], Any]], repeats: int, warmup: int, device: str, chunk: int = 5
) -> list[list[float]]:
    """Wall times [ms] of each of ``fns``, ``repeats`` calls each after ``warmup`` calls each.

    The functions take turns in runs of ``chunk`` calls, so that a noisy machine slows all of
    them alike while each still runs with its own data in cache (calling them strictly in turn
    made a 5 ms controller measure 40 % slower next to a 100 ms one).
    """
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    for fn in fns:
        for _ in range(warmup):
            fn()
    sync()
    times: list[list[float]] = [[] for _ in fns]
    while len(times[0]) < repeats:
        for fn, out in zip(fns, times, strict=True):
            for _ in range(min(chunk, repeats - len(out))):
                start = time.perf_counter()
                fn()
                sync()
                out.append((time.perf_counter() - start) * 1e3)
    return times


def _stats(times: list[float]) -> dict[str, float]:
    return {
        "ms_median": round(statistics.median(times), 3),
        "ms_p95": round(float(np.percentile(times, 95)), 3),
    }


def controller_record(
    name: str,
    case: Case,
    scheme: str,
    repeats: int,
    warmup: int,
    device: str,
    peers: bool = True,
) -> dict[str, Any]:
    """Time one controller on ``case``; with ``peers`` and pytorch-mppi installed, time
    pytorch-mppi's MPPI alternately in the same run and add its median and the ratio. A user
    task (``path="user"``) is timed beside the built-in task's controller too."""
    controller = case.controller(scheme, device)
    fns = [lambda: controller.command(case.obs)]
    if case.path == "user":
        builtin = Case(case.task, case.samples, case.horizon).controller(scheme, device)
        fns.append(lambda: builtin.command(case.obs))
    peer = case.pytorch_mppi(device) if peers else None
    if peer is not None:
        fns.append(peer)
    times = time_calls(fns, repeats, warmup, device)
    record = {
        "case": name,
        "path": case.path,
        "scheme": scheme,
        "M": case.samples,
        "N": case.horizon,
        # The preset's window (51), shortened to the horizon where the horizon is shorter.
        "sg_window": controller.config.sg_window,
        "device": device,
        "threads": kernel_threads(),
        "torch_threads": torch.get_num_threads(),
        "repeats": repeats,
        **_stats(times[0]),
        "buffers_mb": _buffers_mb(controller),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }
    if case.path == "user":
        builtin_stats = _stats(times[1])
        record["builtin_ms_median"] = builtin_stats["ms_median"]
        record["ratio_to_builtin"] = round(record["ms_median"] / builtin_stats["ms_median"], 3)
    if peer is not None:
        peer_stats = _stats(times[-1])
        record["pytorch_mppi_ms_median"] = peer_stats["ms_median"]
        record["pytorch_mppi_ms_p95"] = peer_stats["ms_p95"]
        record["speedup_vs_pytorch_mppi"] = round(peer_stats["ms_median"] / record["ms_median"], 2)
    return record


def run(
    cases: Iterable[str] = tuple(CASES),
    schemes: Iterable[str] = ("mppi", "log-mppi"),
    repeats: int = 50,
    warmup: int = 5,
    device: str = "cpu",
    threads: int | None = None,
    out: Any = None,
    peers: bool = True,
) -> list[dict[str, Any]]:
    """Time each case and scheme; print (to ``out``, default the current ``sys.stdout``) and
    return one record per pair. pytorch-mppi (MPPI only) runs beside each MPPI case when
    installed and ``peers``."""
    out = out if out is not None else sys.stdout
    if threads is not None:
        torch.set_num_threads(threads)
        try:
            import numba

            numba.set_num_threads(threads)
        except ImportError:  # pragma: no cover - numba is a dependency
            pass
    records = []
    for name in cases:
        if name == "soak":
            for env_id in SOAK_ENVS:
                record = soak_record(env_id, "log-mppi", steps=max(repeats, 2))
                print(json.dumps(record), file=out, flush=True)
                records.append(record)
            continue
        if name in ENV_CASES:
            times = time_call(ENV_CASES[name](), repeats, warmup, "cpu")
            record: dict[str, Any] = {"case": name, "repeats": repeats, **_stats(times)}
            if name.startswith("env-"):
                record["steps_per_s"] = round(1000 / (record["ms_median"] / 1e3))
            print(json.dumps(record), file=out, flush=True)
            records.append(record)
            continue
        if name in EPISODE_CASES:
            for scheme in schemes:
                record = episode_record(name, scheme, max(warmup, 20), device)
                print(json.dumps(record), file=out, flush=True)
                records.append(record)
            continue
        if name not in CASES:
            allowed = sorted(CASES) + sorted(ENV_CASES) + sorted(EPISODE_CASES) + ["soak"]
            raise ValueError(f"case must be one of {allowed}, got {name!r}")
        task, samples, horizon, path = CASES[name]
        case = Case(task, samples, horizon, path)
        for scheme in schemes:
            record = controller_record(
                name, case, scheme, repeats, warmup, device, peers and scheme == "mppi"
            )
            print(json.dumps(record), file=out, flush=True)
            records.append(record)
    return records


def run_scaling(
    schemes: Iterable[str] = ("mppi", "log-mppi"),
    repeats: int = 20,
    warmup: int = 3,
    device: str = "cpu",
    out: Any = None,
) -> list[dict[str, Any]]:
    """The navigation fast path over ``SCALING_SAMPLES x SCALING_HORIZONS``, one line each (to
    ``out``, default the current ``sys.stdout``)."""
    out = out if out is not None else sys.stdout
    records = []
    for horizon in SCALING_HORIZONS:
        for samples in SCALING_SAMPLES:
            case = Case("navigation", samples, horizon)
            for scheme in schemes:
                record = controller_record(
                    "nav-scaling", case, scheme, repeats, warmup, device, peers=False
                )
                print(json.dumps(record), file=out, flush=True)
                records.append(record)
    return records
