"""Control-perturbation samplers: Gaussian (MPPI), normal log-normal mixture (log-MPPI), and
both with noise correlated over the horizon (:class:`FilteredGaussianSampler`,
:class:`FilteredNLNSampler`: coloured and AR(1) noise; :class:`KnotSampler`: knots interpolated;
:mod:`logmppi_gym.agents.noise_filters`).

A sampler draws ``du`` of shape ``(M, N, m)`` (samples, horizon steps, control channels) with
zero mean. The controller is the same for all; only the sampler differs.

Where the standard draws come from is a *noise source*: :class:`CounterNoise` on the CPU (the
counter-based generator of the fused kernel, :mod:`logmppi_gym.agents.kernels`, so the fused and
the torch paths see the very same draws) or :class:`NoiseStreams` (``torch.randn``, any device).
Both have ``seed``, ``advance`` (once per controller iteration), ``normal(out)``,
``nln_product(out, mu_ln, std_ln)`` and ``nln_factors(normal_out, factor_out, mu_ln, std_ln)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import torch

from logmppi_gym.planning import sample_block_size

ArrayLike = float | Sequence[float] | np.ndarray


class NoiseStreams:
    """Independent torch generators that fill one buffer in parallel, chunk by chunk.

    ``torch.randn`` runs on one core; splitting the samples into a fixed number of chunks with
    a generator each lets the chunks fill concurrently (torch releases the GIL) while the draws
    stay the same for a seed whatever the number of threads.

    Args:
        device: where the generators live.
        streams: number of chunks (fixed, so results do not depend on the thread count).
    """

    _pool: ThreadPoolExecutor | None = None

    def __init__(self, device: torch.device, streams: int = 4) -> None:
        self.device = torch.device(device)
        self.generators = [torch.Generator(device=self.device) for _ in range(streams)]
        self.seed(None)

    def seed(self, seed: int | None) -> None:
        """Seed every stream from ``seed`` (``None``: fresh entropy)."""
        children = np.random.SeedSequence(seed).spawn(len(self.generators))
        for generator, child in zip(self.generators, children, strict=True):
            generator.manual_seed(int(child.generate_state(1, dtype=np.uint64)[0] >> 1))

    def get_state(self) -> Any:
        """The streams' state (for an agent that keeps one per env)."""
        return [g.get_state() for g in self.generators]

    def set_state(self, state: Any) -> None:
        """Restore a state from :meth:`get_state`."""
        for generator, value in zip(self.generators, state, strict=True):
            generator.set_state(value)

    def normal(self, out: torch.Tensor) -> torch.Tensor:
        """Fill ``out`` (split along dim 0) with standard normal draws; returns ``out``."""
        chunks = out.chunk(len(self.generators), dim=0)
        if self.device.type != "cpu" or out.numel() < 1 << 16:
            for chunk, generator in zip(chunks, self.generators, strict=False):
                torch.randn(chunk.shape, generator=generator, out=chunk)
            return out
        if NoiseStreams._pool is None:
            NoiseStreams._pool = ThreadPoolExecutor(max_workers=len(self.generators))
        jobs = [
            NoiseStreams._pool.submit(torch.randn, c.shape, generator=g, out=c)
            for c, g in zip(chunks, self.generators, strict=False)
        ]
        for job in jobs:
            job.result()
        return out

    def advance(self) -> None:
        """Start a new controller iteration (the generators simply continue)."""

    def nln_factors(self, normal_out: torch.Tensor, factor_out: torch.Tensor,
                    mu_ln: torch.Tensor, std_ln: torch.Tensor) -> None:  # fmt: skip
        """Fill ``normal_out`` ``(M, N, m)`` with standard normals ``z_n`` and ``factor_out``
        with independent log-normal factors ``exp(mu_ln + std_ln z_ln)``, per channel."""
        self.normal(factor_out)
        torch.addcmul(mu_ln, factor_out, std_ln, out=factor_out).exp_()
        self.normal(normal_out)

    def nln_product(
        self, out: torch.Tensor, mu_ln: torch.Tensor, std_ln: torch.Tensor
    ) -> torch.Tensor:
        """Fill ``out`` ``(M, N, m)`` with ``z_n exp(mu_ln + std_ln z_ln)``, per channel."""
        factor = torch.empty_like(out)
        self.normal(factor)
        torch.addcmul(mu_ln, factor, std_ln, out=factor).exp_()
        return self.normal(out).mul_(factor)


