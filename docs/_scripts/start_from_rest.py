"""Whether a guided log-MPPI robot starts from rest, per sampler, on a training room.

``python docs/_scripts/start_from_rest.py`` runs IndoorNav-v0's training room 100 (the
evaluation rooms are 0-4) with the path critics of the guided Table III rows, log-MPPI at the
paper's settings, for 6 s with each NLN sampler at its default, and prints one JSON line per
sampler: the distance driven, and the share of the first iteration's weight on sample 0, the
noise-free one (at rest, rest itself).
"""

from __future__ import annotations

import json
import math

import gymnasium as gym

import logmppi_gym  # noqa: F401  (registers the env ids)
from logmppi_gym.agents.factory import make_agent

ENV_KWARGS = {
    "cost": {"guidance": "path", "critics": {"scale": 1.5, "collision_threshold": 169}},
    "costmap_config": {"window": 6.0, "lookahead": 8.0, "inflation_radius": 0.55},
}
STEPS = 300  # 6 s at 50 Hz


def main() -> None:
    for sampler in ("nln", "ou-nln", "coloured-nln"):
        env = gym.make("logmppi_gym/IndoorNav-v0", room_seed=100, **ENV_KWARGS)
        agent = make_agent("log-mppi", env, seed=0, sampler=sampler)
        obs, _ = env.reset(seed=0)
        agent.reset(seed=0)
        start, rest_weight = obs["pose"][:2].copy(), None
        for _ in range(STEPS):
            obs, _, terminated, truncated, _ = env.step(agent.act(obs))
            if rest_weight is None:
                rest_weight = float(agent.plan.weights_t[0])
            if terminated or truncated:
                break
        driven = math.dist(start, obs["pose"][:2])
        print(
            json.dumps(
                {
                    "sampler": sampler,
                    "seconds": STEPS * 0.02,
                    "distance_m": round(driven, 3),
                    "first_weight_at_rest": round(rest_weight, 3),
                }
            )
        )


if __name__ == "__main__":
    main()
