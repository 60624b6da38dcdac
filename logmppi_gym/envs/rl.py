"""Learning observations and [-1, 1] actions for RL policies on every env id.

The observation an RL policy sees is a pure function of the env's own observation
(:func:`rl_observation`), so that the training wrapper (:class:`RLWrapper`) and an agent acting
on the plain env (:class:`~logmppi_gym.agents.sb3.SB3Agent`) compute the very same thing.

Cartpole (``"cartpole-swingup"``): ``[x, x_dot, sin theta, cos theta, theta_dot]`` float32
([m, m/s, -, -, rad/s]): the angle as sine and cosine, so that a turn of the pole is not a jump.

Navigation (every other task): float32 ``[g_x, g_y, |g|, v, w, r_1 .. r_K]``: the current goal in
the robot's frame [m] (x ahead, y to the left) and its distance, the last applied velocity
[m/s, rad/s], and ``K = beams`` ranges over the full circle, counter-clockwise from straight
ahead, as fractions of ``max_range``: each is how far the robot's centre can go along that
bearing before it meets a cell at or above ``hit_cost`` (253: inscribed or lethal) in the
observed costmap, cast by marching through the grid. The same rule serves the known map and the
lidar-built costmap (what the robot has seen; unknown cells are free, as for the controller).
With ``costmap_image=True`` the observation is a ``Dict`` of that vector (``"state"``) and the
costmap window resampled to ``image_size`` x ``image_size`` (``"costmap"``, ``(1, S, S)`` uint8,
costmap_2d values), for a CNN policy (SB3's ``MultiInputPolicy``). Where the env reports
pedestrians in its observation (PedestrianCorridor-v0 with ``observe_pedestrians=True``), the
vector ends with the ``pedestrians`` nearest ones, nearest first, 5 numbers each: position
relative to the robot in its frame as fractions of ``max_range``, velocity in the robot's frame
[m/s], and 1 (0 for an empty slot, all five then 0).

Actions: the policy acts in ``[-1, 1]`` per channel, mapped linearly onto the env's action box.
Rewards are the env's own, documented with each env; ``success_bonus > 0`` is the one shaped
variant: that much is added on every step whose ``info["is_success"]`` is true (the cartpole's
tolerance holds, a navigation goal is reached), with the env's own reward in
``info["env_reward"]``. Only training sees the bonus: ``evaluate`` and ``compare`` run the plain
env and report its reward.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numba
import numpy as np
from gymnasium import spaces

from logmppi_gym.checks import check_positive, is_int
from logmppi_gym.numba_cache import follow_sources

CARTPOLE_TASK = "cartpole-swingup"


@dataclass(frozen=True)
class RLConfig:
    """What a navigation policy observes (the cartpole's observation has no settings), and the
    shaped reward's bonus.

    Attributes:
        beams: ranges over the full circle.
        max_range: the farthest a range reaches [m] (8 m, the costmap's obstacle range).
        hit_cost: costmap values at or above this stop a range (253: inscribed and lethal
            cells, where the robot's centre cannot go); 255 (unknown) never does.
        costmap_image: add the resampled costmap window for a CNN policy.
        image_size: its side [cells].
        success_bonus: added to the reward on every step with ``info["is_success"]`` (0: the
            env's reward unchanged).
        pedestrians: how many of the nearest pedestrians a navigation policy observes, where
            the env's observation has them.
    """

    beams: int = 64
    max_range: float = 8.0
    hit_cost: int = 253
    costmap_image: bool = False
    image_size: int = 64
    success_bonus: float = 0.0
    pedestrians: int = 4

    def __post_init__(self) -> None:
        if not is_int(self.pedestrians) or self.pedestrians < 0:
            raise ValueError(f"pedestrians must be an integer >= 0, got {self.pedestrians!r}")
        for name in ("beams", "image_size"):
            value = getattr(self, name)
            if not is_int(value) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        check_positive("max_range", self.max_range, "m")
        if not is_int(self.hit_cost) or not 1 <= self.hit_cost <= 254:
            raise ValueError(f"hit_cost must be an integer in [1, 254], got {self.hit_cost!r}")
        if not isinstance(self.costmap_image, bool):
            raise ValueError(f"costmap_image must be a bool, got {self.costmap_image!r}")
        bonus = self.success_bonus
        if isinstance(bonus, bool) or not isinstance(bonus, (int, float)) or not bonus >= 0:
            raise ValueError(f"success_bonus must be a number >= 0, got {bonus!r}")
        if not math.isfinite(bonus):
            raise ValueError(f"success_bonus must be finite, got {bonus!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


# How rl-zoo3's `env_wrapper` setting names our wrapper.
WRAPPER_PATH = "logmppi_gym.envs.rl.RLWrapper"


def config_from_zoo(env_wrapper: Any) -> RLConfig:
    """The :class:`RLWrapper` settings in an rl-zoo3 ``env_wrapper`` entry (a name, a
    ``{name: kwargs}`` mapping, or a list of them); ``ValueError`` when it does not use it."""
    wrappers = env_wrapper if isinstance(env_wrapper, list) else [env_wrapper]
    for w in wrappers:
        if isinstance(w, dict) and WRAPPER_PATH in w:
            return RLConfig(**(w[WRAPPER_PATH] or {}))
        if w == WRAPPER_PATH:
            return RLConfig()
    raise ValueError(f"env_wrapper must use {WRAPPER_PATH}, got {env_wrapper!r}")


def to_env_action(action: Any, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """A policy action in ``[-1, 1]`` per channel, mapped linearly onto ``[low, high]``
    (float64)."""
    a = np.asarray(action, dtype=np.float64).reshape(np.shape(low))
    return low + 0.5 * (a + 1.0) * (high - low)


def task_of(env: gym.Env) -> str:
    """The env's task name (its controller presets' key): ``"cartpole-swingup"``,
    ``"navigation"``, ..."""
    u = env.unwrapped
    name = getattr(u, "task_name", None)
    if name is None:
        problem = getattr(u, "planning_problem", None)
        name = problem().name if problem is not None else None
    if name is None:
        raise ValueError(f"env {u!r} has no task_name or planning_problem(); no RL observation")
    return str(name)


def observation_space(
    task: str, config: RLConfig, env_space: spaces.Space | None = None
) -> spaces.Space:
    """The RL observation space of ``task`` for an env observing ``env_space`` (which says
    whether pedestrians are part of it)."""
    if task == CARTPOLE_TASK:
        return spaces.Box(-np.inf, np.inf, (5,), np.float32)
    sees_people = isinstance(env_space, spaces.Dict) and "pedestrians" in env_space.spaces
    size = 5 + config.beams + (5 * config.pedestrians if sees_people else 0)
    state = spaces.Box(-np.inf, np.inf, (size,), np.float32)
    if not config.costmap_image:
        return state
    s = config.image_size
    return spaces.Dict({"state": state, "costmap": spaces.Box(0, 255, (1, s, s), np.uint8)})


def rl_observation(obs: Any, task: str, config: RLConfig) -> Any:
    """The RL observation of one env observation ``obs`` of ``task`` (see the module)."""
    if task == CARTPOLE_TASK:
        x, x_dot, theta, theta_dot = np.asarray(obs, dtype=np.float64).reshape(4)
        return np.array([x, x_dot, math.sin(theta), math.cos(theta), theta_dot], np.float32)
    x, y, th = (float(v) for v in np.asarray(obs["pose"]).reshape(3))
    gx, gy = (float(v) for v in np.asarray(obs["goal"]).reshape(3)[:2])
    c, s = math.cos(th), math.sin(th)
    dx, dy = gx - x, gy - y
    data = np.asarray(obs["costmap"]).reshape(np.shape(obs["costmap"])[-2:])
    origin = np.asarray(obs["costmap_origin"], dtype=np.float64).reshape(2)
    res = float(np.asarray(obs["costmap_resolution"]).reshape(-1)[0])
    ranges = np.empty(config.beams, np.float64)
    _cast_ranges(np.ascontiguousarray(data, dtype=np.uint8), origin[0], origin[1], res, x, y,
                 th, config.max_range, config.hit_cost, ranges)  # fmt: skip
    v, w = (float(a) for a in np.asarray(obs["velocity"]).reshape(2))
    head = [c * dx + s * dy, -s * dx + c * dy, math.hypot(dx, dy), v, w]
    parts = [head, ranges / config.max_range]
    if "pedestrians" in obs:
        parts.append(_nearest_pedestrians(obs["pedestrians"], x, y, c, s, config))
    state = np.concatenate(parts).astype(np.float32)
    if not config.costmap_image:
        return state
    return {"state": state, "costmap": _resample(data, config.image_size)[None]}


def _nearest_pedestrians(people: Any, x: float, y: float, c: float, s: float,
                         config: RLConfig) -> np.ndarray:  # fmt: skip
    """``(5 P,)``: the ``P = config.pedestrians`` nearest of ``people`` ``(K, 4)`` (world
    ``[x, y, vx, vy]``) seen from the robot at ``(x, y)`` heading ``(cos, sin) = (c, s)``."""
    out = np.zeros((config.pedestrians, 5))
    people = np.asarray(people, dtype=np.float64).reshape(-1, 4)
    rel = people[:, :2] - (x, y)
    order = np.argsort(np.hypot(rel[:, 0], rel[:, 1]), kind="stable")[: config.pedestrians]
    for slot, k in enumerate(order):
        (px, py), (vx, vy) = rel[k], people[k, 2:]
        out[slot] = ((c * px + s * py) / config.max_range, (-s * px + c * py) / config.max_range,
                     c * vx + s * vy, -s * vx + c * vy, 1.0)  # fmt: skip
    return out.reshape(-1)


@numba.njit(cache=True)
def _cast_ranges(data, ox, oy, res, x, y, th, max_range, hit_cost, out):  # pragma: no cover
    """For each of ``len(out)`` bearings, the distance [m] from ``(x, y)`` to the first cell of
    ``data`` at or above ``hit_cost`` (not 255), in steps of half a cell, at most
    ``max_range``; cells off the grid are free."""
    h, w = data.shape
    step = 0.5 * res
    n = out.shape[0]
    for k in range(n):
        a = th + 2.0 * math.pi * k / n
        ca, sa = math.cos(a), math.sin(a)
        r = 0.0
        hit = max_range
        while r <= max_range:
            col = math.floor((x + r * ca - ox) / res)
            row = math.floor((y + r * sa - oy) / res)
            if 0 <= row < h and 0 <= col < w:
                v = data[row, col]
                if v >= hit_cost and v != 255:
                    hit = r
                    break
            r += step
        out[k] = hit


def _resample(data: np.ndarray, size: int) -> np.ndarray:
    """``data`` ``(H, W)`` at ``size`` x ``size`` by taking each output cell's maximum input
    cell (obstacles are never lost by shrinking), as uint8."""
    h, w = data.shape
    rows = np.linspace(0, h, size + 1).astype(int)
    cols = np.linspace(0, w, size + 1).astype(int)
    out = np.empty((size, size), np.uint8)
    for i in range(size):
        band = data[rows[i] : max(rows[i + 1], rows[i] + 1)]
        out[i] = np.maximum.reduceat(band.max(axis=0), np.minimum(cols[:-1], w - 1))
    return out


class RLWrapper(gym.Wrapper):
    """An env as an RL policy sees it: :func:`rl_observation` observations and actions in
    ``[-1, 1]`` mapped onto the env's box (which saturates what lies outside it).

    Args:
        env: a logmppi_gym env (or a wrapper of one).
        beams, max_range, hit_cost, costmap_image, image_size, success_bonus, pedestrians:
            :class:`RLConfig` fields (plain keyword arguments, as rl-zoo3's ``env_wrapper``
            passes them).
    """

    def __init__(self, env: gym.Env, **config: Any) -> None:
        super().__init__(env)
        self.config = RLConfig(**config)
        self.task = task_of(env)
        self.observation_space = observation_space(self.task, self.config, env.observation_space)
        box = env.action_space
        if not isinstance(box, spaces.Box):
            raise ValueError(f"RLWrapper needs a Box action space, got {box}")
        self._low = box.low.astype(np.float64)
        self._high = box.high.astype(np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, box.shape, np.float32)

    def to_env_action(self, action: Any) -> np.ndarray:
        """A policy action in ``[-1, 1]`` as the env's action (physical units)."""
        a = to_env_action(action, self._low, self._high)
        return a.astype(self.env.action_space.dtype)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return rl_observation(obs, self.task, self.config), info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(self.to_env_action(action))
        if self.config.success_bonus:
            info = {**info, "env_reward": reward}
            reward = float(reward) + self.config.success_bonus * bool(info.get("is_success"))
        return rl_observation(obs, self.task, self.config), reward, terminated, truncated, info


def make_rl_env(env_id: str, rl: RLConfig | None = None, **kwargs: Any) -> RLWrapper:
    """``gym.make(env_id, **kwargs)`` wrapped for RL (:class:`RLWrapper`)."""
    import logmppi_gym  # noqa: F401  (registers the ids)

    return RLWrapper(gym.make(env_id, **kwargs), **(rl or RLConfig()).to_dict())


follow_sources(__name__)
