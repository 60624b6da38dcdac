"""The Agent protocol: one act interface for controllers and RL policies.

``act(obs)`` drives one env. ``predict`` has Stable-Baselines3's signature and batch semantics,
so ``stable_baselines3.common.evaluation.evaluate_policy(agent, env)`` works with any agent.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np
from gymnasium import spaces


@runtime_checkable
class Agent(Protocol):
    """Anything that acts in an env: an MPPI controller, an SB3 model wrapper, ..."""

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode; ``seed`` fixes the agent's own randomness."""

    def act(self, obs: Any) -> np.ndarray:
        """The action for one (unbatched) observation, in the env's action space."""

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict``: a single or batched observation -> ``(actions, state)``.
        ``deterministic`` picks a policy's mode instead of a sample (SB3's default, False);
        agents without such a mode document what it does."""


def describe(observation: Any) -> str:
    """A short account of an observation's structure (keys and shapes), for error messages."""
    if isinstance(observation, dict):
        parts = ", ".join(f"{k}: {np.shape(v)}" for k, v in observation.items())
        return f"a dict {{{parts}}}"
    return f"an array of shape {np.shape(observation)}"


def check_observation(
    observation: Any, space: spaces.Space, owner: str | Callable[[], str]
) -> None:
    """``ValueError`` naming ``owner`` (the agent and its env, or a function that says it, called
    only for the message) and what arrived, when ``observation`` does not have the keys and
    shapes of ``space`` (an observation from another env)."""
    if isinstance(space, spaces.Dict):
        ok = isinstance(observation, dict) and all(
            k in observation and np.shape(observation[k]) == s.shape
            for k, s in space.spaces.items()
        )
    else:
        ok = not isinstance(observation, dict) and np.shape(observation) == space.shape
    if not ok:
        owner = owner() if callable(owner) else owner
        raise ValueError(
            f"{owner} expects observations of {space}, got {describe(observation)}: an "
            f"observation from another env? Make the agent for the env it acts in"
        )


def batch_size(observation: Any, space: spaces.Space) -> int | None:
    """``None`` for a single observation of ``space``, else the leading batch dimension."""
    if isinstance(space, spaces.Dict):
        key = next(iter(space.spaces))
        return batch_size(observation[key], space.spaces[key])
    shape = space.shape
    arr = np.asarray(observation)
    if shape is None:
        raise TypeError(f"cannot tell batching for observation space {space}")
    if arr.shape == tuple(shape):
        return None
    if arr.ndim == len(shape) + 1 and arr.shape[1:] == tuple(shape):
        return arr.shape[0]
    raise ValueError(
        f"observation of shape {arr.shape} matches neither the space's {tuple(shape)} nor a batch "
        f"of it"
    )


def select(observation: Any, index: int) -> Any:
    """The ``index``-th observation of a batch (dict observations included)."""
    if isinstance(observation, dict):
        return {key: value[index] for key, value in observation.items()}
    return np.asarray(observation)[index]


class BatchedAgent:
    """Base for agents that keep per-env memory (an MPPI warm start).

    Subclasses implement ``act`` for one env and ``_get_memory`` / ``_set_memory`` /
    ``_reset_memory``; this class maps SB3's batched ``predict`` onto them, keeping one memory
    per env index and resetting it where ``episode_start`` is true (``_reset_memory`` forgets
    the episode, e.g. the warm start, after the env's memory was set). A batch of a size other
    than the last call's starts new episodes in every lane, all from the same memory (the
    first batch too).
    """

    observation_space: spaces.Space
    action_space: spaces.Space

    def __init__(self) -> None:
        self._memories: list[Any] = []

    def _get_memory(self) -> Any:
        raise NotImplementedError

    def _set_memory(self, memory: Any) -> None:
        raise NotImplementedError

    def _reset_memory(self) -> None:
        raise NotImplementedError

    def act(self, obs: Any) -> np.ndarray:
        raise NotImplementedError

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """SB3-compatible, with SB3's default ``deterministic=False``. MPPI has no deterministic
        mode: its action is the weighted mean of random rollouts, so the flag has no effect
        (seed the agent, ``reset(seed=...)``, for repeatable actions). ``state`` is passed
        through."""
        n = batch_size(observation, self.observation_space)
        if n is None:
            if episode_start is not None and bool(np.asarray(episode_start).reshape(-1)[0]):
                self._reset_memory()
            return self.act(observation), state
        starts = (
            np.zeros(n, dtype=bool)
            if episode_start is None
            else np.asarray(episode_start, dtype=bool).reshape(n)
        )
        if len(self._memories) != n:
            # A batch of another size is a new set of episodes: every lane starts one, drawing
            # on from where the noise source stands.
            self._memories = [self._get_memory() for _ in range(n)]
            starts = np.ones(n, dtype=bool)
        actions = []
        for i in range(n):
            self._set_memory(self._memories[i])
            if starts[i]:
                self._reset_memory()
            actions.append(self.act(select(observation, i)))
            self._memories[i] = self._get_memory()
        return np.stack(actions), state
