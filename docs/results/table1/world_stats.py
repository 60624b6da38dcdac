"""The numbers the README quotes about Table I beside its tables, from the worlds and the
committed records: ``python docs/results/table1/world_stats.py`` (about a minute).

1. Mean nearest-neighbour distance between obstacle centres over the minimum spacing, for the
   worlds of tasks 0-9 of each scenario (Poisson-disk packing).
2. Scenario 1 (the lambda / Sigma sweep), success by the swept Sigma.
"""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy.spatial import cKDTree

import logmppi_gym  # noqa: F401  (registers the env ids)
from logmppi_gym.envs.navigation.scenarios import TABLE1

HERE = Path(__file__).resolve().parent


def nearest_neighbour_ratio(spacing: float, seeds: range = range(10)) -> float:
    env = gym.make("logmppi_gym/ClutteredNav-v0", obstacle_spacing=spacing)
    ratios = []
    for seed in seeds:
        env.reset(seed=seed)
        centers = env.unwrapped.world.centers
        distance, _ = cKDTree(centers).query(centers, k=2)
        ratios.append(distance[:, 1].mean() / spacing)
    return float(np.mean(ratios))


def sweep_split(path: Path = HERE.parent / "table1_scenario1" / "episodes.jsonl") -> None:
    records = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    bins = [(0.0, 0.004), (0.004, 0.04), (0.04, 1.0)]
    for low, high in bins:
        cells = []
        for agent in ("mppi", "log-mppi"):
            rs = [r for r in records if r["agent"] == agent
                  and low <= r["agent_kwargs"]["noise_sigma"] < high]  # fmt: skip
            wins = sum(r["is_success"] for r in rs)
            cells.append(f"{agent} {wins}/{len(rs)} ({100 * wins / len(rs):.0f} %)")
        print(f"Sigma in [{low:g}, {high:g}): " + ", ".join(cells))


if __name__ == "__main__":
    for name in ("scenario2", "scenario3", "scenario4"):
        spacing = TABLE1[name]["obstacle_spacing"]
        ratio = nearest_neighbour_ratio(spacing)
        print(f"{name}: mean nearest-neighbour distance {ratio:.3f} x the {spacing:g} m spacing")
    sweep_split()
