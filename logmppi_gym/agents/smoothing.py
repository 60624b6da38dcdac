"""Savitzky-Golay smoothing of a control sequence along time, on the controller's device."""

from __future__ import annotations

import numpy as np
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


def savgol_coefficients(window: int, order: int) -> np.ndarray:
    """The ``(window,)`` float64 weights that give a window's centre value of its least-squares
    polynomial of degree ``order`` (``scipy.signal.savgol_coeffs(window, order, use="dot")``).

    The minimum-norm solution of ``A c = e_0`` with ``A[j, k] = t_k^j`` over the window's offsets
    ``t_k``, as scipy solves it; offsets scaled to [-1, 1] keep ``A`` well conditioned and leave
    that solution unchanged (each row of ``A`` only gets a factor, and row 0 none).
    """
    half = window // 2
    t = np.arange(-half, half + 1, dtype=np.float64) / max(half, 1)
    a = t[None, :] ** np.arange(order + 1, dtype=np.float64)[:, None]
    e0 = np.zeros(order + 1)
    e0[0] = 1.0
    return np.linalg.lstsq(a, e0, rcond=None)[0]


def savgol_matrix(window: int, order: int, horizon: int) -> np.ndarray:
    """The ``(horizon, horizon)`` float64 matrix of the filter with ``mode='mirror'``: the
    sequence is reflected about its end samples (``c b | a b c d | c b``), which
    needs ``window <= horizon``."""
    check_savgol(window, order, horizon)
    half = window // 2
    weights = savgol_coefficients(window, order)
    rows = np.arange(horizon)[:, None]
    cols = rows + np.arange(-half, half + 1)[None, :]
    cols = np.abs(cols)  # reflect about sample 0
    cols = np.where(cols > horizon - 1, 2 * (horizon - 1) - cols, cols)  # and about N - 1
    matrix = np.zeros((horizon, horizon))
    np.add.at(matrix, (np.broadcast_to(rows, cols.shape), cols), weights[None, :])
    return matrix


def band_of(matrix: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """``(first, coefficients)``: row ``i`` of the square ``matrix`` ``(N, N)`` as its ``width``
    consecutive columns from ``first[i]`` ``(N,)`` int64 on, ``coefficients`` ``(N, width)``
    float64, so that ``(matrix @ x)[i] = coefficients[i] @ x[first[i] : first[i] + width]``.
    The columns start at ``i - width // 2``, moved to lie within ``[0, N)``; ``ValueError`` when
    a row has a nonzero outside them (a mirrored Savitzky-Golay matrix has none)."""
    horizon = matrix.shape[0]
    if not 1 <= width <= horizon:
        raise ValueError(f"band width must be in [1, {horizon}], got {width}")
    first = np.clip(np.arange(horizon) - width // 2, 0, horizon - width).astype(np.int64)
    columns = first[:, None] + np.arange(width)[None, :]
    coefficients = np.take_along_axis(matrix, columns, axis=1)
    outside = matrix.copy()
    np.put_along_axis(outside, columns, 0.0, axis=1)
    if np.any(outside != 0.0):
        raise ValueError(f"the matrix has nonzeros outside a band of width {width}")
    return first, coefficients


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
        # The filter is linear: one (N, N) matrix does it as a single small matmul, much faster
        # than a padded conv1d (docs/lab-notes.md).
        self._matrix_np = savgol_matrix(self.window, self.order, int(horizon))
        # The same filter as a band of `window` columns per row, for the CPU kernel that
        # updates the nominal sequence (agents.kernels.update_nominal).
        self.band = band_of(self._matrix_np, self.window)
        self.bind(torch.device("cpu"), torch.float32)

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        self._matrix = torch.as_tensor(self._matrix_np, device=device, dtype=dtype)

    def __call__(self, sequence: torch.Tensor) -> torch.Tensor:
        """Smooth ``sequence`` ``(N, m)`` along its first axis; returns a new ``(N, m)`` tensor."""
        return self._matrix @ sequence
