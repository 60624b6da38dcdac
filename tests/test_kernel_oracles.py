"""The CPU kernels, each called alone against an oracle of its documented formula: the building
blocks of ``agents/fused/sample_kernels.py`` (the counter noise in Python integers and libm,
:mod:`oracles`; the exp against libm; the perturbation, the control cost and a block's share of
the update in numpy float64), ``agents/kernels.py``'s whole pass, weights and update, the
navigation rollout's lanes of ``envs/navigation/kernels.py`` (Eq. 11 and Eq. 12 in Python
floats) and the cartpole's of ``envs/cartpole/kernels.py`` (the model and Eq. 10 in Python
floats). Each test compiles one small kernel, so that these are also the quick first tests of
those modules' mutation runs (mutmut_config.py)."""

import math
import os
import subprocess
import sys

import numba
import numpy as np
import pytest
from numba import njit
from oracles import GOLDEN, MASK64, splitmix64_box_muller, splitmix64_output

from logmppi_gym.agents.fused.sample_kernels import (
    WEIGHT_FLOOR,
    _exp_inplace,
    _mixed_counters,
    _mixed_words,
    block_update,
    gaussian_pairs,
    iteration_key,
    perturb_block,
    perturb_lanes,
    sample_controls,
    scratch_buffers,
    standard_rows,
)
from logmppi_gym.agents.kernels import (
    combine_block_updates,
    importance_weights_into,
    sample_perturbations,
    standard_noise,
    weighted_sum,
)
from logmppi_gym.envs.cartpole import kernels as cartpole_lanes
from logmppi_gym.envs.cartpole.cost import SwingUpCost
from logmppi_gym.envs.navigation import footprint_window
from logmppi_gym.envs.navigation import kernels as nav
from logmppi_gym.models import cartpole
from logmppi_gym.models.cartpole import CartPoleParams
from logmppi_gym.numba_target import target_has
from logmppi_gym.planning import Perturbations

BIG = np.finfo(np.float64).max


def in_order(values) -> float:
    """The float64 sum of ``values`` left to right, as strict IEEE code adds them (Python's
    ``sum`` of floats compensates from 3.12 on)."""
    total = 0.0
    for value in values:
        total += value
    return total


def pairs(key: int, first: int, count: int) -> np.ndarray:
    """``(2, count)``: the cosine and sine halves of pairs ``first .. first + count``."""
    out = np.empty((2, count), np.float32)
    scratch = [np.empty(count, t) for t in (np.uint32, np.uint32, np.float32)]
    gaussian_pairs(np.uint64(key), np.uint64(first), count, out[0], out[1], *scratch)
    return out


def oracle_pairs_at(key: int, counters) -> np.ndarray:
    """``(2, K)``: the documented pairs number ``counters`` (Python integers and libm)."""
    return np.array([splitmix64_box_muller(key, int(c)) for c in counters]).T


@pytest.mark.parametrize(("seed", "first"), [(0, 0), (12345, 7), (2**63 + 5, 2**40 - 3)])
def test_pairs_are_splitmix64_box_muller(seed, first):
    # The float32 polynomials are within 2.5e-6 of libm on 20,000 pairs (the largest errors
    # at the largest radii); a wrong bit in the mixing is far off, and a log without its range
    # reduction to [1/sqrt 2, sqrt 2) 10 times as far.
    key = int(iteration_key(seed, 3))
    expected = oracle_pairs_at(key, range(first, first + 2000))
    np.testing.assert_allclose(pairs(key, first, 2000), expected, atol=5e-6)


def mixed(whole_words: bool, key: int, first: int, count: int) -> tuple[np.ndarray, ...]:
    """``(u1 bits, low bits)`` of pairs ``first .. first + count`` by one of the two mixings."""
    u1_bits, low_bits = np.empty(count, np.uint32), np.empty(count, np.uint32)
    if whole_words:
        _mixed_words(np.uint64(key), np.uint64(first), count, u1_bits, low_bits)
    else:
        scratch = np.empty(count, np.uint32), np.empty(count, np.uint32)
        _mixed_counters(np.uint64(key), np.uint64(first), count, *scratch, u1_bits, low_bits)
    return u1_bits, low_bits


@pytest.mark.parametrize("whole_words", [True, False])
@pytest.mark.parametrize(("key", "first"), [(0, 0), (0xFFFFFFFFFFFFFFFF, 2**64 - 300),
                                            (0x0123456789ABCDEF, 2**33 - 100)])  # fmt: skip
def test_both_mixings_give_splitmix64s_bits(whole_words, key, first):
    # The bits exactly: u1's float32 from the top 24 bits plus 1/2, the low 32 bits as they are.
    # The counters run past 2^64 and over a carry into the high half.
    words = [splitmix64_output((key + ((first + b) & MASK64) * GOLDEN) & MASK64)
             for b in range(600)]  # fmt: skip
    u1_bits, low_bits = mixed(whole_words, key, first, 600)
    expected_u1 = np.array([(z >> 40) + 0.5 for z in words], np.float32).view(np.uint32)
    np.testing.assert_array_equal(u1_bits, expected_u1)
    np.testing.assert_array_equal(low_bits, np.array([z & 0xFFFFFFFF for z in words], np.uint32))


@pytest.mark.skipif(
    bool(os.environ.get("NUMBA_CPU_NAME") or os.environ.get("NUMBA_CPU_FEATURES")),
    reason="numba compiles for another CPU than the host's",
)
def test_the_words_are_mixed_whole_where_the_host_multiplies_64_bit_lanes():
    import llvmlite.binding as llvm

    from logmppi_gym.agents.fused import sample_kernels

    host = llvm.get_host_cpu_features()
    assert sample_kernels._WHOLE_WORDS == bool(host.get("avx512dq", False))
    assert target_has("avx512f") == bool(host.get("avx512f", False))
    assert not target_has("no-such-feature")


