"""The MPPI controller (Williams et al. 2017, as used by the log-MPPI paper, Sec. II-B).

log-MPPI is this same controller with ``sampler="nln"``: the noise sampler is a parameter.

One iteration, for a nominal sequence ``U`` ``(N, m)`` and the state ``x0``:
draw ``du`` ``(M, N, m)`` -> ``v = clamp(U + du)`` (or the authors' rule, ``overflow_scale``) ->
problem rolls out ``v`` -> state cost ``(M,)``
-> add the control cost -> weights ``exp(-(S - min S) / lambda)`` -> ``U += sum_m w_m du_m`` ->
Savitzky-Golay smoothing -> clamp ``U`` to the bounds -> apply ``U[0]`` -> shift ``U`` one step.

Control cost per step (paper Eq. 3), integrated with ``dt`` like the state cost:
``(1 - 1/nu)/2 du^T R du + u^T R du + 1/2 u^T R u``. By default (as in the authors' code) ``du``
there and in the update is the *drawn* perturbation, before clamping; with
``clip_perturbation=True`` it is the perturbation actually applied, ``clamp(U + du) - U``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch

from logmppi_gym.agents.backends import (
    FusedCPUBackend,
    Iteration,
    TorchBackend,
)
from logmppi_gym.agents.config import (
    COLOURED_SAMPLERS,
    KNOT_SAMPLERS,
    NLN_SAMPLERS,
    OU_SAMPLERS,
    SAMPLER_DEFAULTS,
    TORCH_DTYPES,
    MPPIConfig,
)
from logmppi_gym.agents.noise_filters import (
    KnotInterpolation,
    ar1_filter,
    coloured_filter,
    knot_matrix,
)
from logmppi_gym.agents.plan import Plan
from logmppi_gym.agents.sampling import (
    CounterNoise,
    FilteredGaussianSampler,
    FilteredNLNSampler,
    GaussianSampler,
    KnotSampler,
    NLNSampler,
    NoiseStreams,
    as_channel_vector,
)
from logmppi_gym.agents.smoothing import SavitzkyGolay
from logmppi_gym.planning import (
    PlanningProblem,
)


def _own(config: MPPIConfig, name: str) -> Any:
    """A correlated sampler's own setting ``name``: the config's, or its default."""
    value = getattr(config, name)
    return SAMPLER_DEFAULTS[name] if value is None else value


def _sampler_from_config(config: MPPIConfig, control_dim: int, dt: float) -> Any:
    """The sampler ``config.sampler`` names, for ``control_dim`` channels and control period
    ``dt`` [s] (the AR(1) samplers' step correlation)."""
    if config.sampler not in NLN_SAMPLERS:
        if config.nln_mu_ln is not None or config.nln_sigma_ln_sq is not None or config.nln_shared:
            raise ValueError(f"nln_* settings apply only to sampler in {NLN_SAMPLERS}")
    if config.sampler == "gaussian":
        return GaussianSampler(config.noise_sigma, control_dim)
    variance = np.atleast_1d(np.asarray(config.noise_sigma, dtype=np.float64))
    if variance.ndim == 2:
        if not np.allclose(variance, np.diag(np.diag(variance))):
            raise ValueError(
                f"noise_sigma for sampler={config.sampler!r} must be diagonal (independent "
                "channels)"
            )
        variance = np.diag(variance)
    if variance.ndim != 1 or np.any(variance <= 0):
        raise ValueError(
            f"noise_sigma for sampler={config.sampler!r} must be positive variances, scalar or "
            f"({control_dim},), got {np.asarray(config.noise_sigma).tolist()}"
        )
    std = np.sqrt(as_channel_vector(variance, "noise_sigma", control_dim))
    if config.sampler in KNOT_SAMPLERS:
        knots, kind = _own(config, "noise_knots"), _own(config, "noise_interpolation")
        matrix = knot_matrix(knots, config.horizon, kind)
        return KnotSampler(std, KnotInterpolation(matrix), control_dim)
    noise_filter = None
    if config.sampler in COLOURED_SAMPLERS:
        beta = _own(config, "noise_beta")
        noise_filter = coloured_filter(as_channel_vector(beta, "noise_beta", control_dim),
                                       config.horizon)  # fmt: skip
    elif config.sampler in OU_SAMPLERS:
        tau = as_channel_vector(_own(config, "noise_time_constant"), "noise_time_constant",
                                control_dim)  # fmt: skip
        if np.any(tau <= 0):
            raise ValueError(f"noise_time_constant must be > 0 s per channel, got {tau.tolist()}")
        noise_filter = ar1_filter(np.exp(-dt / tau))
    if config.sampler not in NLN_SAMPLERS:
        return FilteredGaussianSampler(std, noise_filter, control_dim)
    nln = NLNSampler(std, control_dim, mu_ln=config.nln_mu_ln,
                     sigma_ln_sq=config.nln_sigma_ln_sq, shared=config.nln_shared)  # fmt: skip
    return nln if noise_filter is None else FilteredNLNSampler(nln, noise_filter)


def _control_cost_matrix(config: MPPIConfig, sampler: Any, control_dim: int) -> np.ndarray:
    if config.control_cost_R is None:
        std_n = (
            sampler.std_n if isinstance(sampler, NLNSampler | FilteredNLNSampler) else sampler.std
        )
        return np.diag(config.control_cost_scale * config.lambda_ / std_n)
    r = np.asarray(config.control_cost_R, dtype=np.float64)
    if r.ndim <= 1:
        r = np.diag(as_channel_vector(r, "control_cost_R", control_dim))
    if r.shape != (control_dim, control_dim):
        raise ValueError(f"control_cost_R must be ({control_dim}, {control_dim}), got {r.shape}")
    if not np.allclose(r, r.T) or np.any(np.linalg.eigvalsh(r) < 0):
        raise ValueError(
            f"control_cost_R must be symmetric positive semi-definite, got {r.tolist()}"
        )
    return r


class MPPIController:
    """Generic MPPI over a :class:`~logmppi_gym.planning.PlanningProblem`.

    It keeps the nominal sequence ``U``, smooths and clamps it, and leaves the samples to one
    backend, chosen at construction (:mod:`logmppi_gym.agents.backends`): the fused numba
    kernels on the CPU with diagonal noise and ``R`` (unless ``fused_kernels=False``), else
    torch.

    Args:
        problem: the task.
        config: :class:`MPPIConfig`.
        seed: seed of the controller's noise generator.
    """

    def __init__(
        self, problem: PlanningProblem, config: MPPIConfig, seed: int | None = None
    ) -> None:
        self.problem = problem
        self.config = config
        self.device = torch.device(config.device)
        self.dtype = TORCH_DTYPES[config.dtype]
        m = problem.control_dim
        self.sampler = _sampler_from_config(config, m, problem.dt)
        self.sampler.bind(self.device, self.dtype)
        self.R = _control_cost_matrix(config, self.sampler, m)
        kw = {"device": self.device, "dtype": self.dtype}
        self._low = torch.as_tensor(np.asarray(problem.control_low, dtype=np.float64), **kw)
        self._high = torch.as_tensor(np.asarray(problem.control_high, dtype=np.float64), **kw)
        self.smoother = (
            SavitzkyGolay(config.sg_window, config.sg_order, config.horizon)
            if config.sg_window is not None
            else None
        )
        if self.smoother is not None:
            self.smoother.bind(self.device, self.dtype)
        problem.bind(self.device, self.dtype)
        r_diag = bool(np.allclose(self.R, np.diag(np.diag(self.R))))
        self.backend: TorchBackend | FusedCPUBackend
        # The fused kernels draw noise on independent channels (sampler.fused); correlated
        # channels go the torch way.
        fusable = self.sampler.fused is not None
        if config.fused_kernels and self.device.type == "cpu" and r_diag and fusable:
            self.backend = FusedCPUBackend(problem, config, self.sampler, self.R, self.dtype)
        else:
            self.backend = TorchBackend(problem, config, self.sampler, self.R, self.device,
                                        self.dtype)  # fmt: skip
        self.noise = CounterNoise() if self.device.type == "cpu" else NoiseStreams(self.device)
        self.U = torch.zeros((config.horizon, m), **kw)
        # On the fused path the update, smoothing and clamping of U are one numba call
        # (kernels.update_nominal), U[0] and the shift numpy: the dozen small torch calls of
        # the torch path cost ~0.3 ms an iteration in an episode, where caches are cold.
        self._fused_tail: tuple[np.ndarray, ...] | None = None
        if isinstance(self.backend, FusedCPUBackend):
            first, band = (
                self.smoother.band
                if self.smoother is not None
                else (np.arange(config.horizon, dtype=np.int64), np.ones((config.horizon, 1)))
            )
            self._fused_tail = (first, band, self._low.numpy(), self._high.numpy())
        k = config.plot_rollouts
        # The last k samples: i.i.d. draws, so a uniformly random subset, and adjacent in the
        # samples-last storage, so the plan's copy reads whole cache lines.
        self._plot_index = torch.arange(
            config.num_samples - k, config.num_samples, device=self.device
        )
        self.plan: Plan | None = None
        self.reset(seed)

    @property
    def noise_covariance(self) -> np.ndarray:
        """``(m, m)`` covariance ``Sigma_u`` of the drawn perturbations."""
        return self.sampler.covariance

    def reset(self, seed: int | None = None) -> None:
        """Zero the nominal sequence; reseed the generator when ``seed`` is given; reset the
        problem when it keeps state between steps (its ``reset``, where it has one)."""
        self.U.zero_()
        self.plan = None
        reset = getattr(self.problem, "reset", None)
        if callable(reset):
            reset()
        if seed is not None:
            self.noise.seed(int(seed))

    def command(self, obs: Any) -> np.ndarray:
        """One MPPI iteration from an observation; returns ``u0`` ``(m,)`` float64 and shifts."""
        x0 = self.problem.update(obs)
        observe = getattr(self.problem, "observe_nominal", None)
        if callable(observe):
            observe(x0, self.U)
        u0 = self.optimize(x0)
        self.shift()
        return u0

    def optimize(self, x0: torch.Tensor) -> np.ndarray:
        """Update ``U`` from state ``x0`` ``(n,)``; returns the new ``U[0]`` ``(m,)``."""
        start = time.perf_counter()
        self.noise.advance()
        it = self.backend.iterate(x0, self.U, self.noise)
        if self._fused_tail is None:
            u_new = self.U + it.update
            if self.smoother is not None:
                u_new = self.smoother(u_new)
            torch.clamp(u_new, self._low, self._high, out=u_new)
            self.U.copy_(u_new)
        else:
            from logmppi_gym.agents.kernels import update_nominal

            update_nominal(self.U.numpy(), it.update.numpy(), *self._fused_tail)
        self.plan = self._make_plan(x0, it, start)
        # A copy: for float64 on the CPU a view would share U's memory, and the shift that
        # follows in command() would overwrite it with U[1].
        if self._fused_tail is not None:
            return self.U.numpy()[0].astype(np.float64)
        return self.U[0].to(device="cpu", dtype=torch.float64, copy=True).numpy()

    def shift(self) -> None:
        """Warm start: drop ``U[0]``, move the rest forward, last entry 0 (authors' code)."""
        if self._fused_tail is not None:
            u = self.U.numpy()
            u[:-1] = u[1:]  # numpy copies overlapping ranges as if through a buffer
            u[-1] = 0.0
            return
        self.U[:-1] = self.U[1:].clone()
        self.U[-1].zero_()

    def _make_plan(self, x0: torch.Tensor, it: Iteration, start: float) -> Plan:
        index = _BestFirst(self._plot_index, it)
        return Plan(
            x0=x0.clone(),
            nominal_controls_t=self.U.clone(),
            iteration_ms=(time.perf_counter() - start) * 1e3,
            _iteration=it,
            _index=index,
            _make_sample_controls=self.backend.sample_controls(it, index),
            _problem=self.problem,
            global_path=getattr(self.problem, "path", None),
        )


class _BestFirst:
    """The kept samples' indices, made on first call: ``base`` with the best sample first (in
    place of one of the others), so that a viewer can always show it."""

    def __init__(self, base: torch.Tensor, it: Iteration) -> None:
        self._base, self._it = base, it
        self._index = None  # made on the first call

    def __call__(self) -> torch.Tensor:
        if self._index is None:
            index = self._base
            if index.numel() > 0:
                index = index.clone()
                index[0] = self._it.best
            self._index = index
        return self._index
