"""Matplotlib rendering shared by the envs (Agg, no pygame).

A :class:`Canvas` owns one figure that is drawn again for every frame (artists are created once
and updated), so a frame costs a redraw, not a new figure.
"""

from __future__ import annotations

import os
import sys
import warnings

import numpy as np

RENDER_MODES = ["human", "rgb_array"]


# Whether this process has been told that 'human' frames go nowhere (told once).
_warned_headless = False


def has_display() -> bool:
    """Whether a window can be shown: macOS and Windows have one; elsewhere ``DISPLAY`` or
    ``WAYLAND_DISPLAY`` must be set."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def check_render_mode(render_mode: str | None) -> None:
    """``ValueError`` for an unknown mode. ``"human"`` without a display works, drawing every
    frame off screen, and says so once per process (a warning), so that code written for a
    desktop, Gymnasium's checker included, also runs on a server."""
    global _warned_headless
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be one of {RENDER_MODES} or None, got {render_mode!r}")
    if render_mode == "human" and not has_display() and not _warned_headless:
        _warned_headless = True
        warnings.warn(
            "render_mode='human' without a display (DISPLAY and WAYLAND_DISPLAY are unset): "
            "frames are drawn off screen and not shown; use render_mode='rgb_array' to get "
            "them, or gymnasium.wrappers.RecordVideo",
            UserWarning,
            stacklevel=3,
        )


class Canvas:
    """One off-screen figure of ``width`` x ``height`` pixels."""

    def __init__(self, width: int = 600, height: int = 400, dpi: int = 100) -> None:
        # matplotlib is imported here, not with the envs: an env that never draws (training,
        # evaluation workers) does not pay for its import.
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.figure = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.figure)
        self._window = None

    def rgb(self) -> np.ndarray:
        """Draw and return the frame, ``(H, W, 3)`` uint8."""
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def show(self) -> None:
        """Show the frame in a window (``render_mode='human'``)."""
        import matplotlib.pyplot as plt

        frame = self.rgb()
        if self._window is None:
            plt.ion()
            fig, ax = plt.subplots()
            ax.set_axis_off()
            self._window = (fig, ax.imshow(frame))
        else:
            self._window[1].set_data(frame)
        self._window[0].canvas.draw_idle()
        plt.pause(0.001)

    def close(self) -> None:
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None


def present(canvas: Canvas, render_mode: str | None) -> np.ndarray | None:
    """What ``env.render()`` returns for ``render_mode``: the frame, or ``None`` after showing it
    in a window (``"human"``; without a display the frame is drawn and dropped)."""
    if render_mode == "human":
        if has_display():
            canvas.show()
        else:
            canvas.rgb()
        return None
    return canvas.rgb()
