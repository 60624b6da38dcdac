"""Write the notebooks from their cells below and run them, so that the committed copies hold
their outputs: ``python docs/notebooks/_build.py [NAME ...]`` (every notebook without names),
then ``ruff format docs/notebooks``. The test suite runs every notebook again
(tests/test_notebooks.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from nbclient import NotebookClient

HERE = Path(__file__).resolve().parent
INLINE = "# Inline figures whatever MPLBACKEND says.\n%matplotlib inline\n"


def md(text: str) -> nbformat.NotebookNode:
    return nbformat.v4.new_markdown_cell(text.strip())


def code(text: str) -> nbformat.NotebookNode:
    return nbformat.v4.new_code_cell(text.strip())


NOTEBOOKS = {
    "navigation_unknown_world": [
        md("""
# Navigation in an unknown world

`ForestNav-v0` puts the robot in a forest it does not know: it sees the trees only through a
2D lidar, whose scans build a rolling costmap as ROS costmap_2d does. Here MPPI and log-MPPI,
with the paper's settings, drive the first 15 s of the Forest #2 route from the same seed, and
the frames show what each robot has seen and the rollouts it sampled.
"""),
        code(
            INLINE
            + """
import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import logmppi_gym

STEPS = 750  # 15 s at 50 Hz
frames, paths = {}, {}
for name in ("mppi", "log-mppi"):
    env = gym.make("logmppi_gym/ForestNav-v0", route="forest2", render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    agent = logmppi_gym.make_agent(name, env, seed=0)
    poses = [obs["pose"]]
    for _ in range(STEPS):
        obs, reward, terminated, truncated, info = env.step(agent.act(obs))
        poses.append(obs["pose"])
        if terminated or truncated:
            break
    env.unwrapped.attach_plan(agent.plan)
    frames[name] = env.render()
    paths[name] = np.array(poses)
    print(f"{name}: {len(poses) - 1} steps, {info['path_length']:.1f} m driven, "
          f"goals reached {info['goals_reached']}, {info['distance_to_goal']:.1f} m to the "
          f"current goal, collision {info['collision']}, ESS {agent.plan.ess:.0f}")
    env.close()
"""
        ),
        md("""
Each frame is the robot's view at its last step. Pale red discs are the forest as it is; what
the robot knows is the costmap over them: grey where the lidar has not looked yet (unknown,
free for the controller), purple the inflated trees it has seen, green dots the last scan's
returns. The orange disc is the robot, blue the path it drove, the sampled rollouts are coloured
by weight (dark: heavy) and cyan is the nominal plan; the dotted line and the stars are the
route.
"""),
        code("""
fig, axes = plt.subplots(1, 2, figsize=(11, 5.5))
for ax, (name, frame) in zip(axes, frames.items(), strict=True):
    ax.imshow(frame)
    ax.set_title(name)
    ax.axis("off")
"""),
        md("""
The observation is what an RL policy or your own controller would read: the scan and the
costmap window around the robot.
"""),
        code("""
print({key: value.shape for key, value in obs.items()})
fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
angles = -np.pi + 2 * np.pi * np.arange(obs["scan"].size) / obs["scan"].size
a.plot(np.degrees(angles), obs["scan"], lw=0.8)
a.set_xlabel("beam angle from the heading [deg]")
a.set_ylabel("range [m]")
b.imshow(obs["costmap"][0], origin="lower", cmap="magma_r")
b.set_title("costmap window (255: unknown)")
b.axis("off");
"""),
        code("""
for name, xy in paths.items():
    plt.plot(xy[:, 0], xy[:, 1], label=name)
plt.plot(20, 20, "k*", ms=12, label="G2")
plt.axis("equal")
plt.legend();
"""),
    ],
    "your_own_task": [
        md("""
# Your own task: torch functions and lane kernels

A task plugs into the controller as a `DynamicsProblem` of batched torch functions, and, for
the built-in tasks' speed, as numba *lane kernels* in a module of its own. The package's
example is a point mass in the plane driven to a goal
(`logmppi_gym/agents/fused/double_integrator.py`): here its two forms are checked against each
other and timed.
"""),
        code(
            INLINE
            + """
import inspect
import time

import matplotlib.pyplot as plt
import numpy as np
import torch

from logmppi_gym.agents import MPPIConfig, MPPIController, fused
from logmppi_gym.agents.fused import double_integrator

print(inspect.getsource(double_integrator.advance))
"""
        ),
        md("""
The same task twice: `lanes=False` is the torch functions alone, `lanes=True` also names the
lane kernels. Costs of the same random control sequences `(M, N, m)` from the same state agree
to float32 rounding.
"""),
        code("""
torch_only = double_integrator.torch_problem(goal=(1.0, -1.0), lanes=False)
with_lanes = double_integrator.torch_problem(goal=(1.0, -1.0), lanes=True)
x0 = torch.tensor([-1.0, 1.0, 0.0, 0.0])
controls = torch.empty(256, 40, 2).uniform_(-2.0, 2.0, generator=torch.Generator().manual_seed(0))
reference = torch_only.evaluate(x0, controls).cost
lanes = fused.evaluate(with_lanes, x0, controls).cost
print("largest relative difference:",
      float(((lanes - reference).abs() / reference.abs()).max()))
"""),
        code("""
config = MPPIConfig(num_samples=1000, horizon=40, lambda_=1.0, noise_sigma=[1.0, 1.0], nu=10.0,
                    sg_window=11)
runs = {}
for name, problem in (("torch", torch_only), ("lane kernels", with_lanes)):
    controller = MPPIController(problem, config, seed=0)
    x = np.array([-1.0, 1.0, 0.0, 0.0])
    states, times = [x], []
    for _ in range(60):
        start = time.perf_counter()
        u = controller.command(x)
        times.append(time.perf_counter() - start)
        x = problem.dynamics(torch.tensor(x[None]), torch.tensor(u[None], dtype=torch.float64))[0]
        x = x.numpy()
        states.append(x)
    runs[name] = np.array(states)
    print(f"{name}: {1e3 * np.median(times[5:]):.2f} ms an iteration (median), "
          f"final distance to the goal {np.hypot(x[0] - 1, x[1] + 1):.3f} m")
"""),
        code("""
for name, xs in runs.items():
    plt.plot(xs[:, 0], xs[:, 1], label=name)
plt.plot(1, -1, "k*", ms=12, label="goal")
plt.axis("equal")
plt.legend();
"""),
        md("""
The two closed loops are not identical to the bit (the kernels add in another order), but both
drive the mass to the goal; the lane kernels' iteration is several times faster. The rules that
keep the lanes vectorised are on the docs' *Your own task* page.
"""),
    ],
    "rl_against_mppi": [
        md("""
# RL against MPPI on the same seeded starts

The SAC cartpole policy committed with the results (`docs/results/rl_cartpole/sac`, 50k steps)
and the paper's two controllers on `CartPoleSwingUp-v0` from the paper's start (hanging at
rest), each with three seeds: the seed draws the controllers' noise; the policy acts with its
mode, so its three runs are one. Every agent speaks the same `act`, so one loop runs them all.
"""),
        code(
            INLINE
            + """
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import logmppi_gym

MODEL = Path(logmppi_gym.__file__).resolve().parents[1] / "docs/results/rl_cartpole/sac"
env = gym.make("logmppi_gym/CartPoleSwingUp-v0")
agents = {name: logmppi_gym.make_agent(name, env, seed=0)
          for name in ("mppi", "log-mppi", f"sac:{MODEL}")}
runs = {}
for name, agent in agents.items():
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        agent.reset(seed=seed)
        states, ret = [obs], 0.0
        while True:
            obs, reward, terminated, truncated, info = env.step(agent.act(obs))
            states.append(obs)
            ret += reward
            if terminated or truncated:
                break
        runs[name.split(":")[0], seed] = (np.array(states), ret, info["is_success"])
for (name, seed), (states, ret, ok) in runs.items():
    print(f"{name:9s} seed {seed}: return {ret:8.1f}, within the 5 cm / 0.05 rad tolerance "
          f"at the end: {ok}, final |x| {abs(states[-1, 0]):.3f} m")
"""
        ),
        code("""
dt = env.unwrapped.params.dt
fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5))
colors = {"mppi": "tab:orange", "log-mppi": "tab:blue", "sac": "tab:green"}
for (name, seed), (states, _, _) in runs.items():
    t = np.arange(len(states)) * dt
    err = np.abs((states[:, 2] - np.pi + np.pi) % (2 * np.pi) - np.pi)
    a.plot(t, err, color=colors[name], lw=1, label=name if seed == 0 else None)
    b.plot(t, states[:, 0], color=colors[name], lw=1)
