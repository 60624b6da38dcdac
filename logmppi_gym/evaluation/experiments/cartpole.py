"""The paper's cartpole swing-up experiment (Sec. IV-A, Fig. 5), as configurations x seeds."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from logmppi_gym.agents import make_agent
from logmppi_gym.agents.presets import CARTPOLE_SIGMA_U
from logmppi_gym.evaluation.episode import play
from logmppi_gym.evaluation.metrics import SwingUpTolerance, swing_up_metrics
from logmppi_gym.evaluation.provenance import code_version
from logmppi_gym.evaluation.records import canonical_json
from logmppi_gym.evaluation.report import Report
from logmppi_gym.evaluation.runner import (
    config_settings,
    controller_settings,
    run_specs,
)
from logmppi_gym.models.cartpole import CARTPOLE, CartPoleParams

ENV_ID = "logmppi_gym/CartPoleSwingUp-v0"
SIGMA_U = CARTPOLE_SIGMA_U  # Fig. 5a/b: the same noise variance for both schemes
DEFAULT_TOLERANCE = SwingUpTolerance()


@dataclass(frozen=True)
class CartPoleConfig:
    """One line of the experiment: a scheme, a sample count and (MPPI only) a noise variance."""

    name: str
    scheme: str
    num_samples: int
    sigma_u: float | None = None  # MPPI's Sigma_u; None keeps the preset (CARTPOLE_SIGMA_U)
    panel: str = "a"  # the Fig. 5 panel it belongs to
    # CartPoleParams fields other than ours (for the env and the controller's model alike),
    # as (name, value) pairs; () is ours.
    params: tuple[tuple[str, float], ...] = ()

    def cartpole_params(self) -> CartPoleParams:
        """The model: ours with ``params`` replaced (``ValueError`` on an unknown field)."""
        known = {f.name for f in dataclasses.fields(CartPoleParams)}
        unknown = sorted({k for k, _ in self.params} - known)
        if unknown:
            raise ValueError(f"params has unknown field(s) {unknown}; allowed: {sorted(known)}")
        return dataclasses.replace(CARTPOLE, **dict(self.params))

    def overrides(self) -> dict[str, Any]:
        out: dict[str, Any] = {"num_samples": self.num_samples}
        if self.sigma_u is not None:
            out["noise_sigma"] = self.sigma_u
        return out


def paper_configs() -> list[CartPoleConfig]:
    """Fig. 5: (a) both schemes at Sigma_u = 0.283 (SIGMA_U), M = 1000; (b) the same at M = 5;
    (c) MPPI at
    M = 1000 with Sigma_u 25 %, 50 %, 73 % and 100 % larger."""
    configs = [
        CartPoleConfig("log-MPPI M=1000", "log-mppi", 1000, None, "a"),
        CartPoleConfig("MPPI M=1000", "mppi", 1000, None, "a"),
        CartPoleConfig("log-MPPI M=5", "log-mppi", 5, None, "b"),
        CartPoleConfig("MPPI M=5", "mppi", 5, None, "b"),
    ]
    for increase in (25, 50, 73, 100):
        sigma = round(SIGMA_U * (1 + increase / 100), 4)
        configs.append(
            CartPoleConfig(f"MPPI M=1000 Sigma_u={sigma} (+{increase}%)", "mppi", 1000, sigma, "c")
        )
    return configs


# The sensitivity grid (the paper gives neither the masses nor the force bound): pole and cart
# masses [kg] around ours (MPPI-Generic's 1 kg each; Gymnasium's CartPole has 1 and 0.1) and
# the force bound [N] (ours 10).
SENSITIVITY_POLE_MASS = (0.1, 0.5, 1.0)
SENSITIVITY_CART_MASS = (0.5, 1.0, 2.0)
SENSITIVITY_MAX_FORCE = (5.0, 10.0, 20.0)


def sensitivity_configs() -> list[CartPoleConfig]:
    """Both schemes at the paper's settings (M = 1000, the shared Sigma_u) on every model of
    the grid ``SENSITIVITY_*`` (panel ``"s"``)."""
    configs = []
    for m_p in SENSITIVITY_POLE_MASS:
        for m_c in SENSITIVITY_CART_MASS:
            for f in SENSITIVITY_MAX_FORCE:
                params = (("cart_mass", m_c), ("pole_mass", m_p), ("max_force", f))
                for scheme, label in (("log-mppi", "log-MPPI"), ("mppi", "MPPI")):
                    name = f"{label} m_c={m_c} m_p={m_p} F={f}"
                    configs.append(CartPoleConfig(name, scheme, 1000, None, "s", params))
    return configs


def run_episode(config: CartPoleConfig, seed: int, tol: SwingUpTolerance) -> dict[str, Any]:
    """One 12 s episode; the seed fixes the env and the controller's noise."""
    env = gym.make(ENV_ID, params=config.cartpole_params())
    obs, _ = env.reset(seed=seed)
    agent = make_agent(config.scheme, env, seed=seed, **config.overrides())
    settings = config_settings(agent.config)
    xs, thetas, forces, costs, iter_ms = [float(obs[0])], [float(obs[2])], [], [], []
    for step in play(env, agent, obs):
        iter_ms.append(step.controller_ms)
        xs.append(float(step.obs[0]))
        thetas.append(float(step.obs[2]))
        forces.append(float(step.info["force"]))
        costs.append(float(step.info["cost"]))
    dt = env.unwrapped.params.dt
    env.close()
    return {
        "config": config.name,
        "overrides": config.overrides(),
        "settings": settings,
        "tolerance": {"x": tol.x, "theta": tol.theta},
        "panel": config.panel,
        "params": dict(config.params),
        "scheme": config.scheme,
        "num_samples": config.num_samples,
        "sigma_u": float(agent.controller.noise_covariance[0, 0]),
        "seed": seed,
        **swing_up_metrics(np.array(xs), np.array(thetas), dt, tol),
        "mean_cost": float(np.mean(costs)),
        "controller_ms_median": float(np.median(iter_ms)),
        "dt": dt,
        "code": code_version(),
        "x": [round(v, 5) for v in xs],
        "theta": [round(v, 5) for v in thetas],
        "force": [round(v, 4) for v in forces],
    }


