"""Training Stable-Baselines3 baselines on logmppi_gym's env ids (``logmppi-gym train``).

Hyperparameters come from the rl-baselines3-zoo YAML files shipped in
``logmppi_gym/hyperparams/`` (one per algorithm, keyed by env id), which rl-zoo3 itself reads
too. A run writes, in its output folder: ``model.zip``, ``vecnormalize.pkl`` (when it
normalised), ``logmppi_gym.json`` (env id and settings, RL observation, algorithm, budget, wall
time, code version), ``best_model.zip`` and ``evaluations.npz`` from the evaluation callback,
and ``tb/`` when tensorboard is installed. ``make_agent("ALGO:DIR", env)`` loads it.

Seeds: training env ``i`` is ``reset(seed=seed + TRAIN_SEED_OFFSET + i)`` once and then draws its
worlds from that stream; the evaluation callback's env starts at ``seed + EVAL_SEED_OFFSET``.
Neither meets the worlds ``reset(seed=k)`` gives for the task numbers ``k < 10_000`` that
``compare`` and ``evaluate`` use by default, so their tasks are held out.
"""

from __future__ import annotations

import json
import time
from importlib import resources
from pathlib import Path
from typing import Any

from logmppi_gym.agents.sb3 import ALGOS, METADATA, algorithm_class
from logmppi_gym.envs.rl import RLConfig, config_from_zoo, make_rl_env

# Offsets that keep training and evaluation callback worlds away from compare's tasks 0, 1, ...
TRAIN_SEED_OFFSET = 20_000
EVAL_SEED_OFFSET = 10_000
# Settings of a zoo entry that are not the algorithm's own.
_NOT_ALGORITHM = ("n_timesteps", "policy", "env_wrapper", "normalize", "n_envs", "noise_type",
                  "noise_std", "frame_stack", "callback", "vec_env_wrapper")  # fmt: skip


def hyperparameters(algo: str, env_id: str) -> dict[str, Any]:
    """The shipped zoo entry of ``env_id`` for ``algo``; ``ValueError`` listing the ids that
    have one."""
    import yaml

    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    text = resources.files("logmppi_gym.hyperparams").joinpath(f"{algo}.yml").read_text()
    table = yaml.safe_load(text)
    if env_id not in table:
        raise ValueError(
            f"no {algo} hyperparameters for {env_id!r}; ids with some: {sorted(table)}"
        )
    return dict(table[env_id])


def rl_config_of(entry: dict[str, Any]) -> RLConfig:
    """The RLWrapper settings named in a zoo entry's ``env_wrapper``."""
    return config_from_zoo(entry.get("env_wrapper"))


def with_overrides(rl: RLConfig, overrides: dict[str, Any]) -> RLConfig:
    """``rl`` with some fields replaced; ``ValueError`` naming the fields there are."""
    fields = rl.to_dict()
    unknown = sorted(set(overrides) - set(fields))
    if unknown:
        raise ValueError(f"unknown RL setting(s) {unknown}; allowed: {sorted(fields)}")
    return RLConfig(**{**fields, **overrides})


def _action_noise(entry: dict[str, Any], dim: int) -> Any:
    if entry.get("noise_type") is None:
        return None
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise

    if entry["noise_type"] != "normal":
        raise ValueError(f"noise_type must be 'normal', got {entry['noise_type']!r}")
    return NormalActionNoise(np.zeros(dim), float(entry["noise_std"]) * np.ones(dim))


