"""Batched dynamics: the one source of truth used by the envs and the controllers."""

from logmppi_gym.models import cartpole, unicycle
from logmppi_gym.models.cartpole import CARTPOLE, CartPoleParams

__all__ = ["CARTPOLE", "CartPoleParams", "cartpole", "unicycle"]