def _episode_key(config: CartPoleConfig, seed: int, tol: SwingUpTolerance) -> tuple:
    """What makes a record this episode: the configuration's name, scheme and settings, the
    seed, and the tolerance its metrics were computed with."""
    tolerance = {"x": tol.x, "theta": tol.theta}
    return (config.name, config.scheme, canonical_json(config.overrides()), seed,
            canonical_json(tolerance), canonical_json(dict(config.params)))  # fmt: skip


def _record_key(record: dict[str, Any]) -> tuple:
    # Records without "overrides" match no key and are run again; without "params", they were
    # made with our model.
    return (record["config"], record["scheme"], canonical_json(record.get("overrides")),
            record["seed"], canonical_json(record.get("tolerance")),
            canonical_json(record.get("params", {})))  # fmt: skip


@dataclass(frozen=True)
class CartPoleEpisode:
    """One episode of the experiment, as the runner takes it: a configuration and a seed, its
    metrics computed with ``tol``."""

    config: CartPoleConfig
    seed: int
    tol: SwingUpTolerance = DEFAULT_TOLERANCE

    @property
    def key(self) -> tuple:
        return _episode_key(self.config, self.seed, self.tol)

    @property
    def label(self) -> str:
        return f"{self.config.name} seed {self.seed}"

    def settings(self) -> dict[str, Any] | None:
        return _settings_of(self.config)


@functools.lru_cache(maxsize=128)
def _settings_of(config: CartPoleConfig) -> dict[str, Any] | None:
    env = gym.make(ENV_ID, params=config.cartpole_params())
    try:
        return controller_settings(env, config.scheme, config.overrides())
    finally:
        env.close()


def _run_cartpole_episode(episode: CartPoleEpisode) -> dict[str, Any]:
    return run_episode(episode.config, episode.seed, episode.tol)