class CounterNoise:
    """The fused kernel's counter-based generator as a noise source (CPU only).

    Iteration ``t`` of a source seeded with ``s`` draws from the key ``iteration_key(s, t)``; a
    draw of shape ``(M, N, m)`` is the kernel's ``(N * m, M)`` block, transposed.
    """

    def __init__(self) -> None:
        self.seed(None)

    def seed(self, seed: int | None) -> None:
        """Seed from ``seed`` (``None``: fresh entropy) and restart the iteration count."""
        state = np.random.SeedSequence(seed).generate_state(1, dtype=np.uint64)[0]
        self.base = int(state)
        self.iteration = -1
        self.advance()

    def advance(self) -> None:
        """Move to the next iteration's key."""
        from logmppi_gym.agents.fused.sample_kernels import iteration_key

        self.iteration += 1
        self.key = iteration_key(self.base, self.iteration)

    def next_key(self) -> np.uint64:
        """The key of the iteration after this one."""
        from logmppi_gym.agents.fused.sample_kernels import iteration_key

        return iteration_key(self.base, self.iteration + 1)

    def get_state(self) -> tuple[int, int]:
        """The seed and iteration count (for an agent that keeps one per env)."""
        return self.base, self.iteration

    def set_state(self, state: tuple[int, int]) -> None:
        """Restore a state from :meth:`get_state`."""
        from logmppi_gym.agents.fused.sample_kernels import iteration_key

        self.base, self.iteration = state
        self.key = iteration_key(self.base, self.iteration)

    def _draw(self, out: torch.Tensor, nln: bool, mu_ln: Any, std_ln: Any) -> torch.Tensor:
        from logmppi_gym.agents.kernels import standard_noise

        samples, horizon, dim = out.shape
        block = np.empty((horizon * dim, samples), dtype=np.float32)
        mu = np.asarray(mu_ln, dtype=np.float32).reshape(-1)
        sl = np.asarray(std_ln, dtype=np.float32).reshape(-1)
        standard_noise(self.key, nln, mu, sl, sample_block_size(samples), block)
        view = torch.from_numpy(block).view(horizon, dim, samples).permute(2, 0, 1)
        return out.copy_(view)

    def normal(self, out: torch.Tensor) -> torch.Tensor:
        """Fill ``out`` ``(M, N, m)`` with this iteration's standard normals."""
        ones = np.ones(out.shape[-1])
        return self._draw(out, False, ones, ones)

    def nln_product(self, out: torch.Tensor, mu_ln: Any, std_ln: Any) -> torch.Tensor:
        """Fill ``out`` ``(M, N, m)`` with ``z_n exp(mu_ln + std_ln z_ln)``, per channel."""
        return self._draw(out, True, mu_ln.cpu().numpy(), std_ln.cpu().numpy())

    def nln_factors(self, normal_out: torch.Tensor, factor_out: torch.Tensor, mu_ln: Any,
                    std_ln: Any) -> None:  # fmt: skip
        """NLN's two factors, each on its own: ``normal_out`` ``(M, N, m)`` the normal factors
        ``z_n`` (the cosine halves of its pairs, one per element), ``factor_out`` the
        log-normal ones ``exp(mu_ln + std_ln z_ln)`` of the sine halves, as the kernels compute
        them (:func:`~logmppi_gym.agents.kernels.nln_factors`)."""
        from logmppi_gym.agents.kernels import nln_factors

        samples, horizon, dim = normal_out.shape
        normal_rows = np.empty((horizon * dim, samples), dtype=np.float32)
        factor_rows = np.empty_like(normal_rows)
        mu = np.asarray(mu_ln.cpu(), dtype=np.float32).reshape(-1)
        sl = np.asarray(std_ln.cpu(), dtype=np.float32).reshape(-1)
        nln_factors(self.key, sample_block_size(samples), mu, sl, normal_rows, factor_rows)
        for out, rows in ((normal_out, normal_rows), (factor_out, factor_rows)):
            out.copy_(torch.from_numpy(rows).view(horizon, dim, samples).permute(2, 0, 1))