def train(
    env_id: str,
    algo: str,
    out: str | Path,
    timesteps: int | None = None,
    seed: int = 0,
    n_envs: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    eval_episodes: int = 5,
    eval_freq: int = 10_000,
    progress: bool = True,
    rl_kwargs: dict[str, Any] | None = None,
    hyperparams: dict[str, Any] | None = None,
) -> Path:
    """Train ``algo`` on ``env_id`` with the shipped hyperparameters; returns the folder.

    Args:
        env_id: a logmppi_gym id.
        algo: ``sac``, ``ppo``, ``td3`` or ``tqc``.
        out: output folder (created; an existing model there is an error, not overwritten).
        timesteps: env steps in all (default the entry's ``n_timesteps``).
        seed: seeds the algorithm, and (with the offsets) the training and evaluation envs.
        n_envs: parallel envs (default the entry's ``n_envs``, else 1).
        env_kwargs: ``gym.make`` settings of the env.
        eval_episodes, eval_freq: the evaluation callback's episodes, every ``eval_freq``
            steps of each env.
        progress: SB3's progress bar (needs ``tqdm`` and ``rich``).
        rl_kwargs: :class:`~logmppi_gym.envs.rl.RLConfig` fields over the entry's wrapper
            settings (e.g. ``{"success_bonus": 1.0}``, the shaped reward).
        hyperparams: entries over the shipped ones (e.g. ``{"gamma": 0.99}``), as rl-zoo3's
            ``--hyperparams``; saved with the model.

    Raises:
        ValueError: a count below 1, or a hyperparameter the algorithm does not take.
        FileExistsError: ``out`` holds a model already.
    """
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    entry = {**hyperparameters(algo, env_id), **(hyperparams or {})}
    rl = with_overrides(rl_config_of(entry), rl_kwargs or {})
    timesteps = int(timesteps if timesteps is not None else entry["n_timesteps"])
    n_envs = int(n_envs if n_envs is not None else entry.get("n_envs", 1))
    for name, value in (("timesteps", timesteps), ("n_envs", n_envs),
                        ("eval_episodes", eval_episodes), ("eval_freq", eval_freq)):  # fmt: skip
        if value < 1:
            raise ValueError(f"{name} must be >= 1, got {value}")
    out = Path(out)
    if (out / "model.zip").exists():
        raise FileExistsError(f"{out / 'model.zip'} exists; train into a new folder")
    out.mkdir(parents=True, exist_ok=True)
    kwargs = dict(env_kwargs or {})

    def make() -> Any:
        return make_rl_env(env_id, rl, **kwargs)

    venv = make_vec_env(make, n_envs=n_envs, seed=seed + TRAIN_SEED_OFFSET)
    eval_env = make_vec_env(make, n_envs=1, seed=seed + EVAL_SEED_OFFSET)
    normalize = bool(entry.get("normalize", False))
    if normalize:
        keys = ["state"] if rl.costmap_image else None  # images are not normalised
        venv = VecNormalize(venv, norm_obs_keys=keys)
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False, norm_obs_keys=keys)
    params = {k: v for k, v in entry.items() if k not in _NOT_ALGORITHM}
    noise = _action_noise(entry, venv.action_space.shape[0])
    if noise is not None:
        params["action_noise"] = noise
    import importlib.util

    has_tb = importlib.util.find_spec("tensorboard") is not None
    tensorboard = str(out / "tb") if has_tb else None
    try:
        model = algorithm_class(algo)(entry["policy"], venv, seed=seed, verbose=0, device="cpu",
                                      tensorboard_log=tensorboard, **params)  # fmt: skip
    except TypeError as exc:  # an entry the algorithm's constructor does not take
        venv.close()
        eval_env.close()
        raise ValueError(f"hyperparams: {algo} does not take {exc}") from None
    callback = EvalCallback(eval_env, n_eval_episodes=eval_episodes,
                            eval_freq=max(eval_freq // n_envs, 1), best_model_save_path=str(out),
                            log_path=str(out), deterministic=True, verbose=0)  # fmt: skip
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=callback, progress_bar=progress)
    wall = time.perf_counter() - start
    model.save(out / "model.zip")
    if normalize:
        venv.save(str(out / "vecnormalize.pkl"))
    from logmppi_gym.evaluation.provenance import code_version

    (out / METADATA).write_text(json.dumps({
        "env_id": env_id, "env_kwargs": kwargs, "algo": algo, "rl": rl.to_dict(),
        "timesteps": timesteps, "n_envs": n_envs, "seed": seed, "wall_s": wall,
        "steps_per_s": timesteps / wall, "hyperparameters": entry, "code": code_version(),
    }, indent=2, default=str) + "\n")  # fmt: skip
    venv.close()
    eval_env.close()
    return out
