"""Differential-drive navigation among obstacles: env core, worlds, costmaps, the planning task."""

from logmppi_gym.envs.navigation.cluttered import ClutteredNavEnv
from logmppi_gym.envs.navigation.costmap import Costmap, inflate, inflation_cost
from logmppi_gym.envs.navigation.env import CostmapConfig, Mission, NavigationEnv, RewardConfig
from logmppi_gym.envs.navigation.problem import NavigationCost, NavigationProblem
from logmppi_gym.envs.navigation.worlds import PoissonForestGenerator, World, poisson_disk

__all__ = [
    "ClutteredNavEnv",
    "Costmap",
    "CostmapConfig",
    "Mission",
    "NavigationCost",
    "NavigationEnv",
    "NavigationProblem",
    "PoissonForestGenerator",
    "RewardConfig",
    "World",
    "inflate",
    "inflation_cost",
    "poisson_disk",
]
