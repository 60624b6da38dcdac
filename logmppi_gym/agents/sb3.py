"""Stable-Baselines3 models as :class:`~logmppi_gym.agents.base.Agent` objects.

A trained model acts on the plain env: the agent computes the RL observation from the env's
observation (:func:`logmppi_gym.envs.rl.rl_observation`, the function the training wrapper
used), normalises it with the saved ``VecNormalize`` statistics, asks the model and maps its
``[-1, 1]`` action onto the env's box. So the evaluation harness, the viewer and ``evaluate``
run it like the MPPI agents.

Two layouts load: ours (``logmppi-gym train --out DIR``: ``DIR/model.zip``,
``DIR/vecnormalize.pkl`` when the run normalised, ``DIR/logmppi_gym.json``) and an rl-zoo3 log
folder (``logs/sac/<env>_1/``: ``<env>.zip`` or ``best_model.zip``, ``<env>/vecnormalize.pkl``
and ``<env>/config.yml``, whose ``env_wrapper`` names our :class:`~logmppi_gym.envs.rl.RLWrapper`
and its settings). A path to a ``.zip`` file loads that model from either layout.
"""

from __future__ import annotations

import json
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from logmppi_gym.agents.base import batch_size, check_observation, select
from logmppi_gym.envs.rl import (
    RLConfig,
    config_from_zoo,
    rl_observation,
    task_of,
    to_env_action,
)

# The algorithms `make_agent("ALGO:PATH", env)` and `logmppi-gym train` know (TQC from
# sb3-contrib).
ALGOS = ("sac", "ppo", "td3", "tqc")
# What our training run writes beside the model.
METADATA = "logmppi_gym.json"


def algorithm_class(algo: str) -> type:
    """The SB3 (or sb3-contrib) class of ``algo``; ``ValueError`` for an unknown name, and
    ``ImportError`` naming the extra when the package is missing."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    if algo == "tqc":
        try:
            from sb3_contrib import TQC
        except ImportError:
            raise ImportError(
                "algo 'tqc' needs sb3-contrib: pip install 'logmppi-gym[rl]'"
            ) from None
        return TQC
    try:
        import stable_baselines3 as sb3
    except ImportError:
        raise ImportError(
            f"algo {algo!r} needs stable-baselines3: pip install 'logmppi-gym[rl]'"
        ) from None
    return {"sac": sb3.SAC, "ppo": sb3.PPO, "td3": sb3.TD3}[algo]


@dataclass(frozen=True)
class SavedPolicy:
    """Where a trained model's files are: the model, the normalisation statistics (or
    ``None``) and the RL observation settings it was trained with."""

    model: Path
    vecnormalize: Path | None
    rl: RLConfig


def find_policy(path: str | Path) -> SavedPolicy:
    """The files of a trained model at ``path`` (see the module for the layouts);
    ``FileNotFoundError`` saying what was looked for."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no trained model at {str(path)!r} (a folder or a .zip)")
    folder = p.parent if p.is_file() else p
    meta = folder / METADATA
    if meta.is_file():  # ours
        info = json.loads(meta.read_text())
        model = p if p.is_file() else folder / "model.zip"
        norm = folder / "vecnormalize.pkl"
        return SavedPolicy(model, norm if norm.is_file() else None,
                           RLConfig(**info.get("rl", {})))  # fmt: skip
    # rl-zoo3: <env>.zip (final) and best_model.zip, with <env>/config.yml, vecnormalize.pkl.
    subdirs = [d for d in folder.iterdir() if d.is_dir() and (d / "config.yml").is_file()]
    if not subdirs:
        raise FileNotFoundError(
            f"{folder} holds neither {METADATA} (logmppi-gym train) nor an rl-zoo3 <env>/config.yml"
        )
    env_dir = subdirs[0]
    if p.is_file():
        model = p
    else:
        candidates = [folder / f"{env_dir.name}.zip", folder / "best_model.zip"]
        found = [c for c in candidates if c.is_file()]
        if not found:
            raise FileNotFoundError(f"no model in {folder}: looked for " +
                                    ", ".join(c.name for c in candidates))  # fmt: skip
        model = found[0]
    norm = env_dir / "vecnormalize.pkl"
    return SavedPolicy(model, norm if norm.is_file() else None, _zoo_rl_config(env_dir))