@pytest.mark.parametrize(
    ("key", "cos_half"),
    [
        # mix64(0) = 0: u1 = 2^-25, the largest radius the generator can draw, at angle 0.
        (0, math.sqrt(50 * math.log(2))),
        # The first word of key 4375518 has its top 24 bits set (found by a search over keys):
        # u1 = fl32(2^24 - 1/2) 2^-24 = 1, radius 0.
        (4375518, 0.0),
    ],
)
def test_the_extreme_uniforms_give_the_documented_tails(key, cos_half):
    assert splitmix64_output(key) >> 40 in (0, 2**24 - 1)  # the premise: an extreme top word
    x = pairs(key, 0, 1)[:, 0]
    assert x[0] == pytest.approx(cos_half, abs=5e-6)
    assert abs(x[1]) <= 5e-6  # at angle 0, or of radius 0
    assert tuple(x) == pytest.approx(splitmix64_box_muller(key, 0), abs=5e-6)


@pytest.mark.parametrize(
    ("key", "tolerance"),
    [
        # u1 within 40 / 2^24 of 1/sqrt 2 (found by a search over keys), on both sides of the
        # log's range reduction: there its series runs at its largest |t| and the radius is
        # small (0.83), so an error in a high-order term is least hidden.
        (444708, 4e-7),
        (867581, 4e-7),
        (896367, 4e-7),
        (1192602, 4e-7),
        # A radius of 5.43 at an angle of 1.5525 rad: the sine's series at its largest angle.
        (2312420, 2e-6),
    ],
)
def test_the_polynomials_at_their_worst_points(key, tolerance):
    # The kernel is within 6e-8 of libm at the first four and 7.5e-7 at the last.
    x = pairs(key, 0, 1)[:, 0]
    assert tuple(x) == pytest.approx(splitmix64_box_muller(key, 0), abs=tolerance)


@pytest.mark.parametrize(("seed", "iteration"), [(0, 0), (7, 1), (2**64 - 1, 2**40 + 3)])
def test_iteration_key_mixes_the_seed_with_the_mixed_iteration(seed, iteration):
    # A regression pin as much as an oracle: every recorded seeded episode drew from these keys.
    expected = splitmix64_output(seed ^ splitmix64_output((iteration * GOLDEN + 1) & MASK64))
    assert int(iteration_key(seed, iteration)) == expected
    # Both taken modulo 2^64, as documented: a negative seed or one of 65 bits is no error.
    key = iteration_key(seed - 2**64, iteration + 2**64)
    assert key == iteration_key(seed + 2**64, iteration - 2**64) == expected


def exp_kernel(x: np.ndarray) -> np.ndarray:
    out = np.array(x, np.float32)
    _exp_inplace(out, out.size, np.empty(out.size, np.uint32))
    return out


@pytest.mark.parametrize("bound", [1.0, 87.33])
def test_the_exp_polynomial_is_libms_exp_to_its_documented_error(bound):
    # A dense grid: every reduced argument f = x log2(e) - n in [-1/2, 1/2] ln 2 is met, so a
    # wrong term of the series shows where it is largest. The bound is the docstring's.
    x = np.linspace(-bound, bound, 400_001).astype(np.float32)
    exact = np.exp(x.astype(np.float64))
    error = np.abs(exp_kernel(x) / exact - 1)
    assert np.all(error <= 1.3e-7 + 2.0**-23 * np.abs(x))


def test_the_exp_saturates_at_float32s_normal_range():
    x = np.array([-1e4, -90.0, -87.34, 87.34, 88.7, 1e4], np.float32)
    assert list(exp_kernel(x)) == [2.0**-126] * 3 + [2.0**126] * 3


MU_LN = np.array([0.1, -0.3], np.float32)
STD_LN = np.array([0.3, 0.5], np.float32)


