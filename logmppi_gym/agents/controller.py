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
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from logmppi_gym.agents.config import TORCH_DTYPES, MPPIConfig
from logmppi_gym.agents.plan import Plan
from logmppi_gym.agents.sampling import (
    CounterNoise,
    GaussianSampler,
    NLNSampler,
    NoiseStreams,
    as_channel_vector,
)
from logmppi_gym.agents.smoothing import SavitzkyGolay
from logmppi_gym.planning import (
    BlockUpdates,
    Perturbations,
    PlanningProblem,
    numpy_dtype,
    sample_block_size,
)


def importance_weights(costs: torch.Tensor, lambda_: float) -> torch.Tensor:
    """Normalised weights ``exp(-(S - min S) / lambda)`` ``(M,)`` in float64 (Eq. 4).

    Never overflows and never returns NaN: NaN and +inf costs count as the largest finite cost,
    so every weight is in [0, 1] and at least one (the best sample's) is positive. The numba
    kernels compute the same weights but set those under ``exp(WEIGHT_FLOOR)`` (e^-600) to 0.
    """
    big = torch.finfo(torch.float64).max
    s = torch.nan_to_num(costs.double(), nan=big, posinf=big, neginf=-big)
    z = (s - s.min()).div_(lambda_).neg_().exp_()
    return z.div_(z.sum())


def _sampler_from_config(config: MPPIConfig, control_dim: int) -> GaussianSampler | NLNSampler:
    if config.sampler == "gaussian":
        if config.nln_mu_ln is not None or config.nln_sigma_ln_sq is not None or config.nln_shared:
            raise ValueError("nln_* settings apply only to sampler='nln'")
        return GaussianSampler(config.noise_sigma, control_dim)
    variance = np.atleast_1d(np.asarray(config.noise_sigma, dtype=np.float64))
    if variance.ndim == 2:
        if not np.allclose(variance, np.diag(np.diag(variance))):
            raise ValueError(
                "noise_sigma for sampler='nln' must be diagonal (independent channels)"
            )
        variance = np.diag(variance)
    if variance.ndim != 1 or np.any(variance <= 0):
        raise ValueError(
            f"noise_sigma for sampler='nln' must be positive variances, scalar or ({control_dim},),"
            f" got {np.asarray(config.noise_sigma).tolist()}"
        )
    return NLNSampler(
        np.sqrt(variance),
        control_dim,
        mu_ln=config.nln_mu_ln,
        sigma_ln_sq=config.nln_sigma_ln_sq,
        shared=config.nln_shared,
    )


