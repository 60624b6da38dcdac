"""The footprint lookups of 16 samples at once in a window of the mask (AVX-512,
:mod:`logmppi_gym.envs.navigation.footprint_window`) against one point at a time, in one
ForestNav-v0 (Forest #1) episode loop: two agents of one scheme, ``window_lookups`` on and off
(the problem's attribute), each on its own env of the same seed, stepping in turns in chunks of
40 steps as ``bench_kernel_team.py`` does, so that the machine's drift hits both alike. The two
take the same actions to the bit (checked at every step). One JSON line per scheme: median step
(act and env step) and iteration [ms]. ``python benchmarks/bench_footprint_window.py
[--rounds 16] [--schemes log-mppi,mppi]``.
"""

import argparse
import json
import statistics
import time

import gymnasium as gym
import numpy as np
from bench_kernel_team import CHUNK, PAUSE, SKIP, _chunk

import logmppi_gym  # noqa: F401
from logmppi_gym.agents import make_agent
from logmppi_gym.envs.navigation.footprint_window import has_window_lookups


def _run(scheme: str, window: bool) -> dict:
    env = gym.make("logmppi_gym/ForestNav-v0")
    obs, _ = env.reset(seed=1)
    agent = make_agent(scheme, env, seed=1)
    agent.controller.problem.window_lookups = window
    actions: list = []
    act = agent.act

    def recorded(observation):
        action = act(observation)
        actions.append(action.copy())
        return action

    agent.act = recorded
    return {"env": env, "obs": obs, "agent": agent, "step": [], "env_ms": [], "iteration": [],
            "rows": [], "actions": actions}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=16)
    parser.add_argument("--schemes", default="log-mppi,mppi")
    args = parser.parse_args()
    for scheme in args.schemes.split(","):
        runs = {window: _run(scheme, window) for window in (True, False)}
        for _ in range(args.rounds):
            for run in runs.values():
                _chunk(run)
                time.sleep(PAUSE)
        same = np.array_equal(np.array(runs[True]["actions"]), np.array(runs[False]["actions"]))

        def median_ms(run: dict, key: str) -> float:
            # The first chunk warms up (and compiles) and is left out.
            return round(statistics.median(run[key][CHUNK - SKIP :]) * 1e3, 3)

        record = {"case": "footprint-window-vs-one-by-one", "scheme": scheme,
                  "window_lookups_here": has_window_lookups(), "steps": len(runs[True]["step"]),
                  "same_actions": bool(same)}  # fmt: skip
        for window, label in ((True, "window"), (False, "one_by_one")):
            for key in ("step", "iteration"):
                record[f"{label}_{key}_ms"] = median_ms(runs[window], key)
        record["step_saved_ms"] = round(record["one_by_one_step_ms"] - record["window_step_ms"], 3)
        print(json.dumps(record))


if __name__ == "__main__":
    main()