def as_channel_vector(value: ArrayLike, name: str, control_dim: int | None = None) -> np.ndarray:
    """``value`` (a number or one per channel) as a finite float64 ``(m,)`` vector; a number is
    repeated over ``control_dim`` channels. ``ValueError`` naming ``name`` otherwise."""
    arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if arr.ndim != 1:
        raise ValueError(
            f"{name} must be a scalar or a 1-D per-channel vector, got shape {arr.shape}"
        )
    if control_dim is not None:
        if arr.shape == (1,):
            arr = np.full(control_dim, arr[0])
        if arr.shape != (control_dim,):
            raise ValueError(
                f"{name} must have one value per control channel ({control_dim}), got shape "
                f"{arr.shape}"
            )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


def nln_parameters(std_n: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's rule for the log-normal factor of the NLN mixture (Sec. III, Eq. 6 and 8).

    The paper takes the mean and variance of ``LN(0, sigma^2)`` with ``sigma^2 = sigma_n`` (the
    *standard deviation* of the normal factor, used where a variance would stand) as the
    parameters of the log-normal factor.

    Args:
        std_n: standard deviation ``sigma_n`` of the normal factor, scalar or ``(m,)``.

    Returns:
        ``(mu_ln, sigma_ln_sq, var_nln)``, each ``(m,)`` float64: the log-normal's underlying
        mean and variance, and the resulting NLN variance ``sigma_n^2 exp(2 mu_ln + 2 sigma_ln^2)``.
    """
    std = as_channel_vector(std_n, "std_n")
    if np.any(std <= 0):
        raise ValueError(f"std_n must be > 0, got {std}")
    mu_ln = np.exp(std / 2.0)
    sigma_ln_sq = np.exp(std) * (np.exp(std) - 1.0)
    var_nln = std**2 * np.exp(2.0 * mu_ln + 2.0 * sigma_ln_sq)
    return mu_ln, sigma_ln_sq, var_nln


class GaussianSampler:
    """``du ~ N(0, Sigma_u)``.

    Args:
        covariance: ``Sigma_u``: a scalar, ``(m,)`` diagonal variances or a ``(m, m)`` symmetric
            positive definite matrix.
        control_dim: ``m``.
    """

    def __init__(self, covariance: ArrayLike, control_dim: int) -> None:
        cov = np.asarray(covariance, dtype=np.float64)
        if cov.ndim <= 1:
            cov = np.diag(as_channel_vector(cov, "noise_sigma", control_dim))
        if cov.shape != (control_dim, control_dim):
            raise ValueError(
                f"noise_sigma must be a scalar, ({control_dim},) or ({control_dim}, {control_dim}),"
                f" got shape {cov.shape}"
            )
        if not np.allclose(cov, cov.T):
            raise ValueError(f"noise_sigma must be symmetric, got {cov.tolist()}")
        try:
            chol = np.linalg.cholesky(cov)
        except np.linalg.LinAlgError:
            raise ValueError(f"noise_sigma must be positive definite, got {cov.tolist()}") from None
        self.control_dim = control_dim
        self._cov = cov
        self._diagonal = bool(np.allclose(cov, np.diag(np.diag(cov))))
        self._std_np = np.sqrt(np.diag(cov))
        self._chol_np = chol
        self.bind(torch.device("cpu"), torch.float32)

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        self._std = torch.as_tensor(self._std_np, device=device, dtype=dtype)
        self._chol_t = torch.as_tensor(self._chol_np.T, device=device, dtype=dtype)

    @property
    def covariance(self) -> np.ndarray:
        """``(m, m)`` covariance of ``du``."""
        return self._cov.copy()

    @property
    def std(self) -> np.ndarray:
        """``(m,)`` per-channel standard deviation of ``du``."""
        return self._std_np.copy()

    @property
    def fused(self) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, None] | None:
        """``(nln, std, mu_ln, std_ln, noise shape)`` for the fused CPU kernel (``None``: white
        noise); ``None`` when the channels are correlated."""
        if not self._diagonal:
            return None
        return False, self._std_np, np.zeros(self.control_dim), np.ones(self.control_dim), None

    def sample(self, out: torch.Tensor, source: NoiseStreams | CounterNoise) -> torch.Tensor:
        """Fill ``out`` ``(M, N, m)`` with draws from ``source`` and return it."""
        source.normal(out)
        if self._diagonal:
            out.mul_(self._std)
        else:
            out.copy_(out @ self._chol_t)
        return out


class NLNSampler:
    """``du = du_n * du_ln``, elementwise: ``du_n ~ N(0, sigma_n^2)``, ``du_ln = exp(N(mu_ln,
    sigma_ln^2))``, independent per sample, step and channel (log-MPPI, Sec. III-C).

    Args:
        std_n: ``(m,)`` (or scalar) standard deviation of the normal factor.
        mu_ln, sigma_ln_sq: ``(m,)`` parameters of the log-normal factor; ``None`` takes the
            paper's rule :func:`nln_parameters`.
        control_dim: ``m``.
        shared: use one ``(mu_ln, sigma_ln_sq)`` pair for all channels, built from the mean of
            ``std_n`` (what the authors' code does); only with the paper's rule.
    """

    def __init__(
        self,
        std_n: ArrayLike,
        control_dim: int,
        mu_ln: ArrayLike | None = None,
        sigma_ln_sq: ArrayLike | None = None,
        shared: bool = False,
    ) -> None:
        std = as_channel_vector(std_n, "noise_sigma (std of the normal factor)", control_dim)
        if np.any(std <= 0):
            raise ValueError(f"noise_sigma must be > 0 per channel, got variances {std**2}")
        if (mu_ln is None) != (sigma_ln_sq is None):
            raise ValueError("nln_mu_ln and nln_sigma_ln_sq must be given together or not at all")
        if mu_ln is None:
            rule_std = np.full(control_dim, std.mean()) if shared else std
            mu, s2, _ = nln_parameters(rule_std)
        else:
            if shared:
                raise ValueError("nln_shared applies only to the paper's rule, not explicit values")
            mu = as_channel_vector(mu_ln, "nln_mu_ln", control_dim)
            s2 = as_channel_vector(sigma_ln_sq, "nln_sigma_ln_sq", control_dim)
            if np.any(s2 < 0):
                raise ValueError(f"nln_sigma_ln_sq must be >= 0, got {s2}")
        self.control_dim = control_dim
        self.std_n = std
        self.mu_ln = mu
        self.sigma_ln_sq = s2
        self.bind(torch.device("cpu"), torch.float32)

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        self._std_n = torch.as_tensor(self.std_n, device=device, dtype=dtype)
        self._mu_ln = torch.as_tensor(self.mu_ln, device=device, dtype=dtype)
        self._std_ln = torch.as_tensor(np.sqrt(self.sigma_ln_sq), device=device, dtype=dtype)

    @property
    def variance(self) -> np.ndarray:
        """``(m,)`` variance of ``du``: ``sigma_n^2 exp(2 mu_ln + 2 sigma_ln^2)``."""
        return self.std_n**2 * np.exp(2.0 * self.mu_ln + 2.0 * self.sigma_ln_sq)

    @property
    def covariance(self) -> np.ndarray:
        """``(m, m)`` diagonal covariance of ``du``."""
        return np.diag(self.variance)

    @property
    def std(self) -> np.ndarray:
        """``(m,)`` per-channel standard deviation of ``du``."""
        return np.sqrt(self.variance)

    @property
    def fused(self) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, None]:
        """``(nln, std_n, mu_ln, std_ln, noise shape)`` for the fused CPU kernel (``None``:
        white noise)."""
        return True, self.std_n, self.mu_ln, np.sqrt(self.sigma_ln_sq), None

    def sample(self, out: torch.Tensor, source: NoiseStreams | CounterNoise) -> torch.Tensor:
        """Fill ``out`` ``(M, N, m)`` with draws from ``source`` and return it."""
        return source.nln_product(out, self._mu_ln, self._std_ln).mul_(self._std_n)


class _PerStepGaussian:
    """What the correlated Gaussian samplers share: each step's ``du`` is ``N(0, std^2)`` per
    channel, whatever ties the steps together."""

    _std_np: np.ndarray

    @staticmethod
    def _checked_std(std: ArrayLike, control_dim: int) -> np.ndarray:
        std = as_channel_vector(std, "noise_sigma (std per step)", control_dim)
        if np.any(std <= 0):
            raise ValueError(f"noise_sigma must be > 0 per channel, got variances {std**2}")
        return std

    @property
    def covariance(self) -> np.ndarray:
        """``(m, m)`` covariance of one step's ``du``."""
        return np.diag(self._std_np**2)

    @property
    def std(self) -> np.ndarray:
        """``(m,)`` per-channel standard deviation of one step's ``du``."""
        return self._std_np.copy()


class FilteredGaussianSampler(_PerStepGaussian):
    """``du = std * f(z)``: white standard normals ``z`` through a recursive filter along the
    horizon (:class:`~logmppi_gym.agents.noise_filters.RecursiveNoiseFilter`: coloured or AR(1)
    noise), independent per sample and channel; every step's ``du`` has variance ``std^2``.

    The draws: the white normals of a Gaussian draw of ``N + K`` steps, whose first ``N`` steps
    drive the filter and whose last ``K`` steps set its stationary start.

    Args:
        std: ``(m,)`` (or scalar) standard deviation of each step's ``du``.
        noise_filter: the filter, one channel per control channel.
        control_dim: ``m``.
    """

    def __init__(self, std: ArrayLike, noise_filter: Any, control_dim: int) -> None:
        std = self._checked_std(std, control_dim)
        if noise_filter.poles.shape[0] != control_dim:
            raise ValueError(
                f"the noise filter has {noise_filter.poles.shape[0]} channels, the controls "
                f"{control_dim}"
            )
        self.control_dim = control_dim
        self.filter = noise_filter
        self._std_np = std
        self.bind(torch.device("cpu"), torch.float32)

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        self._std = torch.as_tensor(self._std_np, device=device, dtype=dtype)
        f = self.filter
        self._poles, self._zeros, self._start = (
            torch.as_tensor(a, device=device, dtype=dtype) for a in (f.poles.T, f.zeros.T, f.start)
        )
        self._gain = torch.as_tensor(f.gain, device=device, dtype=dtype)

    @property
    def fused(self) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, Any]:
        """``(nln, std, mu_ln, std_ln, noise shape)`` for the fused CPU kernel."""
        ones = np.ones(self.control_dim)
        return False, self._std_np, np.zeros(self.control_dim), ones, self.filter

    def shape(self, white: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
        """``white`` ``(M, N, m)`` filtered in place (unit variance per step), from the start
        normals ``start`` ``(M, K, m)``."""
        k = self.filter.sections
        # The start states (M, K, m): start[j] @ w per channel.
        state = torch.einsum("jkl,blj->bkj", self._start, start)
        for t in range(white.shape[1]):
            x = white[:, t]
            for i in range(k):
                y = x + state[:, i]
                state[:, i] = self._poles[i] * y - self._zeros[i] * x
                x = y
            white[:, t] = x
        return white.mul_(self._gain)

    def sample(self, out: torch.Tensor, source: NoiseStreams | CounterNoise) -> torch.Tensor:
        """Fill ``out`` ``(M, N, m)`` with draws from ``source`` and return it."""
        samples, horizon, dim = out.shape
        drawn = torch.empty((samples, horizon + self.filter.sections, dim), dtype=out.dtype,
                            device=out.device)  # fmt: skip
        source.normal(drawn)
        out.copy_(drawn[:, :horizon])
        return self.shape(out, drawn[:, horizon:]).mul_(self._std)


class FilteredNLNSampler:
    """``du = std_n f(z_n) exp(mu_ln + std_ln z_ln)``: log-MPPI's product with its normal factor
    through a recursive filter along the horizon (coloured or AR(1)), the log-normal factor
    white, as in :class:`NLNSampler`.

    The draws: NLN's Box-Muller pairs of ``N + K`` steps, one pair per element (the cosine half
    the normal factor, the sine half the exponent's normal; ``source.nln_factors``); the cosine
    halves of the last ``K`` steps set the filter's stationary start.

    Args:
        nln: the white sampler whose normal factor is filtered.
        noise_filter: the filter, one channel per control channel.
    """

    def __init__(self, nln: NLNSampler, noise_filter: Any) -> None:
        self.nln = nln
        self.control_dim = nln.control_dim
        self.std_n = nln.std_n
        self.mu_ln, self.sigma_ln_sq = nln.mu_ln, nln.sigma_ln_sq
        self._normal = FilteredGaussianSampler(np.ones(nln.control_dim), noise_filter,
                                               nln.control_dim)  # fmt: skip
        self.filter = noise_filter
        self.bind(torch.device("cpu"), torch.float32)

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        self.nln.bind(device, dtype)
        self._normal.bind(device, dtype)

    @property
    def variance(self) -> np.ndarray:
        """``(m,)`` variance of one step's ``du``, as :attr:`NLNSampler.variance`."""
        return self.nln.variance

    @property
    def covariance(self) -> np.ndarray:
        """``(m, m)`` diagonal covariance of one step's ``du``."""
        return self.nln.covariance

    @property
    def std(self) -> np.ndarray:
        """``(m,)`` per-channel standard deviation of one step's ``du``."""
        return self.nln.std

    @property
    def fused(self) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, Any]:
        """``(nln, std_n, mu_ln, std_ln, noise shape)`` for the fused CPU kernel."""
        return True, self.std_n, self.mu_ln, np.sqrt(self.sigma_ln_sq), self.filter

    def sample(self, out: torch.Tensor, source: NoiseStreams | CounterNoise) -> torch.Tensor:
        """Fill ``out`` ``(M, N, m)`` with draws from ``source`` and return it."""
        samples, horizon, dim = out.shape
        shape = (samples, horizon + self.filter.sections, dim)
        normal = torch.empty(shape, dtype=out.dtype, device=out.device)
        factor = torch.empty_like(normal)
        source.nln_factors(normal, factor, self.nln._mu_ln, self.nln._std_ln)
        out.copy_(normal[:, :horizon])
        self._normal.shape(out, normal[:, horizon:])
        return out.mul_(factor[:, :horizon]).mul_(self.nln._std_n)


class KnotSampler(_PerStepGaussian):
    """``du = std * W w``: per sample and channel, ``K`` standard normal knots ``w`` spread over
    the horizon and interpolated (``W`` ``(N, K)``, :func:`~logmppi_gym.agents.noise_filters.
    knot_matrix`, rows of unit norm: every step's ``du`` has variance ``std^2``), as the knots
    of pytorch_mppi's KMPPI, with linear or cubic interpolation in place of its kernel.

    The draws: the white normals of a Gaussian draw of ``K`` steps (knot ``k`` of channel ``j``
    is row ``k m + j``); nothing is drawn per step.

    Args:
        std: ``(m,)`` (or scalar) standard deviation of each step's ``du``.
        knots: the interpolation.
        control_dim: ``m``.
    """

    def __init__(self, std: ArrayLike, knots: Any, control_dim: int) -> None:
        std = self._checked_std(std, control_dim)
        self.control_dim = control_dim
        self.knots = knots
        self._std_np = std
        self.bind(torch.device("cpu"), torch.float32)

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        self._std = torch.as_tensor(self._std_np, device=device, dtype=dtype)
        self._matrix = torch.as_tensor(self.knots.matrix, device=device, dtype=dtype)

    @property
    def fused(self) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, Any]:
        """``(nln, std, mu_ln, std_ln, noise shape)`` for the fused CPU kernel."""
        ones = np.ones(self.control_dim)
        return False, self._std_np, np.zeros(self.control_dim), ones, self.knots

    def sample(self, out: torch.Tensor, source: NoiseStreams | CounterNoise) -> torch.Tensor:
        """Fill ``out`` ``(M, N, m)`` with draws from ``source`` and return it."""
        samples, _, dim = out.shape
        knots = torch.empty((samples, self.knots.knots, dim), dtype=out.dtype, device=out.device)
        source.normal(knots)
        out.copy_(torch.einsum("nk,bkj->bnj", self._matrix, knots))
        return out.mul_(self._std)
