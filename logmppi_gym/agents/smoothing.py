"""Savitzky-Golay smoothing of a control sequence along time, on the controller's device."""

from __future__ import annotations

import numpy as np
import scipy.signal
import torch


def check_savgol(window: int, order: int, horizon: int) -> None:
    """Raise ``ValueError`` unless ``(window, order)`` is a valid filter for ``horizon`` steps.

    The rule for a window longer than the horizon: it is rejected, never shortened silently;
    pass ``sg_window`` <= ``horizon`` (or ``sg_window=None`` to switch smoothing off).
    """
    if not isinstance(window, int | np.integer) or window < 1 or window % 2 == 0:
        raise ValueError(f"sg_window must be a positive odd integer, got {window!r}")
    if not isinstance(order, int | np.integer) or order < 0 or order >= window:
        raise ValueError(
            f"sg_order must be an integer in [0, sg_window) = [0, {window}), got {order!r}"
        )
    if window > horizon:
        raise ValueError(
            f"sg_window {window} is longer than the horizon {horizon}; allowed: odd values in "
            f"({order}, {horizon}], or sg_window=None to switch smoothing off"
        )


class SavitzkyGolay:
    """Savitzky-Golay filter per control channel along time, ``mode='mirror'`` at both ends
    (as ``scipy.signal.savgol_filter(..., mode='mirror')``, which the authors use).

    Args:
        window: odd window length [steps].
        order: polynomial order, ``< window``.
        horizon: sequence length ``N`` the filter is applied to, ``>= window``.
    """

    def __init__(self, window: int, order: int, horizon: int) -> None:
        check_savgol(window, order, horizon)
        self.window = int(window)
        self.order = int(order)
        # The filter is linear: one (N, N) matrix, built by filtering the identity, does it as a
        # single small matmul, much faster than a padded conv1d (docs/performance.md).
        self._matrix_np = scipy.signal.savgol_filter(
            np.eye(horizon), self.window, self.order, axis=0, mode="mirror"
        )
        self.bind(torch.device("cpu"), torch.float32)

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        self._matrix = torch.as_tensor(self._matrix_np, device=device, dtype=dtype)

    def __call__(self, sequence: torch.Tensor) -> torch.Tensor:
        """Smooth ``sequence`` ``(N, m)`` along its first axis; returns a new ``(N, m)`` tensor."""
        return self._matrix @ sequence
