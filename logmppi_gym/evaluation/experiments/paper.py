"""The paper's reported numbers, for the tables and figures that show ours beside them.

The settings of its experiments (env kwargs) are in
:mod:`logmppi_gym.envs.navigation.scenarios`.
"""

from __future__ import annotations

from typing import Any

# The paper's Table I, per agent as text and its success rates as numbers [%], for the tables
# and figures that show both.
TABLE1_PAPER: dict[str, dict[str, Any]] = {
    "scenario1": {"tasks": 100, "mppi": "48 %", "log-mppi": "61 %",
                  "success_percent": {"mppi": 48, "log-mppi": 61}},
    "scenario2": {"tasks": 50, "mppi": "84 % (l_av 76.52, N_lmin 9/40, v_av 1.27 ± 0.18)",
                  "log-mppi": "96 % (75.19, 31/40, 1.34 ± 0.12)",
                  "success_percent": {"mppi": 84, "log-mppi": 96}},
    "scenario3": {"tasks": 50, "mppi": "92 % (76.19, 13/46, 1.32 ± 0.14)",
                  "log-mppi": "100 % (75.29, 33/46, 1.33 ± 0.11)",
                  "success_percent": {"mppi": 92, "log-mppi": 100}},
    "scenario4": {"tasks": 50, "mppi": "100 % (72.17, 21/50, 1.82 ± 0.039)",
                  "log-mppi": "100 % (72.09, 29/50, 1.84 ± 0.037)",
                  "success_percent": {"mppi": 100, "log-mppi": 100}},
}  # fmt: skip

# Table II (Sec. IV-C): unknown forests, 10 trials per scheme, as Markdown rows of N_crash (the
# trials that failed: the paper counts getting stuck in a local minimum), l_av [m], t_mppi [ms]
# (no v_av there).
TABLE2_PAPER = """| | Forest #1 MPPI | Forest #1 log-MPPI | Forest #2 MPPI | Forest #2 log-MPPI |
|---|---|---|---|---|
| N_crash | 2 | 0 | 7 | 1 |
| l_av [m] | 158.71 ± 1.54 | 157.91 ± 0.54 | 76.12 ± 3.31 | 72.64 ± 0.80 |
| t_mppi [ms] | 13.72 ± 1.34 | 13.98 ± 0.68 | 13.70 ± 4.26 | 13.47 ± 1.46 |
"""

# Table III (Sec. V): the real indoor room, as Markdown rows.
TABLE3_PAPER = """| | N_crash | l_av [m] | v_av [m/s] | t_mppi [ms] |
|---|---|---|---|---|
| MPPI | 0 | 40.25 ± 0.13 | 0.55 ± 0.13 | 11.43 ± 0.24 |
| log-MPPI | 0 | 38.95 ± 0.17 | 0.57 ± 0.14 | 11.18 ± 0.08 |
"""