def _control_cost_matrix(config: MPPIConfig, sampler: Any, control_dim: int) -> np.ndarray:
    if config.control_cost_R is None:
        std_n = sampler.std_n if isinstance(sampler, NLNSampler) else sampler.std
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
        self.sampler = _sampler_from_config(config, m)
        self.sampler.bind(self.device, self.dtype)
        self.R = _control_cost_matrix(config, self.sampler, m)
        self._r_diag = bool(np.allclose(self.R, np.diag(np.diag(self.R))))
        kw = {"device": self.device, "dtype": self.dtype}
        self._R_t = torch.as_tensor(self.R, **kw)
        self._R_d = torch.as_tensor(np.diag(self.R).copy(), **kw)
        self._low = torch.as_tensor(np.asarray(problem.control_low, dtype=np.float64), **kw)
        self._high = torch.as_tensor(np.asarray(problem.control_high, dtype=np.float64), **kw)
        self._fold_low = self._low * config.overflow_scale
        self._fold_high = self._high * config.overflow_scale
        self.smoother = (
            SavitzkyGolay(config.sg_window, config.sg_order, config.horizon)
            if config.sg_window is not None
            else None
        )
        if self.smoother is not None:
            self.smoother.bind(self.device, self.dtype)
        problem.bind(self.device, self.dtype)
        self._fused = (
            self.sampler.fused
            if config.fused_kernels and self.device.type == "cpu" and self._r_diag
            else None
        )
        # The fused path's per-block sums and the last recipe (for the plan's samples).
        self._block_updates: BlockUpdates | None = None
        self._recipe: Perturbations | None = None
        # Preallocated: a fresh (M, N, m) tensor per iteration costs page faults, not just flops.
        if self._fused is None:
            shape = (config.num_samples, config.horizon, m)
            self._noise = torch.empty(shape, **kw)
            self._controls = torch.empty(shape, **kw)
            self._scratch = torch.empty(shape, **kw)
        else:
            # Samples last: (N * m, M) rows for the kernels and the update; made at the first
            # iteration that needs them (not at all when the problem draws its own samples).
            self._noise: torch.Tensor | None = None
            self._controls: torch.Tensor | None = None
            np_dtype = numpy_dtype(self.dtype)
            nln, std, mu_ln, std_ln = self._fused
            self._kernel_constants = (
                nln,
                *(np.asarray(a, dtype=np_dtype) for a in (std, mu_ln, std_ln)),
                *(np.asarray(a, dtype=np_dtype) for a in (problem.control_low,
                                                          problem.control_high)),
                *(np.asarray(config.overflow_scale * np.asarray(a, dtype=np.float64),
                             dtype=np_dtype) for a in (problem.control_low,
                                                       problem.control_high)),
                np.diag(self.R).astype(np_dtype),
                (0.5 * (1.0 - 1.0 / config.nu) * np.diag(self.R)).astype(np_dtype),
            )  # fmt: skip
        self.noise = CounterNoise() if self.device.type == "cpu" else NoiseStreams(self.device)
        self.U = torch.zeros((config.horizon, m), **kw)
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
        """Zero the nominal sequence; reseed the generator when ``seed`` is given."""
        self.U.zero_()
        self.plan = None
        if seed is not None:
            self.noise.seed(int(seed))

    def command(self, obs: Any) -> np.ndarray:
        """One MPPI iteration from an observation; returns ``u0`` ``(m,)`` float64 and shifts."""
        x0 = self.problem.update(obs)
        u0 = self.optimize(x0)
        self.shift()
        return u0

    def optimize(self, x0: torch.Tensor) -> np.ndarray:
        """Update ``U`` from state ``x0`` ``(n,)``; returns the new ``U[0]`` ``(m,)``."""
        start = time.perf_counter()
        cfg = self.config
        self.noise.advance()
        # The update comes with the draw where the problem's kernel drew the samples.
        drawn = self._draw_in_problem(x0)
        if drawn is not None:
            (costs, update), v = drawn, None
        else:
            du, v, control_cost = self._sample_and_perturb()
            costs, update = self.problem.evaluate(x0, v).cost + control_cost, None
        if self._fused is None:
            weights = importance_weights(costs, cfg.lambda_)
            ess, best = float(1.0 / weights.square().sum()), int(torch.argmax(weights))
            update = torch.tensordot(weights.to(self.dtype), du, dims=1)  # (N, m)
        else:
            from logmppi_gym.agents.kernels import importance_weights_into, weighted_sum

            weights = torch.empty(cfg.num_samples, dtype=torch.float64)
            ess, best = importance_weights_into(costs.numpy(), cfg.lambda_, weights.numpy())
            if update is None:
                update = torch.empty_like(self.U)
                weighted_sum(self._noise.numpy(), weights.numpy(), update.view(-1).numpy())
        u_new = self.U + update
        if self.smoother is not None:
            u_new = self.smoother(u_new)
        torch.clamp(u_new, self._low, self._high, out=u_new)
        self.U.copy_(u_new)
        self.plan = self._make_plan(x0, v, costs, weights, ess, best, start)
        return self.U[0].double().cpu().numpy()

    def shift(self) -> None:
        """Warm start: drop ``U[0]``, move the rest forward, last entry 0 (authors' code)."""
        self.U[:-1] = self.U[1:].clone()
        self.U[-1].zero_()

    def _perturbations(self, block: int) -> Perturbations:
        """This iteration's recipe for the samples (fused CPU path), ``block`` samples per
        parallel task; it keeps its own copy of ``U``, so that the plan can draw sample
        controls again after the update."""
        cfg = self.config
        nln, std, mu_ln, std_ln, low, high, fold_low, fold_high, r_diag, r_quad = (
            self._kernel_constants
        )
        return Perturbations(
            key=self.noise.key, nominal=self.U.view(-1).numpy().copy(), nln=nln, std=std,
            mu_ln=mu_ln, std_ln=std_ln, low=low, high=high, fold_low=fold_low,
            fold_high=fold_high, r_diag=r_diag, r_quad=r_quad,
            clip=cfg.clip_perturbation, noise_free=cfg.noise_free_sample,
            control_constant=0.5 * float((self.U * self.U * self._R_d).sum()),
            lambda_=cfg.lambda_, block=block,
        )  # fmt: skip

    def _draw_in_problem(self, x0: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor] | None:
        """``(costs (M,), update (N, m))`` when the problem draws, rolls out and weighs the
        samples in its own kernel (no ``(M, N, m)`` array at all); ``None`` when it cannot."""
        method = getattr(self.problem, "evaluate_perturbations", None)
        if self._fused is None or method is None:
            return None
        from logmppi_gym.agents.kernels import combine_block_updates

        cfg = self.config
        recipe = self._perturbations(sample_block_size(cfg.num_samples))
        blocks = -(-cfg.num_samples // recipe.block)
        out = self._block_updates
        if out is None or out.shifts.shape[0] != blocks:
            rows = cfg.horizon * self.problem.control_dim
            out = self._block_updates = BlockUpdates(
                cost=np.empty(cfg.num_samples, numpy_dtype(self.dtype)),
                shifts=np.empty(blocks),
                norms=np.empty(blocks),
                sums=np.empty((blocks, rows)),
            )
        if not method(x0, recipe, out):
            return None
        self._recipe = recipe
        update = torch.empty_like(self.U)
        combine_block_updates(out.shifts, out.norms, out.sums, cfg.lambda_, update.view(-1).numpy())
        return torch.from_numpy(out.cost), update

    def _sample_and_perturb(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Draw the perturbations and apply them: ``(e, v, control cost)``.

        ``v = clamp(U + du)`` ``(M, N, m)``; ``e`` ``(M, N, m)`` is the perturbation the update
        averages (``du``, zero for the noise-free sample, ``v - U`` when clipping); the control
        cost ``(M,)`` is ``dt * sum_k [(1-1/nu)/2 e^T R e + u^T R e + 1/2 u^T R u]``. On the CPU
        with diagonal noise and ``R`` this is one fused numba pass, and ``e`` and ``v`` are views
        of samples-last ``(N * m, M)`` storage.
        """
        cfg = self.config
        if self._fused is None:
            du = self.sampler.sample(self._noise, self.noise)
            return (du, *self._perturb_reference(du))
        from logmppi_gym.agents.kernels import sample_perturbations

        if self._noise is None:
            rows = (cfg.horizon * self.problem.control_dim, cfg.num_samples)
            self._noise = torch.empty(rows, dtype=self.dtype)
            self._controls = torch.empty(rows, dtype=self.dtype)
        cost = torch.empty(cfg.num_samples, dtype=self.dtype)
        recipe = self._perturbations(sample_block_size(cfg.num_samples))
        sample_perturbations(recipe, self._noise.numpy(), self._controls.numpy(), cost.numpy())
        shape = (cfg.horizon, self.problem.control_dim, cfg.num_samples)
        du = self._noise.view(shape).permute(2, 0, 1)
        v = self._controls.view(shape).permute(2, 0, 1)
        return du, v, cost.add_(recipe.control_constant).mul_(self.problem.dt)

    def _perturb_reference(self, du: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The torch path of :meth:`_sample_and_perturb` after the draw: any device, any ``R``.
        Returns ``(v, control cost)``; ``du`` becomes the perturbation the update uses."""
        cfg = self.config
        if cfg.noise_free_sample:
            du[0].zero_()
        v = torch.add(self.U, du, out=self._controls)
        if self.config.overflow_scale == 1.0:
            torch.clamp(v, self._low, self._high, out=v)
        else:
            over, under = v > self._high, v < self._low
            v.copy_(torch.where(over, self._fold_high, torch.where(under, self._fold_low, v)))
        if cfg.clip_perturbation:
            torch.sub(v, self.U, out=du)
        return v, self._control_cost(du)

    def _control_cost(self, eps: torch.Tensor) -> torch.Tensor:
        """``(M,)`` control cost of the perturbations ``eps`` ``(M, N, m)`` around ``U``."""
        a = 0.5 * (1.0 - 1.0 / self.config.nu)
        buf = self._scratch
        if self._r_diag:
            torch.mul(eps, self._R_d, out=buf)
            r_u = self.U * self._R_d
        else:
            torch.matmul(eps, self._R_t, out=buf)
            r_u = self.U @ self._R_t
        per_sample = buf.mul_(a).add_(r_u).mul_(eps).sum(dim=(1, 2))
        constant = 0.5 * (self.U * r_u).sum()
        return per_sample.add_(constant).mul_(self.problem.dt)

    def _sample_controls(
        self, controls: torch.Tensor | None, idx: torch.Tensor
    ) -> Callable[[], torch.Tensor]:
        """A function giving ``(K, N, m)`` the controls of samples ``idx``: copied now (the
        buffer is reused by the next iteration), or, when the problem drew the samples in its
        kernel and kept none, drawn again from this iteration's recipe when first asked for
        (0.4 ms for 64 samples, which an iteration nobody plots need not spend)."""
        if controls is not None:
            copy = controls[idx]
            return lambda: copy
        recipe, num_samples = self._recipe, self.config.num_samples
        shape = (idx.numel(), self.config.horizon, self.problem.control_dim)
        dtype = self.dtype

        def draw() -> torch.Tensor:
            from logmppi_gym.sample_kernels import sample_controls

            out = torch.empty(shape, dtype=dtype)
            samples = idx.numpy().astype(np.int64)
            sample_controls(recipe, num_samples, samples, out.view(shape[0], -1).numpy())
            return out

        return draw

    def _make_plan(
        self,
        x0: torch.Tensor,
        controls: torch.Tensor | None,
        costs: torch.Tensor,
        weights: torch.Tensor,
        ess: float,
        best: int,
        start: float,
    ) -> Plan:
        idx = self._plot_index
        if idx.numel() > 0:
            # The best sample goes first (in place of one of the others), so a viewer can always
            # show it.
            idx = idx.clone()
            idx[0] = best
        return Plan(
            x0=x0.clone(),
            nominal_controls_t=self.U.clone(),
            _make_sample_controls=self._sample_controls(controls, idx),
            sample_costs_t=costs[idx],
            sample_weights_t=weights[idx],
            ess=ess,
            min_cost=float(costs.min()),
            iteration_ms=(time.perf_counter() - start) * 1e3,
            _problem=self.problem,
        )
