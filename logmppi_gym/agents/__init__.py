"""Controllers and policies behind one act interface."""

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
