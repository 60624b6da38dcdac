"""Controller benchmark: one JSON line per case (``logmppi-gym bench``, ``benchmarks/``)."""

from __future__ import annotations

import json
import resource
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import torch

from logmppi_gym.agents.mppi import MPPIConfig, MPPIController
from logmppi_gym.agents.presets import preset
from logmppi_gym.envs.cartpole_swingup import CartPoleProblem
from logmppi_gym.envs.navigation.costmap import Costmap, inflate, rasterize_circles
from logmppi_gym.envs.navigation.problem import NavigationProblem


def paper_costmap(seed: int = 0, size: int = 240, resolution: float = 0.05) -> Costmap:
    """A robot-centred 12 m x 12 m costmap (the paper's local costmap size) with random trees."""
    rng = np.random.default_rng(seed)
    half = size * resolution / 2
    centers = rng.uniform(-half, half, size=(30, 2))
    centers = centers[np.linalg.norm(centers, axis=1) > 1.0]  # keep the robot's spot clear
    radii = rng.uniform(0.1, 0.4, size=len(centers))
    origin = np.array([-half, -half])
    lethal = rasterize_circles(centers, radii, (size, size), origin, resolution)
    return Costmap(inflate(lethal, resolution, 0.22, 0.5, 10.0), origin, resolution)


def _nav_case(
    scheme: str, samples: int, horizon: int, device: str
) -> tuple[Callable[[], Any], str]:
    problem = NavigationProblem(v_des=1.5)
    costmap = paper_costmap()
    cfg = {**preset("navigation", scheme), "num_samples": samples, "horizon": horizon}
    cfg["sg_window"] = min(cfg["sg_window"], horizon - (1 - horizon % 2))
    controller = MPPIController(problem, MPPIConfig(**cfg, device=device), seed=0)
    obs = {
        "pose": np.zeros(3),
        "goal": np.array([50.0, 50.0, 0.0]),
        "costmap": costmap.data[None],
        "costmap_origin": costmap.origin,
        "costmap_resolution": np.array([costmap.resolution]),
    }
    return (lambda: controller.command(obs)), "nav"


def _cartpole_case(
    scheme: str, samples: int, horizon: int, device: str
) -> tuple[Callable[[], Any], str]:
    cfg = {**preset("cartpole-swingup", scheme), "num_samples": samples, "horizon": horizon}
    cfg["sg_window"] = min(cfg["sg_window"], horizon - (1 - horizon % 2))
    controller = MPPIController(CartPoleProblem(), MPPIConfig(**cfg, device=device), seed=0)
    obs = np.zeros(4, dtype=np.float32)
    return (lambda: controller.command(obs)), "cartpole"


CASES: dict[str, tuple[Callable, int, int]] = {
    "nav-paper": (_nav_case, 2500, 250),
    "cartpole-paper": (_cartpole_case, 1000, 100),
}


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


# Env throughput (ms per 1000 steps) and frame time, without a controller.
ENV_CASES: dict[str, Callable[[], Callable[[], Any]]] = {
    "env-nav-1000-steps": lambda: _env_step_case(
        "logmppi_gym/ClutteredNav-v0", np.array([0.2, 0.5], np.float32)
    ),
    "env-cartpole-1000-steps": lambda: _env_step_case(
        "logmppi_gym/CartPoleSwingUp-v0", np.array([1.0], np.float32)
    ),
    "render-nav": lambda: _render_case(
        "logmppi_gym/ClutteredNav-v0", np.array([0.2, 0.5], np.float32)
    ),
    "render-cartpole": lambda: _render_case(
        "logmppi_gym/CartPoleSwingUp-v0", np.array([1.0], np.float32)
    ),
}


def time_call(fn: Callable[[], Any], repeats: int, warmup: int, device: str) -> list[float]:
    """Wall times [ms] of ``repeats`` calls after ``warmup`` calls."""
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    for _ in range(warmup):
        fn()
    sync()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        sync()
        times.append((time.perf_counter() - start) * 1e3)
    return times


def run(
    cases: Iterable[str] = tuple(CASES),
    schemes: Iterable[str] = ("mppi", "log-mppi"),
    repeats: int = 50,
    warmup: int = 5,
    device: str = "cpu",
    threads: int | None = None,
    out: Any = sys.stdout,
) -> list[dict[str, Any]]:
    """Time each case and scheme; print and return one record per pair."""
    if threads is not None:
        torch.set_num_threads(threads)
    records = []
    for case in cases:
        if case in ENV_CASES:
            times = time_call(ENV_CASES[case](), repeats, warmup, "cpu")
            record = {
                "case": case,
                "repeats": repeats,
                "ms_median": round(statistics.median(times), 3),
                "ms_p95": round(float(np.percentile(times, 95)), 3),
            }
            if case.startswith("env-"):
                record["steps_per_s"] = round(1000 / (record["ms_median"] / 1e3))
            print(json.dumps(record), file=out, flush=True)
            records.append(record)
            continue
        if case not in CASES:
            allowed = sorted(CASES) + sorted(ENV_CASES)
            raise ValueError(f"case must be one of {allowed}, got {case!r}")
        build, samples, horizon = CASES[case]
        for scheme in schemes:
            fn, _ = build(scheme, samples, horizon, device)
            times = time_call(fn, repeats, warmup, device)
            record = {
                "case": case,
                "scheme": scheme,
                "M": samples,
                "N": horizon,
                "device": device,
                "threads": torch.get_num_threads(),
                "repeats": repeats,
                "ms_median": round(statistics.median(times), 3),
                "ms_p95": round(float(np.percentile(times, 95)), 3),
                "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            }
            print(json.dumps(record), file=out, flush=True)
            records.append(record)
    return records
