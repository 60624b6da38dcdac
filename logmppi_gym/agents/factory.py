"""``make_agent``: the paper's controllers, or a trained SB3 model, for an env, by name."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from logmppi_gym.agents.config import MPPIConfig
from logmppi_gym.agents.mppi_agent import MPPIAgent
from logmppi_gym.agents.presets import preset
from logmppi_gym.planning import PlanningProblem


def make_agent(name: str, env: gym.Env, seed: int | None = None, **overrides: Any) -> Any:
    """Build ``"mppi"`` or ``"log-mppi"`` for ``env`` from the paper's preset for its task, or
    load a trained model, ``"ALGO:PATH"`` (``sac``, ``ppo``, ``td3``, ``tqc``; PATH a
    ``logmppi-gym train`` output folder, an rl-zoo3 log folder or a model ``.zip``).

    Args:
        name: ``"mppi"``, ``"log-mppi"`` or ``"ALGO:PATH"``.
        env: an env whose ``unwrapped`` has ``planning_problem()`` (MPPI) or a task name.
        seed: seed of the controller's generator (of the policy's sampling for a model).
        **overrides: :class:`MPPIConfig` fields, e.g. ``num_samples=500, lambda_=0.1`` (none
            for a trained model).

    Raises:
        ValueError: unknown agent name or algorithm, task without preset, or unknown override.
        FileNotFoundError: no trained model at PATH.
    """
    algo, sep, path = name.partition(":")
    if sep:
        from logmppi_gym.agents.sb3 import ALGOS, load_agent

        if algo not in ALGOS:
            raise ValueError(f"a trained agent is ALGO:PATH with ALGO one of {ALGOS}, got {name!r}")
        if overrides:
            raise ValueError(
                f"a trained model takes no controller settings, got {sorted(overrides)}"
            )
        return load_agent(algo, path, env, seed=seed)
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
