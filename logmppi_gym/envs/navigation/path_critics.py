"""Path critics: the navigation cost of a controller that follows a global path, as Nav2's MPPI
controller scores its rollouts (nav2_mppi_controller's critics; weights and thresholds are its
code's defaults).

A rollout of poses ``p_k = (x_k, y_k, theta_k)``, ``k = 1..N``, with speeds ``v_k``, costs the
sum of these critics (each a mean over the rollout's poses where Nav2 averages, the last pose
where Nav2 takes the last; no factor ``dt`` except PreferForward's, as in Nav2):

- **Cost** (CostCritic, centre point): ``cost_weight / 254 * mean_k c(p_k)``, ``c`` the costmap
  value of the cell under the robot's centre; a pose on a cell at or above
  ``collision_threshold`` (253, inscribed: the footprint disc overlaps an obstacle cell) is a
  collision, charged ``collision_cost * dt`` per such step as the paper's cost charges one. Passages
  the paper's four-point rule (any footprint point on a cost > 0) closes are open at a price.
  Off within ``cost_near_goal_distance`` of the path's end (Nav2's ``near_goal_distance``).
- **PathAlign**: ``path_align_weight * mean_k d(p_k)``, ``d`` the distance to the path, read from a
  distance field of the path computed when it is planned (the path-distance map of move_base's
  DWA; Nav2 pairs poses with path points by arc length instead). Off until the controller's
  nominal rollout first reaches ``path_align_offset`` along the path (Nav2's
  ``offset_from_furthest``), then on for the episode.
- **PathFollow**: ``path_follow_weight * |p_N - carrot|``, the carrot the path's point
  ``carrot_time * v_des`` beyond the robot's nearest one (Nav2: 6 points beyond the furthest point
  any rollout reached; the horizon at ``v_des`` reaches about as far).
- **PathAngle** (forward mode): ``path_angle_weight * |wrap(theta_N - bearing(p_N -> carrot))|``,
  only while the robot's own heading is more than ``max_angle_to_carrot`` off the bearing to it.
- **Goal**: ``goal_weight * mean_k |p_k - goal|``, and **GoalAngle**: ``goal_angle_weight *
  mean_k |wrap(theta_k - goal_yaw)|``, once the path left to the goal is within their thresholds
  (the goal: the path's end).
- **PreferForward**: ``prefer_forward_weight * sum_k max(-v_k, 0) dt``.

The path critics are off once the path left is shorter than their thresholds, as in Nav2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from scipy import ndimage

from logmppi_gym.checks import check_non_negative, check_positive, is_int
from logmppi_gym.envs.navigation.costmap import FREE, INSCRIBED, NO_INFORMATION, Costmap
from logmppi_gym.envs.navigation.global_path import (
    GlobalPath,
    PathPlannerConfig,
    plan_path,
    polyline_cost,
    polyline_pieces,
)
from logmppi_gym.models.unicycle import wrap_angle

_WEIGHTS = ("cost_weight", "path_align_weight", "path_follow_weight", "path_angle_weight",
            "goal_weight", "goal_angle_weight", "prefer_forward_weight")  # fmt: skip
_DISTANCES = ("cost_near_goal_distance", "path_align_threshold", "path_align_offset",
              "path_follow_threshold",
              "path_angle_threshold", "goal_threshold", "goal_angle_threshold",
              "field_margin")  # fmt: skip


@dataclass(frozen=True)
class PathCritics:
    """Weights [cost units] and thresholds [m] of the path critics (nav2_mppi_controller's
    defaults, its code's, not its example parameters').

    Attributes:
        cost_weight: CostCritic's ``cost_weight``, divided by 254 as Nav2 does.
        collision_threshold: a centre cell at or above this value is a collision (Nav2's
            ``near_collision_cost``, 253: inscribed and lethal cells; 1 closes every inflated cell).
        cost_near_goal_distance: CostCritic's ``near_goal_distance`` [m].
        path_align_weight, path_align_threshold: PathAlignCritic's ``cost_weight`` and
            ``threshold_to_consider`` [m].
        path_align_offset: [m] PathAlign is off until the controller's nominal rollout first
            ends this far along the path beyond the robot, then on for the episode
            (PathAlignCritic's ``offset_from_furthest``, 20 path points, 1 m at Nav2's 0.05 m:
            at rest a turn in place changes no position, and at 45 deg off the path PathAlign
            cancels PathFollow's gain, so a robot at rest would stay there; 0: always on).
        path_follow_weight, path_follow_threshold: PathFollowCritic's.
        carrot_time: [s] the carrot lies ``carrot_time * v_des`` along the path beyond the robot
            (the paper's horizon, 5 s, Sec. IV-B1).
        path_angle_weight, path_angle_threshold: PathAngleCritic's.
        max_angle_to_carrot: PathAngleCritic's ``max_angle_to_furthest`` [rad].
        goal_weight, goal_threshold: GoalCritic's.
        goal_angle_weight, goal_angle_threshold: GoalAngleCritic's.
        prefer_forward_weight: PreferForwardCritic's.
        field_margin: [m] how far beyond the costmap the path's distance field reaches (the
            window moves on between plans).
        scale: multiplies every critic (not the collision charge). Nav2 weighs its critics
            against a control cost of ``gamma = 0.015``; the paper's controller charges
            ``R = lambda Sigma^(-1/2)`` (about 3.8 per m/s per second of horizon for both schemes),
            against which PathFollow's pull at Nav2's weight holds the robot near
            ``path_follow_weight / R``, about 1.3 m/s, less what the other critics take.
    """

    cost_weight: float = 3.81  # CostCritic
    collision_threshold: int = INSCRIBED  # CostCritic near_collision_cost
    cost_near_goal_distance: float = 0.5  # CostCritic near_goal_distance
    path_align_weight: float = 10.0  # PathAlignCritic
    path_align_threshold: float = 0.5
    path_align_offset: float = 1.0  # PathAlignCritic offset_from_furthest, 20 x 0.05 m
    path_follow_weight: float = 5.0  # PathFollowCritic
    path_follow_threshold: float = 1.4
    carrot_time: float = 5.0  # t_p, Sec. IV-B1
    path_angle_weight: float = 2.2  # PathAngleCritic
    path_angle_threshold: float = 0.5
    max_angle_to_carrot: float = 0.785398  # PathAngleCritic max_angle_to_furthest
    goal_weight: float = 5.0  # GoalCritic
    goal_threshold: float = 1.4
    goal_angle_weight: float = 3.0  # GoalAngleCritic
    goal_angle_threshold: float = 0.5
    prefer_forward_weight: float = 5.0  # PreferForwardCritic
    field_margin: float = 2.0
    scale: float = 1.0

    def __post_init__(self) -> None:
        for name in (*_WEIGHTS, *_DISTANCES):
            check_non_negative(name, getattr(self, name))
        check_positive("carrot_time", self.carrot_time, "s")
        check_positive("scale", self.scale)
        check_positive("max_angle_to_carrot", self.max_angle_to_carrot, "rad")
        if not (is_int(self.collision_threshold) and 1 <= self.collision_threshold <= 254):
            raise ValueError(f"collision_threshold must be an integer in [1, 254], got "
                             f"{self.collision_threshold!r}")  # fmt: skip


@dataclass(frozen=True)
class PathField:
    """The distance to the path [m] on a grid: ``distance`` ``((H + 2) * (W + 2),)`` float32,
    row ``i`` (along +y), column ``j`` at ``(i + 1) * (W + 2) + j + 1`` (a border that repeats
    the edge, where points off the grid land)."""

    distance: np.ndarray
    height: int
    width: int
    origin: tuple[float, float]  # [m] lower-left corner of cell (0, 0)
    resolution: float  # [m per cell]

    @classmethod
    def of(cls, path: GlobalPath, costmap: Costmap, margin: float) -> PathField:
        """The field of ``path`` on ``costmap``'s grid widened by ``margin`` [m] on each side."""
        res = costmap.resolution
        pad = math.ceil(margin / res)
        height, width = costmap.shape[0] + 2 * pad, costmap.shape[1] + 2 * pad
        origin = costmap.origin - pad * res
        # The path's points every half cell, so that its cells are 8-connected.
        points = np.concatenate([path.points[:1], polyline_pieces(path.points, res / 2)[0]])
        cols = np.floor((points[:, 0] - origin[0]) / res).astype(np.int64)
        rows = np.floor((points[:, 1] - origin[1]) / res).astype(np.int64)
        keep = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
        off = np.ones((height, width), bool)
        off[rows[keep], cols[keep]] = False
        if keep.any():
            grid = ndimage.distance_transform_edt(off, sampling=res)
        else:  # the path does not cross the grid: the distance to its nearest point
            ys, xs = np.mgrid[0:height, 0:width]
            centres = np.stack([xs, ys], -1) * res + origin + res / 2
            grid = np.min(np.linalg.norm(centres[:, :, None] - path.points, axis=-1), axis=-1)
        padded = np.pad(grid.astype(np.float32), 1, mode="edge")
        return cls(padded.ravel(), height, width, (float(origin[0]), float(origin[1])), res)


class PathGuidance:
    """The global path of a navigation problem, planned again when it crosses a cell that turned
    impassable and when the goal changes, and at ``replan_frequency``, when the new plan beats
    what is left of the path by the planner's ``switch_margin``; and the critics' constants for
    the current pose.

    Args:
        critics: the critics' weights.
        planner: the planner's settings.
        v_des: desired speed [m/s] (the carrot's distance).
        dt: control step [s] (the replanning period in steps).
        goal_heading: whether the goal's yaw is part of the task; ``False`` turns GoalAngle
            off (a goal given by its position alone carries a yaw that means nothing, and
            turning to it near the goal can cost more than the goal's pull gains).
    """

    def __init__(self, critics: PathCritics, planner: PathPlannerConfig, v_des: float,
                 dt: float, goal_heading: bool = True) -> None:  # fmt: skip
        self.critics = critics
        self.goal_heading = bool(goal_heading)
        self.planner = planner
        self.v_des = float(v_des)
        self.dt = float(dt)
        self.period = max(1, round(1.0 / (planner.replan_frequency * dt)))
        self.path: GlobalPath | None = None
        self.field: PathField | None = None
        self.plans = 0
        self.reset()

    def reset(self) -> None:
        """Forget the path (a new episode)."""
        self.path = None
        self.field = None
        self._points = np.zeros((0, 2))
        self._arc = np.zeros(0)
        self._index = 0
        self._goal = None
        self._since = 0
        self.carrot = np.zeros(2)
        self.remaining = math.inf
        self.angle_on = False
        self.align_on = True
        self._going = False

    def update(self, costmap: Costmap, pose: np.ndarray, goal: np.ndarray) -> None:
        """Plan again when due, then place the robot on the path: its nearest point (searched
        forward from the last one), the path left, the carrot and the gates."""
        goal = np.asarray(goal, dtype=np.float64)
        self._since += 1
        must = (self.path is None or self._goal is None or not np.array_equal(goal, self._goal)
                or self._blocked(costmap))  # fmt: skip
        if must or self._since >= self.period:
            path = plan_path(costmap, pose[:2], goal[:2], self.planner)
            self._since = 0
            if must or self._better(path, costmap, pose):
                self.path = path
                self.field = PathField.of(path, costmap, self.critics.field_margin)
                # Tracked on points at most two cells apart (the planner's steps, 1 or 1.41
                # cells, stay whole): a path to a goal beyond the window ends in one long
                # segment, along which the robot must find itself and the carrot move on.
                ends, lengths = polyline_pieces(path.points, 2.0 * costmap.resolution)
                self._points = np.concatenate([path.points[:1], ends])
                self._arc = np.concatenate([[0.0], np.cumsum(lengths)])
                self._index = 0
                self._goal = goal.copy()
                self.plans += 1
        points = self._points
        # The nearest point ahead, within the next 2 s of path at v_des and a metre (Nav2's path
        # handler searches a bounded stretch, so that a path passing near itself is not cut short).
        reach = np.searchsorted(self._arc, self._arc[self._index] + 2.0 * self.v_des + 1.0)
        window = points[self._index : max(reach, self._index + 1) + 1]
        self._index += int(np.argmin(np.hypot(*(window - pose[:2]).T)))
        s = self._arc[self._index]
        total = self._arc[-1]
        self.remaining = float(total - s)
        target = min(s + self.critics.carrot_time * self.v_des, total)
        self.carrot = np.array([np.interp(target, self._arc, points[:, 0]),
                                np.interp(target, self._arc, points[:, 1])])  # fmt: skip
        bearing = math.atan2(self.carrot[1] - pose[1], self.carrot[0] - pose[0])
        self.angle_on = abs(wrap_angle(pose[2] - bearing)) > self.critics.max_angle_to_carrot
        end = self.path.points[-1]
        self.goal = np.array([end[0], end[1], goal[2]])

    @property
    def wants_nominal(self) -> bool:
        """Whether :meth:`observe_nominal` may still change anything (the gate is not yet
        latched on)."""
        return self.path is not None and not self._going and self.critics.path_align_offset > 0

    def observe_nominal(self, end: np.ndarray, travelled: float) -> None:
        """Gate PathAlign by how far along the path the end ``(2,)`` [m] of the nominal rollout
        this iteration samples around lies beyond the robot (its nearest path point's arc
        length less the robot's), searched among the points no further along than the
        rollout's own length ``travelled`` [m] and a cell (a path that doubles back passes near
        itself); a problem that never calls this leaves PathAlign on."""
        if not self.wants_nominal:
            return
        start = self._arc[self._index]
        last = np.searchsorted(self._arc, start + travelled + self.field.resolution, "right")
        ahead = self._points[self._index : max(last, self._index + 1)]
        nearest = self._index + int(np.argmin(np.hypot(*(ahead - np.asarray(end)[:2]).T)))
        reach = self._arc[nearest] - start
        # Latched: once going, PathAlign stays on (a robot slowing in front of obstacles would
        # otherwise lose the pull around them).
        self._going = bool(reach >= self.critics.path_align_offset)
        self.align_on = self._going

    def _better(self, path: GlobalPath, costmap: Costmap, pose: np.ndarray) -> bool:
        """Whether ``path`` beats what is left of the current one by the switch margin (any
        plan does at a margin of 0)."""
        if self.planner.switch_margin == 0:
            return True
        left = np.concatenate([pose[None, :2], self._points[self._index + 1 :]])
        keep = polyline_cost(left, costmap, self.planner)
        new = polyline_cost(path.points, costmap, self.planner)
        return bool(new < (1.0 - self.planner.switch_margin) * keep)

    def _blocked(self, costmap: Costmap) -> bool:
        """Whether a path point ahead of the robot lies on an impassable cell of ``costmap``
        (past those the robot may be leaving, at the path's start); the straight run to a goal
        beyond the window is checked every two cells, so that an obstacle coming into view on
        it makes a new plan at once."""
        if self.path is None:
            return True
        values = costmap.values_at(self._points[self._index + 1 :], FREE)
        blocked = (values >= INSCRIBED) & (values != NO_INFORMATION)
        leaving = np.argmin(blocked) if blocked.any() else 0  # the first passable one
        return bool(blocked[leaving:].any()) if not blocked.all() else False

    def weights(self) -> dict[str, float]:
        """The critics' weights now, gated by the path left (0: off), times ``scale``;
        GoalAngle's 0 throughout where the goal's heading is not part of the task."""
        c, left = self.critics, self.remaining
        gated = {
            "cost": c.cost_weight / 254.0 if left >= c.cost_near_goal_distance else 0.0,
            "align": c.path_align_weight
            if left >= c.path_align_threshold and self.align_on
            else 0.0,
            "follow": c.path_follow_weight if left >= c.path_follow_threshold else 0.0,
            "angle": c.path_angle_weight
            if left >= c.path_angle_threshold and self.angle_on
            else 0.0,
            "goal": c.goal_weight if left <= c.goal_threshold else 0.0,
            "goal_angle": c.goal_angle_weight
            if left <= c.goal_angle_threshold and self.goal_heading
            else 0.0,
            "forward": c.prefer_forward_weight,
        }
        return {name: c.scale * weight for name, weight in gated.items()}


def path_cost_torch(
    guidance: PathGuidance,
    grade: torch.Tensor,
    grid: tuple[int, int, tuple[float, float], float],
    xs: torch.Tensor,
    ys: torch.Tensor,
    ths: torch.Tensor,
    v: torch.Tensor,
    collision_cost: float,
    dt: float,
) -> torch.Tensor:
    """``(M,)`` the critics' cost of rollouts ``xs, ys, ths`` ``(M, N)`` (poses after each step)
    with speeds ``v`` ``(M, N)``, on the costmap values ``grade`` (padded as the lane kernels
    read them: ``(H + 2) (W + 2)`` floats) of grid ``(H, W, origin, resolution)``."""
    w = guidance.weights()
    h, wd, origin, res = grid
    col = ((xs - origin[0]) / res + 1.0).clamp_(0.0, wd + 1.0).long()
    row = ((ys - origin[1]) / res + 1.0).clamp_(0.0, h + 1.0).long()
    c = grade[row * (wd + 2) + col]
    crash = c >= guidance.critics.collision_threshold
    graded = torch.where(crash, torch.zeros_like(c), c)
    f = guidance.field
    fd = torch.as_tensor(f.distance, device=xs.device).to(xs.dtype)
    fcol = ((xs - f.origin[0]) / f.resolution + 1.0).clamp_(0.0, f.width + 1.0).long()
    frow = ((ys - f.origin[1]) / f.resolution + 1.0).clamp_(0.0, f.height + 1.0).long()
    d_path = fd[frow * (f.width + 2) + fcol]
    gx, gy, gyaw = (float(g) for g in guidance.goal)
    d_goal = torch.hypot(xs - gx, ys - gy)
    yaw_err = wrap_angle(ths - gyaw).abs()
    mean = (w["cost"] * graded + w["align"] * d_path + w["goal"] * d_goal
            + w["goal_angle"] * yaw_err).mean(dim=1)  # fmt: skip
    cx, cy = (float(a) for a in guidance.carrot)
    xn, yn, thn = xs[:, -1], ys[:, -1], ths[:, -1]
    follow = torch.hypot(xn - cx, yn - cy)
    angle = wrap_angle(thn - torch.atan2(cy - yn, cx - xn)).abs()
    forward = (-v).clamp_(min=0.0).sum(dim=1) * dt
    total = mean + w["follow"] * follow + w["angle"] * angle + w["forward"] * forward
    return total + collision_cost * dt * crash.sum(dim=1).to(total.dtype)
