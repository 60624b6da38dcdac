"""Controller timings, one JSON line per case: ``python benchmarks/bench_controller.py``.

The same as ``logmppi-gym bench``; arguments are passed through (``--help`` lists them).
"""

import sys

from logmppi_gym.cli import main

if __name__ == "__main__":
    raise SystemExit(main(["bench", *sys.argv[1:]]))