a.set_ylabel("|theta - pi| [rad]")
b.set_ylabel("x [m]")
b.set_xlabel("t [s]")
a.legend();
"""),
        md("""
SAC swings the pole up and holds it, but leaves the cart away from the track's centre where the
controllers bring it back: the docs' *RL baselines* page has the table over 50 starts and the
training budget behind it.
"""),
    ],
    "sweep": [
        md("""
# A sweep of two controller settings

`logmppi_gym.evaluation.sweep.run` (the `logmppi-gym sweep` command) runs every scheme at every
point of a grid of two settings on the same seeded tasks, resumably, and draws the success rate
as heat maps. A small one: the temperature `lambda_` and the noise variance `noise_sigma`
(`Sigma_u` for MPPI, `Sigma_n` for log-MPPI), two values each, on one 6 m x 6 m cluttered
world, each episode cut at 10 s or after 3 s without moving.
"""),
        code(
            INLINE
            + """
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from logmppi_gym.evaluation import sweep

axes = [sweep.Axis.parse("lambda_=0.1:1:log:2"), sweep.Axis.parse("noise_sigma=0.002:0.02:log:2")]
out = Path(tempfile.mkdtemp())
report = sweep.run("logmppi_gym/ClutteredNav-v0", ["mppi", "log-mppi"], axes, tasks=1,
                   out_dir=out, env_kwargs={"world_size": 6.0, "obstacle_spacing": 2.0,
                                               "time_limit": 10.0, "stall_timeout": 3.0},
                   progress=False)
print(report.table)
"""
        ),
        code("""
plt.figure(figsize=(10, 4))
plt.imshow(plt.imread(out / "heat_maps.png"))
plt.axis("off");
"""),
        md("""
Run again with the same `out_dir` and the finished episodes are read back, not replayed; a
larger grid (`--grid lambda_=0.01:10:log:8 noise_sigma=0.0004:0.16:log:8`) is what the paper's
Scenario 1 sweeps.
"""),
    ],
}


def build(name: str) -> Path:
    """Write notebook ``name`` from its cells above and run it; a notebook that has no cells
    here (the quick start, edited as a notebook) is run as it is."""
    path = HERE / f"{name}.ipynb"
    if name in NOTEBOOKS:
        nb = nbformat.v4.new_notebook()
        nb.cells = NOTEBOOKS[name]
    else:
        nb = nbformat.read(path, as_version=4)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}  # fmt: skip
    NotebookClient(nb, timeout=600, kernel_name="python3").execute()
    nbformat.write(nb, path)
    return path


if __name__ == "__main__":
    for name in sys.argv[1:] or ["quickstart", *NOTEBOOKS]:
        print("wrote", build(name))
