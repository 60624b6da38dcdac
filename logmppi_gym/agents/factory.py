"""``make_agent``: the paper's controllers for an env, by name."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from logmppi_gym.agents.mppi import MPPIConfig
from logmppi_gym.agents.mppi_agent import MPPIAgent
from logmppi_gym.agents.presets import preset
from logmppi_gym.planning import PlanningProblem


def make_agent(name: str, env: gym.Env, seed: int | None = None, **overrides: Any) -> MPPIAgent:
    """Build ``"mppi"`` or ``"log-mppi"`` for ``env`` from the paper's preset for its task.

    Args:
        name: ``"mppi"`` or ``"log-mppi"``.
        env: an env whose ``unwrapped`` has ``planning_problem()``.
        seed: seed of the controller's generator.
        **overrides: :class:`MPPIConfig` fields, e.g. ``num_samples=500, lambda_=0.1``.

    Raises:
        ValueError: unknown agent name, task without preset, or unknown override name.
    """
    unknown = sorted(set(overrides) - set(MPPIConfig.field_names()))
    if unknown:
        raise ValueError(
            f"unknown controller setting(s) {unknown}; allowed: {list(MPPIConfig.field_names())}"
        )
    factory = getattr(env.unwrapped, "planning_problem", None)
    if factory is None:
        raise ValueError(f"env {env.unwrapped!r} has no planning_problem(); MPPI needs one")
    problem: PlanningProblem = factory()
    config = MPPIConfig(**{**preset(problem.name, name), **overrides})
    return MPPIAgent(problem, config, env.observation_space, env.action_space, name=name, seed=seed)
