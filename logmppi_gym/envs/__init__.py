"""Environments. Importing :mod:`logmppi_gym` registers every id below with Gymnasium."""

from __future__ import annotations

import gymnasium as gym

ENV_IDS: dict[str, dict] = {
    "logmppi_gym/CartPoleSwingUp-v0": {
        "entry_point": "logmppi_gym.envs.cartpole.env:CartPoleSwingUpEnv",
        "max_episode_steps": 600,  # 12 s at 50 Hz, Sec. IV-A1
    },
    # The env truncates at its own time_limit (default 100 s), so no TimeLimit wrapper here.
    "logmppi_gym/ClutteredNav-v0": {
        "entry_point": "logmppi_gym.envs.navigation.cluttered:ClutteredNavEnv",
    },
    # Table II forests and Table III's room, lidar-built costmaps; each truncates at its own
    # time_limit.
    "logmppi_gym/ForestNav-v0": {
        "entry_point": "logmppi_gym.envs.navigation.forest:ForestNavEnv",
    },
    "logmppi_gym/IndoorNav-v0": {
        "entry_point": "logmppi_gym.envs.navigation.indoor:IndoorNavEnv",
    },
    # The BARN challenge's 300 static Jackal worlds, its task and its score (beyond the paper).
    "logmppi_gym/BARN-v0": {
        "entry_point": "logmppi_gym.envs.navigation.barn:BarnEnv",
    },
    # The paper's Corridor #1 (Sec. IV-C): walking people, seen through the lidar.
    "logmppi_gym/PedestrianCorridor-v0": {
        "entry_point": "logmppi_gym.envs.navigation.corridor:PedestrianCorridorEnv",
    },
}


def register_envs() -> None:
    """Register every env id of the package (idempotent)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, **kwargs)
