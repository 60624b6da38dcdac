"""The seam between environments and controllers.

An environment describes its own control problem with an object that follows
:class:`PlanningProblem`; ``env.unwrapped.planning_problem()`` returns it. The MPPI controller
only ever talks to that object, so it never knows whether it steers a cartpole or a robot, and a
user's own task plugs in by writing one (often by filling in :class:`DynamicsProblem`).

Cost convention (the authors' code, ``mppi_control/scripts/mppi_control/mppi.py`` of
IhabMohamed/log-MPPI_ros): the state part of a rollout's cost is
``phi(x_N) + dt * sum_{k=1..N} q(x_k)``, i.e. the running cost is read on the state *after* each
control is applied and integrated with ``dt``. The controller adds ``dt * sum_k`` of the quadratic
control cost itself.

This module depends on neither ``envs`` nor ``agents``: both import it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
import torch

from logmppi_gym.checks import check_positive, is_int


class Rollouts:
    """What a problem returns for a batch of control sequences.

    Give ``cost`` and exactly one way to get the states:

    Args:
        cost: ``(M,)`` state-dependent cost of each rollout (running + terminal, no control cost).
        states: ``(M, N + 1, n)`` states along each rollout, ``states[:, 0]`` is ``x0``;
        components: ``n`` tensors ``(M, N + 1)``, one per state variable, when the problem
            computes them separately (stacking all of them would cost a full copy); or
        recompute: ``f() -> (M, N + 1, n)``, for a fused kernel that computes costs without
            storing states: the states are rolled out again if someone asks for them.
    """

    def __init__(
        self,
        cost: torch.Tensor,
        states: torch.Tensor | None = None,
        components: tuple[torch.Tensor, ...] | None = None,
        recompute: Callable[[], torch.Tensor] | None = None,
    ) -> None:
        if sum(x is not None for x in (states, components, recompute)) != 1:
            raise ValueError("give exactly one of states, components and recompute")
        self.cost = cost
        self._states = states
        self._components = components
        self._recompute = recompute

    @property
    def states(self) -> torch.Tensor:
        """``(M, N + 1, n)``."""
        if self._states is None:
            if self._components is not None:
                self._states = torch.stack(self._components, dim=-1)
            else:
                self._states = self._recompute()
        return self._states


class Perturbations(NamedTuple):
    """How the controller draws one iteration's samples on the CPU (the fused driver of
    :mod:`logmppi_gym.agents.fused` reads it by field name): with the building blocks of
    :mod:`logmppi_gym.agents.fused.sample_kernels` any kernel draws the very values the
    controller would.

    Shapes: ``nominal`` ``(N * m,)``, the per-channel constants ``(m,)``, all in the controls'
    dtype.
    """

    key: np.uint64  # the iteration's generator key
    nominal: np.ndarray  # U, flattened (N, m)
    nln: bool  # NLN noise (log-MPPI) instead of Gaussian
    std: np.ndarray  # Gaussian: per-channel std; NLN: sigma_n
    mu_ln: np.ndarray  # NLN: mean of the log-normal exponent
    std_ln: np.ndarray  # NLN: std of the log-normal exponent
    low: np.ndarray  # control bounds
    high: np.ndarray
    fold_low: np.ndarray  # what a sampled control below ``low`` becomes (``low``: clamping)
    fold_high: np.ndarray  # and above ``high``
    r_diag: np.ndarray  # R's diagonal: control cost u^T R e
    r_quad: np.ndarray  # R (1 - 1/nu) / 2: control cost e^T R e
    clip: bool  # e = clamp(U + du) - U instead of du
    noise_free: bool  # sample 0 gets no noise
    control_constant: float  # sum_k u_k^T R u_k / 2, the same for every sample
    lambda_: float  # temperature of the weights exp(-(S - min S) / lambda_)
    block: int  # samples per block (sample_block_size)
    # The noise filter along the horizon (logmppi_gym.agents.noise_filters): each channel's K
    # sections' poles and zeros (m, K), output gain (m,) and stationary start factor (m, K, K);
    # K = 0 (the defaults): white noise.
    poles: np.ndarray = np.zeros((0, 0), np.float32)
    zeros: np.ndarray = np.zeros((0, 0), np.float32)
    gain: np.ndarray = np.zeros(0, np.float32)
    start: np.ndarray = np.zeros((0, 0, 0), np.float32)
    # Knots interpolated over the horizon instead of a draw per step: (N, K) each step's
    # combination of the K knots (logmppi_gym.agents.noise_filters.knot_matrix); K = 0: none.
    knot_matrix: np.ndarray = np.zeros((0, 0), np.float32)


class BlockUpdates(NamedTuple):
    """What the fused driver writes: ``cost`` ``(M,)`` the total cost of each sample (state and
    control, with ``dt``), and, for each block ``j`` of ``block`` samples, its share of the
    update ``shifts[j]``, ``norms[j]``, ``sums[j]`` ``(N * m,)``, float64
    (:func:`logmppi_gym.agents.fused.sample_kernels.block_update`)."""

    cost: np.ndarray
    shifts: np.ndarray
    norms: np.ndarray
    sums: np.ndarray


class LaneTask(NamedTuple):
    """A problem's rollout as lane kernels, for the fused CPU driver
    (:mod:`logmppi_gym.agents.fused`, which documents the four functions).

    Attributes:
        module: importable name of the module with ``start``, ``advance``, ``finish`` and
            ``time_step`` (numba functions).
        context: the constants those functions read for the current state and observation: a
            flat tuple of arrays and numbers (numba's parallel loop takes no nested tuples), in
            the controls' dtype where it matters.
    """

    module: str
    context: tuple


@runtime_checkable
class PlanningProblem(Protocol):
    """What a controller needs to know about a task.

    Attributes:
        name: key of the task in the preset table (``"cartpole-swingup"``, ``"navigation"``, ...).
        state_dim: ``n``.
        control_dim: ``m``.
        dt: control period [s].
        control_low, control_high: ``(m,)`` float64 control bounds in physical units.
    """

    name: str
    state_dim: int
    control_dim: int
    dt: float
    control_low: np.ndarray
    control_high: np.ndarray

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        """Move whatever the problem keeps as tensors to the controller's device and dtype."""

    def update(self, obs: Any) -> torch.Tensor:
        """Refresh what changes (goal, costmap, ...) from one env observation.

        Everything must be derived from ``obs`` so that one problem serves several envs.
        Returns ``x0``, the current state, ``(n,)`` on the bound device.
        """

    def evaluate(self, x0: torch.Tensor, controls: torch.Tensor) -> Rollouts:
        """Roll out ``controls`` ``(M, N, m)`` (already within bounds) from ``x0`` ``(n,)``.

        A problem may also offer ``lane_task(x0, dtype) -> LaneTask | None`` (:class:`LaneTask`):
        its rollout as numba lane kernels, which the controller's fused CPU driver runs with the
        sampling in one pass, so that no ``(M, N, m)`` array is written at all. It returns
        ``None`` when it cannot (then the controller draws and calls ``evaluate``), and
        ``rollout(x0, controls) -> (M, N + 1, n)`` must then give the states of a few samples,
        for plotting.

        A problem that keeps state from step to step (a navigation problem's global path) may
        offer ``reset()``, which the controller's ``reset`` calls at each episode's start, and
        ``observe_nominal(x0, controls)``, which the controller's ``command`` calls after
        ``update`` with the nominal sequence ``(N, m)`` the iteration is about to sample around.
        """


# Rows per call of a user's running cost when it is batched over the horizon: big enough that
# torch's per-call overhead vanishes, small enough that a call's temporaries stay in cache
# (measured against other sizes in docs/lab-notes.md).
COST_CHUNK_ROWS = 65536


class DynamicsProblem:
    """A :class:`PlanningProblem` built from batched torch functions, for tasks without a
    closed-form rollout. It loops over the horizon (never over samples) for the dynamics; the
    running cost, which does not feed back into the rollout, is then evaluated on many steps'
    states at once (``batch_cost``), which saves most of the per-call overhead of small torch
    operations.

    Args:
        name: preset key, free text for a user task.
        state_dim, control_dim: ``n`` and ``m``.
        dt: control period [s].
        control_low, control_high: ``(m,)`` bounds.
        dynamics: ``f(x (M, n), u (M, m)) -> x_next (M, n)``.
        running_cost: ``q(x (B, n), u (B, m)) -> (B,)``, evaluated on the state after the step
            ``x_{k+1}`` and the control ``u_k`` that led there.
        terminal_cost: optional ``phi(x_N (M, n)) -> (M,)``.
        state_from_obs: maps an observation to the state, ``(n,)`` array-like; default
            ``np.asarray(obs)``.
        batch_cost: call ``running_cost`` on the rows of several steps at once (``B`` up to
            :data:`COST_CHUNK_ROWS`, a multiple of ``M``): it must then treat each row on its
            own, as any function of one state and control written with batched torch
            operations does. ``False``: once per step with ``B = M``, as pytorch-mppi calls it.
        lane_kernels: optional name of a module with the same task as numba lane kernels
            (:mod:`logmppi_gym.agents.fused`): on the CPU the controller then runs those, at the
            built-in tasks' speed, and the torch functions remain the reference.
        lane_context: ``(x0 (n,) float64, dtype) -> tuple``, the kernels' context at ``x0``;
            default ``(x0 in dtype,)``.
    """

    def __init__(
        self,
        name: str,
        state_dim: int,
        control_dim: int,
        dt: float,
        control_low: np.ndarray,
        control_high: np.ndarray,
        dynamics: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
        running_cost: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
        terminal_cost: Callable[[torch.Tensor], torch.Tensor] | None = None,
        state_from_obs: Callable[[Any], np.ndarray] | None = None,
        batch_cost: bool = True,
        lane_kernels: str | None = None,
        lane_context: Callable[[np.ndarray, np.dtype], tuple] | None = None,
    ) -> None:
        check_positive("dt", dt, "s")
        if lane_kernels is not None and not (isinstance(lane_kernels, str) and lane_kernels):
            raise ValueError(f"lane_kernels must be a module name, got {lane_kernels!r}")
        if lane_context is not None and lane_kernels is None:
            raise ValueError("lane_context needs lane_kernels (the module whose context it is)")
        self.name = name
        self.state_dim = int(state_dim)
        self.control_dim = int(control_dim)
        self.dt = float(dt)
        self.control_low = np.asarray(control_low, dtype=np.float64).reshape(-1)
        self.control_high = np.asarray(control_high, dtype=np.float64).reshape(-1)
        for label, bound in (
            ("control_low", self.control_low),
            ("control_high", self.control_high),
        ):
            if bound.shape != (self.control_dim,):
                raise ValueError(
                    f"{label} must have shape ({self.control_dim},), got {bound.shape}"
                )
        if np.any(self.control_low > self.control_high):
            raise ValueError(
                f"control_low {self.control_low} must not exceed control_high {self.control_high}"
            )
        self.dynamics = dynamics
        self.running_cost = running_cost
        self.terminal_cost = terminal_cost
        self.state_from_obs = state_from_obs or (lambda obs: np.asarray(obs))
        self.batch_cost = bool(batch_cost)
        self.lane_kernels = lane_kernels
        self.lane_context = lane_context or (lambda x0, dtype: (np.asarray(x0, dtype),))
        self._copy_inputs = False  # set once dynamics is seen writing into its input
        self.device = torch.device("cpu")
        self.dtype = torch.float32

    def bind(self, device: torch.device, dtype: torch.dtype) -> None:
        self.device, self.dtype = torch.device(device), dtype

    def update(self, obs: Any) -> torch.Tensor:
        x0 = np.asarray(self.state_from_obs(obs), dtype=np.float64).reshape(-1)
        if x0.shape != (self.state_dim,):
            raise ValueError(f"state from obs must have shape ({self.state_dim},), got {x0.shape}")
        return torch.as_tensor(x0, device=self.device, dtype=self.dtype)

    def lane_task(self, x0: torch.Tensor, dtype: np.dtype) -> LaneTask | None:
        """The lane kernels and their context at ``x0``, on the CPU when given."""
        if self.lane_kernels is None or self.device.type != "cpu":
            return None
        state = x0.double().cpu().numpy()
        return LaneTask(self.lane_kernels, tuple(self.lane_context(state, dtype)))

    def evaluate(self, x0: torch.Tensor, controls: torch.Tensor) -> Rollouts:
        """Costs of ``controls`` ``(M, N, m)`` from ``x0``; the states when asked for."""
        if not self.batch_cost:
            return self._evaluate_per_step(x0, controls)
        num_samples, horizon, _ = controls.shape
        path = self._roll(x0, controls)  # N + 1 states (M, n)
        cost = torch.zeros(num_samples, device=controls.device, dtype=controls.dtype)
        steps = max(1, COST_CHUNK_ROWS // num_samples)
        for first in range(0, horizon, steps):
            last = min(horizon, first + steps)
            x = torch.cat(path[first + 1 : last + 1])
            u = controls[:, first:last].transpose(0, 1).reshape(-1, self.control_dim)
            step_cost = self.running_cost(x, u)
            _check_shape("running_cost", step_cost, (x.shape[0],))
            cost += step_cost.view(last - first, num_samples).sum(dim=0)
        cost *= self.dt
        if self.terminal_cost is not None:
            cost += self._terminal(path[-1])
        return Rollouts(cost=cost, recompute=lambda: torch.stack(path, dim=1))

    def _evaluate_per_step(self, x0: torch.Tensor, controls: torch.Tensor) -> Rollouts:
        """One ``running_cost`` call per step; the states are rolled out again when asked for
        (the controller asks for a few, to plot)."""
        num_samples = controls.shape[0]
        cost = torch.zeros(num_samples, device=controls.device, dtype=controls.dtype)
        x = x0.expand(num_samples, self.state_dim).clone()  # user code may write in place
        for u in controls.unbind(1):
            x = self._step(x, u)
            step_cost = self.running_cost(x, u)
            _check_shape("running_cost", step_cost, (num_samples,))
            cost += step_cost
        cost *= self.dt
        if self.terminal_cost is not None:
            cost += self._terminal(x)
        return Rollouts(cost=cost, recompute=lambda: self.rollout(x0, controls))

    def rollout(self, x0: torch.Tensor, controls: torch.Tensor) -> torch.Tensor:
        """States ``(M, N + 1, n)`` of ``controls`` ``(M, N, m)`` from ``x0``."""
        return torch.stack(self._roll(x0, controls), dim=1)

    def _roll(self, x0: torch.Tensor, controls: torch.Tensor) -> list[torch.Tensor]:
        """The ``N + 1`` states ``(M, n)`` along the rollouts, ``x0`` first. Kept as the user's
        own tensors: copying each step into one buffer cost more than the step itself.

        A ``dynamics`` that writes into its input would overwrite the kept states: the first
        time that is seen (the input's version counter moved; views share it, so a state
        that is a view of an earlier one is covered too), the rollout is redone, from then on
        handing the function a copy."""
        num_samples = controls.shape[0]
        x = x0.expand(num_samples, self.state_dim).clone()
        path = [x]
        for u in controls.unbind(1):
            if self._copy_inputs:
                x = self._step(x.clone(), u)
            else:
                version = x._version
                x_next = self._step(x, u)
                if x._version != version:
                    self._copy_inputs = True
                    return self._roll(x0, controls)
                x = x_next
            path.append(x)
        return path

    def _step(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        x_next = self.dynamics(x, u)
        _check_shape("dynamics", x_next, tuple(x.shape))
        return x_next

    def _terminal(self, x: torch.Tensor) -> torch.Tensor:
        value = self.terminal_cost(x)
        _check_shape("terminal_cost", value, (x.shape[0],))
        return value


@functools.cache
def numpy_dtype(dtype: torch.dtype) -> np.dtype:
    """The numpy dtype of a torch dtype (``torch.float32`` -> ``float32``)."""
    return torch.empty(0, dtype=dtype).numpy().dtype


def _check_shape(name: str, value: Any, shape: tuple[int, ...]) -> None:
    """A clear error when a user function returns the wrong shape (broadcasting would hide it)."""
    if not isinstance(value, torch.Tensor) or tuple(value.shape) != shape:
        got = tuple(value.shape) if isinstance(value, torch.Tensor) else type(value).__name__
        raise ValueError(f"{name} must return a tensor of shape {shape}, got {got}")


def sample_block_size(num_samples: int, max_block: int = 1024, tasks: int = 4) -> int:
    """Samples per parallel task of the CPU kernels (controller and problems alike), a multiple
    of 16 from 16 to ``max_block``: the samples split into a multiple of ``tasks`` blocks.

    It depends on ``num_samples`` only, never on the number of threads: the one-pass kernels
    sum the update per block, so the blocking sets the rounding, and a seeded episode must not
    change with ``--workers`` or the machine's core count. ``tasks`` is the number of threads
    the split keeps balanced (any divisor of it too); the price: up to ``tasks * max_block``
    samples (4096 by default) keep at most ``tasks`` threads busy, whatever the machine has.

    Few, large blocks pay the fixed cost per block and step less often (the sizes against
    which the default was measured are in docs/lab-notes.md).
    """
    for name, value, minimum in (("num_samples", num_samples, 1), ("tasks", tasks, 1),
                                 ("max_block", max_block, 16)):  # fmt: skip
        if not is_int(value) or value < minimum:
            raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if max_block % 16:
        raise ValueError(f"max_block must be a multiple of 16, got {max_block}")
    count = tasks * -(-num_samples // (tasks * max_block))
    per_task = -(-num_samples // count)
    return int(min(max_block, max(16, -(-per_task // 16) * 16)))
