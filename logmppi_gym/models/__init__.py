"""Batched dynamics: the one source of truth used by the envs and the controllers."""

from logmppi_gym.models import cartpole, unicycle
from logmppi_gym.models.cartpole import CARTPOLE, CartPoleParams
from logmppi_gym.models.unicycle import JACKAL, DiffDriveParams

__all__ = ["CARTPOLE", "JACKAL", "CartPoleParams", "DiffDriveParams", "cartpole", "unicycle"]
