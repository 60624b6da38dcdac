"""The navigation env core: a differential-drive robot, a world of round obstacles, a costmap
sensor and a mission of goal poses. Concrete envs (:mod:`.cluttered`) choose the world generator
and the mission; unknown-world envs will swap the sensor."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from logmppi_gym.checks import check_finite, check_non_negative, check_positive, is_number
from logmppi_gym.envs.navigation.costmap import Costmap, inflate, rasterize_circles
from logmppi_gym.envs.navigation.problem import NavigationCost, NavigationProblem
from logmppi_gym.envs.navigation.worlds import World
from logmppi_gym.envs.rendering import check_render_mode, present
from logmppi_gym.models import unicycle
from logmppi_gym.models.unicycle import JACKAL, DiffDriveParams


@dataclass(frozen=True)
class CostmapConfig:
    """The costmap the robot observes (costmap_2d conventions).

    Attributes:
        resolution: cell side [m] (0.05, the paper's local costmap).
        window: side of the robot-centred square window [m]; ``None`` sizes it so that every
            obstacle a horizon of ``lookahead`` at ``v_des`` can reach is inside:
            ``2 (lookahead v_des + 1)``.
        lookahead: that horizon [s] (the controller's t_p = 5 s, Sec. IV-B1).
        inscribed_radius: the footprint's inscribed radius [m]; ``None``: the robot's
            ``footprint_radius`` (0.22 m, the authors' footprint).
        inflation_radius: [m], 0.23 as in the authors' costmap parameters.
        cost_scaling_factor: costmap_2d's decay rate ``k`` [1/m] (its default, 10).
    """

    resolution: float = 0.05
    window: float | None = None
    lookahead: float = 5.0  # t_p, Sec. IV-B1
    inscribed_radius: float | None = None
    inflation_radius: float = 0.23  # [code] costmap parameters
    cost_scaling_factor: float = 10.0

    def __post_init__(self) -> None:
        check_positive("resolution", self.resolution, "m")
        if self.window is not None:
            check_positive("window", self.window, "m")
        check_positive("lookahead", self.lookahead, "s")
        check_non_negative("inflation_radius", self.inflation_radius, "m")
        if self.inscribed_radius is not None:
            check_non_negative("inscribed_radius", self.inscribed_radius, "m")
            self.inscribed(self.inscribed_radius)
        check_positive("cost_scaling_factor", self.cost_scaling_factor, "1/m")

    def inscribed(self, footprint_radius: float) -> float:
        """The inscribed radius [m]: ``inscribed_radius``, or a robot's ``footprint_radius``
        [m] when that is ``None``; it must not exceed the inflation radius."""
        if self.inscribed_radius is None:
            r, source = footprint_radius, "the robot's footprint_radius"
        else:
            r, source = self.inscribed_radius, "inscribed_radius"
        if not r <= self.inflation_radius:
            raise ValueError(
                f"inflation_radius must be >= the inscribed radius ({r} m, {source}), got "
                f"{self.inflation_radius}"
            )
        return r

    def window_cells(self, v_des: float) -> int:
        """Side of the window [cells] at desired speed ``v_des`` [m/s]."""
        side = self.window if self.window is not None else 2.0 * (self.lookahead * v_des + 1.0)
        return math.ceil(side / self.resolution)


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


def wrap_angle(a: float) -> float:
    """``a`` wrapped to ``[-pi, pi)``."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def footprint_hits_circles(
    position: tuple[float, float], radius: float, centers: np.ndarray, radii: np.ndarray
) -> bool:
    """Exact test: does the robot's disc of ``radius`` at ``position`` overlap any obstacle?"""
    if len(radii) == 0:
        return False
    d2 = (centers[:, 0] - position[0]) ** 2 + (centers[:, 1] - position[1]) ** 2
    return bool(np.any(d2 < (radii + radius) ** 2))


class NavigationEnv(gym.Env):
    """Base of the navigation envs; subclasses give ``_make_world`` (and their docstring spec).

    Args:
        v_des: desired (maximum) speed [m/s].
        mission: the goals.
        robot: kinematic limits and footprint.
        costmap: the observed costmap's geometry and inflation.
        reward: reward weights.
        time_limit: episode length [s] before truncation.
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        v_des: float = 1.5,
        mission: Mission | None = None,
        robot: DiffDriveParams = JACKAL,
        costmap: CostmapConfig | None = None,
        reward: RewardConfig | None = None,
        time_limit: float = 150.0,
        render_mode: str | None = None,
    ) -> None:
        check_render_mode(render_mode)
        if not 0 < v_des <= robot.v_max:
            raise ValueError(f"v_des must be in (0, {robot.v_max}] m/s, got {v_des}")
        check_positive("time_limit", time_limit, "s")
        self.v_des = float(v_des)
        self.mission = mission or Mission()
        self.robot = robot
        self.costmap_config = costmap or CostmapConfig()
        # Checked here (against the inflation radius), not at the first reset.
        self._inscribed_radius = self.costmap_config.inscribed(robot.footprint_radius)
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
        cells = self.costmap_config.window_cells(self.v_des)
        self._window = cells
        inf = np.inf
        self.observation_space = spaces.Dict(
            {
                "pose": spaces.Box(-inf, inf, (3,), np.float32),
                "velocity": spaces.Box(-inf, inf, (2,), np.float32),
                "goal": spaces.Box(-inf, inf, (3,), np.float32),
                "costmap": spaces.Box(0, 255, (1, cells, cells), np.uint8),
                "costmap_origin": spaces.Box(-inf, inf, (2,), np.float32),
                "costmap_resolution": spaces.Box(0.0, inf, (1,), np.float32),
            }
        )
        self.world: World | None = None
        self.plan: Any = None
        self._viewer: Any = None

    # -- to override -------------------------------------------------------------------------
    def _make_world(self) -> World:
        raise NotImplementedError

    # -- gym API -----------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise ValueError(f"unknown reset option(s) {sorted(options)}; this env takes none")
        self.world = self._make_world()
        self.plan = None
        self._build_global_costmap()
        self.pose = tuple(float(v) for v in self.mission.start)
        self.velocity = (0.0, 0.0)
        self._saturated = False
        self.goal_index = 0
        self.steps = 0
        self.path_length = 0.0
        self.path = [self.pose[:2]]
        self._distance = self._goal_distance()
        return self._observation(), self._info(False, {})

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be two finite numbers [v m/s, w rad/s], got {action!r}")
        # Saturated at the action box (the motor controller's limits), as an actuator does;
        # info["action_saturated"] says when.
        low, high = (
            self.action_space.low.astype(np.float64),
            self.action_space.high.astype(np.float64),
        )
        v, w = np.clip(a, low, high)
        self._saturated = bool(v != a[0] or w != a[1])
        x0, y0, _ = self.pose
        self.pose = unicycle.step(*self.pose, float(v), float(w), self.robot.dt)
        self.velocity = (float(v), float(w))
        self.steps += 1
        self.path_length += math.hypot(self.pose[0] - x0, self.pose[1] - y0)
        self.path.append(self.pose[:2])
        collision = footprint_hits_circles(
            self.pose[:2], self.robot.footprint_radius, self.world.centers, self.world.radii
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
        truncated = bool(not terminated and self.steps >= self.max_steps)
        info = self._info(success, parts, collision=collision)
        if self.render_mode == "human":
            self.render()
        return self._observation(), float(sum(parts.values())), terminated, truncated, info

    def attach_plan(self, plan: Any) -> None:
        """Show a controller's plan (``agent.plan``: nominal trajectory, sampled rollouts and
        their weights) in the next frames; ``None`` hides it."""
        self.plan = plan

    def planning_problem(self) -> NavigationProblem:
        """The navigation task for a controller: this robot, ``v_des`` and the paper's cost."""
        return NavigationProblem(self.v_des, self.robot, NavigationCost())

    # -- internals ---------------------------------------------------------------------------
    def _goal(self) -> tuple[float, float, float]:
        return self.mission.goals[self.goal_index]

    def _goal_distance(self) -> float:
        g = self._goal()
        return math.hypot(g[0] - self.pose[0], g[1] - self.pose[1])

    def _goal_reached(self) -> bool:
        m = self.mission
        if self._goal_distance() > m.position_tolerance:
            return False
        return (
            not m.use_heading
            or abs(wrap_angle(self.pose[2] - self._goal()[2])) <= m.heading_tolerance
        )

    def _build_global_costmap(self) -> None:
        cfg = self.costmap_config
        x0, y0, x1, y1 = self.world.bounds
        pts = np.array([self.mission.start[:2], *[g[:2] for g in self.mission.goals]])
        margin = self._window * cfg.resolution / 2 + 1.0
        lo = np.minimum([x0, y0], pts.min(axis=0)) - margin
        hi = np.maximum([x1, y1], pts.max(axis=0)) + margin
        # Snap the origin to the grid so every window is a plain slice of the global map.
        origin = np.floor(lo / cfg.resolution) * cfg.resolution
        shape = tuple(int(v) for v in np.ceil((hi - origin) / cfg.resolution)[::-1])
        lethal = rasterize_circles(
            self.world.centers, self.world.radii, shape, origin, cfg.resolution
        )
        data = inflate(lethal, cfg.resolution, self._inscribed_radius, cfg.inflation_radius,
                       cfg.cost_scaling_factor)  # fmt: skip
        self.global_costmap = Costmap(data, origin, cfg.resolution)

    def local_costmap(self) -> Costmap:
        """The robot-centred window of the known map, snapped to the global grid."""
        gm = self.global_costmap
        n = self._window
        row, col = gm.cell_of(np.array(self.pose[:2]))
        r0, c0 = int(row) - n // 2, int(col) - n // 2
        h, w = gm.shape
        out = np.zeros((n, n), dtype=np.uint8)
        rs, cs = max(r0, 0), max(c0, 0)
        re, ce = min(r0 + n, h), min(c0 + n, w)
        if rs < re and cs < ce:
            out[rs - r0 : re - r0, cs - c0 : ce - c0] = gm.data[rs:re, cs:ce]
        origin = gm.origin + np.array([c0, r0]) * gm.resolution
        return Costmap(out, origin, gm.resolution)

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
        }

    def _info(
        self, success: bool, parts: dict[str, float], collision: bool = False
    ) -> dict[str, Any]:
        return {
            "is_success": success,
            "collision": collision,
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
