"""ForestNav-v0: the unknown forests of the paper's Table II, seen through a lidar."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from logmppi_gym.checks import check_non_negative, check_positive, is_int
from logmppi_gym.envs.navigation.env import CostmapConfig, Mission, NavigationEnv, RewardConfig
from logmppi_gym.envs.navigation.gazebo_forest import authors_forest
from logmppi_gym.envs.navigation.lidar import VLP16_RANGE_NOISE, LidarConfig
from logmppi_gym.envs.navigation.problem import NavigationCost
from logmppi_gym.envs.navigation.worlds import ForestGenerator, World
from logmppi_gym.models.unicycle import JACKAL, DiffDriveParams


@dataclass(frozen=True)
class Route:
    """A mission through a forest and the settings the paper ran it with.

    Attributes:
        goals: ``(x, y, theta)`` poses [m, m, rad] after the start, in order.
        v_des: desired speed [m/s].
        density: trees per m^2.
        time_limit: [s]; about twice the straight route at ``v_des``, plus 20 s.
    """

    goals: tuple[tuple[float, float, float], ...]
    v_des: float
    density: float
    time_limit: float

    def length(self, start: tuple[float, float] = (0.0, 0.0)) -> float:
        """The straight-line route from ``start`` through every goal [m]."""
        points = np.array([start, *[g[:2] for g in self.goals]])
        return float(np.hypot(*np.diff(points, axis=0).T).sum())


def _deg(x: float, y: float, yaw_deg: float) -> tuple[float, float, float]:
    return (x, y, math.radians(yaw_deg))


# Table II, Sec. IV-C: G1 (0, 0, 0) -> G2 (20, 20, 45) -> G3 (-18, 2, 0) -> G4 (20, -21, 90)
# -> G5 (20, 20, 0) in (m, m, deg); Forest #1 at 0.1 trees/m^2 and 2 m/s, Forest #2 stops at G3
# (0.2 trees/m^2, 1.5 m/s). Straight routes: 155.7 m and 70.3 m.
G2, G3, G4, G5 = _deg(20, 20, 45), _deg(-18, 2, 0), _deg(20, -21, 90), _deg(20, 20, 0)
ROUTES: dict[str, Route] = {
    "forest1": Route((G2, G3, G4, G5), v_des=2.0, density=0.1, time_limit=180.0),
    "forest2": Route((G2, G3), v_des=1.5, density=0.2, time_limit=115.0),
}


class ForestNavEnv(NavigationEnv):
    """
    ## Description
    A differential-drive robot (the paper's Jackal) drives a route of goal poses through a
    50 m x 50 m forest centred on the origin that it does not know: it sees the trees only
    through a 2D lidar, which builds a robot-centred rolling costmap as ROS costmap_2d does
    (Mohamed, Yin, Liu, RA-L 2022, Sec. IV-C, Table II). The paper ran 10 trials in one forest of
    each kind: ``forest="authors"`` drives in that very forest (the authors' Gazebo world of the
    route, shipped with the package: :mod:`~logmppi_gym.envs.navigation.gazebo_forest`); the
    default, ``forest="generated"``, draws a forest the same way, fixed by ``forest_seed``.
    ``reset(seed=s)`` seeds the sensor noise (and, through the evaluation harness, the
    controller).

    Routes (``route=``): ``"forest1"``: G1 (0, 0, 0) -> G2 (20, 20, 45 deg) -> G3 (-18, 2, 0)
    -> G4 (20, -21, 90 deg) -> G5 (20, 20, 0) at 0.1 trees/m^2 (250 trees) and v_des = 2 m/s;
    ``"forest2"``: G1 -> G2 -> G3 at 0.2 trees/m^2 (500 trees) and v_des = 1.5 m/s.

    ## Action Space
    ``Box([-v_des, -1.5], [v_des, 1.5], (2,), float32)``:

    | Num | Action            | Min            | Max   | Unit  |
    |-----|-------------------|----------------|-------|-------|
    | 0   | linear speed v    | -v_des         | v_des | m/s   |
    | 1   | angular speed w   | -1.5           | 1.5   | rad/s |

    Saturated at the box (``info["action_saturated"]``); a non-finite action raises.

    ## Observation Space
    ``Dict``:

    | Key                | Shape, dtype       | Meaning                                       |
    |--------------------|--------------------|-----------------------------------------------|
    | pose               | (3,) float32       | x, y [m], heading [rad] wrapped to [-pi, pi)  |
    | velocity           | (2,) float32       | last applied v [m/s], w [rad/s]               |
    | goal               | (3,) float32       | current goal x, y [m], heading [rad]          |
    | costmap            | (1, 240, 240) uint8| rolling lidar costmap, 12 m x 12 m            |
    | costmap_origin     | (2,) float32       | world position of the window's (0, 0) corner  |
    | costmap_resolution | (1,) float32       | cell side [m], 0.05                           |
    | scan               | (1800,) float32    | lidar ranges [m], 8 where nothing was hit     |

    Costmap values are costmap_2d's: 0 free, 1-252 inflated, 253 inscribed, 254 lethal, 255
    unknown (not yet seen). Returns within 8 m are marked, beams clear up to 6 m, inflation
    radius 0.23 m with costmap_2d's cell rule (5 cells), inscribed radius 0.22 m, decay 10/m.
    The lidar: 1800 beams all around (0.2 deg), 0.1-8 m, a scan every step, Gaussian range noise
    of 0.008 m (the authors' simulated VLP-16) drawn from the env's ``np_random``. The costmap
    takes in every scan; ``costmap_config={"update_frequency": 20.0}`` updates it at the
    authors' 20 Hz instead (costmap_2d's ``update_frequency``).
    ``costmap="known"`` gives the known map's window instead (no ``scan`` key).

    ## Dynamics
    Unicycle, explicit Euler at dt = 0.02 s.

    ## Rewards
    ``progress (d_prev - d) + 10 [goal reached] - 50 [collision] - 0.01`` per step, ``d`` the
    distance to the current goal [m]; the terms are in ``info["reward_terms"]``.

    ## Starting State
    Pose (0, 0, 0), at rest, the costmap unknown but for the first scan. Generated forests:
    trees uniform at random (no minimum spacing), each one of the authors' six tree models
    (trunks of 0.20-0.36 m) scaled by U(0.3, 1) as in their world files, none within
    ``clear_radius`` (1 m) of a goal pose or the start. The authors' forests: their trees as
    they stand (the nearest trunk's edge is 0.99 m from a goal in Forest #1 and 0.61 m in
    Forest #2), each trunk its mesh's radius times its scale.

    ## Episode End
    Terminated on a collision (the robot's 0.22 m disc touches a trunk) or when the last goal
    is reached (``info["is_success"]``); a goal counts within 0.3 m and 0.15 rad of its heading
    (the authors' check), and ``info["goal_index"]`` / ``info["goals_reached"]`` follow the
    route. Truncated after
    ``time_limit`` (180 s for forest1, 115 s for forest2).

    ## Arguments
    ``gym.make("logmppi_gym/ForestNav-v0", route="forest1", forest="generated", forest_seed=0,
    density=None, v_des=None, clear_radius=None, costmap="lidar", lidar=None, time_limit=None,
    render_mode=None, cost=None, ...)``; ``None`` takes the route's value; ``forest`` is
    ``"generated"`` or ``"authors"`` (which takes neither ``forest_seed`` nor ``density``);
    ``forest_seed=None`` draws a new forest at every reset; ``clear_radius`` [m] leaves out the
    trees that reach within it of the start or a goal (the same forest otherwise; ``None``: 1 m
    for a generated forest, none for the authors').
    """

    # The authors' simulated scanner noise; reset(seed=s) seeds it.
    default_lidar = LidarConfig(range_noise_std=VLP16_RANGE_NOISE)
    forests = ("generated", "authors")

    def __init__(
        self,
        route: str = "forest1",
        forest: str = "generated",
        forest_seed: int | None = 0,
        density: float | None = None,
        v_des: float | None = None,
        clear_radius: float | None = None,
        costmap: str = "lidar",
        costmap_config: CostmapConfig | None = None,
        lidar: LidarConfig | None = None,
        time_limit: float | None = None,
        robot: DiffDriveParams = JACKAL,
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        cost: NavigationCost | None = None,
    ) -> None:
        if route not in ROUTES:
            raise ValueError(f"route must be one of {sorted(ROUTES)}, got {route!r}")
        if forest not in self.forests:
            raise ValueError(f"forest must be one of {list(self.forests)}, got {forest!r}")
        if forest_seed is not None and not (is_int(forest_seed) and forest_seed >= 0):
            raise ValueError(f"forest_seed must be an integer >= 0 or None, got {forest_seed!r}")
        if forest == "authors" and (forest_seed != 0 or density is not None):
            # Their forest is one fixed world of the route's density: neither applies.
            raise ValueError("forest='authors' is the authors' own forest of the route: it takes "
                             f"no forest_seed (got {forest_seed!r}) and no density (got "
                             f"{density!r})")  # fmt: skip
        spec = ROUTES[route]
        density = spec.density if density is None else density
        check_positive("density", density, "trees/m^2")
        if clear_radius is None:
            clear_radius = 1.0 if forest == "generated" else 0.0
        check_non_negative("clear_radius", clear_radius, "m")
        self.route, self.forest, self.forest_seed = route, forest, forest_seed
        start = (0.0, 0.0, 0.0)
        self.keep_clear = tuple((p[:2], float(clear_radius)) for p in (start, *spec.goals))
        self.generator = ForestGenerator(density=density, keep_clear=self.keep_clear)
        super().__init__(
            v_des=spec.v_des if v_des is None else v_des,
            mission=Mission(goals=spec.goals, start=start, use_heading=True), robot=robot,
            costmap=costmap, costmap_config=costmap_config, lidar=lidar, reward=reward,
            time_limit=spec.time_limit if time_limit is None else time_limit,
            render_mode=render_mode, cost=cost,
        )  # fmt: skip
        self._forest: World | None = None

    def _make_world(self) -> World:
        if self.forest == "authors":
            if self._forest is None:
                self._forest = authors_forest(self.route).without(self.keep_clear)
            return self._forest
        if self.forest_seed is None:
            return self.generator(self.np_random)
        if self._forest is None:  # one fixed forest: drawn once, from its own seed
            self._forest = self.generator(np.random.default_rng(self.forest_seed))
        return self._forest

    def __repr__(self) -> str:
        forest = (
            "forest='authors'" if self.forest == "authors" else f"forest_seed={self.forest_seed}"
        )
        return (f"ForestNavEnv(route={self.route!r}, {forest}, "
                f"density={self.generator.density}, costmap={self.sensor.name!r})")  # fmt: skip


__all__ = ["ROUTES", "ForestNavEnv", "Route"]
