"""Run from the repository root: ``python docs/results/rl_cartpole_random/hold.py``.

How many of the 50 held-out random starts of the comparison each SAC model swings up and holds
(the pole within 0.05 rad of upright over the last 2 s), and how far from the centre its cart
ends. One JSON line per model.
"""

import json
import math

import gymnasium as gym
import numpy as np

from logmppi_gym import make_agent

START = {"start_low": [-0.5] * 4, "start_high": [0.5] * 4}
MODELS = (
    "docs/results/rl_cartpole/sac",
    "docs/results/rl_cartpole_random/sac",
    "docs/results/rl_cartpole_g99/sac",
)
LAST_STEPS = 100  # 2 s at 50 Hz


def main() -> None:
    env = gym.make("logmppi_gym/CartPoleSwingUp-v0", **START)
    for path in MODELS:
        agent = make_agent("sac:" + path, env)
        held, x_end = 0, []
        for seed in range(50):
            obs, _ = env.reset(seed=seed)
            agent.reset(seed=seed)
            errors, terminated, truncated = [], False, False
            while not (terminated or truncated):
                obs, _, terminated, truncated, _ = env.step(agent.act(obs))
                theta = env.unwrapped.state[2]
                errors.append(abs(theta % (2 * math.pi) - math.pi))
            held += max(errors[-LAST_STEPS:]) < 0.05
            x_end.append(abs(env.unwrapped.state[0]))
        record = {"model": path, "held": int(held), "episodes": 50,
                  "abs_x_end_median": round(float(np.median(x_end)), 2),
                  "abs_x_end_max": round(float(max(x_end)), 2)}  # fmt: skip
        print(json.dumps(record))


if __name__ == "__main__":
    main()
