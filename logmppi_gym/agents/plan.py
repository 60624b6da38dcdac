"""What the controller did in its last iteration (:class:`Plan`), for viewers and diagnosis."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from logmppi_gym.planning import PlanningProblem


@dataclass
class Plan:
    """What the controller did in its last iteration. Tensors stay on the device; the weights
    (on the fused path), the picks of the kept samples and the numpy views are made on first
    access.

    Attributes:
        nominal_controls: ``(N, m)`` the updated sequence before the shift, ``[0]`` was applied.
        sample_controls: ``(K, N, m)`` a subset of the sampled control sequences (the best
            first, then the last ``K - 1`` of the i.i.d. samples).
        sample_states: ``(K, N + 1, n)`` their rollouts, computed on first access.
        sample_costs: ``(K,)`` their total costs ``S``.
        sample_weights: ``(K,)`` their normalised weights.
        ess: effective sample size ``1 / sum w^2`` of all ``M`` weights.
        min_cost: lowest ``S``.
        iteration_ms: wall time of the iteration [ms].
        costs_t, weights_t: ``(M,)`` all samples' total costs and normalised weights, on the
            device.
        sample_index_t: ``(K,)`` the kept samples' indices into them.
        global_path: ``(P, 2)`` the global path the problem's cost followed in this iteration
            (a navigation problem with ``guidance="path"``), else ``None``.
    """

    x0: torch.Tensor
    nominal_controls_t: torch.Tensor
    iteration_ms: float
    _iteration: Any = field(repr=False)  # the backend's Iteration: costs, weights, ess, best
    _index: Callable[[], torch.Tensor] = field(repr=False)  # the kept samples' indices
    _make_sample_controls: Callable[[], torch.Tensor] = field(repr=False)
    _problem: PlanningProblem = field(repr=False)
    global_path: np.ndarray | None = field(default=None, repr=False)
    _nominal_states: np.ndarray | None = field(default=None, repr=False)
    _sample_states: np.ndarray | None = field(default=None, repr=False)
    _sample_controls_t: torch.Tensor | None = field(default=None, repr=False)

    # Arrays the iteration made for itself: no later iteration writes into them.
    @property
    def costs_t(self) -> torch.Tensor:
        """``(M,)`` all samples' total costs ``S``, on the device."""
        return self._iteration.costs

    @property
    def weights_t(self) -> torch.Tensor:
        """``(M,)`` all samples' normalised weights, on the device."""
        return self._iteration.weights

    @property
    def ess(self) -> float:
        """Effective sample size ``1 / sum w^2`` of all ``M`` weights."""
        return self._iteration.ess

    @property
    def sample_index_t(self) -> torch.Tensor:
        """``(K,)`` the kept samples' indices into :attr:`costs_t` and :attr:`weights_t`."""
        return self._index()

    @property
    def sample_costs_t(self) -> torch.Tensor:
        """``(K,)`` the kept samples' total costs ``S``, on the device."""
        return self.costs_t[self.sample_index_t]

    @property
    def sample_weights_t(self) -> torch.Tensor:
        """``(K,)`` the kept samples' normalised weights, on the device."""
        return self.weights_t[self.sample_index_t]

    @property
    def min_cost(self) -> float:
        """The lowest total cost ``S`` of all samples (NaN when one is NaN)."""
        return float(self.costs_t.min())

    @property
    def sample_controls_t(self) -> torch.Tensor:
        """``(K, N, m)`` on the device, made on first access (drawn again when the problem drew
        the samples in its own kernel)."""
        if self._sample_controls_t is None:
            self._sample_controls_t = self._make_sample_controls()
        return self._sample_controls_t

    @property
    def nominal_controls(self) -> np.ndarray:
        """``(N, m)`` the updated sequence before the shift (``[0]`` was applied)."""
        return self.nominal_controls_t.cpu().numpy()

    @property
    def nominal_states(self) -> np.ndarray:
        """``(N + 1, n)`` the rollout of ``nominal_controls`` from ``x0``."""
        if self._nominal_states is None:
            rollout = self._problem.evaluate(self.x0, self.nominal_controls_t.unsqueeze(0))
            self._nominal_states = rollout.states[0].cpu().numpy()
        return self._nominal_states

    @property
    def sample_controls(self) -> np.ndarray:
        """``(K, N, m)`` the kept sampled control sequences, as numpy."""
        return self.sample_controls_t.cpu().numpy()

    @property
    def sample_states(self) -> np.ndarray:
        """``(K, N + 1, n)`` their rollouts from ``x0``, computed on first access."""
        if self._sample_states is None:
            rollout = self._problem.evaluate(self.x0, self.sample_controls_t)
            self._sample_states = rollout.states.cpu().numpy()
        return self._sample_states

    @property
    def sample_costs(self) -> np.ndarray:
        return self.sample_costs_t.cpu().numpy()

    @property
    def sample_weights(self) -> np.ndarray:
        return self.sample_weights_t.cpu().numpy()
