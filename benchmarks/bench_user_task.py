"""The benchmark's user task (``logmppi_gym/bench/user_task.py``) against the built-in
navigation kernel in one process, calls interleaved, so that the machine's drift hits both
alike: M = 2500, N = 250, float32, both schemes. One JSON line per scheme:
``python benchmarks/bench_user_task.py [--repeats 150]``.
"""

import argparse
import json
import time

import numpy as np

from logmppi_gym.bench.cases import Case


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=150)
    args = parser.parse_args()
    for scheme in ("mppi", "log-mppi"):
        built, user = Case("navigation", 2500, 250, "fast"), Case("navigation", 2500, 250, "user")
        pair = [
            (built.controller(scheme, "cpu"), built.obs),
            (user.controller(scheme, "cpu"), user.obs),
        ]
        times: list[list[float]] = [[], []]
        for k in range(10 + args.repeats):
            for i, (controller, obs) in enumerate(pair):
                start = time.perf_counter()
                controller.command(obs)
                if k >= 10:  # the first calls compile and warm up
                    times[i].append(time.perf_counter() - start)
        t_built, t_user = (np.median(t) * 1e3 for t in times)
        print(json.dumps({"case": "user-task-vs-built-in", "scheme": scheme,
                          "built_in_ms": round(t_built, 3), "user_ms": round(t_user, 3),
                          "ratio": round(t_user / t_built, 3)}))  # fmt: skip


if __name__ == "__main__":
    main()
