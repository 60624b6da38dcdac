"""The benchmark problems as plain batched torch step functions, for pytorch-mppi (the optional
``bench`` extra) and for this package's generic path (:class:`~logmppi_gym.planning.
DynamicsProblem`), so that both solve the very same problem in the same process.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import torch

from logmppi_gym.envs.cartpole import CartPoleProblem
from logmppi_gym.envs.navigation.problem import NavigationProblem
from logmppi_gym.models import cartpole
from logmppi_gym.planning import DynamicsProblem

StepFunctions = tuple[
    Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
]


def navigation_functions(problem: NavigationProblem) -> StepFunctions:
    """``(dynamics, running_cost)`` of ``problem`` (its costmap, goal and heading target as set
    by its last ``update``): a unicycle Euler step on ``(M, 3)`` states and ``(M, 2)`` controls,
    and the cost of the state after the step, footprint lookup included."""
    dt = problem.dt

    def dynamics(state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        x, y, th = state[:, 0], state[:, 1], state[:, 2]
        v, w = control[:, 0], control[:, 1]
        return torch.stack((x + dt * v * torch.cos(th), y + dt * v * torch.sin(th), th + dt * w), 1)

    def running_cost(state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        x, y, th = state[:, 0], state[:, 1], state[:, 2]
        gx, gy = float(problem.goal[0]), float(problem.goal[1])
        dth = torch.remainder(th - problem.heading_target + math.pi, 2 * math.pi) - math.pi
        cost = problem.q_xy * ((x - gx) ** 2 + (y - gy) ** 2) + problem.q_theta * dth**2
        crash = problem.collisions(x, y, th)  # the footprint at the pose after the step
        return cost + problem.cost.collision_cost * crash.to(cost.dtype)

    return dynamics, running_cost


def cartpole_functions(problem: CartPoleProblem) -> StepFunctions:
    """``(dynamics, running_cost)`` of the cartpole swing-up on ``(M, 4)`` states."""

    def dynamics(state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        s = cartpole.step(*state.unbind(1), control[:, 0], problem.params, torch)
        return torch.stack(s, 1)

    def running_cost(state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        return problem.cost(*state.unbind(1), xp=torch)

    return dynamics, running_cost


def step_functions(problem: NavigationProblem | CartPoleProblem) -> StepFunctions:
    """``(dynamics, running_cost)`` of a built-in problem."""
    if isinstance(problem, NavigationProblem):
        return navigation_functions(problem)
    return cartpole_functions(problem)


def generic_problem(
    problem: NavigationProblem | CartPoleProblem,
    batch_cost: bool = True,
    lane_kernels: str | None = None,
    lane_context: Callable[[np.ndarray, np.dtype], tuple] | None = None,
) -> DynamicsProblem:
    """The same task as a :class:`DynamicsProblem` of torch step functions (no closed form);
    ``batch_cost``, ``lane_kernels`` and ``lane_context`` as there."""
    dynamics, cost = step_functions(problem)
    return DynamicsProblem(
        name=f"{problem.name}-generic",
        state_dim=problem.state_dim,
        control_dim=problem.control_dim,
        dt=problem.dt,
        control_low=problem.control_low,
        control_high=problem.control_high,
        dynamics=dynamics,
        running_cost=cost,
        state_from_obs=lambda obs: problem.update(obs).double().cpu().numpy(),
        batch_cost=batch_cost,
        lane_kernels=lane_kernels,
        lane_context=lane_context,
    )


def pytorch_mppi_controller(
    problem: NavigationProblem | CartPoleProblem,
    covariance: np.ndarray,
    num_samples: int,
    horizon: int,
    lambda_: float,
    device: str = "cpu",
) -> object:
    """pytorch-mppi's ``MPPI`` on the same step functions with noise covariance ``covariance``
    ``(m, m)``, float32 on ``device`` (the problem must be bound to the same device). Raises
    ``ImportError`` without the ``bench`` extra."""
    from pytorch_mppi import MPPI

    funcs = step_functions(problem)
    kw = {"dtype": torch.float32, "device": device}
    sigma = torch.as_tensor(covariance, **kw)
    return MPPI(
        funcs[0],
        funcs[1],
        problem.state_dim,
        sigma,
        num_samples=num_samples,
        horizon=horizon,
        lambda_=lambda_,
        u_min=torch.as_tensor(problem.control_low, **kw),
        u_max=torch.as_tensor(problem.control_high, **kw),
        device=device,
    )
