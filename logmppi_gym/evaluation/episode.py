"""The one episode loop of the evaluation code: an agent acts in an env until the episode ends.

The runner, the demo, the cartpole experiment and the benchmark's episode case all step their
episodes through :func:`play` and keep what they need from each :class:`Step`.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from logmppi_gym.agents.base import Agent


@dataclass(frozen=True)
class Step:
    """One env step: the action taken, what ``env.step`` returned, and the agent's time.

    ``controller_ms`` is the controller's own iteration time [ms] for agents that keep a plan
    (MPPI: ``agent.plan.iteration_ms``), else the wall time of ``agent.act`` (RL policies)."""

    action: np.ndarray
    obs: Any
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]
    controller_ms: float


def play(env: gym.Env, agent: Agent, obs: Any) -> Iterator[Step]:
    """Step ``env`` with ``agent`` from ``obs`` (the observation ``reset`` returned) until the
    episode terminates or is truncated, yielding every step; the last one ends it."""
    while True:
        start = time.perf_counter()
        action = agent.act(obs)
        act_ms = (time.perf_counter() - start) * 1e3
        plan = getattr(agent, "plan", None)
        ms = float(plan.iteration_ms) if plan is not None else act_ms
        obs, reward, terminated, truncated, info = env.step(action)
        yield Step(action, obs, float(reward), bool(terminated), bool(truncated), info, ms)
        if terminated or truncated:
            return
