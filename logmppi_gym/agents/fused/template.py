"""The one fused driver of an MPPI iteration on the CPU, written once for every lane task.

This file is a template: :func:`logmppi_gym.agents.fused.lane_driver` copies it for each task
module, with the import marked ``# TASK`` pointing at that module, and numba compiles and caches
each copy (numba cannot cache one kernel that takes the task's functions as arguments). As it
stands it is the driver of the example task, :mod:`logmppi_gym.agents.fused.double_integrator`.

A lane task is four numba functions over a block of ``count`` samples (lanes), which the driver
calls inside its parallel loop (:mod:`logmppi_gym.agents.fused` documents them):
``start(context, count) -> lanes``, ``advance(context, lanes, u, count)`` (one step with the
controls ``u`` ``(m, >= count)``, adding the step's running cost), ``finish(context, lanes,
count) -> (count,)`` (``sum_k q(x_k) + phi(x_N) / dt`` of each lane), ``time_step(context) ->
dt``.

Samples are last everywhere (``(N * m, M)`` rows), so that the inner loops run over lanes.

One iteration runs block by block (:func:`_run_block`), the blocks in parallel either on
OpenMP's threads (:func:`sampled_cost`) or on a kernel team, the caller and a helper thread
(:func:`team_run` and :func:`team_help`, :mod:`logmppi_gym.agents.fused.team`); a block's results
do not depend on the thread that ran it.
"""

from __future__ import annotations

import numba
import numpy as np

from logmppi_gym.agents.fused.double_integrator import advance, finish, start, time_step  # TASK
from logmppi_gym.agents.fused.sample_kernels import (
    block_update,
    filter_lanes,
    filtered_nln_row,
    knot_lanes,
    perturb_lanes,
    scratch_buffers,
    shape_start,
    standard_rows,
)
from logmppi_gym.agents.fused.team import (
    HELPED,
    block_done,
    claim_block,
    draw_ahead,
    post,
    wait_blocks,
    wait_job,
)
from logmppi_gym.numba_cache import follow_sources
from logmppi_gym.planning import BlockUpdates, Perturbations


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _block(index, block, num_samples):
    """``(first, count)``: the samples of block ``index``."""
    first = index * block
    return first, min(block, num_samples - first)