def _read_zoo_config(path: Path) -> dict[str, Any]:
    """rl-zoo3's ``config.yml``: ``yaml.dump`` of an ``OrderedDict``, read with a safe loader
    that knows only that one Python tag (a list of ``[key, value]`` pairs)."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def ordered(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
        (pairs,) = loader.construct_sequence(node, deep=True)
        return dict(pairs)

    Loader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict",
                           ordered)  # fmt: skip
    loaded = yaml.load(path.read_text(), Loader=Loader) or {}
    return dict(loaded)


def _zoo_rl_config(env_dir: Path) -> RLConfig:
    """The RLWrapper settings in an rl-zoo3 ``config.yml`` (its ``env_wrapper`` entry)."""
    try:
        return config_from_zoo(_read_zoo_config(env_dir / "config.yml").get("env_wrapper"))
    except ValueError as exc:
        raise ValueError(
            f"{env_dir / 'config.yml'}: {exc}; an SB3Agent acts through that wrapper's observation"
        ) from None


class SB3Agent:
    """A trained SB3 model acting in a logmppi_gym env (physical actions, plain observations).

    Args:
        model: the SB3 model.
        env: the env it acts in (for its spaces and task).
        rl: the RL observation settings the model was trained with.
        vec_normalize: the training run's ``VecNormalize`` (observations are normalised with
            its statistics, frozen), or ``None``.
        name: label used in tables.
        deterministic: act with the policy's mode (the mean action), as an evaluation does;
            ``False`` samples from the policy.
    """

    def __init__(self, model: Any, env: gym.Env, rl: RLConfig,
                 vec_normalize: Any = None, name: str = "sb3",
                 deterministic: bool = True) -> None:  # fmt: skip
        from logmppi_gym.envs.rl import observation_space

        self.model = model
        self.name = name
        self.rl = rl
        self.task = task_of(env)
        self.observation_space = env.observation_space
        self.action_space = env.action_space
        self.deterministic = deterministic
        expected = observation_space(self.task, rl, env.observation_space)
        if model.observation_space != expected:
            raise ValueError(
                f"the model observes {model.observation_space}, but {env.unwrapped!r} with "
                f"these settings gives {expected}: was it trained on another env?"
            )
        self._norm = vec_normalize
        self._low = env.action_space.low.astype(np.float64)
        self._high = env.action_space.high.astype(np.float64)

    def reset(self, seed: int | None = None) -> None:
        """A policy keeps nothing between episodes; ``seed`` seeds its sampling (used only with
        ``deterministic=False``)."""
        if seed is not None:
            self.model.set_random_seed(int(seed))

    def _policy_input(self, obs: Any) -> Any:
        """The model's input for one env observation: the RL observation, normalised with the
        training run's frozen statistics when it kept any."""
        x = rl_observation(obs, self.task, self.rl)
        if self._norm is None:
            return x
        if isinstance(x, dict):
            batched = self._norm.normalize_obs({k: v[None] for k, v in x.items()})
            return {k: v[0] for k, v in batched.items()}
        return self._norm.normalize_obs(x[None])[0]

    def act(self, obs: Any) -> np.ndarray:
        check_observation(obs, self.observation_space, f"{self!r}")
        x = self._policy_input(obs)
        action, _ = self.model.predict(x, deterministic=self.deterministic)
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        return to_env_action(a, self._low, self._high).astype(self.action_space.dtype)

    def predict(self, observation: Any, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = False) -> tuple[np.ndarray, Any]:  # fmt: skip
        """SB3's ``predict`` on plain env observations (single or batched); ``deterministic``
        picks the policy's mode for this call."""
        keep, self.deterministic = self.deterministic, deterministic
        try:
            n = batch_size(observation, self.observation_space)
            if n is None:
                return self.act(observation), state
            return np.stack([self.act(select(observation, i)) for i in range(n)]), state
        finally:
            self.deterministic = keep

    def __repr__(self) -> str:
        return f"SB3Agent(name={self.name!r}, task={self.task!r})"


def load_agent(algo: str, path: str | Path, env: gym.Env, seed: int | None = None) -> SB3Agent:
    """The model trained with ``algo`` at ``path`` (our layout or an rl-zoo3 log folder) as
    an agent for ``env``."""
    cls = algorithm_class(algo)
    saved = find_policy(path)
    model = cls.load(str(saved.model), device="cpu")
    norm = None
    if saved.vecnormalize is not None:
        with saved.vecnormalize.open("rb") as f:
            norm = pickle.load(f)
        norm.training = False
        norm.norm_reward = False
    agent = SB3Agent(model, env, saved.rl, norm, name=f"{algo}:{path}")
    agent.reset(seed)
    return agent
