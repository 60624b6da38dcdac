"""The cartpole swing-up: env, cost and tolerance, planning problem, kernels, viewer."""

from logmppi_gym.envs.cartpole.cost import (
    SWING_UP_COST,
    SwingUpCost,
    SwingUpTolerance,
    build_swing_up_cost,
    upright_error,
)
from logmppi_gym.envs.cartpole.env import CartPoleSwingUpEnv
from logmppi_gym.envs.cartpole.problem import CartPoleProblem

__all__ = [
    "SWING_UP_COST",
    "CartPoleProblem",
    "CartPoleSwingUpEnv",
    "SwingUpCost",
    "SwingUpTolerance",
    "build_swing_up_cost",
    "upright_error",
]
