"""The controller's settings (:class:`MPPIConfig`): the paper's values by default, checked at
construction, every field an override ``make_agent`` accepts."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import ArrayLike

from logmppi_gym.agents.smoothing import check_savgol
from logmppi_gym.checks import is_int, is_number

# The paper's two, and each with its noise correlated over the horizon (docs/samplers.md):
# coloured 1/f^beta noise and AR(1) (Ornstein-Uhlenbeck) noise, alone or as log-MPPI's normal
# factor; and Gaussian knots interpolated over the horizon.
SAMPLERS = ("gaussian", "nln", "coloured", "coloured-nln", "ou", "ou-nln", "knots")
COLOURED_SAMPLERS = ("coloured", "coloured-nln")
OU_SAMPLERS = ("ou", "ou-nln")
KNOT_SAMPLERS = ("knots",)
NLN_SAMPLERS = ("nln", "coloured-nln", "ou-nln")
# The correlated samplers' own settings when left None (beyond the paper; docs/samplers.md):
# pink noise (Eberhard et al., ICLR 2023), a tenth of the paper's 5 s horizon, a knot a second.
SAMPLER_DEFAULTS = {"noise_beta": 1.0, "noise_time_constant": 0.5, "noise_knots": 6,
                    "noise_interpolation": "cubic"}  # fmt: skip
_SWITCHES = ("nln_shared", "clip_perturbation", "noise_free_sample", "fused_kernels", "kernel_team")
TORCH_DTYPES = {"float32": torch.float32, "float64": torch.float64}


@dataclass
class MPPIConfig:
    """Controller settings. Defaults are the paper's navigation values (Sec. IV-B1); the presets
    in :mod:`logmppi_gym.agents.presets` hold each task's values.

    Attributes:
        num_samples: ``M`` rollouts per iteration.
        horizon: ``N`` steps (``t_p = N * dt``).
        lambda_: temperature ``lambda`` > 0 of the weights ``exp(-(S - min S) / lambda)``
            (Eq. 4): a larger ``lambda`` spreads the weight over more samples.
        sampler: ``"gaussian"`` (MPPI), ``"nln"`` (log-MPPI), or either with its (normal)
            noise correlated over the horizon: ``"coloured"`` / ``"coloured-nln"``
            (``1/f^beta`` noise, exponent ``noise_beta``), ``"ou"`` / ``"ou-nln"`` (AR(1)
            noise, time constant ``noise_time_constant``), ``"knots"`` (``noise_knots``
            Gaussian knots interpolated over the horizon); :data:`SAMPLERS`.
        noise_sigma: Gaussian: ``Sigma_u`` as a scalar, ``(m,)`` variances or ``(m, m)``;
            NLN: ``Sigma_n``, the variances of the normal factor, scalar or ``(m,)``; the
            correlated samplers: each step's variances (diagonal), as the white ones.
        noise_beta: coloured samplers: the spectrum's exponent per channel (scalar or
            ``(m,)``) in ``[0, 2]``: 0 white, 1 pink, 2 red; ``None``: 1 (pink noise, the
            choice of Eberhard et al., ICLR 2023).
        noise_time_constant: AR(1) samplers: the time constant ``tau`` [s] > 0 per channel
            (scalar or ``(m,)``), a step-to-step correlation of ``exp(-dt / tau)``; ``None``:
            0.5 s.
        noise_knots, noise_interpolation: the knots sampler: knots per channel, from the
            horizon's first step to its last (``None``: 6, one a second at the paper's 5 s),
            and ``"linear"`` or ``"cubic"`` (``None``: cubic, Catmull-Rom through the knots).
        nln_mu_ln, nln_sigma_ln_sq: explicit log-normal parameters ``(m,)``; ``None`` takes the
            paper's rule from ``sqrt(noise_sigma)``.
        nln_shared: one log-normal pair for all channels from the mean std (authors' code).
        nu: exploration variance ``nu`` >= 1 of the control cost.
        control_cost_R: ``R`` as ``(m,)`` diagonal or ``(m, m)``; ``None`` means
            ``control_cost_scale * lambda * Sigma_n^(-1/2)`` (paper: ``R = lambda Sigma_n^-1/2``).
        control_cost_scale: factor of that rule (the cartpole uses 1/2).
        sg_window, sg_order: Savitzky-Golay window (odd, <= horizon) and order; ``sg_window=None``
            switches smoothing off.
        clip_perturbation: use the applied (bounded) perturbation in the cost and update.
        overflow_scale: a sampled control beyond a bound is set to ``overflow_scale`` times that
            bound in the rollouts: 1 clamps it (ours); 0.6 is the authors' rule (their
            ``jackal.py``, ``ctrl_scale``), which makes samples over the speed limit slow and so
            pulls the mean speed below ``v_des``. The nominal ``U`` is clamped to the bounds
            after each update either way (the authors' is not; the robot saturates it).
        noise_free_sample: make sample 0 noise-free (authors' code).
        num_plot_rollouts: how many sampled rollouts the plan diagnostics keep, at most
            ``num_samples``; ``None``: 64, or every sample when there are fewer.
        fused_kernels: on the CPU, draw, perturb and cost the samples in one numba pass, samples
            last (where the noise and ``R`` are diagonal); ``False`` uses the torch reference
            path. On the CPU both draw the same noise (:class:`CounterNoise`).
        kernel_team: on that fused path with two numba threads, run the driver's blocks on
            the caller and a helper thread of the backend's own instead of OpenMP's, and let
            the helper draw the next iteration's noise while the caller is between iterations
            (Linux on x86-64; :mod:`logmppi_gym.agents.fused.team`). The same results to the
            bit either way.
        device: torch device string.
        dtype: ``"float32"`` or ``"float64"``.
    """

    num_samples: int = 2500  # Sec. IV-B1
    horizon: int = 250  # t_p = 5 s at 50 Hz, Sec. IV-B1
    lambda_: float = 0.572  # MPPI, Sec. IV-B1
    sampler: str = "gaussian"
    noise_sigma: ArrayLike = (0.023, 0.028)  # Sigma_u of MPPI, Sec. IV-B1
    noise_beta: ArrayLike | None = None  # beyond the paper
    noise_time_constant: ArrayLike | None = None  # [s], beyond the paper
    noise_knots: int | None = None  # beyond the paper
    noise_interpolation: str | None = None  # beyond the paper
    nln_mu_ln: ArrayLike | None = None
    nln_sigma_ln_sq: ArrayLike | None = None
    nln_shared: bool = False
    nu: float = 1200.0  # Sec. IV-B1
    control_cost_R: ArrayLike | None = None
    control_cost_scale: float = 1.0  # R = lambda * Sigma_n^(-1/2), Sec. IV-B1
    sg_window: int | None = 51  # Sec. IV-B1
    sg_order: int = 3  # Sec. IV-B1
    clip_perturbation: bool = False
    overflow_scale: float = 1.0
    noise_free_sample: bool = True
    num_plot_rollouts: int | None = None
    fused_kernels: bool = True
    kernel_team: bool = True
    device: str = "cpu"
    dtype: str = "float32"

    def __post_init__(self) -> None:
        for name in ("num_samples", "horizon", "num_plot_rollouts"):
            value = getattr(self, name)
            if name == "num_plot_rollouts" and value is None:
                continue
            minimum = 0 if name == "num_plot_rollouts" else 1
            if not is_int(value) or value < minimum:
                raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
        for name in _SWITCHES:
            value = getattr(self, name)
            if not isinstance(value, bool | np.bool_):
                raise ValueError(f"{name} must be True or False, got {value!r}")
        if self.num_plot_rollouts is not None and self.num_plot_rollouts > self.num_samples:
            raise ValueError(
                f"num_plot_rollouts must be at most num_samples ({self.num_samples}), got "
                f"{self.num_plot_rollouts}"
            )
        if not (is_number(self.lambda_) and math.isfinite(self.lambda_)) or self.lambda_ <= 0:
            raise ValueError(f"lambda_ must be a finite number > 0, got {self.lambda_!r}")
        if self.sampler not in SAMPLERS:
            raise ValueError(f"sampler must be one of {SAMPLERS}, got {self.sampler!r}")
        for name, owners in (("noise_beta", COLOURED_SAMPLERS),
                             ("noise_time_constant", OU_SAMPLERS), ("noise_knots", KNOT_SAMPLERS),
                             ("noise_interpolation", KNOT_SAMPLERS)):  # fmt: skip
            if getattr(self, name) is not None and self.sampler not in owners:
                raise ValueError(f"{name} applies only to sampler in {owners}, got sampler="
                                 f"{self.sampler!r}")  # fmt: skip
        if not (is_number(self.nu) and self.nu >= 1):
            raise ValueError(f"nu must be a number >= 1, got {self.nu!r}")
        if not (is_number(self.control_cost_scale) and 0 <= self.control_cost_scale < math.inf):
            raise ValueError(
                f"control_cost_scale must be a finite number >= 0, got {self.control_cost_scale!r}"
            )
        if not (is_number(self.overflow_scale) and 0 <= self.overflow_scale <= 1):
            raise ValueError(
                f"overflow_scale must be a number in [0, 1], got {self.overflow_scale!r}"
            )
        if self.sg_window is not None:
            check_savgol(self.sg_window, self.sg_order, self.horizon)
        if self.dtype not in TORCH_DTYPES:
            raise ValueError(f"dtype must be one of {tuple(TORCH_DTYPES)}, got {self.dtype!r}")
        try:
            torch.device(self.device)
        except (RuntimeError, TypeError):
            raise ValueError(f"device must be a torch device string, got {self.device!r}") from None

    @property
    def plot_rollouts(self) -> int:
        """The number of sampled rollouts the plan keeps (``num_plot_rollouts`` resolved)."""
        if self.num_plot_rollouts is None:
            return min(64, self.num_samples)
        return self.num_plot_rollouts

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The names of the settings (what ``make_agent`` accepts as overrides)."""
        return tuple(f.name for f in dataclasses.fields(cls))
