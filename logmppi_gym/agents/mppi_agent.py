"""MPPI and log-MPPI as :class:`~logmppi_gym.agents.base.Agent` objects."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from logmppi_gym.agents.base import BatchedAgent, check_observation
from logmppi_gym.agents.config import MPPIConfig
from logmppi_gym.agents.controller import MPPIController
from logmppi_gym.agents.plan import Plan
from logmppi_gym.planning import PlanningProblem


class MPPIAgent(BatchedAgent):
    """An MPPI controller acting in a Gymnasium env.

    Args:
        problem: the env's planning problem.
        config: controller settings.
        observation_space, action_space: the env's spaces (for batching and the action dtype).
        name: label used in tables (``"mppi"``, ``"log-mppi"``).
        seed: seed of the controller's generator.
    """

    def __init__(
        self,
        problem: PlanningProblem,
        config: MPPIConfig,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        name: str = "mppi",
        seed: int | None = None,
    ) -> None:
        super().__init__()
        self.name = name
        self.config = config
        self.observation_space = observation_space
        self.action_space = action_space
        self.controller = MPPIController(problem, config, seed=seed)

    @property
    def plan(self) -> Plan | None:
        """Diagnostics of the last ``act``: nominal trajectory, sampled rollouts with costs and
        weights, effective sample size and iteration time."""
        return self.controller.plan

    def reset(self, seed: int | None = None) -> None:
        self.controller.reset(seed)
        self._memories = []

    def act(self, obs: Any) -> np.ndarray:
        check_observation(obs, self.observation_space, self._owner)
        u = self.controller.command(obs)
        return u.astype(self.action_space.dtype, copy=False)

    def _owner(self) -> str:
        return f"{self!r} (task {self.controller.problem.name!r})"

    def _get_memory(self) -> Any:
        # The warm start and the noise source's position: each env of a batch then draws the
        # noise a single seeded agent would, whatever the batch size.
        return self.controller.U.clone(), self.controller.noise.get_state()

    def _set_memory(self, memory: Any) -> None:
        u, noise = memory
        self.controller.U.copy_(u)
        self.controller.noise.set_state(noise)

    def _reset_memory(self) -> None:
        self.controller.U.zero_()

    def __repr__(self) -> str:
        c = self.config
        return (
            f"MPPIAgent(name={self.name!r}, sampler={c.sampler!r}, M={c.num_samples}, "
            f"N={c.horizon}, lambda_={c.lambda_})"
        )
