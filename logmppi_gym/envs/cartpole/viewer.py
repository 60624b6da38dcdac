"""The cartpole drawn with matplotlib."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.patches import Rectangle

from logmppi_gym.envs.rendering import Canvas
from logmppi_gym.models.cartpole import CartPoleParams


class CartPoleViewer:
    """Track, cart, pole and a force arrow."""

    def __init__(self, params: CartPoleParams) -> None:
        self.params = params
        self.canvas = Canvas(600, 400)
        ax = self.canvas.figure.add_axes((0, 0, 1, 1))
        ax.set_xlim(-3.0, 3.0)
        ax.set_ylim(-1.6, 1.6)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.axhline(0.0, color="0.4", lw=2, zorder=0)
        self.ax = ax
        self.cart = ax.add_patch(Rectangle((-0.25, -0.12), 0.5, 0.24, color="tab:blue", zorder=2))
        (self.pole,) = ax.plot([0, 0], [0, -params.pole_length], color="tab:brown", lw=4, zorder=3)
        (self.tip,) = ax.plot([0], [-params.pole_length], "o", color="tab:red", ms=10, zorder=4)
        self.arrow = ax.annotate(
            "",
            xy=(0, 0),
            xytext=(0, 0),
            arrowprops={"arrowstyle": "->", "color": "tab:green", "lw": 2},
        )
        self.label = ax.text(-2.9, 1.4, "", fontsize=10, family="monospace")

    def update(self, state: np.ndarray, force: float) -> None:
        x, _, theta, _ = (float(v) for v in state)
        # Keep the cart in view by wrapping the drawing position on a 6 m wide window.
        shown = (x + 3.0) % 6.0 - 3.0
        length = self.params.pole_length
        tip = (shown + length * math.sin(theta), -length * math.cos(theta))
        self.cart.set_xy((shown - 0.25, -0.12))
        self.pole.set_data([shown, tip[0]], [0.0, tip[1]])
        self.tip.set_data([tip[0]], [tip[1]])
        arrow = 0.8 * force / self.params.max_force
        self.arrow.xy = (shown + arrow, -0.3)
        self.arrow.set_position((shown, -0.3))
        self.label.set_text(f"x={x:+.2f} m  theta={theta:+.2f} rad  F={force:+.1f} N")
