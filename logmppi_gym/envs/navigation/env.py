"""The navigation env core: a differential-drive robot, a world of obstacles, a sensor that makes
the costmap it observes (:mod:`.sensors`: the known map or a lidar) and a mission of goal poses.
Concrete envs (:mod:`.cluttered`, :mod:`.forest`, :mod:`.indoor`) choose the world generator,
the mission and the default sensor."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from logmppi_gym.checks import check_finite, check_positive, is_number, settings_of
from logmppi_gym.envs.navigation.costmap import Costmap
from logmppi_gym.envs.navigation.lidar import LidarConfig
from logmppi_gym.envs.navigation.problem import NavigationCost, NavigationProblem
from logmppi_gym.envs.navigation.sensors import CostmapConfig, make_sensor
from logmppi_gym.envs.navigation.worlds import World, footprint_hits_circles
from logmppi_gym.envs.rendering import check_render_mode, present
from logmppi_gym.models import unicycle
from logmppi_gym.models.unicycle import JACKAL, DiffDriveParams, wrap_angle


@dataclass(frozen=True)
class RewardConfig:
    """Reward for RL: ``progress * (d_prev - d) + goal_bonus * [goal reached] - collision_penalty
    * [collision] - time_penalty``, with ``d`` the distance to the current goal [m]."""

    progress: float = 1.0
    goal_bonus: float = 10.0
    collision_penalty: float = 50.0
    time_penalty: float = 0.01

    def __post_init__(self) -> None:
        for name in ("progress", "goal_bonus", "collision_penalty", "time_penalty"):
            value = getattr(self, name)
            check_finite(f"reward {name}", value)


@dataclass(frozen=True)
class Mission:
    """Goal poses ``(x, y, theta)`` [m, m, rad] reached in order.

    Attributes:
        goals: the poses.
        start: the robot's start pose.
        position_tolerance: a goal is reached within this distance [m] (0.3, authors' code).
        heading_tolerance: and within this heading error [rad] (0.15) when ``use_heading``.
        use_heading: whether reaching a goal needs its heading too.
    """

    goals: tuple[tuple[float, float, float], ...] = ((50.0, 50.0, 0.0),)
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    position_tolerance: float = 0.3
    heading_tolerance: float = 0.15
    use_heading: bool = False

    def __post_init__(self) -> None:
        if len(self.goals) == 0:
            raise ValueError("mission goals must hold at least one (x, y, theta) pose")
        for label, poses in (("goals", self.goals), ("start", (self.start,))):
            for g in poses:
                if len(g) != 3 or not all(is_number(c) and math.isfinite(c) for c in g):
                    raise ValueError(
                        f"mission {label} must be finite (x, y, theta) poses, got {g!r}"
                    )
        check_positive("position_tolerance", self.position_tolerance, "m")
        check_positive("heading_tolerance", self.heading_tolerance, "rad")


def _costmap_config(config: CostmapConfig | Mapping[str, Any] | None) -> CostmapConfig:
    return settings_of("costmap_config", CostmapConfig, config)


class NavigationEnv(gym.Env):
    """Base of the navigation envs; subclasses give ``_make_world`` (and their docstring spec).

    Args:
        v_des: desired (maximum) speed [m/s].
        mission: the goals.
        robot: kinematic limits and footprint.
        costmap: what the robot observes: ``"known"`` (a window of the known map) or
            ``"lidar"`` (a rolling costmap built from a simulated lidar).
        costmap_config: the observed costmap's geometry, inflation and obstacle layer (a
            :class:`CostmapConfig`, or a mapping of its fields, as JSON kwargs give).
        lidar: the scanner, with ``costmap="lidar"`` (default: the class's ``default_lidar``).
        reward: reward weights.
        cost: the controller's cost for this task (:meth:`planning_problem`), e.g.
            ``NavigationCost(unknown_is_obstacle=True)``, or a mapping of its fields; default
            the paper's.
        time_limit: episode length [s] before truncation.
        stall_timeout: truncate the episode, with ``info["stalled"] = True``, once the robot
            has moved less than ``stall_distance`` [m] in the last ``stall_timeout`` [s]
            (``None``: never). An evaluation setting that ends a stuck run early: in our Table I
            runs no robot that stalled so for 10 s ever moved on.
        stall_distance: see ``stall_timeout`` [m].
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}
    # The controller presets' key (agents/presets.py) for this env's task.
    task_name: ClassVar[str] = "navigation"
    # The scanner with costmap="lidar" when no lidar= is given.
    default_lidar: ClassVar[LidarConfig] = LidarConfig()

    def __init__(
        self,
        v_des: float = 1.5,
        mission: Mission | None = None,
        robot: DiffDriveParams = JACKAL,
        costmap: str = "known",
        costmap_config: CostmapConfig | None = None,
        lidar: LidarConfig | None = None,
        reward: RewardConfig | None = None,
        time_limit: float = 150.0,
        render_mode: str | None = None,
        cost: NavigationCost | Mapping[str, Any] | None = None,
        stall_timeout: float | None = None,
        stall_distance: float = 0.25,
    ) -> None:
        check_render_mode(render_mode)
        self.cost = settings_of("cost", NavigationCost, cost)
        if not 0 < v_des <= robot.v_max:
            raise ValueError(f"v_des must be in (0, {robot.v_max}] m/s, got {v_des}")
        check_positive("time_limit", time_limit, "s")
        if stall_timeout is not None:
            check_positive("stall_timeout", stall_timeout, "s")
        check_positive("stall_distance", stall_distance, "m")
        self.stall_steps = None if stall_timeout is None else round(stall_timeout / robot.dt)
        self.stall_distance = float(stall_distance)
        self.v_des = float(v_des)
        self.mission = mission or Mission()
        self.robot = robot
        self.costmap_config = _costmap_config(costmap_config)
        # Checked here (against the inflation radius), not at the first reset.
        inflation = self.costmap_config.inflation(robot.footprint_radius)
        cells = self.costmap_config.window_cells(self.v_des, costmap)
        if lidar is None and costmap == "lidar":
            lidar = self.default_lidar
        self.sensor = make_sensor(costmap, self.costmap_config, inflation, cells, lidar,
                                  robot.dt)  # fmt: skip
        self.reward_config = reward or RewardConfig()
        self.max_steps = round(time_limit / robot.dt)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / robot.dt)}
        v_min = -self.v_des if robot.allow_reverse else 0.0
        self.action_space = spaces.Box(
            np.array([v_min, -robot.w_max], dtype=np.float32),
            np.array([self.v_des, robot.w_max], dtype=np.float32),
            dtype=np.float32,
        )
        # The box in float64 once: step saturates every action at it.
        self._action_low = self.action_space.low.astype(np.float64)
        self._action_high = self.action_space.high.astype(np.float64)
        inf = np.inf
        self.observation_space = spaces.Dict(
            {
                "pose": spaces.Box(-inf, inf, (3,), np.float32),
                "velocity": spaces.Box(-inf, inf, (2,), np.float32),
                "goal": spaces.Box(-inf, inf, (3,), np.float32),
                "costmap": spaces.Box(0, 255, (1, cells, cells), np.uint8),
                "costmap_origin": spaces.Box(-inf, inf, (2,), np.float32),
                "costmap_resolution": spaces.Box(0.0, inf, (1,), np.float32),
                **self.sensor.spaces(),
            }
        )
        self.world: World | None = None
        self.plan: Any = None
        self._viewer: Any = None

    # -- to override -------------------------------------------------------------------------
    def _make_world(self) -> World:
        raise NotImplementedError

    def moving_obstacles(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Discs that move (centres ``(K, 2)``, radii ``(K,)`` [m]) or ``None``: they collide
        and the lidar sees them, but they are on no known map."""
        return None

    def _advance_world(self) -> None:
        """Move what moves in the world by one step (before sensing)."""

    # -- gym API -----------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise ValueError(f"unknown reset option(s) {sorted(options)}; this env takes none")
        self.world = self._make_world()
        self.plan = None
        self.pose = tuple(float(v) for v in self.mission.start)
        points = np.array([self.mission.start[:2], *[g[:2] for g in self.mission.goals]])
        self.sensor.reset(self.world, self.pose, points, self.np_random)
        self.velocity = (0.0, 0.0)
        self._saturated = False
        self.goal_index = 0
        self.steps = 0
        self.path_length = 0.0
        self.path = [self.pose[:2]]
        self.sensor.sense(self.world, self.pose, self.np_random, 0, self.moving_obstacles())
        self._distance = self._goal_distance()
        return self._observation(), self._info(False, {})

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be two finite numbers [v m/s, w rad/s], got {action!r}")
        # Saturated at the action box (the motor controller's limits), as an actuator does;
        # info["action_saturated"] says when.
        v, w = np.clip(a, self._action_low, self._action_high)
        self._saturated = bool(v != a[0] or w != a[1])
        x0, y0, _ = self.pose
        self.pose = unicycle.step(*self.pose, float(v), float(w), self.robot.dt)
        self.velocity = (float(v), float(w))
        self.steps += 1
        self.path_length += math.hypot(self.pose[0] - x0, self.pose[1] - y0)
        self.path.append(self.pose[:2])
        self._advance_world()
        moving = self.moving_obstacles()
        self.sensor.sense(self.world, self.pose, self.np_random, self.steps, moving)
        collision = self.world.collides(self.pose[:2], self.robot.footprint_radius) or (
            moving is not None
            and footprint_hits_circles(self.pose[:2], self.robot.footprint_radius, *moving)
        )
        rc = self.reward_config
        distance = self._goal_distance()
        parts = {"progress": rc.progress * (self._distance - distance), "goal": 0.0,
                 "collision": 0.0, "time": -rc.time_penalty}  # fmt: skip
        success = False
        if collision:
            parts["collision"] = -rc.collision_penalty
        elif self._goal_reached():
            parts["goal"] = rc.goal_bonus
            self.goal_index += 1
            if self.goal_index == len(self.mission.goals):
                success = True
                self.goal_index -= 1  # keep observing the last goal
            distance = self._goal_distance()
        self._distance = distance
        terminated = bool(collision or success)
        stalled = not terminated and self._stalled()
        truncated = bool(not terminated and (stalled or self._time_is_up()))
        info = self._info(success, parts, collision=collision, stalled=stalled)
        if self.render_mode == "human":
            self.render()
        return self._observation(), float(sum(parts.values())), terminated, truncated, info

    def attach_plan(self, plan: Any) -> None:
        """Show a controller's plan (``agent.plan``: nominal trajectory, sampled rollouts and
        their weights) in the next frames; ``None`` hides it."""
        self.plan = plan

    def planning_problem(self) -> NavigationProblem:
        """The navigation task for a controller: this robot, ``v_des`` and the env's cost (the
        path critics aim at the goal's heading only where the mission needs it)."""
        return NavigationProblem(self.v_des, self.robot, self.cost, name=self.task_name,
                                 goal_heading=self.mission.use_heading)  # fmt: skip

    # -- internals ---------------------------------------------------------------------------
    def _goal(self) -> tuple[float, float, float]:
        return self.mission.goals[self.goal_index]

    def _goal_distance(self) -> float:
        g = self._goal()
        return math.hypot(g[0] - self.pose[0], g[1] - self.pose[1])

    def _time_is_up(self) -> bool:
        """Whether the episode's clock has run out (``time_limit``), asked once a step that
        did not terminate; the clock starts at reset."""
        return self.steps >= self.max_steps

    def _stalled(self) -> bool:
        k = self.stall_steps
        if k is None or self.steps < k:
            return False
        (x1, y1), (x0, y0) = self.path[-1], self.path[-1 - k]
        return math.hypot(x1 - x0, y1 - y0) < self.stall_distance

    def _goal_reached(self) -> bool:
        m = self.mission
        if self._goal_distance() > m.position_tolerance:
            return False
        return (
            not m.use_heading
            or abs(wrap_angle(self.pose[2] - self._goal()[2])) <= m.heading_tolerance
        )

    def local_costmap(self) -> Costmap:
        """The costmap the robot observes now (a copy): the robot-centred window, snapped to the
        grid."""
        return self.sensor.costmap(self.pose)

    def _observation(self) -> dict[str, np.ndarray]:
        cm = self.local_costmap()
        x, y, th = self.pose
        return {
            "pose": np.array([x, y, wrap_angle(th)], dtype=np.float32),
            "velocity": np.array(self.velocity, dtype=np.float32),
            "goal": np.array(self._goal(), dtype=np.float32),
            "costmap": cm.data[None],
            "costmap_origin": cm.origin.astype(np.float32),
            "costmap_resolution": np.array([cm.resolution], dtype=np.float32),
            **self.sensor.observation(),
        }

    def _info(
        self,
        success: bool,
        parts: dict[str, float],
        collision: bool = False,
        stalled: bool = False,
    ) -> dict[str, Any]:
        return {
            "is_success": success,
            "collision": collision,
            "stalled": stalled,
            "goal_index": self.goal_index,
            "goals_reached": self.goal_index + (1 if success else 0),
            "distance_to_goal": self._goal_distance(),
            "path_length": self.path_length,
            "reward_terms": parts,
            "speed": self.velocity[0],
            "action_saturated": self._saturated,
        }

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        from logmppi_gym.envs.navigation.viewer import NavigationViewer

        if self._viewer is None:
            self._viewer = NavigationViewer()
        self._viewer.draw(self)
        return present(self._viewer.canvas, self.render_mode)

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.canvas.close()
            self._viewer = None


__all__ = ["CostmapConfig", "Mission", "NavigationEnv", "RewardConfig", "footprint_hits_circles"]
