"""Drawing the navigation iteration's noise (N m = 500 rows x M = 2500 samples, float32), one
JSON line per case: ``python benchmarks/bench_noise.py [--repeats 100]``.

- ``noise``: the 1.25 M standard normals into one ``(500, 2500)`` array, the counter-based
  generator of the CPU kernels against ``torch.randn`` into the same buffer, taking turns.
- ``noise-blocks``: each scheme's unscaled noise as the fused kernels draw it, block by block
  in cache-sized scratch, blocks in parallel (Gaussian: 0.625 M Box-Muller pairs; NLN: 1.25 M
  pairs and as many exps), nothing written out.
- ``noise-pair``: one thread, one block of 625 pairs drawn over and over, ns per pair.
- ``noise-mixing``: the generator's SplitMix64 part alone, one thread, both ways of computing
  it in turns: on whole 64-bit words (what targets with AVX-512DQ's vector 64-bit multiply run)
  and on 32-bit halves (the others), ns per pair, and whether their bits agree.

To compare with another version of the package, run the same command with ``PYTHONPATH`` set
to a checkout of it (``git worktree add``), alternating with this one.
"""

import argparse
import json
import time

import numba
import numpy as np
import torch

from logmppi_gym.agents.fused import sample_kernels
from logmppi_gym.agents.fused.sample_kernels import iteration_key
from logmppi_gym.agents.kernels import standard_noise
from logmppi_gym.bench.cases import _stats, time_calls
from logmppi_gym.evaluation.runner import kernel_threads
from logmppi_gym.planning import sample_block_size

ROWS, SAMPLES = 500, 2500


@numba.njit(parallel=True, fastmath=True, error_model="numpy")
def _draw_blocks(key, rows, samples, block, nln, mu_ln, std_ln, sink):
    """Every block's noise, as the one-pass kernels draw it; ``sink`` keeps the work alive."""
    blocks = (samples + block - 1) // block
    for t in numba.prange(blocks):
        first = t * block
        count = min(block, samples - first)
        scratch = sample_kernels.scratch_buffers(block)
        step = 1 if nln else 2
        acc = 0.0
        for q in range((rows + step - 1) // step):
            sample_kernels.standard_rows(key, q, samples, first, count, nln, mu_ln, std_ln,
                                         scratch)  # fmt: skip
            acc += scratch[0][0] + scratch[1][count - 1]
        sink[t] = acc


@numba.njit
def _mix_blocks(whole_words, calls, count, u1_bits, low_bits, high, low):
    """``calls`` blocks of ``count`` pairs' SplitMix64 words, by one of the two mixings."""
    for c in range(calls):
        first = np.uint64(c * count)
        if whole_words:
            sample_kernels._mixed_words(np.uint64(7), first, count, u1_bits, low_bits)
        else:
            sample_kernels._mixed_counters(np.uint64(7), first, count, high, low, u1_bits,
                                           low_bits)  # fmt: skip


@numba.njit
def _draw_one_block(calls, count, scratch, unit):
    """``calls`` Gaussian blocks of ``count`` pairs into ``scratch``, one thread."""
    for c in range(calls):
        sample_kernels.standard_rows(np.uint64(c), 0, count, 0, count, False, unit, unit,
                                     scratch)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=100)
    args = parser.parse_args()
    out = np.empty((ROWS, SAMPLES), np.float32)
    out_t = torch.from_numpy(out)
    ones = np.ones(2, np.float32)
    block = sample_block_size(SAMPLES)
    threads = {"threads": kernel_threads(), "torch_threads": torch.get_num_threads()}
    counter = [0]

    def counter_noise() -> None:
        counter[0] += 1
        standard_noise(iteration_key(0, counter[0]), False, ones, ones, block, out)

    cases = {"counter-splitmix64-box-muller": counter_noise,
             "torch.randn": lambda: torch.randn(ROWS, SAMPLES, out=out_t)}  # fmt: skip
    times = time_calls(list(cases.values()), args.repeats, 5, "cpu")
    for name, t in zip(cases, times, strict=True):
        print(json.dumps({"case": "noise", "generator": name, "values": ROWS * SAMPLES,
                          **threads, **_stats(t)}))  # fmt: skip

    # The NLN parameters of the navigation preset's order of magnitude; timing only.
    mu_ln = np.full(2, -0.1, np.float32)
    std_ln = np.full(2, 0.4, np.float32)
    sink = np.zeros(-(-SAMPLES // block))
    schemes = {"gaussian": False, "nln": True}

    def draw_blocks(nln: bool) -> None:
        _draw_blocks(iteration_key(1, 0), ROWS, SAMPLES, block, nln, mu_ln, std_ln, sink)

    fns = [lambda nln=nln: draw_blocks(nln) for nln in schemes.values()]
    times = time_calls(fns, args.repeats, 5, "cpu")
    for name, t in zip(schemes, times, strict=True):
        pairs = ROWS * SAMPLES // (1 if schemes[name] else 2)
        print(json.dumps({"case": "noise-blocks", "scheme": name, "pairs": pairs,
                          "block": block, **threads, **_stats(t)}))  # fmt: skip

    count, calls = 625, 2000
    scratch = sample_kernels.scratch_buffers(count)
    _draw_one_block(10, count, scratch, ones)
    per_pair = []
    for _ in range(9):
        start = time.perf_counter()
        _draw_one_block(calls, count, scratch, ones)
        per_pair.append((time.perf_counter() - start) / (calls * count) * 1e9)
    print(json.dumps({"case": "noise-pair", "block": count, "threads": 1,
                      "ns_per_pair_median": round(float(np.median(per_pair)), 3)}))  # fmt: skip

    words = {True: [np.empty(count, np.uint32) for _ in range(2)],
             False: [np.empty(count, np.uint32) for _ in range(2)]}  # fmt: skip
    halves = np.empty(count, np.uint32), np.empty(count, np.uint32)
    per_pair = {True: [], False: []}
    for turn in range(18):
        whole = turn % 2 == 0
        _mix_blocks(whole, 10, count, *words[whole], *halves)
        start = time.perf_counter()
        _mix_blocks(whole, calls, count, *words[whole], *halves)
        per_pair[whole].append((time.perf_counter() - start) / (calls * count) * 1e9)
    same = all(np.array_equal(a, b) for a, b in zip(words[True], words[False], strict=True))
    print(json.dumps({"case": "noise-mixing", "block": count, "threads": 1,
                      "whole_words_here": bool(sample_kernels._WHOLE_WORDS),
                      "whole_words_ns_per_pair": round(float(np.median(per_pair[True])), 3),
                      "halves_ns_per_pair": round(float(np.median(per_pair[False])), 3),
                      "same_bits": bool(same)}))  # fmt: skip


if __name__ == "__main__":
    main()
