"""Drawing the navigation iteration's standard normals (N m = 500 rows x M = 2500 samples,
1.25 M values, float32): the counter-based generator of the CPU kernels against
``torch.randn`` into the same buffer, taking turns, one JSON line per case:
``python benchmarks/bench_noise.py [--repeats 100]``.
"""

import argparse
import json

import numpy as np
import torch

from logmppi_gym.agents.fused.sample_kernels import iteration_key
from logmppi_gym.agents.kernels import standard_noise
from logmppi_gym.bench.cases import _stats, time_calls
from logmppi_gym.evaluation.runner import kernel_threads
from logmppi_gym.planning import sample_block_size

ROWS, SAMPLES = 500, 2500


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=100)
    args = parser.parse_args()
    out = np.empty((ROWS, SAMPLES), np.float32)
    out_t = torch.from_numpy(out)
    ones = np.ones(2, np.float32)
    block = sample_block_size(SAMPLES)
    counter = [0]

    def counter_noise() -> None:
        counter[0] += 1
        standard_noise(iteration_key(0, counter[0]), False, ones, ones, block, out)

    cases = {"counter-splitmix64-box-muller": counter_noise,
             "torch.randn": lambda: torch.randn(ROWS, SAMPLES, out=out_t)}  # fmt: skip
    times = time_calls(list(cases.values()), args.repeats, 5, "cpu")
    for name, t in zip(cases, times, strict=True):
        print(json.dumps({"case": "noise", "generator": name, "values": ROWS * SAMPLES,
                          "threads": kernel_threads(), "torch_threads":
                          torch.get_num_threads(), **_stats(t)}))  # fmt: skip


if __name__ == "__main__":
    main()
