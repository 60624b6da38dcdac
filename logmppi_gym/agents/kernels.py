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
    for i in numba.prange(num_samples):
        total = 0.0
        for k in range(horizon):
            for j in range(dim):
                u = nominal[k, j]
                if noise_free_sample and i == 0:
                    d = 0.0
                elif use_factor:
                    d = std[j] * normal[i, k, j] * factor[i, k, j]
                else:
                    d = std[j] * normal[i, k, j]
                v = min(max(u + d, low[j]), high[j])
                controls_out[i, k, j] = v
                if clip_perturbation:
                    d = v - u
                normal[i, k, j] = d
                total += r_diag[j] * (quad * d * d + u * d)
        cost_out[i] = total
