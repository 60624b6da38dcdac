"""The parts of one lidar env step, each timed alone on the same state: the scan, the obstacle
layer's clearing and marking, the inflation layer, and the whole step, in ForestNav-v0's
0.2 trees/m^2 forest after 50 steps of a gentle curve; one JSON line per part:
``python benchmarks/bench_lidar_step.py [--repeats 200]``.
"""

import argparse
import json

import gymnasium as gym
import numpy as np

import logmppi_gym  # noqa: F401
from logmppi_gym.bench.cases import _stats, time_call
from logmppi_gym.envs.navigation.costmap import LETHAL
from logmppi_gym.evaluation.runner import kernel_threads


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    env = gym.make("logmppi_gym/ForestNav-v0", route="forest2")
    env.reset(seed=0)
    action = np.array([0.3, 0.4], np.float32)
    for _ in range(50):
        env.step(action)
    u = env.unwrapped
    sensor, pose = u.sensor, u.pose
    rolling = sensor.rolling
    ranges, hits = sensor.lidar.scan(pose, u.np_random)
    directions = sensor.lidar.directions  # as the env's sensor passes them
    parts = {
        "scan": lambda: sensor.lidar.scan(pose, u.np_random),
        "costmap-update": lambda: rolling.update_along(pose[:2], directions, ranges, hits),
        "inflation": rolling.inflate,
        "step": lambda: env.step(np.zeros(2, np.float32)),  # the robot stands: same state
    }
    lethal = int(np.count_nonzero(rolling.obstacles == LETHAL))
    for name, fn in parts.items():
        times = time_call(fn, args.repeats, 5, "cpu")
        record = {"case": f"lidar-{name}", "threads": kernel_threads(), "lethal_cells": lethal}
        print(json.dumps({**record, "repeats": args.repeats, **_stats(times)}))


if __name__ == "__main__":
    main()
