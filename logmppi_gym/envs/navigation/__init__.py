"""Differential-drive navigation among obstacles: env core, worlds, sensors (known map, lidar),
costmaps, the planning task."""

from logmppi_gym.envs.navigation.barn import BarnEnv, barn_score, barn_world
from logmppi_gym.envs.navigation.barn_worlds import barn_record, read_barn_world
from logmppi_gym.envs.navigation.cluttered import ClutteredNavEnv
from logmppi_gym.envs.navigation.costmap import Costmap, Inflation, inflate, inflate_layer
from logmppi_gym.envs.navigation.env import Mission, NavigationEnv, RewardConfig
from logmppi_gym.envs.navigation.forest import ROUTES, ForestNavEnv
from logmppi_gym.envs.navigation.gazebo_forest import authors_forest, read_gazebo_forest
from logmppi_gym.envs.navigation.indoor import IndoorNavEnv
from logmppi_gym.envs.navigation.lidar import Lidar, LidarConfig, SpatialIndex
from logmppi_gym.envs.navigation.problem import NavigationCost, NavigationProblem, Occupancy
from logmppi_gym.envs.navigation.rolling import RollingCostmap
from logmppi_gym.envs.navigation.sensors import CostmapConfig, KnownMapSensor, LidarSensor
from logmppi_gym.envs.navigation.worlds import (
    ForestGenerator,
    IndoorRoomGenerator,
    PoissonForestGenerator,
    World,
    poisson_disk,
)

__all__ = [
    "ROUTES",
    "BarnEnv",
    "ClutteredNavEnv",
    "Costmap",
    "CostmapConfig",
    "ForestGenerator",
    "ForestNavEnv",
    "IndoorNavEnv",
    "IndoorRoomGenerator",
    "Inflation",
    "KnownMapSensor",
    "Lidar",
    "LidarConfig",
    "LidarSensor",
    "Mission",
    "NavigationCost",
    "NavigationEnv",
    "NavigationProblem",
    "Occupancy",
    "PoissonForestGenerator",
    "RewardConfig",
    "RollingCostmap",
    "SpatialIndex",
    "World",
    "authors_forest",
    "barn_record",
    "barn_score",
    "barn_world",
    "inflate",
    "inflate_layer",
    "poisson_disk",
    "read_barn_world",
    "read_gazebo_forest",
]
