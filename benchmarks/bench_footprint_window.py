"""The footprint lookups of 16 samples at once in a window of the mask (AVX-512,
:mod:`logmppi_gym.envs.navigation.footprint_window`) against one point at a time, in one
ForestNav-v0 (Forest #1) episode loop: two agents of one scheme, ``window_lookups`` on and off
(the problem's attribute), each on its own env of the same seed, stepping in turns in chunks of
40 steps as ``bench_kernel_team.py`` does, so that the machine's drift hits both alike. The two
take the same actions to the bit (checked at every step). One JSON line per scheme: median step
(act and env step) and iteration [ms]. ``python benchmarks/bench_footprint_window.py
[--rounds 16] [--schemes log-mppi,mppi]``.

With AVX-512 the kernels hold the window code either way, and the one-by-one path runs 5-7 %
slower than kernels without it (docs/lab-notes.md). ``--kernel`` times the fused driver alone
instead, with every noise row given (so only the rollout and the weighing run), on the states of
one episode, every 10th of ``--steps``, and with ``--previous MODULE`` also a lane task module of
the same interface: with the 5-field context of before the windows, e.g. the previous kernels
saved as a module of their own::

    git show 4989383:logmppi_gym/envs/navigation/kernels.py > /tmp/navk_previous.py
    PYTHONPATH=/tmp python benchmarks/bench_footprint_window.py --kernel --previous navk_previous

or, with ``--previous-windows MODULE`` (the window module that lane module imports), with the
6-field context of the windows on rows of ``W + 2`` cells (before they were a power of two),
its mask and bits made by those modules' ``occupancy_mask`` and ``column_bits``::

    mkdir -p /tmp/prev
    git show ddf0816:logmppi_gym/envs/navigation/footprint_window.py > /tmp/prev/fw_previous.py
    git show ddf0816:logmppi_gym/envs/navigation/kernels.py \
        | sed 's/logmppi_gym.envs.navigation.footprint_window/fw_previous/' \
        > /tmp/prev/navk_previous.py
    PYTHONPATH=/tmp/prev python benchmarks/bench_footprint_window.py --kernel \
        --previous navk_previous --previous-windows fw_previous

One JSON line per scheme: the median over the states of each one's median of 40 calls [ms], and
whether its costs and block sums equal the windows' to the bit.
"""

import argparse
import importlib
import json
import statistics
import time

import gymnasium as gym
import numpy as np
from bench_kernel_team import median_ms, take_turns

import logmppi_gym  # noqa: F401
from logmppi_gym.agents import fused, make_agent
from logmppi_gym.agents.kernels import standard_noise
from logmppi_gym.envs.navigation.costmap import NO_INFORMATION
from logmppi_gym.envs.navigation.footprint_window import has_window_lookups
from logmppi_gym.planning import BlockUpdates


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


def _padded_context(context: tuple, costmap: np.ndarray, lanes: str, windows: str) -> tuple:
    """``context`` with the mask and bits on rows of ``W + 2`` cells, made by the modules
    ``lanes`` (its ``occupancy_mask(data, unknown, out)``) and ``windows`` (``column_bits``)."""
    height, width = costmap.shape
    window_module = importlib.import_module(windows)
    mask = np.empty((height + 2) * (width + 2), context[2].dtype)
    importlib.import_module(lanes).occupancy_mask(costmap, NO_INFORMATION, mask)
    bits = np.empty(mask.size + window_module.WINDOW, np.uint32)
    window_module.column_bits(mask, width + 2, bits)
    return (*context[:2], mask, context[3], np.int32(width + 2), bits)


def kernel_only(scheme: str, steps: int, previous: str | None, windows: str | None) -> None:
    """The driver alone on the episode's states: windows, one by one, and ``previous``."""
    env = gym.make("logmppi_gym/ForestNav-v0")
    obs, _ = env.reset(seed=1)
    agent = make_agent(scheme, env, seed=1)
    ctl = agent.controller
    backend, rows, samples = ctl.backend, ctl.config.horizon * 2, ctl.config.num_samples
    task_module = "logmppi_gym.envs.navigation.kernels"
    variants = {"window": task_module, "one_by_one": task_module}
    if previous:
        variants["previous"] = previous
    drivers = {name: fused.lane_driver(module) for name, module in variants.items()}
    times: dict[str, list[float]] = {name: [] for name in variants}
    same = dict.fromkeys(variants, True)
    for i in range(steps):
        obs, *_ = env.step(agent.act(obs))
        if i % 10 != 9:
            continue
        task = ctl.problem.lane_task(ctl.problem.update(obs), backend.np_dtype)
        recipe = backend.recipe_for(ctl.U, ctl.noise, backend.block)
        nln, _, mu_ln, std_ln = backend.constants[:4]
        ahead = np.empty((rows, samples), np.float32)
        standard_noise(recipe.key, nln, mu_ln, std_ln, backend.block, ahead)
        before = task.context[:5]  # the context without the mask bits
        contexts = {"window": task.context, "one_by_one": (*before, np.zeros(0, np.uint32)),
                    "previous": before}  # fmt: skip
        if previous and windows:
            contexts["previous"] = _padded_context(task.context, obs["costmap"][0], previous,
                                                   windows)  # fmt: skip
        results = {}
        for name, driver in drivers.items():
            calls = []
            for _ in range(40):
                out = BlockUpdates(
                    np.empty(samples, np.float32), *(a.copy() for a in backend.block_sums)
                )
                start = time.perf_counter()
                driver.sampled_cost(contexts[name], recipe, out, ahead, rows)
                calls.append(time.perf_counter() - start)
            times[name].append(statistics.median(calls))
            results[name] = out
        for name, out in results.items():
            same[name] &= bool(np.array_equal(out.cost, results["window"].cost)
                               and np.array_equal(out.sums, results["window"].sums))  # fmt: skip
    record = {"case": "footprint-window-kernel", "scheme": scheme,
              "window_lookups_here": has_window_lookups(),
              "states": len(times["window"])}  # fmt: skip
    for name in variants:
        record[f"{name}_ms"] = round(statistics.median(times[name]) * 1e3, 3)
        record[f"{name}_same"] = same[name]
    print(json.dumps(record))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=16)
    parser.add_argument("--schemes", default="log-mppi,mppi")
    parser.add_argument("--kernel", action="store_true")
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--previous", default=None)
    parser.add_argument("--previous-windows", default=None)
    args = parser.parse_args()
    if args.kernel:
        for scheme in args.schemes.split(","):
            kernel_only(scheme, args.steps, args.previous, args.previous_windows)
        return
    for scheme in args.schemes.split(","):
        runs = {window: _run(scheme, window) for window in (True, False)}
        take_turns(runs, args.rounds)
        same = np.array_equal(np.array(runs[True]["actions"]), np.array(runs[False]["actions"]))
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
