"""The kernel team against OpenMP in one ForestNav-v0 (Forest #1) episode loop: two agents of
one scheme, ``kernel_team=True`` and ``False``, each on its own env of the same seed, stepping
in turns in chunks of 40 steps, so that the machine's drift hits both alike. Between chunks the
process sleeps 30 ms (OpenMP's threads and the team's helper then sleep too, so that neither
spins into the other's chunk), and the first 5 steps of a chunk are left out. One JSON line
per scheme: median step (act and env step), iteration and env step [ms], and the rows of each
iteration's noise the team's helper had drawn. ``python benchmarks/bench_kernel_team.py
[--rounds 16] [--schemes log-mppi,mppi]``.

``--in-turns``: instead, an MPPI and a log-MPPI agent stepped in turns, one step each, as two
agents compared side by side are (their teams share the thread's helper); the pair with the
team and the pair on OpenMP take turns in chunks of 40 rounds. One JSON line: each agent's
median step either way.
"""

import argparse
import json
import statistics
import time

import gymnasium as gym

import logmppi_gym  # noqa: F401
from logmppi_gym.agents import make_agent

CHUNK, SKIP, PAUSE = 40, 5, 0.03


def _chunk(run: dict) -> None:
    env, agent = run["env"], run["agent"]
    for i in range(CHUNK):
        start = time.perf_counter()
        action = agent.act(run["obs"])
        middle = time.perf_counter()
        run["obs"], _, terminated, truncated, _ = env.step(action)
        end = time.perf_counter()
        if i >= SKIP:
            run["step"].append(end - start)
            run["env_ms"].append(end - middle)
            run["iteration"].append(agent.plan.iteration_ms / 1e3)
            run["rows"].append(agent.controller.backend.rows_ahead)
        if terminated or truncated:
            run["obs"], _ = env.reset(seed=1)
            agent.reset(seed=1)


def take_turns(runs: dict, rounds: int) -> None:
    """Step the runs in turns, a chunk each, ``rounds`` times, the process idle in between."""
    for _ in range(rounds):
        for run in runs.values():
            _chunk(run)
            time.sleep(PAUSE)


def median_ms(run: dict, key: str) -> float:
    """The median of ``run[key]`` [ms]; the first chunk warms up (and compiles) and is left out."""
    return round(statistics.median(run[key][CHUNK - SKIP :]) * 1e3, 3)


def _run(scheme: str, team: bool) -> dict:
    env = gym.make("logmppi_gym/ForestNav-v0")
    obs, _ = env.reset(seed=1)
    agent = make_agent(scheme, env, seed=1, kernel_team=team)
    return {"env": env, "obs": obs, "agent": agent, "step": [], "env_ms": [], "iteration": [],
            "rows": []}  # fmt: skip


def in_turns(rounds: int) -> None:
    """Two agents in turns, one step each, the team's pair and OpenMP's pair in chunks."""
    pairs = {team: [_run("mppi", team), _run("log-mppi", team)] for team in (True, False)}
    for _ in range(rounds):
        for pair in pairs.values():
            for i in range(CHUNK):
                for run in pair:
                    start = time.perf_counter()
                    action = run["agent"].act(run["obs"])
                    run["obs"], _, terminated, truncated, _ = run["env"].step(action)
                    if i >= SKIP:
                        run["step"].append(time.perf_counter() - start)
                    if terminated or truncated:
                        run["obs"], _ = run["env"].reset(seed=1)
                        run["agent"].reset(seed=1)
            time.sleep(PAUSE)
    record = {"case": "kernel-team-vs-openmp-in-turns"}
    for team, label in ((True, "team"), (False, "openmp")):
        for run in pairs[team]:
            name = run["agent"].name.replace("-", "_")
            steps = run["step"][CHUNK - SKIP :]
            record[f"{label}_{name}_step_ms"] = round(statistics.median(steps) * 1e3, 3)
    print(json.dumps(record))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=16)
    parser.add_argument("--schemes", default="log-mppi,mppi")
    parser.add_argument("--in-turns", action="store_true")
    args = parser.parse_args()
    if args.in_turns:
        in_turns(args.rounds)
        return
    for scheme in args.schemes.split(","):
        runs = {team: _run(scheme, team) for team in (True, False)}
        take_turns(runs, args.rounds)
        steps = len(runs[True]["step"])
        record = {"case": "kernel-team-vs-openmp", "scheme": scheme, "steps": steps}
        for team, label in ((True, "team"), (False, "openmp")):
            for key in ("step", "iteration", "env_ms"):
                record[f"{label}_{key.removesuffix('_ms')}_ms"] = median_ms(runs[team], key)
        record["team_rows_ahead_median"] = statistics.median(runs[True]["rows"])
        record["step_saved_ms"] = round(record["openmp_step_ms"] - record["team_step_ms"], 3)
        print(json.dumps(record))


if __name__ == "__main__":
    main()
