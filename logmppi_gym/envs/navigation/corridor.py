"""PedestrianCorridor-v0: the paper's Corridor #1, a corridor with walking people, seen through
the lidar."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from gymnasium import spaces

from logmppi_gym.checks import check_positive, is_int
from logmppi_gym.envs.navigation.env import CostmapConfig, Mission, NavigationEnv, RewardConfig
from logmppi_gym.envs.navigation.lidar import VLP16_RANGE_NOISE, LidarConfig
from logmppi_gym.envs.navigation.pedestrians import Crowd, SocialForceParams
from logmppi_gym.envs.navigation.problem import NavigationCost
from logmppi_gym.envs.navigation.worlds import World
from logmppi_gym.models.unicycle import JACKAL, DiffDriveParams

# Sec. IV-C, Corridor #1: 6 m x 20 m, 8 pedestrians at most 0.3 m/s, v_des = 1.5 m/s.
CORRIDOR_SIZE = (20.0, 6.0)
NUM_PEDESTRIANS = 8
PEDESTRIAN_MAX_SPEED = 0.3
WALL_THICKNESS = 0.1
# The robot starts 1 m from one end and drives to 1 m from the other; pedestrians turn back
# 2.5 m from the ends, so neither the start nor the goal is a turning point of theirs.
ROBOT_END_OFFSET = 1.0
LANE_END_OFFSET = 2.5
TRACK_SECONDS = 2.0


class PedestrianCorridorEnv(NavigationEnv):
    """
    ## Description
    The paper's Corridor #1 (Mohamed, Yin, Liu, RA-L 2022, Sec. IV-C): a differential-drive
    robot drives the length of a 20 m x 6 m corridor while pedestrians walk back and forth along
    it, each on a lane of its own. The robot sees walls and people only through its lidar and
    rolling costmap (no prediction of their motion), as in the paper. Pedestrians follow the
    social force model as PedSim simulates it (:mod:`~logmppi_gym.envs.navigation.pedestrians`)
    and, by default, avoid the robot as they avoid each other.

    ## Action Space
    ``Box([-1.5, -1.5], [1.5, 1.5], (2,), float32)``: v [m/s], w [rad/s], saturated at the box.

    ## Observation Space
    ``Dict`` as ForestNav-v0: ``pose``, ``velocity``, ``goal``, ``costmap`` ``(1, 240, 240)``
    uint8 (the lidar costmap; moving people appear where the beams hit them and are cleared once
    beams pass where they were), ``costmap_origin``, ``costmap_resolution``, ``scan``
    ``(1800,)`` float32. With ``costmap="known"`` the costmap shows the walls and every
    pedestrian's current disc (perfect perception, for comparison) and there is no ``scan``.
    With ``observe_pedestrians=True`` the observation also has ``pedestrians``
    ``(num_pedestrians, 4)`` float32: each one's position and velocity ``[x, y, vx, vy]``
    [m, m/s] in the world frame (perfect tracking, for learned policies; the paper's
    controller sees people only in the costmap).

    ## Dynamics
    Robot: unicycle, explicit Euler at dt = 0.02 s. Pedestrians: discs of radius 0.3 m, desired
    speeds uniform in [0.5, 1] x ``max_speed`` (0.15-0.3 m/s by default), capped at
    ``max_speed``; the crowd moves after the robot each step, then the lidar scans.

    ## Rewards
    ``progress (d_prev - d) + 10 [goal reached] - 50 [collision] - 0.01`` per step.

    ## Starting State
    Robot at (1, 3, 0), at rest; goal (19, 3). Pedestrians at random, at least 0.7 m apart
    (centres), 1.5 m from the robot and the goal, each walking toward one end of its lane
    (x = 2.5 or 17.5 m at its start height), then back.

    ## Episode End
    Terminated when the robot's 0.22 m disc touches a wall or a pedestrian
    (``info["collision"]``), or reaches the goal within 0.3 m (``info["is_success"]``).
    Truncated after ``time_limit`` (60 s). Every step ``info["nearest_pedestrian_m"]`` is the
    gap between the robot's disc and the nearest pedestrian's [m] and ``info["pedestrians"]``
    their ``(K, 4)`` positions and velocities [m, m/s].

    ## Arguments
    ``gym.make("logmppi_gym/PedestrianCorridor-v0", num_pedestrians=8, max_speed=0.3,
    corridor_size=(20, 6), pedestrians_see_robot=True, observe_pedestrians=False,
    costmap="lidar", lidar=None, time_limit=60.0, render_mode=None, cost=None, ...)``;
    ``reset(seed=s)`` draws the crowd (and seeds the sensor noise).
    """

    default_lidar = LidarConfig(range_noise_std=VLP16_RANGE_NOISE)

    def __init__(
        self,
        num_pedestrians: int = NUM_PEDESTRIANS,
        max_speed: float = PEDESTRIAN_MAX_SPEED,
        corridor_size: tuple[float, float] = CORRIDOR_SIZE,
        pedestrians_see_robot: bool = True,
        observe_pedestrians: bool = False,
        v_des: float = 1.5,
        costmap: str = "lidar",
        costmap_config: CostmapConfig | None = None,
        lidar: LidarConfig | None = None,
        time_limit: float = 60.0,
        social_force: SocialForceParams | None = None,
        robot: DiffDriveParams = JACKAL,
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        cost: NavigationCost | None = None,
    ) -> None:
        if not (is_int(num_pedestrians) and num_pedestrians >= 0):
            raise ValueError(f"num_pedestrians must be an integer >= 0, got {num_pedestrians!r}")
        check_positive("max_speed", max_speed, "m/s")
        length, width = (float(v) for v in corridor_size)
        if not (length > 2 * LANE_END_OFFSET + 1.0 and width > 1.5):
            raise ValueError(f"corridor_size must be (length > {2 * LANE_END_OFFSET + 1}, width > "
                             f"1.5) m, got {corridor_size}")  # fmt: skip
        for name, flag in (("pedestrians_see_robot", pedestrians_see_robot),
                           ("observe_pedestrians", observe_pedestrians)):  # fmt: skip
            if not isinstance(flag, bool):
                raise ValueError(f"{name} must be a bool, got {flag!r}")
        self.num_pedestrians = int(num_pedestrians)
        self.max_speed = float(max_speed)
        self.corridor_size = (length, width)
        self.pedestrians_see_robot = pedestrians_see_robot
        self.social_force = social_force or SocialForceParams()
        start = (ROBOT_END_OFFSET, width / 2, 0.0)
        goal = (length - ROBOT_END_OFFSET, width / 2, 0.0)
        super().__init__(
            v_des=v_des, mission=Mission(goals=(goal,), start=start), robot=robot,
            costmap=costmap, costmap_config=costmap_config, lidar=lidar, reward=reward,
            time_limit=time_limit, render_mode=render_mode, cost=cost,
        )  # fmt: skip
        self._check_capacity()
        self.crowd: Crowd | None = None
        self.observe_pedestrians = observe_pedestrians
        if observe_pedestrians:
            shape = (self.num_pedestrians, 4)
            self.observation_space = spaces.Dict({
                **self.observation_space.spaces,
                "pedestrians": spaces.Box(-np.inf, np.inf, shape, np.float32),
            })  # fmt: skip

    # -- the world ---------------------------------------------------------------------------
    @property
    def spacing(self) -> float:
        """Minimum distance between pedestrians' start centres [m]."""
        return 2 * self.social_force.radius + 0.1

    def _walkable(self) -> tuple[float, float, float, float]:
        length, width = self.corridor_size
        r = self.social_force.radius
        return (r, r, length - r, width - r)

    def _check_capacity(self) -> None:
        x0, y0, x1, y1 = self._walkable()
        x0, x1 = (
            max(x0, LANE_END_OFFSET - 1.0),
            min(x1, self.corridor_size[0] - LANE_END_OFFSET + 1),
        )
        # Random sequential packing of discs fills about half the plane at best: ask for no
        # more than a third of the area, so that placement always succeeds.
        capacity = int((x1 - x0) * (y1 - y0) / (math.pi * (self.spacing / 2) ** 2) / 3)
        if self.num_pedestrians > capacity:
            raise ValueError(
                f"num_pedestrians must be at most {capacity} in a {self.corridor_size[0]:g} m x "
                f"{self.corridor_size[1]:g} m corridor (pedestrians {self.spacing:g} m apart), "
                f"got {self.num_pedestrians}"
            )

    def _make_world(self) -> World:
        length, width = self.corridor_size
        t = WALL_THICKNESS / 2
        walls = np.array([
            [length / 2, -t, length / 2 + 2 * t, t, 0.0],
            [length / 2, width + t, length / 2 + 2 * t, t, 0.0],
            [-t, width / 2, t, width / 2 + 2 * t, 0.0],
            [length + t, width / 2, t, width / 2 + 2 * t, 0.0],
        ])  # fmt: skip
        self.crowd = self._make_crowd()
        self._tracks: deque = deque(maxlen=round(TRACK_SECONDS / self.robot.dt / 5) + 1)
        self._tracks.append(self.crowd.positions.copy())
        return World(np.zeros((0, 2)), np.zeros(0), (0.0, 0.0, length, width),
                     {"corridor_size": self.corridor_size}, boxes=walls)  # fmt: skip

    def _make_crowd(self) -> Crowd:
        rng = self.np_random
        length, _ = self.corridor_size
        x0, y0, x1, y1 = self._walkable()
        lo, hi = LANE_END_OFFSET - 1.0, length - LANE_END_OFFSET + 1.0
        keep_out = [self.mission.start[:2], self.mission.goals[0][:2]]
        points: list[tuple[float, float]] = []
        for _ in range(10_000 * max(self.num_pedestrians, 1)):
            if len(points) == self.num_pedestrians:
                break
            p = (float(rng.uniform(max(x0, lo), min(x1, hi))), float(rng.uniform(y0, y1)))
            if all(math.dist(p, q) >= self.spacing for q in points) and all(
                math.dist(p, q) >= 1.5 for q in keep_out
            ):
                points.append(p)
        if len(points) < self.num_pedestrians:  # _check_capacity leaves room: not expected
            raise RuntimeError(f"could not place {self.num_pedestrians} pedestrians")
        positions = np.array(points).reshape(-1, 2)
        ends = np.array([LANE_END_OFFSET, length - LANE_END_OFFSET])
        waypoints = np.stack(
            [np.column_stack([np.full(len(positions), e), positions[:, 1]]) for e in ends], axis=1
        )
        # Half of them walk toward the far end first: swap the order of their waypoints.
        flip = rng.random(len(positions)) < 0.5
        waypoints[flip] = waypoints[flip][:, ::-1]
        speeds = rng.uniform(0.5, 1.0, len(positions)) * self.max_speed
        return Crowd(positions, waypoints, speeds, self.max_speed, (0.0, 0.0, *self.corridor_size),
                     self.social_force)  # fmt: skip

    def moving_obstacles(self) -> tuple[np.ndarray, np.ndarray] | None:
        if self.crowd is None or self.crowd.size == 0:
            return None
        return self.crowd.positions, self.crowd.radii

    def _advance_world(self) -> None:
        if self.crowd is None:
            return
        robot = None
        if self.pedestrians_see_robot:
            x, y, th = self.pose
            v = self.velocity[0]
            robot = np.array([x, y, v * math.cos(th), v * math.sin(th)])
        self.crowd.step(self.robot.dt, robot)
        if self.steps % 5 == 0:
            self._tracks.append(self.crowd.positions.copy())

    # -- what the env reports ----------------------------------------------------------------
    def pedestrian_states(self) -> np.ndarray:
        """``(K, 4)`` positions and velocities ``[x, y, vx, vy]`` [m, m/s] of the pedestrians."""
        if self.crowd is None or self.crowd.size == 0:
            return np.zeros((0, 4))
        return np.hstack([self.crowd.positions, self.crowd.velocities])

    def _observation(self) -> dict[str, np.ndarray]:
        obs = super()._observation()
        if self.observe_pedestrians:
            obs["pedestrians"] = self.pedestrian_states().astype(np.float32)
        return obs

    def pedestrian_tracks(self) -> np.ndarray:
        """``(T, K, 2)`` recent pedestrian positions [m], every 5 steps over the last 2 s."""
        return np.array(self._tracks)

    def _info(
        self,
        success: bool,
        parts: dict[str, float],
        collision: bool = False,
        stalled: bool = False,
    ) -> dict:
        info = super()._info(success, parts, collision, stalled)
        if self.crowd is not None and self.crowd.size:
            gaps = (np.hypot(*(self.crowd.positions - self.pose[:2]).T) - self.crowd.radii
                    - self.robot.footprint_radius)  # fmt: skip
            info["nearest_pedestrian_m"] = float(gaps.min())
        else:
            info["nearest_pedestrian_m"] = math.inf
        info["pedestrians"] = self.pedestrian_states()
        return info

    def __repr__(self) -> str:
        return (f"PedestrianCorridorEnv(num_pedestrians={self.num_pedestrians}, "
                f"max_speed={self.max_speed}, costmap={self.sensor.name!r})")  # fmt: skip


__all__ = ["PedestrianCorridorEnv"]
