"""ClutteredNav-v0: the known-map cluttered worlds of the paper's Table I."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from logmppi_gym.checks import check_non_negative
from logmppi_gym.envs.navigation.env import CostmapConfig, Mission, NavigationEnv, RewardConfig
from logmppi_gym.envs.navigation.lidar import LidarConfig
from logmppi_gym.envs.navigation.problem import NavigationCost
from logmppi_gym.envs.navigation.worlds import PoissonForestGenerator, World
from logmppi_gym.models.unicycle import JACKAL, DiffDriveParams


class ClutteredNavEnv(NavigationEnv):
    """
    ## Description
    A differential-drive robot (the paper's Jackal) drives from (0, 0, 0) to (50, 50) through a
    50 m x 50 m world of round obstacles placed by Poisson-disk sampling, with the map known
    (Mohamed, Yin, Liu, RA-L 2022, Sec. IV-B, Table I). ``reset(seed=s)`` draws the world.

    ## Action Space
    ``Box([-v_des, -1.5], [v_des, 1.5], (2,), float32)``:

    | Num | Action            | Min            | Max   | Unit  |
    |-----|-------------------|----------------|-------|-------|
    | 0   | linear speed v    | -v_des         | v_des | m/s   |
    | 1   | angular speed w   | -1.5           | 1.5   | rad/s |

    Reverse is allowed, as in the authors' controller, which clamps v to [-v_max, v_max]
    (``DiffDriveParams(allow_reverse=False)`` makes the bound 0). An action outside the box is
    saturated at the box, as an actuator would (``info["action_saturated"]`` says when; the
    applied velocity is ``obs["velocity"]``); a non-finite action raises ``ValueError``.

    ## Observation Space
    ``Dict``:

    | Key                | Shape, dtype    | Meaning                                        |
    |--------------------|-----------------|------------------------------------------------|
    | pose               | (3,) float32    | x, y [m], heading [rad] wrapped to [-pi, pi)   |
    | velocity           | (2,) float32    | last applied v [m/s], w [rad/s]                |
    | goal               | (3,) float32    | current goal x, y [m], heading [rad]           |
    | costmap            | (1, H, W) uint8 | robot-centred window of the known map          |
    | costmap_origin     | (2,) float32    | world position of the window's (0, 0) corner   |
    | costmap_resolution | (1,) float32    | cell side [m], 0.05                            |

    Costmap values are costmap_2d's: 0 free, 1-252 inflated, 253 inscribed, 254 lethal (and 255
    unknown with ``costmap="lidar"``).
    Rows of the costmap grow with y, columns with x. The window (``H = W = 2 (5 v_des + 1) /
    0.05`` cells: 340 at v_des = 1.5) covers every obstacle a 5 s horizon at v_des can reach; it
    is snapped to the global grid. Inflation follows costmap_2d's InflationLayer: 254 inside
    obstacles, 253 within 0.22 m (the footprint's inscribed radius), ``252 exp(-10 (d - 0.22))``
    for cells up to ``ceil(0.23 / 0.05) = 5`` cells (0.25 m) from an obstacle cell, as its
    wavefront reaches them.

    ## Dynamics
    Unicycle, explicit Euler at dt = 0.02 s: ``x += dt v cos th, y += dt v sin th, th += dt w``.

    ## Rewards
    ``progress (d_prev - d) + 10 [goal reached] - 50 [collision] - 0.01`` per step, ``d`` the
    distance to the current goal [m]; the terms are in ``info["reward_terms"]``.

    ## Starting State
    Pose (0, 0, 0), at rest. Obstacles: centres at least ``obstacle_spacing`` apart (1.5, 2 or
    3 m; default 2), discs of radius 0.25 m (our choice, the paper gives none) or, with
    ``obstacle_model="cell"``, single 0.05 m cells as the authors' controller saw them
    (:class:`~logmppi_gym.envs.navigation.worlds.PoissonForestGenerator`); none within
    ``start_clear_radius`` (1 m) of the start or 1 m of the goal, measured to the obstacle's
    edge.

    ## Episode End
    Terminated on a collision (the robot's disc of radius 0.22 m, the authors' footprint,
    touches an obstacle, checked exactly every step; ``info["collision"] = True``) or when the
    goal is reached within 0.3 m (``info["is_success"] = True``; heading is not required).
    Truncated after ``time_limit`` seconds (default 100 s, twice the straight route at
    1.5 m/s), or, with ``stall_timeout``, once the robot has moved less than ``stall_distance``
    in that many seconds (``info["stalled"] = True``; off by default).

    ## Arguments
    ``gym.make("logmppi_gym/ClutteredNav-v0", obstacle_spacing=2.0, v_des=1.5,
    obstacle_radius=None, obstacle_model="disc", start_clear_radius=1.0, time_limit=100.0,
    costmap="known", stall_timeout=None, render_mode=None, ...)`` (``obstacle_radius`` None:
    0.25 m discs; it is refused with ``obstacle_model="cell"``);
    ``costmap="lidar"`` observes the world through a lidar-built rolling costmap instead (as
    ForestNav-v0; adds ``scan``), and ``cost`` sets the controller's ``NavigationCost``.
    ``generator`` replaces the Poisson-disk worlds with your own: any callable taking the env's
    ``np_random`` and returning a :class:`~logmppi_gym.envs.navigation.worlds.World` (it should
    keep the start and the goal ``(world_size, world_size)`` clear); the obstacle settings are
    then its own, and giving one of them as well is an error.
    """

    def __init__(
        self,
        obstacle_spacing: float = 2.0,
        v_des: float = 1.5,
        obstacle_radius: float | None = None,
        obstacle_model: str = "disc",
        start_clear_radius: float = 1.0,
        world_size: float = 50.0,
        time_limit: float = 100.0,
        robot: DiffDriveParams = JACKAL,
        costmap: str = "known",
        costmap_config: CostmapConfig | None = None,
        lidar: LidarConfig | None = None,
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        cost: NavigationCost | None = None,
        stall_timeout: float | None = None,
        stall_distance: float = 0.25,
        generator: Callable[[np.random.Generator], World] | None = None,
    ) -> None:
        if generator is not None:
            given = {"obstacle_spacing": (obstacle_spacing, 2.0),
                     "obstacle_radius": (obstacle_radius, None),
                     "obstacle_model": (obstacle_model, "disc"),
                     "start_clear_radius": (start_clear_radius, 1.0)}  # fmt: skip
            clash = sorted(k for k, (value, default) in given.items() if value != default)
            if clash:
                raise ValueError(f"{clash} are settings of the built-in worlds; with a generator "
                                 "the worlds are the generator's")  # fmt: skip
            if not callable(generator):
                raise ValueError(f"generator must be a callable (rng -> World), got {generator!r}")
        if not world_size > 2.0:
            raise ValueError(f"world_size must be > 2 m, got {world_size}")
        check_non_negative("start_clear_radius", start_clear_radius, "m")
        if obstacle_model == "cell" and obstacle_radius is not None:
            raise ValueError(
                f"obstacle_radius is for obstacle_model='disc'; got obstacle_radius="
                f"{obstacle_radius} with obstacle_model='cell' (a cell obstacle is one cell)"
            )
        goal = (world_size, world_size, 0.0)
        super().__init__(v_des=v_des, mission=Mission(goals=(goal,)), robot=robot,
                         costmap=costmap, costmap_config=costmap_config, lidar=lidar,
                         reward=reward, time_limit=time_limit, render_mode=render_mode,
                         cost=cost, stall_timeout=stall_timeout,
                         stall_distance=stall_distance)  # fmt: skip
        if generator is not None:
            self.generator = generator
            return
        # The generator's default radius unless one is given.
        radius = {} if obstacle_radius is None else {"obstacle_radius": obstacle_radius}
        self.generator = PoissonForestGenerator(
            bounds=(0.0, 0.0, world_size, world_size),
            obstacle_spacing=obstacle_spacing,
            **radius,
            keep_clear=(((0.0, 0.0), start_clear_radius), ((world_size, world_size), 1.0)),
            obstacle_model=obstacle_model,
            cell_size=self.costmap_config.resolution,
        )

    def _make_world(self) -> World:
        world = self.generator(self.np_random)
        if not isinstance(world, World):
            raise TypeError(f"the generator must return a World, got {type(world).__name__}")
        return world

    def __repr__(self) -> str:
        g: Any = self.generator
        if isinstance(g, PoissonForestGenerator):
            return f"ClutteredNavEnv(obstacle_spacing={g.obstacle_spacing}, v_des={self.v_des})"
        return f"ClutteredNavEnv(generator={g!r}, v_des={self.v_des})"
