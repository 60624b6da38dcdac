"""Fused CPU kernel of the controller's per-sample work (numba): noise transform, perturb,
clamp and control cost in one pass over the ``(M, N, m)`` samples.

The torch code in :mod:`logmppi_gym.agents.mppi` and :mod:`logmppi_gym.agents.sampling` does the
same on any device and is the reference this kernel is tested against. The NLN's log-normal
factor is exponentiated by torch beforehand: its vectorised ``exp`` is several times faster than
numba's scalar one here.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(parallel=True, fastmath=True, cache=True)
def perturb_and_control_cost(
    nominal: np.ndarray,
    normal: np.ndarray,
    factor: np.ndarray,
    use_factor: bool,
    std: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    r_diag: np.ndarray,
    quad: float,
    clip_perturbation: bool,
    noise_free_sample: bool,
    controls_out: np.ndarray,
    cost_out: np.ndarray,
) -> None:
    """Build perturbations, controls and control costs in one pass.

    Inputs: standard normal draws ``normal`` ``(M, N, m)``; for NLN also the log-normal
    ``factor`` of the same shape. The perturbation is ``du = std z`` (Gaussian) or
    ``du = std z factor`` (NLN). Writes ``v = clamp(U + du, low, high)`` into ``controls_out``
    and ``sum_k sum_j R_j (quad e^2 + U e)`` into ``cost_out`` ``(M,)``, with ``e = du`` or,
    when ``clip_perturbation``, ``e = v - U``. ``e`` replaces ``normal``: the update averages it.
    With ``noise_free_sample``, sample 0 has ``e = 0``.
    """
    num_samples, horizon, dim = normal.shape
    length = horizon * dim
    # Flat per-element constants keep the inner loop branch-free, so it vectorises.
    u = nominal.reshape(length)
    scale = np.empty(length, dtype=normal.dtype)
    lo = np.empty(length, dtype=normal.dtype)
    hi = np.empty(length, dtype=normal.dtype)
    r = np.empty(length, dtype=normal.dtype)
    for e in range(length):
        j = e % dim
        scale[e], lo[e], hi[e], r[e] = std[j], low[j], high[j], r_diag[j]
    z = normal.reshape(num_samples, length)
    f = factor.reshape(num_samples, length)
    out = controls_out.reshape(num_samples, length)
    for i in numba.prange(num_samples):
        if noise_free_sample and i == 0:
            for e in range(length):
                z[i, e] = 0.0
                out[i, e] = min(max(u[e], lo[e]), hi[e])
            cost_out[i] = 0.0
            continue
        total = 0.0
        for e in range(length):
            d = scale[e] * z[i, e]
            if use_factor:
                d *= f[i, e]
            v = min(max(u[e] + d, lo[e]), hi[e])
            out[i, e] = v
            if clip_perturbation:
                d = v - u[e]
            z[i, e] = d
            total += r[e] * (quad * d * d + u[e] * d)
        cost_out[i] = total
