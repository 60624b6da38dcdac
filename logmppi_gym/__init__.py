"""logmppi-gym: MPPI and log-MPPI controllers and the Gymnasium environments of the log-MPPI paper
(Mohamed, Yin, Liu, "Autonomous Navigation of AGVs in Unknown Cluttered Environments: log-MPPI
Control Strategy", IEEE RA-L 2022).

Importing the package registers the env ids with Gymnasium and nothing more: the controllers
(and torch) load when one of their names is first used, so that what needs only the registry
(``--gym-packages logmppi_gym``, the evaluation's worker processes before their first episode)
starts quickly.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from logmppi_gym.envs import ENV_IDS, register_envs

if TYPE_CHECKING:
    from logmppi_gym.agents import (
        MPPIAgent,
        MPPIConfig,
        MPPIController,
        make_agent,
        nln_parameters,
    )
    from logmppi_gym.envs.rl import make_rl_env
    from logmppi_gym.planning import DynamicsProblem, PlanningProblem, Rollouts

__version__ = "0.1.0"

register_envs()

# Public name -> the module that defines it, imported on first use (PEP 562).
_LAZY = {
    "MPPIAgent": "logmppi_gym.agents",
    "MPPIConfig": "logmppi_gym.agents",
    "MPPIController": "logmppi_gym.agents",
    "make_agent": "logmppi_gym.agents",
    "nln_parameters": "logmppi_gym.agents",
    "make_rl_env": "logmppi_gym.envs.rl",
    "DynamicsProblem": "logmppi_gym.planning",
    "PlanningProblem": "logmppi_gym.planning",
    "Rollouts": "logmppi_gym.planning",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'logmppi_gym' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])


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
    "make_rl_env",
    "nln_parameters",
]
