"""IndoorNav-v0: the paper's indoor cluttered room (Table III), simulated, seen through a lidar."""

from __future__ import annotations

import math

import numpy as np

from logmppi_gym.checks import is_int
from logmppi_gym.envs.navigation.env import CostmapConfig, Mission, NavigationEnv, RewardConfig
from logmppi_gym.envs.navigation.lidar import VLP16_RANGE_NOISE, LidarConfig
from logmppi_gym.envs.navigation.problem import NavigationCost
from logmppi_gym.envs.navigation.worlds import IndoorRoomGenerator, World
from logmppi_gym.models.unicycle import JACKAL, DiffDriveParams

# Table III, Sec. V: G1 (0, 0, 0) -> G2 (7, 5.1, 45) -> G3 (5.5, 1.5, 0) -> G4 (0, 3, 45)
# -> G2 -> G1, in (m, m, deg), at 0.75 m/s with t_p = 8 s and a 120 x 120 costmap.
_G1 = (0.0, 0.0, 0.0)
_G2 = (7.0, 5.1, math.radians(45))
_G3 = (5.5, 1.5, 0.0)
_G4 = (0.0, 3.0, math.radians(45))
INDOOR_GOALS = (_G2, _G3, _G4, _G2, _G1)
INDOOR_V_DES = 0.75  # Sec. V
INDOOR_HORIZON_S = 8.0  # t_p, Sec. V
INDOOR_WINDOW = 6.0  # [m]: 120 x 120 cells at 0.05 m, Sec. V


class IndoorNavEnv(NavigationEnv):
    """
    ## Description
    The paper's indoor experiment (Mohamed, Yin, Liu, RA-L 2022, Sec. V, Table III) as a
    simulated room: a differential-drive robot drives G1 (0, 0, 0) -> G2 (7, 5.1, 45 deg) ->
    G3 (5.5, 1.5, 0) -> G4 (0, 3, 45 deg) -> G2 -> G1 among boxes with about 1.3 m of floor
    between neighbours in a 7 m x 5.5 m room, seeing them only through a 2D lidar and a
    6 m x 6 m rolling costmap. The paper's room was real and fixed: ``room_seed`` fixes the
    boxes, ``reset(seed=s)`` the sensor noise.

    ## Action Space
    ``Box([-0.75, -1.5], [0.75, 1.5], (2,), float32)``: v [m/s], w [rad/s], saturated at the box
    (``info["action_saturated"]``); a non-finite action raises.

    ## Observation Space
    ``Dict``:

    | Key                | Shape, dtype        | Meaning                                      |
    |--------------------|---------------------|----------------------------------------------|
    | pose               | (3,) float32        | x, y [m], heading [rad] wrapped to [-pi, pi) |
    | velocity           | (2,) float32        | last applied v [m/s], w [rad/s]              |
    | goal               | (3,) float32        | current goal x, y [m], heading [rad]         |
    | costmap            | (1, 120, 120) uint8 | rolling lidar costmap, 6 m x 6 m, 0.05 m     |
    | costmap_origin     | (2,) float32        | world position of the window's (0, 0) corner |
    | costmap_resolution | (1,) float32        | cell side [m], 0.05                          |
    | scan               | (1800,) float32     | lidar ranges [m], 8 where nothing was hit    |

    Costmap values, layers and lidar as ForestNav-v0 (costmap_2d's; 255 unknown until seen;
    0.008 m range noise).
    ``costmap="known"`` gives the known map's 120 x 120 window instead (no ``scan``).

    ## Dynamics
    Unicycle, explicit Euler at dt = 0.02 s.

    ## Rewards
    ``progress (d_prev - d) + 10 [goal reached] - 50 [collision] - 0.01`` per step.

    ## Starting State
    Pose (0, 0, 0), at rest. Boxes: square, sides uniform in [0.3, 0.5] m (our choice), yaw
    uniform, centres by Poisson-disk sampling in [0, 7] x [0, 5.5] with at least 0.9 m between
    the circles around any two (the paper's were "on average 1.3 m apart", read as the floor
    between them: the nearest neighbour's gap is 1.30 m on average over rooms 0-19, with 10
    boxes a room), none within 0.6 m (to a corner) of a goal. Walls 0.8 m outside that area, so
    that G2 on its edge is reachable.

    ## Episode End
    Terminated on a collision (the robot's 0.22 m disc touches a box or a wall) or when the
    last goal is reached (``info["is_success"]``); each goal counts within 0.3 m and 0.15 rad of
    its heading (the authors' check). Truncated after
    ``time_limit`` (150 s: the 39 m route at 0.55 m/s, the paper's mean speed, takes 71 s).

    ## Arguments
    ``gym.make("logmppi_gym/IndoorNav-v0", room_seed=0, v_des=0.75, costmap="lidar",
    lidar=None, time_limit=150.0, render_mode=None, cost=None, ...)``; ``room_seed=None`` draws
    a new room at every reset; ``cost`` is the controller's
    :class:`~logmppi_gym.envs.navigation.problem.NavigationCost`.
    """

    task_name = "navigation-indoor"

    # The authors' simulated scanner noise; reset(seed=s) seeds it.
    default_lidar = LidarConfig(range_noise_std=VLP16_RANGE_NOISE)

    def __init__(
        self,
        room_seed: int | None = 0,
        v_des: float = INDOOR_V_DES,
        costmap: str = "lidar",
        costmap_config: CostmapConfig | None = None,
        lidar: LidarConfig | None = None,
        time_limit: float = 150.0,
        robot: DiffDriveParams = JACKAL,
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        cost: NavigationCost | None = None,
    ) -> None:
        if room_seed is not None and not (is_int(room_seed) and room_seed >= 0):
            raise ValueError(f"room_seed must be an integer >= 0 or None, got {room_seed!r}")
        self.room_seed = room_seed
        clear = tuple((g[:2], 0.6) for g in (_G1, *INDOOR_GOALS))
        self.generator = IndoorRoomGenerator(keep_clear=clear)
        config = costmap_config or CostmapConfig(window=INDOOR_WINDOW, lookahead=INDOOR_HORIZON_S)
        super().__init__(
            v_des=v_des, mission=Mission(goals=INDOOR_GOALS, start=_G1, use_heading=True),
            robot=robot, costmap=costmap, costmap_config=config, lidar=lidar, reward=reward,
            time_limit=time_limit, render_mode=render_mode, cost=cost,
        )  # fmt: skip
        self._room: World | None = None

    def _make_world(self) -> World:
        if self.room_seed is None:
            return self.generator(self.np_random)
        if self._room is None:
            self._room = self.generator(np.random.default_rng(self.room_seed))
        return self._room

    def __repr__(self) -> str:
        return f"IndoorNavEnv(room_seed={self.room_seed}, costmap={self.sensor.name!r})"
