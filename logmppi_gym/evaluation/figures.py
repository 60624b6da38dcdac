"""The paper's figures that need no experiment run: Fig. 3 (the N, LN and NLN distributions),
Fig. 4 (sampled trajectories of MPPI and log-MPPI from one state and command) and Fig. 7 (the
robot's lidar costmap in an unknown forest)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import scipy.integrate
import scipy.stats
import torch
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from logmppi_gym.agents.presets import preset
from logmppi_gym.agents.sampling import GaussianSampler, NLNSampler, NoiseStreams, nln_parameters
from logmppi_gym.models import unicycle
from logmppi_gym.models.unicycle import JACKAL

SIGMA_N_SQ = 0.002  # Fig. 3 and 4: the normal factor's variance
SAMPLES = 2500


def nln_pdf(z: np.ndarray, std_n: float, mu_ln: float, sigma_ln: float) -> np.ndarray:
    """Density of ``X exp(W)``, ``X ~ N(0, std_n^2)``, ``W ~ N(mu_ln, sigma_ln^2)``, by
    integrating over ``W`` (Eq. 9 of the paper, with ``x = e^w``): at each ``z``,
    ``int N(z; 0, (std_n e^w)^2) N(w; mu_ln, sigma_ln^2) dw``."""
    norm = 1.0 / (2.0 * math.pi * std_n * sigma_ln)

    def one(value: float) -> float:
        def integrand(w: float) -> float:
            u, v = value / (std_n * math.exp(w)), (w - mu_ln) / sigma_ln
            return norm * math.exp(-w - 0.5 * (u * u + v * v))

        lo, hi = mu_ln - 10 * sigma_ln, mu_ln + 10 * sigma_ln
        return scipy.integrate.quad(integrand, lo, hi)[0]

    return np.array([one(float(v)) for v in np.atleast_1d(z)])


def figure3(path: str | Path, seed: int = 0) -> None:
    """Histograms and pdfs of 2500 draws of N(0, 0.002), LN(1.023, 0.048) and NLN(0, 0.017)."""
    std_n = float(np.sqrt(SIGMA_N_SQ))
    mu, s2, var = (float(v[0]) for v in nln_parameters(std_n))
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, std_n, SAMPLES)
    y = np.exp(rng.normal(mu, np.sqrt(s2), SAMPLES))
    z = x * np.exp(rng.normal(mu, np.sqrt(s2), SAMPLES))
    fig = Figure(figsize=(12, 3.5), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    s_ln = float(np.sqrt(s2))
    panels = (
        (x, f"(a) N(0, {SIGMA_N_SQ})", lambda t: scipy.stats.norm.pdf(t, 0, std_n)),
        (
            y,
            f"(b) LN({mu:.3f}, {s2:.3f})",
            lambda t: scipy.stats.lognorm.pdf(t, s_ln, scale=np.exp(mu)),
        ),
        (z, f"(c) NLN(0, {var:.3f})", lambda t: nln_pdf(t, std_n, mu, s_ln)),
    )
    for ax, (data, title, pdf) in zip(axes, panels, strict=True):
        ax.hist(data, bins=50, density=True, color="tab:blue", alpha=0.5)
        t = np.linspace(data.min(), data.max(), 200)
        ax.plot(t, pdf(t), color="tab:red", lw=1.5)
        ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path)


def figure4(path: str | Path, seed: int = 0) -> None:
    """2500 rollouts over the navigation horizon from (0, 0, 0) with command u = [1.5, 0]:
    MPPI with du ~ N(0, 0.002 I) and log-MPPI with du ~ NLN(0, 0.017 I)."""
    horizon, dt = preset("navigation", "mppi")["horizon"], JACKAL.dt
    std_n = float(np.sqrt(SIGMA_N_SQ))
    samplers = {
        "MPPI, du ~ N(0, 0.002 I)": GaussianSampler(SIGMA_N_SQ, 2),
        "log-MPPI, du ~ NLN(0, 0.017 I)": NLNSampler(std_n, 2),
    }
    fig = Figure(figsize=(11, 4), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2, sharex=True, sharey=True)
    for ax, (title, sampler) in zip(axes, samplers.items(), strict=True):
        streams = NoiseStreams("cpu")
        streams.seed(seed)
        du = sampler.sample(torch.empty(SAMPLES, horizon, 2), streams)
        controls = du + torch.tensor([1.5, 0.0])
        states = unicycle.rollout(torch.zeros(3), controls, dt).numpy()
        ax.plot(states[:, :, 0].T, states[:, :, 1].T, lw=0.3, alpha=0.3, color="tab:blue")
        ax.set_title(f"{title}, Sigma_u = {np.diag(sampler.covariance)[0]:.3f}")
        ax.set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(path)


def figure7(path: str | Path, steps: int = 40, seed: int = 0) -> None:
    """The robot's view in an unknown forest, as the paper's Fig. 7: ForestNav-v0 (forest1)
    after ``steps`` steps of log-MPPI, the rolling lidar costmap (lethal, inflated and unknown
    cells), the scan's returns, the sampled rollouts and the plan, over the true trees."""
    import gymnasium as gym

    import logmppi_gym  # noqa: F401  (registers the env ids)
    from logmppi_gym.agents import make_agent
    from logmppi_gym.evaluation.episode import play

    env = gym.make("logmppi_gym/ForestNav-v0", render_mode="rgb_array")
    obs, _ = env.reset(seed=seed)
    agent = make_agent("log-mppi", env, seed=seed)
    for k, step in enumerate(play(env, agent, obs)):
        if k + 1 == steps or step.terminated or step.truncated:
            break
    env.unwrapped.attach_plan(agent.plan)
    frame = env.render()
    env.close()
    fig = Figure(figsize=(6, 6), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.imshow(frame)
    ax.set_axis_off()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