def oracle_noise(key: int, row: int, samples: np.ndarray, num_samples: int, nln: bool):
    """The unscaled noise of ``row`` of the flattened ``(N, m)`` for ``samples``, by the module
    docstring: Gaussian rows 2q and 2q + 1 are the halves of pair ``q M + i``; NLN row ``r``
    takes pair ``r M + i``, ``cos_half exp(mu_ln + std_ln sin_half)`` of channel ``r % m``."""
    if nln:
        cos, sin = oracle_pairs_at(key, row * num_samples + samples)
        j = row % len(MU_LN)
        return cos * np.exp(np.float64(MU_LN[j]) + np.float64(STD_LN[j]) * sin)
    halves = oracle_pairs_at(key, (row // 2) * num_samples + samples)
    return halves[row % 2]


@pytest.mark.parametrize("nln", [False, True])
@pytest.mark.parametrize("q", [0, 3])
def test_standard_rows_are_the_documented_noise(nln, q):
    key, num_samples, first, count = int(iteration_key(4, 2)), 50, 7, 20
    scratch = scratch_buffers(count)
    standard_rows(np.uint64(key), q, num_samples, first, count, nln, MU_LN, STD_LN, scratch)
    samples = np.arange(first, first + count)
    rows = [q] if nln else [2 * q, 2 * q + 1]
    for got, row in zip(scratch, rows, strict=False):
        expected = oracle_noise(key, row, samples, num_samples, nln)
        np.testing.assert_allclose(got[:count], expected, rtol=2e-5, atol=1e-5)


# Per channel: std, bounds, what a control beyond a bound becomes (the authors' 0.6 x the bound
# where clamping would be the bound itself), R's diagonal and R (1 - 1/nu) / 2.
STD = np.array([0.8, 0.3], np.float32)
LOW, HIGH = np.array([-1.0, -0.2], np.float32), np.array([1.0, 0.25], np.float32)
FOLD_LOW, FOLD_HIGH = (0.6 * LOW).astype(np.float32), (0.6 * HIGH).astype(np.float32)
R_DIAG = np.array([3.0, 5.0], np.float32)
R_QUAD = np.array([1.25, -0.5], np.float32)


def oracle_perturbation(u: float, j: int, z: np.ndarray, clip: bool):
    """``e``, ``v`` and the control cost ``(r_quad e + R U) e`` of channel ``j`` at nominal
    ``u`` for noise ``z`` (float64)."""
    d = np.float64(STD[j]) * z
    raw = u + d
    v = np.where(raw > HIGH[j], FOLD_HIGH[j], np.where(raw < LOW[j], FOLD_LOW[j], raw))
    e = v - u if clip else d
    return e, v, (np.float64(R_QUAD[j]) * e + np.float64(R_DIAG[j]) * u) * e


@pytest.mark.parametrize("clip", [False, True])
@pytest.mark.parametrize("noise_free", [False, True])
@pytest.mark.parametrize("first", [0, 5])
def test_perturb_lanes_by_the_formula(clip, noise_free, first):
    count, row, u = 400, 3, np.float32(0.15)  # row 3: channel 1; U + 0.3 z crosses both bounds
    z = np.random.default_rng(1).normal(size=count).astype(np.float32)
    acc0 = np.linspace(-1.0, 1.0, count).astype(np.float32)
    nominal = np.zeros(6, np.float32)
    nominal[row] = u
    e, v, acc = np.empty(count + 3, np.float32), np.empty(count + 3, np.float32), acc0.copy()
    perturb_lanes(z.copy(), row, first, count, nominal, STD, LOW, HIGH, FOLD_LOW, FOLD_HIGH,
                  R_DIAG, R_QUAD, clip, noise_free, e, v, acc)  # fmt: skip
    if noise_free and first == 0:
        z[0] = 0.0  # the noise-free sample, only when the block starts at sample 0
    e_ref, v_ref, cost = oracle_perturbation(float(u), 1, z.astype(np.float64), clip)
    assert (v_ref == FOLD_HIGH[1]).sum() > 20 and (v_ref == FOLD_LOW[1]).sum() > 20
    np.testing.assert_allclose(e[:count], e_ref, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(v[:count], v_ref, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(acc, acc0 + cost, rtol=1e-6, atol=1e-6)


def oracle_block(key, nominal, nln, clip, noise_free, num_samples, samples):
    """``e``, ``v`` ``(R, K)`` and control costs ``(K,)`` of ``samples`` by the formulas."""
    rows = len(nominal)
    e, v = np.empty((rows, len(samples))), np.empty((rows, len(samples)))
    cost = np.zeros(len(samples))
    for r in range(rows):
        z = oracle_noise(key, r, samples, num_samples, nln)
        if noise_free:
            z = np.where(samples == 0, 0.0, z)
        e[r], v[r], c = oracle_perturbation(float(nominal[r]), r % 2, z, clip)
        cost += c
    return e, v, cost


# An odd number of rows: a Gaussian draw's last pair has only its cosine half used. Some
# nominal controls lie beyond the bounds, so the noise-free sample is folded too.
NOMINAL = np.array([0.2, -0.1, 1.3, 0.3, -0.5, -0.4, 0.9], np.float32)


def recipe(key: int, nln: bool, clip: bool, noise_free: bool) -> Perturbations:
    return Perturbations(
        key=np.uint64(key), nominal=NOMINAL, nln=nln, std=STD, mu_ln=MU_LN, std_ln=STD_LN,
        low=LOW, high=HIGH, fold_low=FOLD_LOW, fold_high=FOLD_HIGH, r_diag=R_DIAG,
        r_quad=R_QUAD, clip=clip, noise_free=noise_free, control_constant=0.0, lambda_=1.0,
        block=16,
    )  # fmt: skip


@pytest.mark.parametrize("nln", [False, True])
@pytest.mark.parametrize("clip", [False, True])
@pytest.mark.parametrize("first", [0, 13])
def test_perturb_block_by_the_formula(nln, clip, first):
    key, num_samples, count, column = int(iteration_key(6, 1)), 40, 9, 3
    rows = len(NOMINAL)
    e, v = np.full((rows, 15), 7.0, np.float32), np.full((rows, 15), 7.0, np.float32)
    acc = np.zeros(count, np.float32)
    p = recipe(key, nln, clip, True)
    perturb_block(p.key, p.nominal, nln, STD, MU_LN, STD_LN, LOW, HIGH, FOLD_LOW, FOLD_HIGH,
                  R_DIAG, R_QUAD, clip, True, num_samples, first, count, scratch_buffers(count),
                  e, v, column, acc)  # fmt: skip
    samples = np.arange(first, first + count)
    e_ref, v_ref, cost = oracle_block(key, NOMINAL, nln, clip, True, num_samples, samples)
    block = slice(column, column + count)
    np.testing.assert_allclose(e[:, block], e_ref, rtol=2e-5, atol=2e-5)
    np.testing.assert_allclose(v[:, block], v_ref, rtol=2e-5, atol=2e-5)
    np.testing.assert_allclose(acc, cost, rtol=1e-4, atol=1e-4)
    # Only the block's columns are written.
    outside = np.ones(15, bool)
    outside[block] = False
    assert np.all(e[:, outside] == 7.0) and np.all(v[:, outside] == 7.0)


@pytest.mark.parametrize("nln", [False, True])
def test_sample_controls_are_the_documented_controls(nln):
    key, num_samples = int(iteration_key(8, 5)), 60
    # Singles and a run, then picks out of order, repeated and descending: only runs of
    # ascending consecutive numbers may be drawn together.
    picked = np.array([0, 17, 30, 31, 32, 59, 10, 11, 10, 12, 20, 19, 7, 9, 8], np.int64)
    out = np.empty((len(picked), len(NOMINAL)), np.float32)
    sample_controls(recipe(key, nln, True, True), num_samples, picked, out)
    _, v_ref, _ = oracle_block(key, NOMINAL, nln, True, True, num_samples, picked)
    np.testing.assert_allclose(out, v_ref.T, rtol=2e-5, atol=2e-5)


def share(costs, count: int, lambda_: float, index: int = 1, rows: int = 5):
    """Block ``index``'s share from ``block_update`` (of 3 blocks), and its perturbations
    ``(rows, count + 2)``: only the first ``count`` costs and columns belong to the block."""
    e = np.random.default_rng(len(costs)).normal(size=(rows, count + 2))
    shifts, norms, sums = np.full(3, 9.0), np.full(3, 9.0), np.full((3, rows), 9.0)
    block_update(np.asarray(costs), e, count, lambda_, index, shifts, norms, sums)
    others = [b for b in range(3) if b != index]
    # The other blocks' entries are left alone.
    assert np.all(shifts[others] == 9.0) and np.all(norms[others] == 9.0)
    assert np.all(sums[others] == 9.0)
    return shifts[index], norms[index], sums[index], e[:, :count]


@pytest.mark.parametrize("lambda_", [0.5, 3.0, 40.0])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_block_update_by_the_formula(lambda_, dtype):
    costs = np.array([2.0, 0.5, 1.75, 3e4, -0.25, 0.9, 60.0, 99.0], dtype)
    costs[5] = -0.25 + 0.99 * -WEIGHT_FLOOR * lambda_  # just above the floor: kept
    costs[6] = -0.25 + 1.01 * -WEIGHT_FLOOR * lambda_  # just below: 0
    shift, norm, sums, e = share(costs, 7, lambda_)
    c = [float(x) for x in costs[:7]]
    w = [math.exp(-(x - min(c)) / lambda_) for x in c]
    w[6] = 0.0
    assert w[5] > 0 and shift == -0.25
    # Strict IEEE: the weights' sum in sample order, to the bit (a reordered sum or a division
    # made a multiplication by 1 / lambda differs in the last bits for most costs).
    assert norm == in_order(w)
    np.testing.assert_allclose(sums, e @ np.array(w), rtol=1e-12, atol=1e-300)


def test_a_block_weight_at_the_floor_is_zero():
    # Exponent exactly WEIGHT_FLOOR: exp(-600) would be 1e-261, seen only where the best
    # sample's perturbation is 0.
    costs = np.array([0.0, -WEIGHT_FLOOR * 2.0])
    e = np.array([[0.0, 1.0]])
    shifts, norms, sums = np.empty(1), np.empty(1), np.empty((1, 1))
    block_update(costs, e, 2, 2.0, 0, shifts, norms, sums)
    assert -(costs[1] - costs[0]) / 2.0 == WEIGHT_FLOOR  # the premise
    assert norms[0] == 1.0 and sums[0, 0] == 0.0


def test_block_update_counts_nan_and_inf_as_the_largest_finite_cost():
    shift, norm, sums, e = share([np.nan, np.inf, np.nan], 3, 1.0)
    assert shift == BIG  # all equal: each weighs 1
    assert norm == 3.0
    np.testing.assert_allclose(sums, e.sum(axis=1), rtol=1e-12)
    shift, norm, sums, e = share([np.nan, 1.0, np.inf, 1.5], 4, 2.0)
    assert shift == 1.0 and norm == pytest.approx(1 + math.exp(-0.25), rel=1e-12)
    np.testing.assert_allclose(sums, e[:, 1] + math.exp(-0.25) * e[:, 3], rtol=1e-12)


def test_block_update_counts_minus_inf_as_the_lowest_finite_cost():
    shift, norm, sums, e = share([2.0, -np.inf, 1.0, -np.inf], 4, 1.0, index=0)
    assert shift == -BIG and norm == 2.0
    np.testing.assert_allclose(sums, e[:, 1] + e[:, 3], rtol=1e-12)


# agents/kernels.py: the pass over all samples, the weights, the update.


@pytest.mark.parametrize("nln", [False, True])
@pytest.mark.parametrize("clip", [False, True])
@pytest.mark.parametrize("noise_free", [False, True])
@pytest.mark.parametrize("num_samples", [40, 33])
def test_sample_perturbations_by_the_formula(nln, clip, noise_free, num_samples):
    # In blocks of 16, drawn in parallel tasks: two whole blocks and a part one of 8 samples,
    # or of 1.
    key, rows = int(iteration_key(2, 9)), len(NOMINAL)
    e, v = np.empty((rows, num_samples), np.float32), np.empty((rows, num_samples), np.float32)
    cost = np.full(num_samples, 7.0, np.float32)
    sample_perturbations(recipe(key, nln, clip, noise_free), e, v, cost)
    samples = np.arange(num_samples)
    e_ref, v_ref, c_ref = oracle_block(key, NOMINAL, nln, clip, noise_free, num_samples, samples)
    np.testing.assert_allclose(e, e_ref, rtol=2e-5, atol=2e-5)
    np.testing.assert_allclose(v, v_ref, rtol=2e-5, atol=2e-5)
    np.testing.assert_allclose(cost, c_ref, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("nln", [False, True])
def test_standard_noise_is_the_documented_noise(nln):
    # More rows than samples, in blocks of 2: the recipe's placeholders follow the rows.
    key, rows, num_samples = int(iteration_key(3, 4)), 7, 5
    out = np.empty((rows, num_samples), np.float32)
    standard_noise(np.uint64(key), nln, MU_LN, STD_LN, 2, out)
    samples = np.arange(num_samples)
    for r in range(rows):
        expected = oracle_noise(key, r, samples, num_samples, nln)
        np.testing.assert_allclose(out[r], expected, rtol=2e-5, atol=1e-5)


def oracle_weights(costs, lambda_: float) -> list[float]:
    """Eq. 4's normalised weights in Python floats, sample by sample: NaN and +inf as the
    largest finite cost, -inf as the lowest; weights at or under ``exp(WEIGHT_FLOOR)`` before
    normalising are 0."""
    c = [float(x) for x in np.nan_to_num(costs, nan=BIG, posinf=BIG, neginf=-BIG)]
    exponents = [-(x - min(c)) / lambda_ for x in c]
    raw = [math.exp(x) if x > WEIGHT_FLOOR else 0.0 for x in exponents]
    total = in_order(raw)
    return [weight / total for weight in raw]


@pytest.mark.parametrize(
    ("costs", "lambda_", "best"),
    [
        ([3.0, 1.0, 2.5, 1.0, 40.0], 0.8, 1),  # a tie: the first of the lowest
        ([3.0, np.nan, 2.0, np.inf, 2.0 + 0.99 * 600 * 0.5, 2.0 + 1.01 * 600 * 0.5], 0.5, 2),
        ([np.nan, np.inf, np.nan], 1.0, 0),  # all the largest finite cost: equal weights
        ([5.0, -np.inf, 1.0, -np.inf], 2.0, 1),  # -inf as the lowest finite cost
        ([-1e300, 1e300], 1e-3, 0),
        ([0.0, 1200.0, 300.0], 2.0, 0),  # exponent exactly WEIGHT_FLOOR: 0
    ],
)
def test_importance_weights_by_the_formula(costs, lambda_, best):
    out = np.full(len(costs), 9.0)
    ess, index = importance_weights_into(np.array(costs), lambda_, out)
    w = oracle_weights(costs, lambda_)
    # Strict IEEE: the formula in Python floats, sample by sample, to the bit.
    assert out.tolist() == w
    assert index == best
    assert ess == pytest.approx(1.0 / np.sum(np.square(w)), rel=1e-12)


def test_importance_weights_of_many_samples_to_the_bit():
    # Enough samples that a vectorised (reordered) sum or a division by the total made a
    # multiplication by its reciprocal would move some weights' last bits; some under the floor.
    costs = np.random.default_rng(3).uniform(0.0, 500.0, 1000)
    out = np.empty(1000)
    ess, index = importance_weights_into(costs, 0.7, out)
    w = oracle_weights(costs, 0.7)
    assert 0 < w.count(0.0) < 1000  # the premise
    assert out.tolist() == w
    assert index == int(np.argmin(costs))
    assert ess == 1.0 / in_order(x * x for x in w)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_weighted_sum_by_the_formula(dtype):
    rng = np.random.default_rng(5)
    rows = rng.normal(size=(9, 300)).astype(dtype)
    # Weights far below float32's smallest normal must still count: the sum is in float64.
    weights = np.exp(rng.uniform(-120.0, 0.0, 300))
    out = np.full(9, 7.0)
    weighted_sum(rows, weights, out)
    np.testing.assert_allclose(out, rows.astype(np.float64) @ weights, rtol=1e-12)


@pytest.mark.parametrize("lambda_", [0.5, 4.0])
def test_combine_block_updates_by_the_formula(lambda_):
    # Block j's shares were weighed from its own lowest cost shift_j: rescaled by
    # exp(-(shift_j - min shift) / lambda), the sum of all w_i e_i over the sum of all w_i.
    # The last two blocks' scales are under the floor and exactly at it: 0.
    shifts = np.array([2.0, 0.5, 1.25, 0.5 + 1.01 * 600 * lambda_, 0.5 + 600 * lambda_])
    norms = np.array([1.5, 2.25, 1.0, 3.0, 2.0])
    sums = np.random.default_rng(7).normal(size=(5, 6))
    # A row only the zeroed blocks have shares in: any weight left to them would show there.
    sums[:3, 0] = 0.0
    out = np.full(6, 9.0)
    combine_block_updates(shifts, norms, sums, lambda_, out)
    assert -(shifts[4] - 0.5) / lambda_ == WEIGHT_FLOOR  # the premise
    # Strict IEEE: the formula in Python floats, block by block, to the bit.
    scale = [math.exp(-(x - 0.5) / lambda_) for x in shifts[:3]] + [0.0, 0.0]
    total = in_order(k * n for k, n in zip(scale, norms, strict=True))
    expected = [in_order(scale[j] * sums[j, r] for j in range(5)) / total for r in range(6)]
    assert out.tolist() == expected
    assert out[0] == 0.0


def test_combine_block_updates_of_many_blocks_to_the_bit():
    # Enough blocks and rows that a vectorised (reordered) sum would move some last bits.
    rng = np.random.default_rng(8)
    shifts, norms = rng.uniform(0.0, 30.0, 40), rng.uniform(0.5, 3.0, 40)
    sums = rng.normal(size=(40, 30))
    out = np.empty(30)
    combine_block_updates(shifts, norms, sums, 1.5, out)
    scale = [math.exp(-(x - shifts.min()) / 1.5) for x in shifts]
    total = in_order(k * n for k, n in zip(scale, norms, strict=True))
    expected = [in_order(scale[j] * sums[j, r] for j in range(40)) / total for r in range(30)]
    assert out.tolist() == expected


# envs/navigation/kernels.py: the navigation rollout in lanes (Eq. 11 and Eq. 12).

DT, GOAL, TARGET, Q_XY, Q_THETA, COLLISION = 0.05, (1.5, -0.4), -2.9, 2.0, 0.7, 100.0
ORIGIN, RES, FOOTPRINT = (-1.0, -1.5), 0.1, 0.22


def nav_context(data: np.ndarray, pose, unknown: int, turn: float = 1.0) -> tuple:
    """The lane context ``(pose, params, mask, constants, row length, mask bits)`` of a
    costmap, float64; ``turn = -1`` turns the footprint by minus the heading (the authors')."""
    h, w = data.shape
    length = footprint_window.row_length(w + 2)
    mask = np.empty((h + 2) * length)
    nav.occupancy_mask(data, unknown, length, mask)
    bits = np.empty(mask.size + footprint_window.WINDOW, np.uint32)
    footprint_window.column_bits(mask, length, bits)
    values = dict(dt=DT, goal_x=GOAL[0], goal_y=GOAL[1], heading_target=TARGET, q_xy=Q_XY,
                  q_theta=Q_THETA, origin_x=ORIGIN[0], origin_y=ORIGIN[1], inv_resolution=1 / RES,
                  footprint_cells=FOOTPRINT / RES, collision_cost=COLLISION,
                  footprint_sin_cells=turn * FOOTPRINT / RES)  # fmt: skip
    params = np.array([values[name] for name in nav.PARAMS])
    return (
        np.array(pose),
        params,
        mask,
        nav.lane_constants(w, h, params.dtype),
        np.int32(length),
        bits,
    )


def footprint_cells(x: float, y: float, th: float, shape, turn: float = 1.0) -> list:
    """The ``(row, col)`` cells of a map of ``shape`` under the footprint points ahead, behind,
    left and right at the footprint radius of pose ``(x, y, th)``, the points turned by
    ``turn * th``; ``None`` for a point off it."""
    c, s = FOOTPRINT * math.cos(th), FOOTPRINT * math.sin(turn * th)
    cells = []
    for px, py in ((x + c, y + s), (x - c, y - s), (x - s, y + c), (x + s, y - c)):
        col, row = math.floor((px - ORIGIN[0]) / RES), math.floor((py - ORIGIN[1]) / RES)
        cells.append((row, col) if 0 <= col < shape[1] and 0 <= row < shape[0] else None)
    return cells


def oracle_nav_cost(data, pose, controls, unknown_is_obstacle, turn=1.0):
    """``sum_k q(x_k)`` and the crash count of each sample by Eq. 11 (Euler) and Eq. 12: the
    goal cost with the heading error wrapped to [-pi, pi), a crash where a footprint point
    (ahead, behind, left, right at the footprint radius) lies on a cell of cost > 0 (unknown
    cells by the flag); points off the map are free."""
    totals, crashes = [], []
    for sample in controls:
        x, y, th = pose
        total, crash = 0.0, 0
        for v, om in sample:
            x, y, th = x + DT * v * math.cos(th), y + DT * v * math.sin(th), th + DT * om
            d = (th - TARGET + math.pi) % (2 * math.pi) - math.pi
            total += Q_XY * ((x - GOAL[0]) ** 2 + (y - GOAL[1]) ** 2) + Q_THETA * d * d
            hit = False
            for cell in footprint_cells(x, y, th, data.shape, turn):
                if cell is not None:
                    value = data[cell]
                    hit |= bool(value > 0 and (value != 255 or unknown_is_obstacle))
            crash += hit
        totals.append(total)
        crashes.append(crash)
    return np.array(totals), np.array(crashes)


@pytest.mark.parametrize("max_turn", [1.5, 4.0])  # below and above TAYLOR_LIMIT / dt = 2 rad/s
@pytest.mark.parametrize("unknown_is_obstacle", [False, True])
@pytest.mark.parametrize("spread", [4.0, 0.05])  # most groups of 16 lanes wider than a window; none
@pytest.mark.parametrize("turn", [1.0, -1.0])  # the footprint turned by the heading, or minus it
def test_navigation_lanes_by_eq11_and_eq12(max_turn, unknown_is_obstacle, spread, turn):
    rng = np.random.default_rng(11)
    # 70 % free cells: a step, four points, is free about a quarter of the time.
    values = np.array([0] * 12 + [1, 50, 253, 254, 255], np.uint8)
    data = rng.choice(values, size=(30, 40))
    pose, count, steps = (0.2, 0.1, 0.3), 37, 25
    base = np.stack([rng.uniform(0.0, 2.0, steps), rng.uniform(-max_turn, max_turn, steps)], -1)
    noise = np.stack(
        [rng.uniform(-1.0, 1.0, (count, steps)), rng.uniform(-max_turn, max_turn, (count, steps))],
        axis=-1,
    )
    controls = base + spread * noise
    context = nav_context(data, pose, 256 if unknown_is_obstacle else 255, turn)
    lanes = nav.start(context, count)
    # The documented state: x, y, theta, cos, sin, summed cost, crashes; four footprint cells.
    assert lanes[0].shape == (7, count) and lanes[1].shape == (4, count)
    for k in range(steps):
        nav.advance(context, lanes, np.ascontiguousarray(controls[:, k].T), count)
    costs = nav.finish(context, lanes, count)
    totals, crashes = oracle_nav_cost(data, pose, controls, unknown_is_obstacle, turn)
    assert 0 < crashes.sum() < count * steps  # the premise: some steps crash, not all
    np.testing.assert_array_equal(lanes[0][6], crashes)
    np.testing.assert_allclose(costs, totals + COLLISION * crashes, rtol=1e-9)
    assert nav.time_step(context) == DT


def test_column_bits_are_the_mask_down_each_column():
    rng = np.random.default_rng(3)
    for rows, width in ((1, 1), (5, 7), (30, 42), (17, 16)):
        mask = (rng.random(rows * width) < 0.3) * rng.choice([1.0, 0.5], rows * width)
        out = np.full(rows * width + 16, 7, np.uint32)
        footprint_window.column_bits(mask, width, out)
        grid = mask.reshape(rows, width) > 0
        expected = np.zeros((rows, width), np.uint32)
        for k in range(16):
            shifted = np.zeros_like(grid)
            shifted[: max(rows - k, 0)] = grid[k:]
            expected |= shifted.astype(np.uint32) << np.uint32(k)
        assert out[: rows * width].tolist() == expected.reshape(-1).tolist()
        assert not out[rows * width :].any()


@njit
def _add_window_hits(bits, width, cells, crashes, first):
    return footprint_window.add_window_hits(bits.ctypes.data, width, cells.ctypes.data,
                                            cells.strides[0], crashes, first)  # fmt: skip


def _cells(cols, rows, width):
    """The ``(4, 16)`` int32 flat cells of 4 points of 16 lanes."""
    return np.ascontiguousarray((rows * width + cols).astype(np.int32))


@pytest.mark.skipif(
    bool(os.environ.get("NUMBA_CPU_NAME") or os.environ.get("NUMBA_CPU_FEATURES")),
    reason="numba compiles for another CPU than the host's",
)
def test_window_lookups_are_on_where_the_host_has_avx512():
    import llvmlite.binding as llvm

    assert footprint_window.has_window_lookups() == bool(
        llvm.get_host_cpu_features().get("avx512f", False)
    )


def test_window_hits_count_only_into_float_lanes():
    bits = np.zeros(64, np.uint32)
    cells = np.zeros((4, 16), np.int32)
    with pytest.raises(numba.core.errors.TypingError):
        _add_window_hits(bits, 4, cells, np.zeros(16, np.int64), 0)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("seed", range(4))
def test_window_hits_are_the_points_lookups_or_nothing(seed, dtype):
    """Points of 16 lanes within 16 x 16 cells (at the map's corners too): lane b's count goes
    up by 1 where one of its points is occupied; one point a cell too far: -1, no count."""
    rng = np.random.default_rng(seed)
    rows, width = 40, 64
    mask = (rng.random(rows * width) < 0.2).astype(np.float32)
    bits = np.empty(mask.size + 16, np.uint32)
    footprint_window.column_bits(mask, width, bits)
    grid = mask.reshape(rows, width)
    inside = (rng.integers(0, rows - 16), rng.integers(0, width - 16))
    corners = ((0, 0), (rows - 16, width - 16), inside)
    for corner in corners:
        cols = corner[1] + rng.integers(0, 16, (4, 16))
        rws = corner[0] + rng.integers(0, 16, (4, 16))
        cols[0, 0], rws[1, 3] = corner[1] + 15, corner[0] + 15  # the window's far edges
        before = rng.integers(0, 5, 20).astype(dtype)
        crashes = before.copy()
        answer = _add_window_hits(bits, width, _cells(cols, rws, width), crashes, 3)
        if not footprint_window.has_window_lookups():
            assert answer == -1 and crashes.tolist() == before.tolist()
            continue
        hit = [float((grid[rws[:, b], cols[:, b]] > 0).any()) for b in range(16)]
        assert answer == 0
        expected = before.copy()
        expected[3:19] += hit
        assert crashes.tolist() == expected.tolist()
        for far in (cols, rws):  # a column, then a row, one past the window
            wide = far.copy()
            wide[2, 7] = far.min() + 16
            cells = _cells(wide, rws, width) if far is cols else _cells(cols, wide, width)
            crashes = before.copy()
            assert _add_window_hits(bits, width, cells, crashes, 3) == -1
            assert crashes.tolist() == before.tolist()
        # Rows of a length not a power of two: no window (its row and column would be wrong).
        for length in (width - 1, 48, 0):
            crashes = before.copy()
            assert _add_window_hits(bits, length, _cells(cols, rws, length), crashes, 3) == -1
            assert crashes.tolist() == before.tolist()


@pytest.mark.parametrize(("columns", "length"), [(1, 1), (2, 2), (3, 4), (16, 16), (17, 32),
                                                 (242, 256), (122, 128), (2049, 4096)])  # fmt: skip
def test_row_length_is_the_power_of_two_at_or_above(columns, length):
    assert footprint_window.row_length(columns) == length


@pytest.mark.parametrize("columns", [0, -3, 2.5, "8"])
def test_row_length_names_a_bad_column_count(columns):
    with pytest.raises(ValueError, match="columns must be an integer >= 1"):
        footprint_window.row_length(columns)


def one_step(data: np.ndarray, poses, controls) -> np.ndarray:
    """The ``(7, count)`` lane state after one step of the lanes from ``poses`` ``(count, 3)``
    (the context's pose is the first; each lane's own is written into the state) with
    ``controls`` ``(count, 2)``."""
    poses, controls = np.asarray(poses, float), np.asarray(controls, float)
    count = len(poses)
    context = nav_context(data, poses[0], 255)
    state, cells = nav.start(context, count)
    state[0], state[1], state[2] = poses.T
    state[3], state[4] = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    nav.advance(context, (state, cells), np.ascontiguousarray(controls.T), count)
    return state


@pytest.mark.parametrize(
    "turns",
    [[0.0999, -0.0999, 0.03, 0.0, -0.07], [0.0999, 0.1, -0.5, 1.0], [0.05, 3.0, -2.5]],
    ids=["all-below-the-taylor-limit", "the-largest-1-rad", "the-largest-3-rad"],
)
def test_navigation_heading_is_carried_as_its_cosine_and_sine_to_1e_12(turns):
    # The module's promise for its rotation by a Taylor series where every turn dt w of a block
    # is below TAYLOR_LIMIT, and by cos and sin where one is not: after a step the lanes' cosine
    # and sine are those of the new heading to 1e-12.
    headings = np.linspace(-3.0, 3.0, len(turns))
    poses = np.stack([np.zeros_like(headings), np.zeros_like(headings), headings], axis=1)
    controls = np.stack([np.ones(len(turns)), np.asarray(turns) / DT], axis=1)
    state = one_step(np.zeros((30, 40), np.uint8), poses, controls)
    np.testing.assert_allclose(state[2], headings + turns, rtol=0, atol=1e-15)
    np.testing.assert_allclose(state[3], np.cos(headings + turns), rtol=0, atol=1e-12)
    np.testing.assert_allclose(state[4], np.sin(headings + turns), rtol=0, atol=1e-12)
    # The step itself moves along the heading before the turn (Eq. 11, Euler).
    np.testing.assert_allclose(state[0], DT * np.cos(headings), rtol=0, atol=1e-15)
    np.testing.assert_allclose(state[1], DT * np.sin(headings), rtol=0, atol=1e-15)


# Out of the 4 m x 3 m map of the tests through the middle of each side and through each corner.
OUTWARDS = {
    "east": 0.0,
    "north": math.pi / 2,
    "west": math.pi,
    "south": -math.pi / 2,
    **{f"{ns}{ew}": math.atan2(sy * 1.5, sx * 2.0)
       for ns, sy in (("north", 1), ("south", -1)) for ew, sx in (("east", 1), ("west", -1))},
}  # fmt: skip


@pytest.mark.parametrize("heading", OUTWARDS.values(), ids=OUTWARDS.keys())
@pytest.mark.parametrize("distance", [0.05, 0.35, 50.0])
def test_navigation_points_off_the_map_are_free_and_on_it_are_read(heading, distance):
    # A map lethal everywhere, the robot driven out of it through each side and each corner to
    # just past its edge, well past it and far away: only the footprint points still on the map
    # crash, whichever border cell the rest are clamped onto.
    data = np.full((30, 40), 254, np.uint8)
    h, w = data.shape
    centre = (ORIGIN[0] + RES * w / 2, ORIGIN[1] + RES * h / 2)
    edge = min(RES * w / 2 / max(abs(math.cos(heading)), 1e-9),
               RES * h / 2 / max(abs(math.sin(heading)), 1e-9))  # fmt: skip
    x = centre[0] + (edge + distance) * math.cos(heading)
    y = centre[1] + (edge + distance) * math.sin(heading)
    state = one_step(data, [(x, y, heading)], [(0.0, 0.0)])
    on_map = [cell is not None for cell in footprint_cells(x, y, heading, data.shape)]
    assert state[6, 0] == float(any(on_map))
    # The premise, as the distances are chosen: just past the edge a point behind is still on it.
    assert any(on_map) == (distance < FOOTPRINT)


# envs/cartpole/kernels.py: the swing-up's rollout in lanes (the model's RK4 step, Eq. 10).


def test_cartpole_lanes_are_the_models_steps_and_eq10():
    # Constants and weights all distinct, so that a lane function reading the wrong entry of
    # the flat context shows; the oracle steps the model in Python floats (math's sin and cos,
    # where the lanes use lane_math's polynomials).
    params = CartPoleParams(cart_mass=1.3, pole_mass=0.7, pole_length=0.9, gravity=9.7, dt=0.03)
    weights = SwingUpCost(w_x=3.0, w_theta=50.0, w_theta_dot=0.7, w_x_dot=1.9)
    x0, count, steps = (0.1, -0.2, 2.5, 0.3), 13, 20
    forces = np.random.default_rng(4).uniform(-10.0, 10.0, (steps, count))
    context = (*x0, *params.constants, *weights.weights)
    lanes = cartpole_lanes.start(context, count)
    for k in range(steps):
        cartpole_lanes.advance(context, lanes, forces[k][None, :], count)
    costs = cartpole_lanes.finish(context, lanes, count)
    for b in range(count):
        state, total = x0, 0.0
        for k in range(steps):
            state = cartpole.step(*state, forces[k, b], params)
            total += weights(*state)
        np.testing.assert_allclose([lane[b] for lane in lanes[:4]], state, rtol=1e-11, atol=1e-12)
        assert costs[b] == pytest.approx(total, rel=1e-11)
    assert cartpole_lanes.time_step(context) == params.dt


@pytest.mark.slow
@pytest.mark.parametrize(
    "kernels", ["not navigation", "navigation"], ids=["sampling-and-cartpole", "navigation"]
)
def test_the_kernels_index_only_within_their_arrays(kernels, tmp_path):
    # numba checks no index: a kernel writing past the end of a view (a row slice cut short),
    # or reading past the end of the navigation mask (a footprint cell clamped one too far),
    # would still give the numbers above, from the memory beside it. Compiled with bounds
    # checks, in a process of its own with its own cache (the flag changes the code), every
    # oracle of this module passes without an IndexError (the sampling kernels' and the
    # navigation lanes' apart, each the first test of its own modules' mutants).
    env = {**os.environ, "NUMBA_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": str(tmp_path)}
    command = [sys.executable, "-m", "pytest", "-q", "-x", "-n", "0", "-p", "no:cacheprovider",
               __file__, "-k", f"({kernels}) and not index_only_within"]  # fmt: skip
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-4000:]
