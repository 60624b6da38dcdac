"""Named env settings of the paper's experiments (kwargs for ``gym.make``)."""

from __future__ import annotations

from typing import Any

# Table I, Sec. IV-B2: 50 m x 50 m known-map worlds, start (0, 0, 0), goal (50, 50, 0), and
# the two schemes it compares.
TABLE1_ENV_ID = "logmppi_gym/ClutteredNav-v0"
TABLE1_AGENTS = ("mppi", "log-mppi")
TABLE1: dict[str, dict[str, Any]] = {
    "scenario1": {"obstacle_spacing": 2.0, "v_des": 1.5},  # lambda / Sigma_u sweep
    "scenario2": {"obstacle_spacing": 1.5, "v_des": 1.5},
    "scenario3": {"obstacle_spacing": 2.0, "v_des": 1.5},
    "scenario4": {"obstacle_spacing": 3.0, "v_des": 2.0},
}