def run(
    out_dir: str | Path,
    seeds: Sequence[int] = tuple(range(20)),
    configs: Sequence[CartPoleConfig] | None = None,
    tol: SwingUpTolerance = DEFAULT_TOLERANCE,
    progress: bool = True,
    workers: int = 1,
    backend: str | None = None,
    address: str | None = None,
) -> list[dict[str, Any]]:
    """Run every (config, seed) not yet in ``out_dir/episodes.jsonl`` (with these settings and
    this tolerance) on the runner's executors (``workers``, ``backend``, ``address`` as in
    :func:`~logmppi_gym.evaluation.runner.run_specs`); return the records of all of them."""
    configs = list(configs or paper_configs())
    names = [c.name for c in configs]
    if len(set(names)) != len(names):
        raise ValueError(f"configuration names must be distinct, got {names}")
    episodes = [CartPoleEpisode(c, s, tol) for c in configs for s in seeds]
    return run_specs(episodes, Path(out_dir) / "episodes.jsonl", workers=workers,
                     progress=progress, episode_fn=_run_cartpole_episode, backend=backend,
                     address=address, key_of_record=_record_key)  # fmt: skip


def select(
    records: Sequence[dict[str, Any]],
    configs: Sequence[CartPoleConfig] | None = None,
    tol: SwingUpTolerance = DEFAULT_TOLERANCE,
) -> list[dict[str, Any]]:
    """The records of ``configs`` (default: the paper's) with tolerance ``tol``, any seed."""
    wanted = {_episode_key(c, r["seed"], tol) for c in configs or paper_configs() for r in records}
    return [r for r in records if _record_key(r) in wanted]


def reproduce(
    out_dir: str | Path,
    seeds: int = 20,
    command: str = "",
    progress: bool = True,
    **executor: Any,
) -> Report:
    """Fig. 5: :func:`paper_configs` on seeds ``0..seeds-1``; writes ``table.md`` and
    ``fig5.png``."""
    from logmppi_gym.evaluation.report import cartpole_figure, cartpole_table

    out = Path(out_dir)
    records = run(out, seeds=range(seeds), progress=progress, **executor)
    text = cartpole_table(records)
    tol = DEFAULT_TOLERANCE
    (out / "table.md").write_text(
        f"# Cartpole swing-up (paper Sec. IV-A, Fig. 5)\n\nMade by `{command}`.\n"
        f"Converged: |x| < {tol.x} m and |theta - pi| < {tol.theta} rad from that time to the "
        "end of the 12 s episode.\n\n" + text
    )
    cartpole_figure(records, out / "fig5.png")
    return Report(text, [out / "table.md", out / "fig5.png", out / "episodes.jsonl"])


def reproduce_sensitivity(
    out_dir: str | Path,
    seeds: int = 10,
    command: str = "",
    progress: bool = True,
    **executor: Any,
) -> Report:
    """Both schemes over :func:`sensitivity_configs` on seeds ``0..seeds-1``; writes
    ``table.md`` and ``sensitivity.png``."""
    from logmppi_gym.evaluation.report import sensitivity_figure, sensitivity_table

    out = Path(out_dir)
    records = run(out, seeds=range(seeds), configs=sensitivity_configs(), progress=progress,
                  **executor)  # fmt: skip
    text = sensitivity_table(records)
    tol = DEFAULT_TOLERANCE
    (out / "table.md").write_text(
        "# Cartpole swing-up: sensitivity to the model the paper does not give\n\n"
        f"Made by `{command}`. Both schemes at the paper's settings (M = 1000, Sigma_u = "
        f"{SIGMA_U}); converged: |x| < {tol.x} m and |theta - pi| < {tol.theta} rad from "
        "that time to the end of the 12 s episode. Ours: m_c = m_p = 1 kg, F_max = 10 N.\n\n" + text
    )
    sensitivity_figure(records, out / "sensitivity.png")
    return Report(text, [out / "table.md", out / "sensitivity.png", out / "episodes.jsonl"])
