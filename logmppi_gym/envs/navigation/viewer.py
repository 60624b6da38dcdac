"""Matplotlib view of a navigation env: obstacles, robot footprint, path, the route's goals,
the observed costmap (lethal, inflated and unknown cells in distinct colours, the window's edge),
the lidar's returns, and a controller's plan."""

from __future__ import annotations

import math
from typing import Any

import matplotlib
import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection, PolyCollection
from matplotlib.patches import Circle, Rectangle

from logmppi_gym.envs.rendering import Canvas


class NavigationViewer:
    """Draws the world once per reset and updates the moving artists every frame."""

    def __init__(self, width: int = 600, height: int = 600, view: float = 16.0) -> None:
        self.canvas = Canvas(width, height)
        self.ax = self.canvas.figure.add_axes((0.0, 0.0, 1.0, 1.0))
        self.ax.set_aspect("equal")
        # No ticks: drawing tick labels took more than half of a frame; a text gives the pose.
        self.ax.set_axis_off()
        self.view = view
        self._world: Any = None  # the world whose obstacles are drawn
        self._costmap = self.ax.imshow(np.zeros((2, 2, 4), dtype=np.uint8), origin="lower",
                                       interpolation="nearest", zorder=0)  # fmt: skip
        # Cost -> RGBA once, as a lookup table: faster than colormapping every frame. Inflated
        # cells in purples by cost, inscribed in violet, lethal in black, unknown in grey (as
        # the paper's Fig. 1b and Fig. 7), free transparent.
        lut = (matplotlib.colormaps["Purples"](0.25 + 0.6 * np.arange(256) / 252.0) * 255).astype(
            np.uint8
        )
        lut[:, 3] = np.where(np.arange(256) == 0, 0, 150)
        lut[253] = (120, 40, 170, 200)
        lut[254] = (20, 20, 20, 230)
        lut[255] = (190, 190, 190, 110)
        self._lut = lut
        self._window = self.ax.add_patch(Rectangle((0, 0), 1, 1, fill=False, ec="0.35", lw=1.0,
                                                   ls="--", zorder=1))  # fmt: skip
        (self._hits,) = self.ax.plot([], [], ".", color="tab:green", ms=1.5, zorder=4)
        (self._route,) = self.ax.plot([], [], ":", color="tab:green", lw=1.0, zorder=2)
        (self._path,) = self.ax.plot([], [], color="tab:blue", lw=1.5, zorder=3)
        self._robot = self.ax.add_patch(Circle((0, 0), 0.22, color="tab:orange", zorder=5))
        (self._heading,) = self.ax.plot([], [], color="k", lw=1.5, zorder=6)
        (self._goals,) = self.ax.plot([], [], "*", color="tab:green", ms=14, zorder=4)
        # A margin of a few pixels on every side: the text is never cut at the frame's edge.
        self._label = self.ax.text(0.015, 0.985, "", transform=self.ax.transAxes, va="top",
                                   family="monospace", fontsize=9)  # fmt: skip
        self._obstacles: EllipseCollection | None = None
        self._boxes: PolyCollection | None = None
        # Moving discs (pedestrians): drawn every frame, with their heading and recent track.
        self._walkers = EllipseCollection([], [], [], units="xy", offsets=np.zeros((0, 2)),
                                          offset_transform=self.ax.transData,
                                          facecolor="tab:olive", edgecolor="k", lw=0.5,
                                          zorder=5)  # fmt: skip
        self.ax.add_collection(self._walkers)
        self._walker_heading = LineCollection([], colors="k", linewidths=1.0, zorder=6)
        self.ax.add_collection(self._walker_heading)
        self._walker_tracks = LineCollection([], colors="tab:olive", linewidths=0.8, alpha=0.7,
                                             zorder=4)  # fmt: skip
        self.ax.add_collection(self._walker_tracks)
        self._rollouts = LineCollection([], cmap="viridis", linewidths=0.6, alpha=0.6, zorder=3)
        self.ax.add_collection(self._rollouts)
        (self._nominal,) = self.ax.plot([], [], color="tab:cyan", lw=2.0, zorder=4)
        # The global path a guided controller follows, over the costmap.
        (self._global_path,) = self.ax.plot([], [], color="tab:purple", lw=1.2, ls="--",
                                            zorder=4)  # fmt: skip

    def draw(self, env: Any) -> None:
        world = env.world
        if world is not self._world:
            for old in (self._obstacles, self._boxes):
                if old is not None:
                    old.remove()
            # The world's truth, pale under the lidar costmap (which is what the robot knows).
            alpha = 0.35 if env.sensor.name == "lidar" else 1.0
            # One circle path with per-obstacle offsets: faster to draw than a patch per tree.
            d = 2 * world.radii
            self._obstacles = EllipseCollection(
                d, d, np.zeros_like(d), units="xy", offsets=world.centers,
                offset_transform=self.ax.transData, color="tab:red", alpha=alpha, zorder=2,
            )  # fmt: skip
            self.ax.add_collection(self._obstacles)
            self._boxes = PolyCollection(_box_corners(world.boxes), color="tab:brown",
                                         alpha=alpha, zorder=2)  # fmt: skip
            self.ax.add_collection(self._boxes)
            self._world = world  # a reference: an id could be reused by the next world
        cm = env.local_costmap()
        h, w = cm.shape
        # Every other cell: the overlay is resampled to the screen, and half the cells cost a
        # quarter of the time at no visible loss at this size.
        self._costmap.set_data(self._lut[cm.data[::2, ::2]])
        self._costmap.set_extent((cm.origin[0], cm.origin[0] + w * cm.resolution,
                                  cm.origin[1], cm.origin[1] + h * cm.resolution))  # fmt: skip
        self._window.set_xy(cm.origin)
        self._window.set_width(w * cm.resolution)
        self._window.set_height(h * cm.resolution)
        hit_points = getattr(env.sensor, "hit_points", None)
        hits = hit_points() if hit_points is not None else np.zeros((0, 2))
        self._hits.set_data(hits[:, 0], hits[:, 1])
        path = np.asarray(env.path)
        self._path.set_data(path[:, 0], path[:, 1])
        x, y, th = env.pose
        r = env.robot.footprint_radius
        self._robot.set_center((x, y))
        self._robot.set_radius(r)
        self._heading.set_data([x, x + r * math.cos(th)], [y, y + r * math.sin(th)])
        plan = getattr(env, "plan", None)
        if plan is not None:
            # Sampled rollouts coloured by weight (light: low, dark: high), as the paper's Fig. 4.
            states = plan.sample_states
            self._rollouts.set_segments([st[:, :2] for st in states])
            w = plan.sample_weights
            self._rollouts.set_array(np.log10(np.maximum(w, 1e-12)))
            nominal = plan.nominal_states
            self._nominal.set_data(nominal[:, 0], nominal[:, 1])
        else:
            self._rollouts.set_segments([])
            self._nominal.set_data([], [])
        guide = getattr(plan, "global_path", None)
        guide = np.zeros((0, 2)) if guide is None else guide
        self._global_path.set_data(guide[:, 0], guide[:, 1])
        self._draw_walkers(env)
        goals = np.array([g[:2] for g in env.mission.goals])
        self._goals.set_data(goals[:, 0], goals[:, 1])
        route = np.vstack([env.mission.start[:2], goals])
        self._route.set_data(route[:, 0], route[:, 1])
        half = self.view / 2
        self.ax.set_xlim(x - half, x + half)
        self.ax.set_ylim(y - half, y + half)
        v, wz = env.velocity
        self._label.set_text(
            f"t={env.steps * env.robot.dt:6.2f} s  x={x:6.2f} y={y:6.2f} m  v={v:4.2f} m/s  "
            f"w={wz:+5.2f} rad/s"
        )

    def _draw_walkers(self, env: Any) -> None:
        moving = env.moving_obstacles()
        if moving is None:
            self._walkers.set_offsets(np.zeros((0, 2)))
            self._walkers.set_widths([])
            self._walkers.set_heights([])
            self._walkers.set_angles([])
            self._walker_heading.set_segments([])
            self._walker_tracks.set_segments([])
            return
        centers, radii = moving
        d = 2 * np.asarray(radii)
        self._walkers.set_offsets(centers)
        self._walkers.set_widths(d)
        self._walkers.set_heights(d)
        self._walkers.set_angles(np.zeros_like(d))
        if getattr(env, "crowd", None) is not None:
            v = env.crowd.velocities
            speed = np.maximum(np.hypot(*v.T), 1e-9)[:, None]
            tips = centers + v / speed * np.asarray(radii)[:, None]
            self._walker_heading.set_segments(np.stack([centers, tips], axis=1))
            tracks = env.pedestrian_tracks()
            self._walker_tracks.set_segments(np.transpose(tracks, (1, 0, 2)))


def _box_corners(boxes: np.ndarray) -> np.ndarray:
    """``(B, 4, 2)`` corners [m] of boxes ``(B, 5)`` (centre, half length, half width, yaw)."""
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=np.float64)
    local = signs[None] * boxes[:, None, 2:4]
    c, s = np.cos(boxes[:, 4])[:, None], np.sin(boxes[:, 4])[:, None]
    x = local[..., 0] * c - local[..., 1] * s + boxes[:, None, 0]
    y = local[..., 0] * s + local[..., 1] * c + boxes[:, None, 1]
    return np.stack([x, y], axis=-1)
