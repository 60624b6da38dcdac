"""The swing-up as a planning problem: the same model, cost and bounds as the env."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from logmppi_gym.envs.cartpole.cost import SWING_UP_COST, SwingUpCost
from logmppi_gym.models import cartpole
from logmppi_gym.models.cartpole import CARTPOLE, CartPoleParams
from logmppi_gym.planning import LaneTask, Rollouts


class CartPoleProblem:
    """The cartpole swing-up as a :class:`~logmppi_gym.planning.PlanningProblem`.

    State ``[x, x_dot, theta, theta_dot]``; control ``[F]`` within ``+-max_force``. On the CPU
    it offers its rollout as numba lane kernels (``use_kernel``,
    :mod:`~logmppi_gym.envs.cartpole.kernels`), which the controller's fused driver runs; the
    torch path keeps one ``(M,)`` tensor per state variable, loops over the horizon only, and is
    the kernels' reference.
    """

    name = "cartpole-swingup"
    state_dim = 4
    control_dim = 1

    def __init__(
        self,
        params: CartPoleParams = CARTPOLE,
        cost: SwingUpCost = SWING_UP_COST,
        use_kernel: bool = True,
    ) -> None:
        self.use_kernel = use_kernel
        self.params = params
        self.cost = cost
        self.dt = params.dt
        self.control_low = np.array([-params.max_force])
        self.control_high = np.array([params.max_force])
        self.device, self.dtype = torch.device("cpu"), torch.float32

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        self.device, self.dtype = torch.device(device), dtype

    def update(self, obs: Any) -> torch.Tensor:
        state = np.asarray(obs, dtype=np.float64).reshape(-1)
        if state.shape != (4,):
            raise ValueError(f"cartpole observation must have 4 entries, got shape {state.shape}")
        return torch.as_tensor(state, device=self.device, dtype=self.dtype)

    def lane_task(self, x0: torch.Tensor, dtype: np.dtype) -> LaneTask | None:
        """The rollout as lane kernels at ``x0`` (:mod:`~logmppi_gym.envs.cartpole.kernels`);
        ``None`` off the CPU or with ``use_kernel=False``."""
        if not (self.use_kernel and self.device.type == "cpu"):
            return None
        context = (*x0.double().tolist(), *self.params.constants, *self.cost.weights)
        return LaneTask("logmppi_gym.envs.cartpole.kernels", context)

    def rollout(self, x0: torch.Tensor, controls: torch.Tensor) -> torch.Tensor:
        """States ``(M, N + 1, 4)`` of ``controls`` ``(M, N, 1)`` from ``x0``."""
        return self.evaluate(x0, controls).states

    def evaluate(self, x0: torch.Tensor, controls: torch.Tensor) -> Rollouts:
        """The torch path: any device, vectorised over samples, a loop over the horizon."""
        m, n, _ = controls.shape
        kw = {"device": controls.device, "dtype": controls.dtype}
        comps = tuple(torch.empty((m, n + 1), **kw) for _ in range(4))
        for c, value in zip(comps, x0, strict=True):
            c[:, 0] = value
        s = [c[:, 0] for c in comps]
        force = controls[..., 0]
        cost = torch.zeros(m, **kw)
        for k in range(n):
            s = cartpole.step(*s, force[:, k], self.params, torch)
            for c, value in zip(comps, s, strict=True):
                c[:, k + 1] = value
            cost += self.cost(*s, xp=torch)
        return Rollouts(cost=cost.mul_(self.dt), components=comps)
