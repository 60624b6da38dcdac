"""Run from the repository root: `python docs/results/rl_cartpole_random/hold.py`.

How many of the 50 held-out random starts each SAC model swings up and holds (pole within
0.05 rad of upright over the last 2 s), and where the cart ends."""
import math, json, numpy as np, gymnasium as gym, logmppi_gym
from logmppi_gym import make_agent
kw = {"start_low": [-0.5]*4, "start_high": [0.5]*4}
env = gym.make("logmppi_gym/CartPoleSwingUp-v0", **kw)
for path in ("docs/results/rl_cartpole/sac", "docs/results/rl_cartpole_random/sac"):
    agent = make_agent("sac:" + path, env)
    held, xs_end = 0, []
    for seed in range(50):
        obs, _ = env.reset(seed=seed); agent.reset(seed=seed)
        ths, xs = [], []
        for t in range(600):
            obs, r, term, trunc, info = env.step(agent.act(obs))
            s = env.unwrapped.state; xs.append(s[0]); ths.append(abs((s[2] % (2*math.pi)) - math.pi))
            if term or trunc: break
        held += max(ths[-100:]) < 0.05
        xs_end.append(abs(xs[-1]))
    print(json.dumps({"model": path, "held": int(held), "abs_x_end_median": round(float(np.median(xs_end)), 2), "abs_x_end_max": round(float(max(xs_end)), 2)}))
