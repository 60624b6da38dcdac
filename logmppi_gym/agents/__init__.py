"""Controllers and policies behind one act interface.

The names below load their modules on first use (PEP 562): :mod:`logmppi_gym.agents.base`,
which the evaluation's workers need, comes without torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from logmppi_gym.agents.backends import importance_weights
    from logmppi_gym.agents.base import Agent, BatchedAgent
    from logmppi_gym.agents.config import MPPIConfig
    from logmppi_gym.agents.controller import MPPIController
    from logmppi_gym.agents.factory import make_agent
    from logmppi_gym.agents.mppi_agent import MPPIAgent
    from logmppi_gym.agents.plan import Plan
    from logmppi_gym.agents.presets import PRESETS, SCHEMES
    from logmppi_gym.agents.sampling import GaussianSampler, NLNSampler, nln_parameters
    from logmppi_gym.agents.smoothing import SavitzkyGolay

# Public name -> the submodule that defines it.
_LAZY = {
    "importance_weights": "backends",
    "Agent": "base",
    "BatchedAgent": "base",
    "MPPIConfig": "config",
    "MPPIController": "controller",
    "make_agent": "factory",
    "MPPIAgent": "mppi_agent",
    "Plan": "plan",
    "PRESETS": "presets",
    "SCHEMES": "presets",
    "GaussianSampler": "sampling",
    "NLNSampler": "sampling",
    "nln_parameters": "sampling",
    "SavitzkyGolay": "smoothing",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])


__all__ = [
    "PRESETS",
    "SCHEMES",
    "Agent",
    "BatchedAgent",
    "GaussianSampler",
    "MPPIAgent",
    "MPPIConfig",
    "MPPIController",
    "NLNSampler",
    "Plan",
    "SavitzkyGolay",
    "importance_weights",
    "make_agent",
    "nln_parameters",
]
