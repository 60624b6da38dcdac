"""The paper's controller settings, by (task, scheme). The one place they live
(:class:`~logmppi_gym.agents.config.MPPIConfig`'s defaults are the navigation MPPI entry; a test
keeps the two equal).

Keys are :attr:`PlanningProblem.name` and the scheme (``"mppi"`` or ``"log-mppi"``); values are
:class:`~logmppi_gym.agents.config.MPPIConfig` fields. Each entry names where its numbers come from.
"""

from __future__ import annotations

from typing import Any

SCHEMES = ("mppi", "log-mppi")

# Cartpole swing-up, Sec. IV-A1: t_p = 2 s at 50 Hz, M = 1000, nu = 1000, lambda = 0.07,
# R = lambda/2 * Sigma_n^(-1/2) with Sigma_n = 0.0225 (log-MPPI), SG order 5, window 51.
_CARTPOLE_LAMBDA = 0.07
_CARTPOLE_SIGMA_N = 0.0225
# Fig. 5a/b: the Sigma_u both schemes share, as the paper states it (the NLN rule gives
# 0.28297 for Sigma_n = 0.0225; a test checks that they agree to the three digits).
CARTPOLE_SIGMA_U = 0.283
_CARTPOLE_COMMON: dict[str, Any] = {
    "num_samples": 1000,
    "horizon": 100,
    "lambda_": _CARTPOLE_LAMBDA,
    "nu": 1000.0,
    "sg_window": 51,
    "sg_order": 5,
}

# Navigation, Sec. IV-B1: t_p = 5 s at 50 Hz, M = 2500, nu = 1200, R = lambda * Sigma_n^(-1/2),
# SG order 3, window 51. Sigma_u of MPPI plays the role of Sigma_n ("herein Sigma_u = Sigma_n").
# The authors' simulation settings (mppi_params_sim.yaml) have time_horizon: 6 and 2496 samples;
# the Table I ablation (evaluation/experiments/ablation.py) measures the horizon.
_NAV_COMMON: dict[str, Any] = {
    "num_samples": 2500,
    "horizon": 250,
    "nu": 1200.0,
    "control_cost_scale": 1.0,
    "sg_window": 51,
    "sg_order": 3,
}

PRESETS: dict[tuple[str, str], dict[str, Any]] = {
    ("cartpole-swingup", "log-mppi"): {
        **_CARTPOLE_COMMON,
        "sampler": "nln",
        "noise_sigma": _CARTPOLE_SIGMA_N,  # -> Sigma_u = 0.283 by the paper's rule
        "control_cost_scale": 0.5,
    },
    ("cartpole-swingup", "mppi"): {
        **_CARTPOLE_COMMON,
        "sampler": "gaussian",
        "noise_sigma": CARTPOLE_SIGMA_U,  # the same Sigma_u as log-MPPI, Fig. 5a
        # R = lambda/2 Sigma_u^(-1/2) ~ 0.066, the rule with MPPI's own variance, as navigation
        # does ("Sigma_u = Sigma_n"). The Fig. 5 footnote says MPPI does slightly worse with
        # log-MPPI's higher R = 0.233, so the paper's MPPI ran with a lower one.
        "control_cost_scale": 0.5,
    },
    ("navigation", "mppi"): {
        **_NAV_COMMON,
        "sampler": "gaussian",
        "lambda_": 0.572,  # Sec. IV-B1
        "noise_sigma": (0.023, 0.028),  # Sigma_u, Sec. IV-B1
    },
    ("navigation", "log-mppi"): {
        **_NAV_COMMON,
        "sampler": "nln",
        "lambda_": 0.169,  # Sec. IV-B1
        "noise_sigma": (0.002, 0.0022),  # Sigma_n -> Sigma_u ~ Diag(0.017, 0.019), Sec. IV-B1
    },
}

# Table III, Sec. V: the navigation settings with t_p = 8 s (N = 400 at 50 Hz).
for _scheme in SCHEMES:
    PRESETS[("navigation-indoor", _scheme)] = {**PRESETS[("navigation", _scheme)], "horizon": 400}


def preset(task: str, scheme: str) -> dict[str, Any]:
    """A copy of the settings for ``task`` and ``scheme``; ``ValueError`` when there are none."""
    if scheme not in SCHEMES:
        raise ValueError(f"agent name must be one of {SCHEMES}, got {scheme!r}")
    try:
        return dict(PRESETS[(task, scheme)])
    except KeyError:
        tasks = sorted({t for t, _ in PRESETS})
        raise ValueError(
            f"no preset for task {task!r}; tasks with presets: {tasks}. Build the agent with "
            f"MPPIAgent(problem, MPPIConfig(...), ...) instead"
        ) from None
