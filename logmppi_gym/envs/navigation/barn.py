"""BARN-v0: the BARN challenge's 300 static Jackal worlds, with the challenge's task and score."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from logmppi_gym.checks import is_int
from logmppi_gym.envs.navigation.barn_worlds import (
    CYLINDER_RADIUS,
    GOAL,
    GRID_ORIGIN,
    GRID_SHAPE,
    GRID_SPACING,
    NUM_WORLDS,
    START,
    BarnRecord,
    barn_record,
)
from logmppi_gym.envs.navigation.env import CostmapConfig, Mission, NavigationEnv, RewardConfig
from logmppi_gym.envs.navigation.lidar import LidarConfig
from logmppi_gym.envs.navigation.problem import NavigationCost
from logmppi_gym.envs.navigation.worlds import World
from logmppi_gym.models.unicycle import JACKAL, DiffDriveParams

# test.sh: the challenge's protocol worlds 0, 6, ..., 294; the other 250 are ours to tune on.
TEST_WORLDS = tuple(range(0, NUM_WORLDS, 6))
TRAIN_WORLDS = tuple(i for i in range(NUM_WORLDS) if i % 6 != 0)
SPLITS = {"test": TEST_WORLDS, "train": TRAIN_WORLDS}
# run.py: success within 1 m of the goal; the clock starts once the robot is 0.1 m from the start
# and stops the run after 100 s; the optimal time is the reference path at 2 m/s.
SUCCESS_RADIUS = 1.0
MOTION_START = 0.1
TIME_LIMIT = 100.0
OPTIMAL_SPEED = 2.0
# The score's clip of the time taken, in optimal times: run.py's today, and the one of the
# 2022-2023 challenge results (run.py until 2024).
SCORE_CLIP = (2.0, 8.0)
SCORE_CLIP_2022 = (4.0, 8.0)
# The Jackal's Hokuyo UST-10 in the challenge's setup (jackal_description's
# hokuyo_ust10.urdf.xacro): 720 samples over +-2.35619 rad, 0.1-30 m, Gaussian noise 0.001 m,
# 50 Hz (a scan every 50 Hz control step).
UST10 = LidarConfig(beams=720, fov=2 * 2.35619, min_range=0.1, range_noise_std=0.001)
# The area of the obstacle grid [m]: 30 columns by 64 rows of 0.15 m cells.
GRID_BOUNDS = (
    GRID_ORIGIN[0] - (GRID_SHAPE[1] - 0.5) * GRID_SPACING,
    GRID_ORIGIN[1] - GRID_SPACING / 2,
    GRID_ORIGIN[0] + GRID_SPACING / 2,
    GRID_ORIGIN[1] + (GRID_SHAPE[0] - 0.5) * GRID_SPACING,
)


def barn_score(
    success: bool, actual_time: float, optimal_time: float, clip: tuple[float, float] = SCORE_CLIP
) -> float:
    """The challenge's navigation metric: ``success * OT / clip(AT, lo OT, hi OT)`` with the
    actual time ``AT`` [s], the optimal time ``OT`` [s] and ``clip = (lo, hi)`` (run.py's
    ``(2, 8)``; ``(4, 8)`` for the 2022-2023 results). 0 for a failed run; at most ``1 / lo``."""
    if not optimal_time > 0:
        raise ValueError(f"optimal_time must be > 0 s, got {optimal_time}")
    lo, hi = clip
    if not 0 < lo <= hi:
        raise ValueError(f"clip must be (lo, hi) with 0 < lo <= hi, got {clip}")
    if not success:
        return 0.0
    return float(optimal_time / np.clip(actual_time, lo * optimal_time, hi * optimal_time))


def optimal_time(record: BarnRecord) -> float:
    """run.py's optimal time of a world [s]: its reference path (start and goal added) at
    2 m/s."""
    return record.reference_length() / OPTIMAL_SPEED


def barn_world(record: BarnRecord) -> World:
    """A BARN world as discs: every cylinder of radius 0.075 m, the file's and those it
    leaves out."""
    centers = record.cylinders()
    meta = {"barn_world": record.index, "reference_length": record.reference_length(),
            "optimal_time_s": optimal_time(record)}  # fmt: skip
    return World(centers, np.full(len(centers), CYLINDER_RADIUS), GRID_BOUNDS, meta)


def _world_ids(worlds: str | Sequence[int]) -> tuple[int, ...]:
    if isinstance(worlds, str):
        if worlds not in SPLITS:
            raise ValueError(f"worlds must be one of {sorted(SPLITS)} or a list of world "
                             f"indices in 0-{NUM_WORLDS - 1}, got {worlds!r}")  # fmt: skip
        return SPLITS[worlds]
    ids = tuple(worlds)
    if not ids:
        raise ValueError("worlds must hold at least one world index")
    for i in ids:
        if not (is_int(i) and 0 <= i < NUM_WORLDS):
            raise ValueError(f"worlds must be indices in 0-{NUM_WORLDS - 1}, got {i!r}")
    return tuple(int(i) for i in ids)


class BarnEnv(NavigationEnv):
    """
    ## Description
    A Clearpath Jackal drives 10 m through one of the 300 static worlds of the BARN challenge
    (Benchmark for Autonomous Robot Navigation; Perille et al., 2020; the ICRA BARN challenge's
    ``Daffan/the-barn-challenge``): unit cylinders of radius 0.075 m on a 0.15 m grid of 30 x 64
    cells, walled on three sides, the start inside, the goal 3.5 m past the open side. The
    robot sees the cylinders through a lidar like the challenge's Hokuyo UST-10, which builds a
    rolling costmap as ROS costmap_2d does; ``costmap="known"`` gives it the map instead. The
    task, the time limit and the score are the challenge's ``run.py``'s.
    ``world=i`` (0-299) fixes the world; ``worlds="test"`` (the challenge's protocol worlds 0,
    6, ..., 294), ``"train"`` (the other 250) or a list of indices draws one at every reset from
    ``np_random``. ``reset(seed=s)`` seeds that draw and the lidar's noise.

    ## Action Space
    ``Box([-v_des, -1.5], [v_des, 1.5], (2,), float32)``:

    | Num | Action            | Min            | Max   | Unit  |
    |-----|-------------------|----------------|-------|-------|
    | 0   | linear speed v    | -v_des         | v_des | m/s   |
    | 1   | angular speed w   | -1.5           | 1.5   | rad/s |

    Saturated at the box (``info["action_saturated"]``); a non-finite action raises.

    ## Observation Space
    ``Dict``:

    | Key                | Shape, dtype        | Meaning                                      |
    |--------------------|---------------------|----------------------------------------------|
    | pose               | (3,) float32        | x, y [m], heading [rad] wrapped to [-pi, pi) |
    | velocity           | (2,) float32        | last applied v [m/s], w [rad/s]              |
    | goal               | (3,) float32        | the goal (-2.25, 13) [m], heading 1.57 rad   |
    | costmap            | (1, 240, 240) uint8 | rolling lidar costmap, 12 m x 12 m           |
    | costmap_origin     | (2,) float32        | world position of the window's (0, 0) corner |
    | costmap_resolution | (1,) float32        | cell side [m], 0.05                          |
    | scan               | (720,) float32      | lidar ranges [m], 8 where nothing was hit    |

    Costmap values are costmap_2d's: 0 free, 1-252 inflated, 253 inscribed, 254 lethal, 255
    unknown (not yet seen); the costmap's settings are the other navigation envs' (returns
    marked within 8 m, cleared to 6 m, inflation radius 0.23 m). The lidar: 720 beams over
    270 deg centred on the heading, 0.1-8 m, Gaussian range noise of 0.001 m (the UST-10's
    in the challenge's Jackal model; it reads to 30 m, the costmap takes 8), a scan every step,
    from the robot's centre (the challenge mounts it 0.065 m behind). ``costmap="known"``: the
    known map's window, ``2 (5 v_des + 1)`` m wide (no ``scan`` key).

    ## Dynamics
    Unicycle, explicit Euler at dt = 0.02 s.

    ## Rewards
    ``progress (d_prev - d) + 10 [goal reached] - 50 [collision] - 0.01`` per step, ``d`` the
    distance to the goal [m]; the terms are in ``info["reward_terms"]``.

    ## Starting State
    Pose (-2.25, 3, 1.57) (run.py's), at rest, facing the goal at (-2.25, 13). The world: the
    cylinders of its Gazebo file and those the file leaves out (a cell whose 8 neighbours
    are all cylinders), as shipped with the package
    (:mod:`~logmppi_gym.envs.navigation.barn_worlds`).

    ## Episode End
    Terminated on a collision (the robot's 0.22 m disc, the footprint of the other navigation
    envs, touches a cylinder; the Jackal's Gazebo body, chassis and wheels, is 0.46 m x
    0.42 m) or within 1 m of the goal (``info["is_success"]``). Truncated (a timeout) 100 s
    after the robot first stands 0.1 m from its start, as run.py's clock runs (100 s after the
    reset if it never does), or, with ``stall_timeout``, once it has moved less than
    ``stall_distance`` in that many seconds (``info["stalled"]``).
    At the episode's end ``info`` holds the challenge's score, ``barn_score = success * OT /
    clip(AT, 2 OT, 8 OT)``, and ``barn_score_2022`` with the clip ``(4 OT, 8 OT)`` of the
    2022-2023 results, from ``barn_time_s`` (AT, the time on run.py's clock) and
    ``barn_optimal_time_s`` (OT, the reference path with start and goal at 2 m/s); also in
    ``info["task_metrics"]``. ``info["barn_world"]`` is the world's index at every step.

    ## Arguments
    ``gym.make("logmppi_gym/BARN-v0", world=None, worlds=None, v_des=1.0, costmap="lidar",
    costmap_config=None, lidar=None, time_limit=100.0, stall_timeout=None, render_mode=None,
    cost=None, ...)``: ``world`` and ``worlds`` as above (neither: world 0; not both);
    ``v_des`` [m/s] 1 by default: the score is full at twice the optimal time, 1 m/s along the
    reference path; ``lidar`` replaces the UST-10's settings, ``cost`` the controller's
    ``NavigationCost``.
    """

    default_lidar = UST10

    def __init__(
        self,
        world: int | None = None,
        worlds: str | Sequence[int] | None = None,
        v_des: float = 1.0,
        costmap: str = "lidar",
        costmap_config: CostmapConfig | Mapping[str, Any] | None = None,
        lidar: LidarConfig | None = None,
        time_limit: float = TIME_LIMIT,
        robot: DiffDriveParams = JACKAL,
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        cost: NavigationCost | Mapping[str, Any] | None = None,
        stall_timeout: float | None = None,
        stall_distance: float = 0.25,
    ) -> None:
        if world is not None and worlds is not None:
            raise ValueError(f"give world (one fixed world) or worlds (one drawn per reset), "
                             f"not both: world={world!r}, worlds={worlds!r}")  # fmt: skip
        if world is not None and not (is_int(world) and 0 <= world < NUM_WORLDS):
            raise ValueError(f"world must be an integer in 0-{NUM_WORLDS - 1}, got {world!r}")
        self.world_ids = _world_ids(worlds) if worlds is not None else (int(world or 0),)
        self.fixed_world = worlds is None
        mission = Mission(goals=((GOAL[0], GOAL[1], START[2]),), start=START,
                          position_tolerance=SUCCESS_RADIUS)  # fmt: skip
        super().__init__(
            v_des=v_des, mission=mission, robot=robot, costmap=costmap,
            costmap_config=costmap_config, lidar=lidar, reward=reward, time_limit=time_limit,
            render_mode=render_mode, cost=cost, stall_timeout=stall_timeout,
            stall_distance=stall_distance,
        )  # fmt: skip
        self.world_index = self.world_ids[0]
        self._worlds: dict[int, World] = {}
        self.motion_step: int | None = None

    def _make_world(self) -> World:
        if not self.fixed_world:
            self.world_index = int(self.world_ids[self.np_random.integers(len(self.world_ids))])
        if self.world_index not in self._worlds:
            self._worlds[self.world_index] = barn_world(barn_record(self.world_index))
        return self._worlds[self.world_index]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self.motion_step = None
        return super().reset(seed=seed, options=options)

    def _time_is_up(self) -> bool:
        """run.py's clock: it starts at the first step the robot stands ``MOTION_START`` from
        its start and runs ``time_limit``; before that, the limit counts from the reset."""
        self._start_clock()
        return self._clock_steps() >= self.max_steps

    def _clock_steps(self) -> int:
        """Steps on run.py's clock: since the robot first stood ``MOTION_START`` from its
        start, or since the reset if it has not yet."""
        return self.steps - (0 if self.motion_step is None else self.motion_step)

    def _start_clock(self) -> None:
        if self.motion_step is None:
            x0, y0 = self.mission.start[:2]
            if math.hypot(self.pose[0] - x0, self.pose[1] - y0) >= MOTION_START:
                self.motion_step = self.steps

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = super().step(action)
        self._start_clock()  # a step that terminated did not ask _time_is_up
        if terminated or truncated:
            metrics = self.score(bool(info["is_success"]))
            info.update(metrics)
            info["task_metrics"] = metrics
        return obs, reward, terminated, truncated, info

    def score(self, success: bool) -> dict[str, float]:
        """The challenge's score of the episode so far, ended with ``success`` or not: both
        formulas and their inputs (the time on run.py's clock [s], the optimal time [s])."""
        actual = self._clock_steps() * self.robot.dt
        optimal = self.world.meta["optimal_time_s"]
        return {
            "barn_score": barn_score(success, actual, optimal, SCORE_CLIP),
            "barn_score_2022": barn_score(success, actual, optimal, SCORE_CLIP_2022),
            "barn_time_s": actual,
            "barn_optimal_time_s": optimal,
        }

    def _info(self, success: bool, parts: dict[str, float], collision: bool = False,
              stalled: bool = False) -> dict[str, Any]:  # fmt: skip
        return {**super()._info(success, parts, collision, stalled),
                "barn_world": self.world_index}  # fmt: skip

    def __repr__(self) -> str:
        chosen = (f"world={self.world_index}" if self.fixed_world
                  else f"worlds={len(self.world_ids)} drawn per reset")  # fmt: skip
        return f"BarnEnv({chosen}, v_des={self.v_des}, costmap={self.sensor.name!r})"


__all__ = [
    "SCORE_CLIP",
    "SCORE_CLIP_2022",
    "TEST_WORLDS",
    "TRAIN_WORLDS",
    "UST10",
    "BarnEnv",
    "barn_score",
    "barn_world",
    "optimal_time",
]
