"""Goal-directed navigation on a costmap as a :class:`~logmppi_gym.planning.PlanningProblem`.

Cost of a rollout (Sec. IV-B1, Eq. 12, and the authors' code):
``dt * sum_{k=1..N} [(x_k - x_f)^T Q (x_k - x_f) + 1e7 C_crash(x_k)]``, with
``Q = Diag(5, 5, 2)`` for ``v_des <= 1`` m/s, else ``Diag(2.5, 2.5, 2)``. The heading error is
wrapped to ``[-pi, pi)``. Heading target (authors' rule): the robot's current heading while it is
farther than ``heading_switch_distance`` (0.4 m) from the goal, then the goal's yaw.
``C_crash`` is 1 when any of the 4 footprint points (ahead, behind, left and right of the centre
at the footprint radius, 0.22 m) lies on a cell with cost > 0 other than 255 (unknown, unless
``NavigationCost.unknown_is_obstacle``); points off the map count as free. The points turn
with the heading ``theta``; the authors' code turns them by ``-theta``, which
``NavigationCost(footprint_rotation="authors")`` reproduces (the cross of points is the same
where ``theta`` is a multiple of 45 deg). Rollouts are not cut short at a collision.

``NavigationCost(guidance="path")`` replaces this cost by a global path's critics
(:mod:`.path_critics`, :mod:`.path_kernels`; ``docs/guidance.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import torch

from logmppi_gym.checks import settings_of
from logmppi_gym.envs.navigation.costmap import NO_INFORMATION, Costmap
from logmppi_gym.envs.navigation.global_path import PathPlannerConfig
from logmppi_gym.envs.navigation.path_critics import PathCritics, PathGuidance, path_cost_torch
from logmppi_gym.models import unicycle
from logmppi_gym.models.unicycle import JACKAL, DiffDriveParams
from logmppi_gym.planning import LaneTask, Rollouts, numpy_dtype


class Occupancy(NamedTuple):
    """The grid that the collision cost reads, padded by a free one-cell border where footprint
    points off the map land, in rows of ``row_length`` cells: the cell of map column ``j`` and
    row ``i`` (``i`` along +y) is ``mask[(i + 1) * row_length + j + 1]``, and a point ``(x, y)``
    [m] lies in map column ``floor((x - origin[0]) / resolution)``."""

    mask: np.ndarray  # ((height + 2) * row_length,) in the problem's dtype: 1 occupied, 0 free
    height: int  # map rows [cells]
    width: int  # map columns [cells]
    origin: tuple[float, float]  # the map's lower-left corner [m]
    resolution: float  # [m per cell]
    # Cells from one padded row to the next: the power of two at or above width + 2 (the
    # footprint windows find a cell's row and column from its index's bits); free past the border.
    row_length: int


@dataclass(frozen=True)
class NavigationCost:
    """Weights of the navigation cost (Sec. IV-B1), or the path critics that replace it.

    ``guidance=None`` (the default) is the paper's goal-only cost; ``guidance="path"`` plans a
    global path on the observed costmap (:mod:`.global_path`, settings ``planner``) and scores
    rollouts by the path critics (:mod:`.path_critics`, weights ``critics``) instead: the goal's
    quadratic cost and the four-point crash rule give way to the path terms and a graded cost of
    the cell under the robot, with ``collision_cost`` per step on an impassable cell. ``critics``
    and ``planner`` take their dataclass or a mapping of its fields.
    """

    collision_cost: float = 1e7  # per colliding step, Eq. 12
    heading_switch_distance: float = 0.4  # [m], authors' code
    # Unknown (255) cells are free for the collision cost, as in the authors' code; True makes
    # them obstacles (a cautious robot in an unexplored map).
    unknown_is_obstacle: bool = False
    # The 4 footprint points turn with the heading ("heading"), or by minus it ("authors"), as
    # the authors' get_crash does (its rotation matrix is the transpose of the body-to-world one).
    footprint_rotation: str = "heading"
    guidance: str | None = None  # None: the paper's cost; "path": a global path and its critics
    critics: PathCritics = field(default_factory=PathCritics)
    planner: PathPlannerConfig = field(default_factory=PathPlannerConfig)

    rotations = ("heading", "authors")
    guidances = (None, "path")

    def __post_init__(self) -> None:
        if self.footprint_rotation not in self.rotations:
            raise ValueError(f"footprint_rotation must be one of {list(self.rotations)}, got "
                             f"{self.footprint_rotation!r}")  # fmt: skip
        if self.guidance not in self.guidances:
            raise ValueError(f"guidance must be one of {list(self.guidances)}, got "
                             f"{self.guidance!r}")  # fmt: skip
        object.__setattr__(self, "critics", settings_of("critics", PathCritics, self.critics))
        object.__setattr__(self, "planner", settings_of("planner", PathPlannerConfig,
                                                        self.planner))  # fmt: skip

    @property
    def footprint_sin_sign(self) -> float:
        """The sign of ``sin(theta)`` in the footprint points' offsets: -1 for the authors'."""
        return -1.0 if self.footprint_rotation == "authors" else 1.0

    @staticmethod
    def state_weights(v_des: float) -> tuple[float, float, float]:
        """Diagonal of ``Q``: (5, 5, 2) for ``v_des <= 1`` m/s, else (2.5, 2.5, 2) (Sec. IV-B1)."""
        return (5.0, 5.0, 2.0) if v_des <= 1.0 else (2.5, 2.5, 2.0)


# Mask bits that tell the lane kernels to look each footprint point up alone.
_NO_BITS = np.zeros(0, np.uint32)


class NavigationProblem:
    """Unicycle with ``[v, w]`` in ``[v_min, v_des] x [-w_max, w_max]`` on a costmap.

    Observations it reads (the navigation envs' Dict): ``pose`` ``(3,)``, ``goal`` ``(3,)``,
    ``costmap`` ``(1, H, W)`` uint8, ``costmap_origin`` ``(2,)`` [m], ``costmap_resolution``
    ``(1,)`` [m].

    Args:
        v_des: desired (maximum) speed [m/s].
        robot: limits and footprint.
        cost: cost weights.
        name: the task's name, the key of the controller presets (``"navigation"``, or
            ``"navigation-indoor"`` for Table III's longer horizon).
        use_kernel: on the CPU, offer the rollout as numba lane kernels
            (:mod:`~logmppi_gym.envs.navigation.kernels`, :meth:`lane_task`), which the
            controller's fused driver runs; ``False``: only the torch path, which also serves
            CUDA and is the reference the kernels are tested against.
        goal_heading: whether the goal's yaw is part of the task (the env's
            ``Mission.use_heading``); with ``guidance="path"``, ``False`` turns GoalAngle off.
            The paper's cost ignores it (its heading target is the authors' rule).

    Attribute ``window_lookups`` (default ``True``): the kernels look up the footprint points
    of 16 samples at once where the target has AVX-512
    (:mod:`~logmppi_gym.envs.navigation.footprint_window`); ``False`` looks every point up
    alone, the same costs (for comparing the two).
    """

    state_dim = 3
    control_dim = 2

    def __init__(
        self,
        v_des: float,
        robot: DiffDriveParams = JACKAL,
        cost: NavigationCost | None = None,
        use_kernel: bool = True,
        name: str = "navigation",
        goal_heading: bool = True,
    ) -> None:
        if not 0 < v_des <= robot.v_max:
            raise ValueError(f"v_des must be in (0, {robot.v_max}] m/s, got {v_des}")
        self.name = name
        self.v_des = float(v_des)
        self.robot = robot
        self.cost = cost or NavigationCost()
        self.use_kernel = use_kernel
        self.dt = robot.dt
        v_min = -v_des if robot.allow_reverse else 0.0
        self.control_low = np.array([v_min, -robot.w_max])
        self.control_high = np.array([v_des, robot.w_max])
        self.q_xy, _, self.q_theta = NavigationCost.state_weights(v_des)
        self.device, self.dtype = torch.device("cpu"), torch.float32
        self.goal = np.zeros(3)
        self.heading_target = 0.0
        from logmppi_gym.envs.navigation.footprint_window import has_window_lookups

        self._mask_np: np.ndarray | None = None
        # The mask's column bits (an array) for the lane task; None where the kernels compile
        # without the footprint windows, which read them.
        self._bits_np = None
        self._target_windows = has_window_lookups()
        self.window_lookups = True
        self._mask: torch.Tensor | None = None
        self.guidance = None
        if self.cost.guidance == "path":
            self.guidance = PathGuidance(self.cost.critics, self.cost.planner, self.v_des,
                                         self.dt, goal_heading)  # fmt: skip
        self._costmap: Costmap | None = None
        self._grade_np: np.ndarray | None = None
        self._grade: torch.Tensor | None = None

    @property
    def path(self) -> np.ndarray | None:
        """``(P, 2)`` [m] the global path the critics follow (``guidance="path"``), from the
        robot's position at its last plan; ``None`` without guidance or before a plan."""
        if self.guidance is None or self.guidance.path is None:
            return None
        return self.guidance.path.points

    def reset(self) -> None:
        """Forget the global path (a new episode); the controller's ``reset`` calls it."""
        if self.guidance is not None:
            self.guidance.reset()

    def observe_nominal(self, x0: torch.Tensor, controls: torch.Tensor) -> None:
        """Look at the nominal sequence ``controls`` ``(N, 2)`` the next iteration samples around,
        from ``x0`` ``(3,)``: where its rollout ends gates PathAlign (the controller's
        ``command`` calls this after :meth:`update`)."""
        if self.guidance is None or not self.guidance.wants_nominal:
            return
        from logmppi_gym.models.unicycle import rollout_components

        u = controls.detach().cpu().double()
        xs, ys, _ = rollout_components(x0.detach().cpu().double(), u[None], self.dt)
        travelled = float(u[:, 0].abs().sum()) * self.dt
        self.guidance.observe_nominal(np.array([float(xs[0, -1]), float(ys[0, -1])]), travelled)

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        self.device, self.dtype = torch.device(device), dtype
        self._mask = None  # made again, on the new device, when the torch path needs it
        if self._mask_np is not None:
            self._mask_np = self._mask_np.astype(numpy_dtype(dtype))
        self._grade = None
        if self._grade_np is not None:
            self._grade_np = self._grade_np.astype(numpy_dtype(dtype))

    def set_costmap(self, costmap: Costmap) -> None:
        """Use ``costmap`` for the collision cost (an env's obs does this through ``update``)."""
        from logmppi_gym.envs.navigation.footprint_window import WINDOW, column_bits, row_length
        from logmppi_gym.envs.navigation.kernels import occupancy_mask

        data = np.ascontiguousarray(costmap.data, dtype=np.uint8)
        h, w = data.shape
        # The kernel gathers from a mask in its own float type (SIMD gathers need 32 bits). The
        # buffer is kept from map to map of one size: the kernels read it only while the
        # controller iterates on this map.
        length = row_length(w + 2)
        size, dtype = (h + 2) * length, numpy_dtype(self.dtype)
        if self._mask_np is None or self._mask_np.shape != (size,) or self._mask_np.dtype != dtype:
            self._mask_np = np.empty(size, dtype=dtype)
        # 256 matches no uint8 value: unknown cells then count as obstacles like any cost > 0.
        occupancy_mask(data, 256 if self.cost.unknown_is_obstacle else NO_INFORMATION, length,
                       self._mask_np)  # fmt: skip
        if self._target_windows:
            if self._bits_np is None or self._bits_np.shape != (size + WINDOW,):
                self._bits_np = np.empty(size + WINDOW, dtype=np.uint32)
            column_bits(self._mask_np, length, self._bits_np)
        self._mask = None
        self._row_length = length
        self._map_shape = (h, w)
        self._origin = (float(costmap.origin[0]), float(costmap.origin[1]))
        self._resolution = float(costmap.resolution)
        if self.guidance is not None:
            self._costmap = costmap
            # The values the Cost critic reads, on a free border; unknown cells free, or lethal.
            grade = np.pad(data.astype(dtype), 1)
            grade[1:-1, 1:-1][data == NO_INFORMATION] = 254 if self.cost.unknown_is_obstacle else 0
            self._grade_np = grade.ravel()
            self._grade = None

    @property
    def occupancy(self) -> Occupancy | None:
        """The last costmap as the collision cost sees it (``None`` before one arrived), for a
        task of one's own written against the same map (the benchmark's user task)."""
        if self._mask_np is None:
            return None
        return Occupancy(self._mask_np, *self._map_shape, self._origin, self._resolution,
                         self._row_length)  # fmt: skip

    def update(self, obs: dict[str, Any]) -> torch.Tensor:
        pose = np.asarray(obs["pose"], dtype=np.float64).reshape(3)
        self.goal = np.asarray(obs["goal"], dtype=np.float64).reshape(3)
        if "costmap" in obs:
            data = np.asarray(obs["costmap"]).reshape(np.shape(obs["costmap"])[-2:])
            origin = np.asarray(obs["costmap_origin"], dtype=np.float64).reshape(2)
            resolution = float(np.asarray(obs["costmap_resolution"]).reshape(-1)[0])
            self.set_costmap(Costmap(data.astype(np.uint8, copy=False), origin, resolution))
        near = math.hypot(*(self.goal[:2] - pose[:2])) <= self.cost.heading_switch_distance
        self.heading_target = float(self.goal[2]) if near else float(pose[2])
        if self.guidance is not None and self._costmap is not None:
            self.guidance.update(self._costmap, pose, self.goal)
        # (on the CPU a third of torch.as_tensor's time; .to is then a no-op)
        return torch.from_numpy(pose.astype(numpy_dtype(self.dtype))).to(self.device)

    def lane_task(self, x0: torch.Tensor, dtype: np.dtype) -> LaneTask | None:
        """The rollout as lane kernels at ``x0`` (:mod:`~logmppi_gym.envs.navigation.kernels`),
        constants in ``dtype``; ``None`` off the CPU, with ``use_kernel=False`` or before a
        costmap arrives."""
        if not (self.use_kernel and self.device.type == "cpu" and self._mask_np is not None):
            return None
        if self.guidance is not None:
            self._ensure_path(x0)
            return self._path_lane_task(x0, dtype)
        from logmppi_gym.envs.navigation.kernels import lane_constants

        h, w = self._map_shape
        params = self._kernel_params(dtype)
        context = (self._kernel_pose(x0, dtype), params, self._kernel_mask(dtype),
                   lane_constants(w, h, dtype), np.int32(self._row_length),
                   self._bits_np if self.window_lookups and self._bits_np is not None
                   else _NO_BITS)  # fmt: skip
        return LaneTask("logmppi_gym.envs.navigation.kernels", context)

    def _path_lane_task(self, x0: torch.Tensor, dtype: np.dtype) -> LaneTask:
        """The lane task of the path critics (:mod:`~logmppi_gym.envs.navigation.path_kernels`)."""
        from logmppi_gym.envs.navigation.path_kernels import PARAMS, lane_constants

        g, f = self.guidance, self.guidance.field
        w = g.weights()
        h, wd = self._map_shape
        values = dict(
            dt=self.dt, origin_x=self._origin[0], origin_y=self._origin[1],
            inv_resolution=1.0 / self._resolution, field_origin_x=f.origin[0],
            field_origin_y=f.origin[1], field_inv_resolution=1.0 / f.resolution,
            collision_threshold=g.critics.collision_threshold, cost_weight=w["cost"],
            align_weight=w["align"], goal_weight=w["goal"], goal_x=g.goal[0], goal_y=g.goal[1],
            goal_yaw=g.goal[2], goal_angle_weight=w["goal_angle"],
            forward_weight=w["forward"] * self.dt, carrot_x=g.carrot[0], carrot_y=g.carrot[1],
            follow_weight=w["follow"], angle_weight=w["angle"],
            collision_cost=self.cost.collision_cost,
        )  # fmt: skip
        params = np.array([values[name] for name in PARAMS], dtype=dtype)
        grade = self._grade_np if self._grade_np.dtype == dtype else self._grade_np.astype(dtype)
        context = (self._kernel_pose(x0, dtype), params, grade,
                   f.distance.astype(dtype, copy=False),
                   lane_constants(wd, h, f.width, f.height, dtype))  # fmt: skip
        return LaneTask("logmppi_gym.envs.navigation.path_kernels", context)

    def _ensure_path(self, x0: torch.Tensor) -> None:
        """Plan from ``x0`` when a costmap came without an :meth:`update` (set directly)."""
        if self.guidance.path is None:
            pose = x0.detach().cpu().double().numpy()
            self.guidance.update(self._costmap, pose, self.goal)

    def rollout(self, x0: torch.Tensor, controls: torch.Tensor) -> torch.Tensor:
        """States ``(M, N + 1, 3)`` of ``controls`` ``(M, N, 2)`` from ``x0``."""
        return unicycle.rollout(x0, controls, self.dt)

    def _kernel_params(self, dtype: np.dtype) -> np.ndarray:
        """The constants of :data:`~logmppi_gym.envs.navigation.kernels.PARAMS`, in its order."""
        from logmppi_gym.envs.navigation.kernels import PARAMS

        values = dict(
            dt=self.dt, goal_x=self.goal[0], goal_y=self.goal[1],
            heading_target=self.heading_target, q_xy=self.q_xy, q_theta=self.q_theta,
            origin_x=self._origin[0], origin_y=self._origin[1],
            inv_resolution=1.0 / self._resolution,
            footprint_cells=self.robot.footprint_radius / self._resolution,
            collision_cost=self.cost.collision_cost,
            footprint_sin_cells=self.cost.footprint_sin_sign * self.robot.footprint_radius
            / self._resolution,
        )  # fmt: skip
        return np.array([values[name] for name in PARAMS], dtype=dtype)

    def _kernel_mask(self, dtype: np.dtype) -> np.ndarray:
        return self._mask_np if self._mask_np.dtype == dtype else self._mask_np.astype(dtype)

    @staticmethod
    def _kernel_pose(x0: torch.Tensor, dtype: np.dtype) -> np.ndarray:
        return x0.detach().cpu().numpy().astype(dtype)

    def evaluate(self, x0: torch.Tensor, controls: torch.Tensor) -> Rollouts:
        """Costs of ``controls`` ``(M, N, 2)`` from ``x0`` by torch: any device, vectorised
        over samples and time (Eq. 12)."""
        xs, ys, ths = unicycle.rollout_components(x0, controls, self.dt)
        x, y, th = xs[:, 1:], ys[:, 1:], ths[:, 1:]
        if self.guidance is not None and self._costmap is not None:
            self._ensure_path(x0)
            if self._grade is None:
                self._grade = torch.as_tensor(self._grade_np, device=self.device)
            grid = (*self._map_shape, self._origin, self._resolution)
            cost = path_cost_torch(self.guidance, self._grade, grid, x, y, th, controls[..., 0],
                                   self.cost.collision_cost, self.dt)  # fmt: skip
            return Rollouts(cost=cost, components=(xs, ys, ths))
        gx, gy = float(self.goal[0]), float(self.goal[1])
        dth = torch.remainder(th - self.heading_target + math.pi, 2 * math.pi).sub_(math.pi)
        step_cost = (x - gx).square_().add_((y - gy).square_()).mul_(self.q_xy)
        step_cost.add_(dth.square_().mul_(self.q_theta))
        if self._mask_np is not None:
            crash = self.collisions(x, y, th)
            step_cost.add_(crash.to(step_cost.dtype).mul_(self.cost.collision_cost))
        cost = step_cost.sum(dim=1).mul_(self.dt)
        return Rollouts(cost=cost, components=(xs, ys, ths))

    def collisions(self, x: torch.Tensor, y: torch.Tensor, th: torch.Tensor) -> torch.Tensor:
        """Bool, the shape of ``x``: any footprint point of the pose ``(x, y, th)`` [m, m, rad] on
        an occupied cell of the current costmap (points off the map are free)."""
        h, w = self._map_shape
        res = self._resolution
        r_cells = self.robot.footprint_radius / res
        # Points ahead, behind, left and right, in cells: (+-a, +-b) combinations below.
        a = torch.cos(th).mul_(r_cells)
        b = torch.sin(th).mul_(r_cells * self.cost.footprint_sin_sign)
        gx = (x - self._origin[0]).div_(res).add_(1.0)  # +1: the padded border
        gy = (y - self._origin[1]).div_(res).add_(1.0)
        if self._mask is None:
            self._mask = torch.as_tensor(self._mask_np > 0, device=self.device)
        crash = torch.zeros(x.shape, dtype=torch.bool, device=x.device)
        for ox, oy, sx, sy in ((a, b, 1, 1), (a, b, -1, -1), (b, a, -1, 1), (b, a, 1, -1)):
            col = torch.add(gx, ox, alpha=sx).clamp_(0.0, w + 1.0).long()
            row = torch.add(gy, oy, alpha=sy).clamp_(0.0, h + 1.0).long()
            crash |= self._mask[row.mul_(self._row_length).add_(col)]
        return crash
