"""Where one MPPI iteration's samples are drawn, perturbed, costed and weighed.

:class:`TorchBackend` works on any device and with any ``R``: the sampler fills ``(M, N, m)``
tensors and torch does the rest (the reference of the fast path). :class:`FusedCPUBackend`, on
the CPU with diagonal noise and ``R``, hands the iteration's recipe
(:class:`~logmppi_gym.planning.Perturbations`) to numba kernels: the fused driver, which draws,
rolls out and weighs in one pass, when the problem has a lane task
(:mod:`logmppi_gym.agents.fused`), or the shared perturbation kernel and the problem's rollout
otherwise. The controller (:class:`~logmppi_gym.agents.controller.MPPIController`)
picks one at construction and keeps the nominal sequence, the smoothing and the plan.
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np
import torch

from logmppi_gym.agents import fused
from logmppi_gym.agents.config import MPPIConfig
from logmppi_gym.agents.fused import sync
from logmppi_gym.agents.fused.team import KernelTeam
from logmppi_gym.agents.noise_filters import KnotInterpolation, RecursiveNoiseFilter
from logmppi_gym.agents.sampling import CounterNoise, GaussianSampler, NLNSampler, NoiseStreams
from logmppi_gym.planning import (
    BlockUpdates,
    Perturbations,
    PlanningProblem,
    numpy_dtype,
    sample_block_size,
)


class Iteration:
    """One iteration's outcome.

    Attributes:
        costs: ``(M,)`` each sample's total cost ``S`` (state and control).
        update: ``(N, m)`` the weighted mean perturbation (Eq. 4) to add to ``U``.
        controls: ``(M, N, m)`` the sampled controls, or ``None`` when the fused driver drew
            them and kept none.
        weights: ``(M,)`` float64, normalised.
        ess: effective sample size ``1 / sum w^2``.
        best: index of the largest weight.

    The weights, ``ess`` and ``best`` are the backend's when it needed them for the update,
    else (the fused driver, whose update comes from its blocks' sums) computed from the costs
    on first access: an episode that reads only the controls spends nothing on them.
    """

    def __init__(self, costs: torch.Tensor, update: torch.Tensor, controls: torch.Tensor | None,
                 lambda_: float, weights: torch.Tensor | None = None, ess: float | None = None,
                 best: int | None = None) -> None:  # fmt: skip
        self.costs = costs
        self.update = update
        self.controls = controls
        self._lambda = lambda_
        self._weighed = None if weights is None else (weights, ess, best)

    def _weigh(self) -> tuple[torch.Tensor, float, int]:
        if self._weighed is None:
            from logmppi_gym.agents.kernels import importance_weights_into

            weights = np.empty(self.costs.shape[0], np.float64)
            ess, best = importance_weights_into(self.costs.numpy(), self._lambda, weights)
            self._weighed = (torch.from_numpy(weights), float(ess), int(best))
        return self._weighed

    @property
    def weights(self) -> torch.Tensor:
        return self._weigh()[0]

    @property
    def ess(self) -> float:
        return self._weigh()[1]

    @property
    def best(self) -> int:
        return self._weigh()[2]


class TorchBackend:
    """Samples ``(M, N, m)`` from the sampler and torch arithmetic: any device, any ``R``."""

    def __init__(
        self,
        problem: PlanningProblem,
        config: MPPIConfig,
        sampler: GaussianSampler | NLNSampler,
        R: np.ndarray,
        device: torch.device,
        dtype: torch.dtype,
    ) -> None:
        self.problem = problem
        self.config = config
        self.sampler = sampler
        kw = {"device": device, "dtype": dtype}
        self.dtype = dtype
        self.r_diag = bool(np.allclose(R, np.diag(np.diag(R))))
        self.R = torch.as_tensor(R, **kw)
        self.R_diag = torch.as_tensor(np.diag(R).copy(), **kw)
        self.low = torch.as_tensor(np.asarray(problem.control_low, dtype=np.float64), **kw)
        self.high = torch.as_tensor(np.asarray(problem.control_high, dtype=np.float64), **kw)
        self.fold_low = self.low * config.overflow_scale
        self.fold_high = self.high * config.overflow_scale
        # Preallocated: a fresh (M, N, m) tensor per iteration costs page faults, not just flops.
        shape = (config.num_samples, config.horizon, problem.control_dim)
        self.noise = torch.empty(shape, **kw)
        self.controls = torch.empty(shape, **kw)
        self.scratch = torch.empty(shape, **kw)

    def iterate(
        self, x0: torch.Tensor, U: torch.Tensor, source: NoiseStreams | CounterNoise
    ) -> Iteration:
        """Draw, perturb, roll out and weigh the samples around ``U`` ``(N, m)``."""
        du, v, control_cost = self.perturb(U, source)
        costs = fused.evaluate(self.problem, x0, v).cost + control_cost
        weights = importance_weights(costs, self.config.lambda_)
        ess, best = float(1.0 / weights.square().sum()), int(torch.argmax(weights))
        update = torch.tensordot(weights.to(self.dtype), du, dims=1)  # (N, m)
        return Iteration(costs, update, v, self.config.lambda_, weights, ess, best)

    def perturb(
        self, U: torch.Tensor, source: NoiseStreams | CounterNoise
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(e, v, control cost)``: ``v = clamp(U + du)`` ``(M, N, m)`` (or the authors' rule),
        ``e`` the perturbation the update averages (``du``, zero for the noise-free sample,
        ``v - U`` when clipping), the control cost ``(M,)`` ``dt * sum_k [(1-1/nu)/2 e^T R e +
        u^T R e + 1/2 u^T R u]`` (Eq. 3)."""
        cfg = self.config
        du = self.sampler.sample(self.noise, source)
        if cfg.noise_free_sample:
            du[0].zero_()
        v = torch.add(U, du, out=self.controls)
        if cfg.overflow_scale == 1.0:
            torch.clamp(v, self.low, self.high, out=v)
        else:
            over, under = v > self.high, v < self.low
            v.copy_(torch.where(over, self.fold_high, torch.where(under, self.fold_low, v)))
        if cfg.clip_perturbation:
            torch.sub(v, U, out=du)
        return du, v, self.control_cost(U, du)

    def control_cost(self, U: torch.Tensor, eps: torch.Tensor) -> torch.Tensor:
        """``(M,)`` control cost (Eq. 3) of the perturbations ``eps`` ``(M, N, m)`` around
        ``U``."""
        a = 0.5 * (1.0 - 1.0 / self.config.nu)
        buf = self.scratch
        if self.r_diag:
            torch.mul(eps, self.R_diag, out=buf)
            r_u = U * self.R_diag
        else:
            torch.matmul(eps, self.R, out=buf)
            r_u = U @ self.R
        per_sample = buf.mul_(a).add_(r_u).mul_(eps).sum(dim=(1, 2))
        constant = 0.5 * (U * r_u).sum()
        return per_sample.add_(constant).mul_(self.problem.dt)

    def sample_controls(
        self, it: Iteration, index: Callable[[], torch.Tensor]
    ) -> Callable[[], torch.Tensor]:
        """A function giving ``(K, N, m)`` the controls of the samples ``index()``, copied now
        (the buffer is reused by the next iteration)."""
        copy = it.controls[index()]
        return lambda: copy


class FusedCPUBackend:
    """numba kernels over samples-last storage, from the iteration's recipe: CPU, diagonal
    noise and ``R``. Draws agree with :class:`TorchBackend` draw for draw (the counter noise)."""

    def __init__(
        self,
        problem: PlanningProblem,
        config: MPPIConfig,
        sampler: GaussianSampler | NLNSampler,
        R: np.ndarray,
        dtype: torch.dtype,
    ) -> None:
        self.problem = problem
        self.config = config
        self.dtype = dtype
        self._r_diag64 = np.diag(R).astype(np.float64)
        self.np_dtype = np_dtype = numpy_dtype(dtype)
        self.block = sample_block_size(config.num_samples)
        nln, std, mu_ln, std_ln, shape = sampler.fused
        # The noise's shape over the horizon, in the controls' dtype: a filter's arrays (K = 0
        # sections: none), a knot matrix (K = 0 knots: none).
        m = len(std)
        noise_filter = shape if isinstance(shape, RecursiveNoiseFilter) else None
        self.filter_arrays = tuple(
            np.asarray(a, dtype=np_dtype)
            for a in (
                (noise_filter.poles, noise_filter.zeros, noise_filter.gain, noise_filter.start)
                if noise_filter is not None
                else (np.zeros((m, 0)), np.zeros((m, 0)), np.ones(m), np.zeros((m, 0, 0)))
            )
        )  # fmt: skip
        self.knot_matrix = np.asarray(
            shape.matrix if isinstance(shape, KnotInterpolation) else np.zeros((0, 0)), np_dtype
        )
        # The kernel team's helper draws the next iteration's unscaled rows ahead: white
        # normals or NLN's products, of no use to a filtered normal factor or to knots.
        self.draws_ahead = shape is None or (noise_filter is not None and not nln)
        self.constants = (
            nln,
            *(np.asarray(a, dtype=np_dtype) for a in (std, mu_ln, std_ln)),
            *(np.asarray(a, dtype=np_dtype) for a in (problem.control_low, problem.control_high)),
            *(np.asarray(config.overflow_scale * np.asarray(a, dtype=np.float64),
                         dtype=np_dtype) for a in (problem.control_low,
                                                   problem.control_high)),
            np.diag(R).astype(np_dtype),
            (0.5 * (1.0 - 1.0 / config.nu) * np.diag(R)).astype(np_dtype),
        )  # fmt: skip
        # Samples last: (N * m, M) rows for the kernels and the update; made at the first
        # iteration that needs them (not at all when the fused driver draws the samples).
        self.noise: torch.Tensor | None = None
        self.controls: torch.Tensor | None = None
        # The blocks' shifts, norms and sums (BlockUpdates' last three fields), made once.
        self.block_sums: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.recipe: Perturbations | None = None  # the last one, to draw the plan's samples
        self.team = None
        if config.kernel_team and sync.available():
            self.team = KernelTeam(config.horizon * problem.control_dim, config.num_samples)
        self._no_rows = np.empty((0, config.num_samples), np.float32)
        self.rows_ahead = 0  # rows of the last iteration's noise the team's helper had drawn

    def iterate(self, x0: torch.Tensor, U: torch.Tensor, source: CounterNoise) -> Iteration:
        """Draw, perturb, roll out and weigh the samples around ``U`` ``(N, m)``: in one pass of
        the fused driver when the problem has a lane task, else in two passes."""
        from logmppi_gym.agents.kernels import importance_weights_into, weighted_sum

        cfg = self.config
        drawn = self.draw_in_one_pass(x0, U, source)
        if drawn is not None:
            return Iteration(*drawn, None, cfg.lambda_)
        _, v, control_cost = self.perturb(U, source)
        costs = fused.evaluate(self.problem, x0, v).cost + control_cost
        weights = np.empty(cfg.num_samples, np.float64)
        ess, best = importance_weights_into(costs.numpy(), cfg.lambda_, weights)
        update = torch.empty_like(U)
        weighted_sum(self.noise.numpy(), weights, update.view(-1).numpy())
        return Iteration(costs, update, v, cfg.lambda_, torch.from_numpy(weights), ess, best)

    def recipe_for(self, U: torch.Tensor, source: CounterNoise, block: int) -> Perturbations:
        """This iteration's recipe for the samples, ``block`` samples per parallel task; it
        keeps its own copy of ``U``, so that the plan can draw sample controls again after the
        update."""
        cfg = self.config
        nln, std, mu_ln, std_ln, low, high, fold_low, fold_high, r_diag, r_quad = self.constants
        nominal = U.numpy().reshape(-1).copy()
        # sum_k u_k^T R u_k / 2, in float64 and in one numpy call (torch took three)
        u = U.numpy()
        constant = 0.5 * float(np.einsum("kj,kj,j->", u, u, self._r_diag64, dtype=np.float64))
        return Perturbations(
            key=source.key, nominal=nominal, nln=nln, std=std,
            mu_ln=mu_ln, std_ln=std_ln, low=low, high=high, fold_low=fold_low,
            fold_high=fold_high, r_diag=r_diag, r_quad=r_quad,
            clip=cfg.clip_perturbation, noise_free=cfg.noise_free_sample,
            control_constant=constant,
            lambda_=cfg.lambda_, block=block, poles=self.filter_arrays[0],
            zeros=self.filter_arrays[1], gain=self.filter_arrays[2], start=self.filter_arrays[3],
            knot_matrix=self.knot_matrix,
        )  # fmt: skip

    def draw_in_one_pass(
        self, x0: torch.Tensor, U: torch.Tensor, source: CounterNoise
    ) -> tuple[torch.Tensor, torch.Tensor] | None:
        """``(costs (M,), update (N, m))`` from the fused driver of the problem's lane task (no
        ``(M, N, m)`` array at all); ``None`` when the problem has none now."""
        method = getattr(self.problem, "lane_task", None)
        task = method(x0, self.np_dtype) if method is not None else None
        if task is None:
            return None
        from logmppi_gym.agents.kernels import combine_block_updates

        cfg = self.config
        recipe = self.recipe_for(U, source, self.block)
        block_sums = self.block_sums
        if block_sums is None:  # made once: the sample count, and so the blocks, are the config's
            blocks = -(-cfg.num_samples // recipe.block)
            rows = cfg.horizon * self.problem.control_dim
            block_sums = self.block_sums = (
                np.empty(blocks), np.empty(blocks), np.empty((blocks, rows))
            )  # fmt: skip
        # Costs of their own each iteration: the plan keeps them (the blocks' sums are used here).
        out = BlockUpdates(np.empty(cfg.num_samples, self.np_dtype), *block_sums)
        driver = fused.lane_driver(task.module)
        # The team with exactly two threads: with more, OpenMP's keeps them all busy in the
        # kernel; with one, the caller asked for one core.
        if self.team is not None and numba.get_num_threads() == 2 and self.draws_ahead:
            self.rows_ahead = self.team.run(driver, task.context, recipe, out, source.next_key())
        else:
            self.rows_ahead = 0
            driver.sampled_cost(task.context, recipe, out, self._no_rows, 0)
        self.recipe = recipe
        update = np.empty(U.shape, self.np_dtype)
        combine_block_updates(out.shifts, out.norms, out.sums, cfg.lambda_, update.reshape(-1))
        return torch.from_numpy(out.cost), torch.from_numpy(update)

    def perturb(
        self, U: torch.Tensor, source: CounterNoise
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """As :meth:`TorchBackend.perturb`, in one numba pass; ``e`` and ``v`` are views of
        samples-last ``(N * m, M)`` storage."""
        from logmppi_gym.agents.kernels import sample_perturbations

        cfg = self.config
        if self.noise is None:
            rows = (cfg.horizon * self.problem.control_dim, cfg.num_samples)
            self.noise = torch.empty(rows, dtype=self.dtype)
            self.controls = torch.empty(rows, dtype=self.dtype)
        cost = torch.empty(cfg.num_samples, dtype=self.dtype)
        recipe = self.recipe_for(U, source, self.block)
        sample_perturbations(recipe, self.noise.numpy(), self.controls.numpy(), cost.numpy())
        shape = (cfg.horizon, self.problem.control_dim, cfg.num_samples)
        du = self.noise.view(shape).permute(2, 0, 1)
        v = self.controls.view(shape).permute(2, 0, 1)
        return du, v, cost.add_(recipe.control_constant).mul_(self.problem.dt)

    def sample_controls(
        self, it: Iteration, index: Callable[[], torch.Tensor]
    ) -> Callable[[], torch.Tensor]:
        """A function giving ``(K, N, m)`` the controls of the samples ``index()``: copied now,
        or, when the fused driver drew the samples and kept none, drawn again from this
        iteration's recipe when first asked for (a cost an iteration nobody plots need not
        spend)."""
        if it.controls is not None:
            copy = it.controls[index()]
            return lambda: copy
        recipe, num_samples = self.recipe, self.config.num_samples
        horizon, dim, dtype = self.config.horizon, self.problem.control_dim, self.dtype

        def draw() -> torch.Tensor:
            from logmppi_gym.agents.fused.sample_kernels import sample_controls

            idx = index()
            shape = (idx.numel(), horizon, dim)
            out = torch.empty(shape, dtype=dtype)
            samples = idx.numpy().astype(np.int64)
            sample_controls(recipe, num_samples, samples, out.view(shape[0], -1).numpy())
            return out

        return draw


def importance_weights(costs: torch.Tensor, lambda_: float) -> torch.Tensor:
    """Normalised weights ``exp(-(S - min S) / lambda)`` ``(M,)`` in float64 (Eq. 4).

    Never overflows and never returns NaN: NaN and +inf costs count as the largest finite cost,
    so every weight is in [0, 1] and at least one (the best sample's) is positive. The numba
    kernels compute the same weights but set those at or under ``exp(WEIGHT_FLOOR)`` (e^-600)
    to 0.
    """
    big = torch.finfo(torch.float64).max
    s = torch.nan_to_num(costs.double(), nan=big, posinf=big, neginf=-big)
    z = (s - s.min()).div_(lambda_).neg_().exp_()
    return z.div_(z.sum())