@numba.njit(fastmath=True, error_model="numpy", cache=True)
def _run_block(index, context, p, out, ahead, ahead_rows):
    """Block ``index`` of :func:`sampled_cost`: draw, perturb, roll out and weigh its
    samples."""
    # The recipe's fields into names first: reading a tuple's arrays at every step takes a
    # reference each time (docs/lab-notes.md).
    key, nominal, nln, std = p.key, p.nominal, p.nln, p.std
    mu_ln, std_ln, low, high = p.mu_ln, p.std_ln, p.low, p.high
    fold_low, fold_high, r_diag, r_quad = p.fold_low, p.fold_high, p.r_diag, p.r_quad
    clip, noise_free, control_constant = p.clip, p.noise_free, p.control_constant
    lambda_, block = p.lambda_, p.block
    poles, zeros, gain, filter_factor = p.poles, p.zeros, p.gain, p.start
    knot_matrix = p.knot_matrix
    cost_out, shifts, norms, sums = out.cost, out.shifts, out.norms, out.sums
    num_samples = cost_out.shape[0]
    rows = nominal.shape[0]
    dim = std.shape[0]
    dt = time_step(context)
    first, count = _block(index, block, num_samples)
    scratch = scratch_buffers(block)
    u = np.empty((dim, block), cost_out.dtype)
    e_block = np.empty((rows, block), cost_out.dtype)
    acc = np.zeros(block, cost_out.dtype)
    # Noise correlated over the horizon: the white rows through the filter's sections, whose
    # states start stationary, or each step a combination of the block's knots, drawn first.
    filtered, knotted = poles.shape[1] > 0, knot_matrix.shape[1] > 0
    filter_state = np.empty((dim, poles.shape[1], block), cost_out.dtype)
    knots = np.empty((dim, knot_matrix.shape[1], block), cost_out.dtype)
    shaped = np.empty(block, cost_out.dtype)
    shape_start(key, rows, num_samples, first, count, nln, filter_factor, filter_state, knots,
                scratch)  # fmt: skip
    shaped_noise = filtered or knotted
    lanes = start(context, count)
    for k in range(rows // dim):
        for j in range(dim):
            r = k * dim + j
            if knotted:
                knot_lanes(knots, j, knot_matrix[k], count, shaped)
            elif filtered and nln:
                # The normal factor filtered, the log-normal one white (no rows drawn ahead).
                filtered_nln_row(key, r, num_samples, first, count, mu_ln, std_ln, poles, zeros,
                                 gain, filter_state, scratch, shaped)  # fmt: skip
            else:
                if r < ahead_rows:
                    # Read in place (the noise-free sample's noise is set to 0 there).
                    z = ahead[r, first : first + count]
                else:
                    if nln:
                        standard_rows(key, r, num_samples, first, count, nln, mu_ln, std_ln,
                                      scratch)  # fmt: skip
                    elif r % 2 == 0:
                        standard_rows(key, r // 2, num_samples, first, count, nln, mu_ln,
                                      std_ln, scratch)  # fmt: skip
                    z = scratch[1] if not nln and r % 2 == 1 else scratch[0]
                if filtered:
                    filter_lanes(z, j, poles, zeros, gain, filter_state, count, shaped)
                else:
                    perturb_lanes(z, r, first, count, nominal, std, low, high, fold_low,
                                  fold_high, r_diag, r_quad, clip, noise_free, e_block[r],
                                  u[j], acc)  # fmt: skip
            if shaped_noise:
                perturb_lanes(shaped, r, first, count, nominal, std, low, high, fold_low,
                              fold_high, r_diag, r_quad, clip, noise_free, e_block[r], u[j],
                              acc)  # fmt: skip
        advance(context, lanes, u, count)
    state = finish(context, lanes, count)
    costs = cost_out[first : first + count]
    for b in range(count):
        costs[b] = (state[b] + acc[b] + control_constant) * dt
    block_update(costs, e_block, count, lambda_, index, shifts, norms, sums)


@numba.njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def sampled_cost(context: tuple, p: Perturbations, out: BlockUpdates, ahead: np.ndarray,
                 ahead_rows: int) -> None:  # fmt: skip
    """Draw, perturb, roll out and weigh the samples by the recipe ``p`` in one pass per block
    of ``p.block`` samples, from the task's ``context`` (Eq. 2-4), the blocks in parallel.

    Writes ``out.cost`` ``(M,)``, the total cost ``S`` (state and control, Eq. 3), and block
    ``j``'s share of the update into ``out.shifts[j]``, ``out.norms[j]``, ``out.sums[j]``
    ``(N * m,)`` (:func:`~logmppi_gym.agents.fused.sample_kernels.block_update`). A block's
    perturbations never leave its task: no ``(N * m, M)`` array is written, and one is read
    only in ``ahead`` ``(>= ahead_rows, M)`` float32: the unscaled noise of the first
    ``ahead_rows`` rows drawn already (even for Gaussian noise, which draws rows in pairs), the
    very values the driver would draw (:mod:`logmppi_gym.agents.fused.team`); the driver draws
    the rest itself, and may write the noise-free sample's noise in ``ahead`` to 0.

    Rows of the flattened ``(N, m)``: Gaussian noise takes one Box-Muller pair for the rows
    ``2q`` and ``2q + 1`` (the cosine half for the even row), NLN one pair per row.
    """
    blocks = (out.cost.shape[0] + p.block - 1) // p.block
    for index in numba.prange(blocks):
        _run_block(index, context, p, out, ahead, ahead_rows)


@numba.njit(fastmath=True, error_model="numpy", cache=True, nogil=True)
def team_run(words: np.ndarray, job: int, context: tuple, p: Perturbations, out: BlockUpdates,
             ahead: np.ndarray, ahead_rows: int, next_key: np.uint64,
             following: np.ndarray) -> None:  # fmt: skip
    """:func:`sampled_cost` as job ``job`` of a kernel team (:mod:`logmppi_gym.agents.fused.
    team`): post it, take blocks until none is left, and wait for the helper's, drawing the
    rows of ``next_key`` into ``following`` meanwhile (as the helper does after its blocks)."""
    blocks = (out.cost.shape[0] + p.block - 1) // p.block
    post(words, job)
    while True:
        index = claim_block(words, job, blocks)
        if index < 0:
            break
        _run_block(index, context, p, out, ahead, ahead_rows)
        block_done(words)
    wait_blocks(words, job, blocks, next_key, p.nln, p.mu_ln, p.std_ln, p.block, following)


@numba.njit(fastmath=True, error_model="numpy", cache=True, nogil=True)
def team_help(words: np.ndarray, job: int, context: tuple, p: Perturbations, out: BlockUpdates,
              ahead: np.ndarray, ahead_rows: int, next_key: np.uint64, following: np.ndarray,
              linger: int) -> int:  # fmt: skip
    """The helper's part of job ``job`` (:func:`team_run`'s arguments): take blocks until none
    is left, then draw the rows of ``next_key`` into ``following`` until stopped, then wait
    for the next job. Returns its number (-1: quit)."""
    blocks = (out.cost.shape[0] + p.block - 1) // p.block
    helped = 0
    while True:
        index = claim_block(words, job, blocks)
        if index < 0:
            break
        _run_block(index, context, p, out, ahead, ahead_rows)
        helped += 1
        words[HELPED] = helped
        block_done(words)
    draw_ahead(words, job, next_key, p.nln, p.mu_ln, p.std_ln, p.block, following)
    return wait_job(words, job, linger)


@numba.njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def rollout_cost(
    context: tuple, controls: np.ndarray, control_dim: int, block: int, out: np.ndarray
) -> None:
    """Write the state cost ``phi(x_N) + dt * sum_{k=1..N} q(x_k)`` of each given control
    sequence into ``out`` ``(M,)``.

    Args:
        context: the task's constants for this state.
        controls: ``(N * m, M)`` rows ``u_0[0], .., u_0[m-1], u_1[0], ..``, samples last.
        control_dim: ``m``.
        block: samples per parallel task.
        out: ``(M,)`` costs.
    """
    num_samples = controls.shape[1]
    dt = time_step(context)
    for index in numba.prange((num_samples + block - 1) // block):
        first, count = _block(index, block, num_samples)
        lanes = start(context, count)
        for k in range(controls.shape[0] // control_dim):
            first_row = k * control_dim
            advance(context, lanes, controls[first_row : first_row + control_dim, first:],
                    count)  # fmt: skip
        state = finish(context, lanes, count)
        for b in range(count):
            out[first + b] = state[b] * dt


follow_sources(__name__)
