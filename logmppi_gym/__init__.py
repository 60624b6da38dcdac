"""logmppi-gym: MPPI and log-MPPI controllers and the Gymnasium environments of the log-MPPI paper
(Mohamed, Yin, Liu, "Autonomous Navigation of AGVs in Unknown Cluttered Environments: log-MPPI
Control Strategy", IEEE RA-L 2022)."""

from logmppi_gym.agents import MPPIAgent, MPPIConfig, MPPIController, make_agent, nln_parameters
from logmppi_gym.envs import ENV_IDS, register_envs
from logmppi_gym.planning import DynamicsProblem, PlanningProblem, Rollouts

__version__ = "0.1.0"

register_envs()

__all__ = [
    "ENV_IDS",
    "DynamicsProblem",
    "MPPIAgent",
    "MPPIConfig",
    "MPPIController",
    "PlanningProblem",
    "Rollouts",
    "__version__",
    "make_agent",
    "nln_parameters",
]
