"""The fused CPU path: its noise generator, its kernels against the torch references, and the
generic path against the built-in one."""

import math

import numba
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles import splitmix64_box_muller
from scipy import stats

from logmppi_gym import lane_math, planning
from logmppi_gym.agents import NLNSampler, fused
from logmppi_gym.agents.config import MPPIConfig
from logmppi_gym.agents.controller import MPPIController
from logmppi_gym.agents.fused.sample_kernels import iteration_key
from logmppi_gym.agents.kernels import sample_perturbations, standard_noise
from logmppi_gym.agents.presets import preset
from logmppi_gym.agents.sampling import CounterNoise
from logmppi_gym.bench import cases as bench
from logmppi_gym.bench.cases import paper_costmap
from logmppi_gym.bench.peers import generic_problem
from logmppi_gym.envs.cartpole import CartPoleProblem
from logmppi_gym.envs.cartpole.kernels import PolynomialMath
from logmppi_gym.envs.navigation import NavigationProblem
from logmppi_gym.planning import Perturbations

ONES = np.ones(2, np.float32)


def numba_threads():
    import numba

    return numba.config.NUMBA_NUM_THREADS


def draw(key, rows, samples, nln=False, mu=ONES, std_ln=ONES, block=64):
    out = np.empty((rows, samples), np.float32)
    standard_noise(np.uint64(key), nln, mu, std_ln, block, out)
    return out


def test_standard_normals_are_standard_normal():
    x = draw(iteration_key(3, 0), 500, 2000).astype(np.float64)
    n = x.size
    assert abs(x.mean()) < 5 / math.sqrt(n)
    assert abs(x.var() - 1) < 5 * math.sqrt(2 / n)
    assert abs(stats.skew(x.ravel())) < 5 * math.sqrt(6 / n)
    assert abs(stats.kurtosis(x.ravel())) < 5 * math.sqrt(24 / n)
    assert stats.kstest(x.ravel()[::10], "norm").pvalue > 1e-3
    # Both halves of the Box-Muller pairs (even and odd rows) and every sample are N(0, 1).
    assert stats.kstest(x[0::2].ravel()[::5], "norm").pvalue > 1e-3
    assert stats.kstest(x[1::2].ravel()[::5], "norm").pvalue > 1e-3
    assert stats.kstest(x[:, 7], "norm").pvalue > 1e-3


@pytest.mark.parametrize("seed", [0, 12345, 2**63 + 5])
def test_gaussian_draws_are_splitmix64_box_muller(seed):
    # An oracle of the generator's integer part and its Box-Muller transform, independent of
    # the kernel: rows 2q and 2q + 1 of sample i are pair q M + i.
    key, rows, samples = iteration_key(seed, 7), 4, 1000
    x = draw(key, rows, samples)
    expected = np.empty_like(x, dtype=np.float64)
    for q in range(rows // 2):
        for i in range(samples):
            expected[2 * q, i], expected[2 * q + 1, i] = splitmix64_box_muller(
                int(key), q * samples + i
            )
    # The float32 polynomials are within 2.5e-6 of libm on 20,000 pairs (the largest errors
    # at the largest radii); a wrong bit in the mixing is far off, and a log without its range
    # reduction to [1/sqrt 2, sqrt 2) 10 times as far.
    np.testing.assert_allclose(x, expected, rtol=0, atol=5e-6)


def test_draws_are_uncorrelated_across_rows_samples_and_iterations():
    a = draw(iteration_key(5, 0), 200, 4000).astype(np.float64)
    b = draw(iteration_key(5, 1), 200, 4000).astype(np.float64)
    # Rows 0 and 1 share Box-Muller pairs; rows 0 and 2 do not; samples 0 and 1 are
    # neighbouring counters; b is the next iteration.
    for u, v in ((a[0], a[1]), (a[10], a[11]), (a[0], a[2]), (a[:, 0], a[:, 1]), (a[0], b[0])):
        assert abs(np.corrcoef(u, v)[0, 1]) < 5 / math.sqrt(u.size)


@pytest.mark.parametrize("block", [16, 48, 256])
def test_draws_do_not_depend_on_blocking(block):
    np.testing.assert_array_equal(
        draw(iteration_key(1, 2), 30, 300, block=block), draw(iteration_key(1, 2), 30, 300)
    )
    np.testing.assert_array_equal(
        draw(iteration_key(1, 2), 30, 300, nln=True, block=block),
        draw(iteration_key(1, 2), 30, 300, nln=True),
    )


def test_kernel_nln_draw_has_the_formula_moments():
    sampler = NLNSampler(np.sqrt([0.002, 0.0022]), 2)
    mu = sampler.mu_ln.astype(np.float32)
    sl = np.sqrt(sampler.sigma_ln_sq).astype(np.float32)
    z = draw(iteration_key(9, 0), 200, 5000, nln=True, mu=mu, std_ln=sl).astype(np.float64)
    for channel in (0, 1):
        x = z[channel::2].ravel() * sampler.std_n[channel]
        var = sampler.variance[channel]
        fourth = 3 * sampler.std_n[channel] ** 4 * np.exp(4 * mu[channel] + 8 * sl[channel] ** 2)
        assert abs(x.mean()) < 5 * math.sqrt(var / x.size)
        assert abs(x.var() - var) < 5 * math.sqrt((fourth - var**2) / x.size)


def test_counter_noise_is_reproducible_and_advances():
    a, b = CounterNoise(), CounterNoise()
    a.seed(4)
    b.seed(4)
    x, y = torch.empty(50, 10, 2), torch.empty(50, 10, 2)
    torch.testing.assert_close(a.normal(x), b.normal(y), rtol=0, atol=0)
    first = x.clone()
    a.advance()
    assert not torch.equal(a.normal(x), first)


def recipe(key, nominal, nln, std, mu_ln, std_ln, low, high, r_diag, r_quad, clip, noise_free,
           block, fold=1.0):  # fmt: skip
    return Perturbations(
        key=key, nominal=nominal, nln=nln, std=std, mu_ln=mu_ln, std_ln=std_ln, low=low,
        high=high, fold_low=(fold * low).astype(low.dtype),
        fold_high=(fold * high).astype(high.dtype), r_diag=r_diag, r_quad=r_quad, clip=clip,
        noise_free=noise_free,
        control_constant=0.0, lambda_=1.0, block=block,
    )  # fmt: skip


def test_perturbation_kernel_applies_bounds_and_cost():
    rows, samples = 20, 300
    nominal = np.linspace(-0.5, 0.5, rows).astype(np.float32)
    std = np.array([2.0, 0.1], np.float32)
    low, high = np.array([-1.0, -0.2], np.float32), np.array([1.0, 0.2], np.float32)
    r = np.array([3.0, 5.0], np.float32)
    e, v = np.empty((rows, samples), np.float32), np.empty((rows, samples), np.float32)
    cost = np.empty(samples, np.float32)
    key = iteration_key(2, 0)
    args = (nominal, False, std, ONES, ONES, low, high, r, 0.25 * r)
    sample_perturbations(recipe(key, *args, False, True, 64), e, v, cost)
    z = draw(key, rows, samples)
    channel = np.arange(rows) % 2
    du = std[channel][:, None] * z
    du[:, 0] = 0.0  # the noise-free sample
    np.testing.assert_allclose(e, du, rtol=1e-6)
    np.testing.assert_allclose(
        v, np.clip(nominal[:, None] + du, low[channel][:, None], high[channel][:, None])
    )
    expected = (r[channel][:, None] * (0.25 * du**2 + nominal[:, None] * du)).sum(0)
    np.testing.assert_allclose(cost, expected, rtol=1e-4, atol=1e-4)
    sample_perturbations(recipe(key, *args, True, True, 64), e, v, cost)  # clipping
    np.testing.assert_allclose(e, v - nominal[:, None], atol=1e-6)
    expected = (r[channel][:, None] * (0.25 * e**2 + nominal[:, None] * e)).sum(0)
    np.testing.assert_allclose(cost, expected, rtol=1e-4, atol=1e-4)
    # The authors' rule: over a bound -> 0.6 x that bound (jackal.py), e stays the draw.
    sample_perturbations(recipe(key, *args, False, True, 64, fold=0.6), e, v, cost)
    raw = nominal[:, None] + du
    lo, hi = low[channel][:, None], high[channel][:, None]
    folded = np.where(raw > hi, 0.6 * hi, np.where(raw < lo, 0.6 * lo, raw))
    assert (raw > hi).sum() > 100 and (raw < lo).sum() > 100
    np.testing.assert_allclose(v, folded, rtol=1e-6)
    np.testing.assert_allclose(e, du, rtol=1e-6)


@settings(max_examples=200, deadline=None)
@given(x=st.floats(-1e3, 1e3))
def test_polynomial_sin_cos(x):
    assert PolynomialMath.sin(x) == pytest.approx(math.sin(x), abs=1e-13)
    assert PolynomialMath.cos(x) == pytest.approx(math.cos(x), abs=1e-13)


@numba.njit(fastmath=True, error_model="numpy")
def _lane_sin_cos(x, sin_out, cos_out):
    # Compiled as a task's lane loop is (fastmath, vectorised): what LLVM may reorder there is
    # what the accuracy must survive.
    for i in range(x.size):
        sin_out[i] = lane_math.sin(x[i])
        cos_out[i] = lane_math.cos(x[i])


@pytest.mark.parametrize(("dtype", "bound", "tolerance"), [
    (np.float32, 1e4, 1.5e-7), (np.float32, 1.0, 1.5e-7), (np.float64, 1e3, 5e-14),
])  # fmt: skip
def test_lane_sin_cos_in_a_vectorised_loop_keep_the_argument_precision(dtype, bound, tolerance):
    x = np.random.default_rng(0).uniform(-bound, bound, 100_000).astype(dtype)
    x[:4] = (0.0, np.pi / 4, -np.pi / 2, np.pi)
    sin_out, cos_out = np.empty_like(x), np.empty_like(x)
    _lane_sin_cos(x, sin_out, cos_out)
    exact = x.astype(np.float64)  # the argument as given: its own rounding is not the error
    assert np.abs(sin_out - np.sin(exact)).max() <= tolerance
    assert np.abs(cos_out - np.cos(exact)).max() <= tolerance


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_lane_sin_cos_compile_in_the_argument_dtype(dtype):
    @numba.njit(fastmath=True)
    def both(x):
        return lane_math.sin(x), lane_math.cos(x)

    x = dtype(0.7)
    both(x)
    (signature,) = both.nopython_signatures
    assert str(signature.return_type) == f"UniTuple({np.dtype(dtype).name} x 2)"
    assert type(lane_math.sin(x)) is (np.float32 if dtype is np.float32 else float)
    assert lane_math.sin(x) == pytest.approx(math.sin(0.7), abs=1.5e-7)
    assert lane_math.cos(x) == pytest.approx(math.cos(0.7), abs=1.5e-7)


def _nav_problem():
    problem = NavigationProblem(1.5)
    costmap = paper_costmap()
    problem.update(bench._nav_obs(costmap))
    return problem


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_navigation_kernel_reads_samples_last_views(dtype):
    problem = _nav_problem()
    problem.bind(torch.device("cpu"), dtype)
    problem.update(bench._nav_obs(paper_costmap()))
    g = torch.Generator().manual_seed(1)
    rows = torch.rand(250, 2, 400, generator=g, dtype=dtype)
    rows[:, 0] *= 1.5
    rows[:, 1] = rows[:, 1] * 3.0 - 1.5
    view = rows.permute(2, 0, 1)  # (M, N, 2) over samples-last storage
    x0 = torch.tensor([0.3, -0.2, 0.4], dtype=dtype)
    fast = fused.evaluate(problem, x0, view).cost
    ref = problem.evaluate(x0, view.contiguous()).cost
    tol = 1e-5 if dtype == torch.float32 else 1e-10
    torch.testing.assert_close(fast, ref, rtol=tol, atol=tol)
    assert (ref > 1e5).any() and (ref < 1e5).any()  # some rollouts hit trees, some do not


def test_navigation_kernel_takes_both_turn_branches():
    """Steps whose turns all stay below the Taylor limit rotate by the series, the others by
    cos and sin; either way the kernel matches the torch reference."""
    from logmppi_gym.envs.navigation.kernels import TAYLOR_LIMIT

    problem = _nav_problem()
    problem.bind(torch.device("cpu"), torch.float64)
    problem.update(bench._nav_obs(paper_costmap()))
    g = torch.Generator().manual_seed(5)
    rows = torch.rand(120, 2, 300, generator=g, dtype=torch.float64)
    rows[:, 0] *= 1.5
    fast_turn = 10 * TAYLOR_LIMIT / problem.dt
    rows[:, 1] = (rows[:, 1] - 0.5) * fast_turn  # some steps of some blocks turn fast
    rows[::2, 1] *= 0.1  # every other step stays below the limit everywhere
    view = rows.permute(2, 0, 1)
    x0 = torch.tensor([0.3, -0.2, 0.4], dtype=torch.float64)
    fast = fused.evaluate(problem, x0, view).cost
    ref = problem.evaluate(x0, view.contiguous()).cost
    torch.testing.assert_close(fast, ref, rtol=1e-10, atol=1e-8)


@pytest.mark.parametrize("chunk_rows", [450, planning.COST_CHUNK_ROWS])
@pytest.mark.parametrize("batch_cost", [True, False])
@pytest.mark.parametrize("task", ["navigation", "cartpole"])
def test_generic_path_computes_the_built_in_cost(task, batch_cost, chunk_rows, monkeypatch):
    # 450 rows: two steps of 200 samples per running-cost call, so calls span steps.
    monkeypatch.setattr(planning, "COST_CHUNK_ROWS", chunk_rows)
    problem = _nav_problem() if task == "navigation" else CartPoleProblem()
    start = [0.3, -0.2, 0.4] if task == "navigation" else [0.0, 0.1, 0.5, -0.2]
    x0 = torch.tensor(start, dtype=torch.float64)
    low, high = torch.as_tensor(problem.control_low), torch.as_tensor(problem.control_high)
    generic = generic_problem(problem, batch_cost=batch_cost)
    g = torch.Generator().manual_seed(2)
    unit = torch.rand(200, 40, len(low), generator=g, dtype=torch.float64)
    controls = low + unit * (high - low)
    problem.bind(torch.device("cpu"), torch.float64)
    generic.bind(torch.device("cpu"), torch.float64)
    a = generic.evaluate(x0, controls)
    b = problem.evaluate(x0, controls)
    torch.testing.assert_close(a.cost, b.cost, rtol=1e-9, atol=1e-6)
    torch.testing.assert_close(a.states, b.states, rtol=1e-9, atol=1e-9)


def test_controller_runs_the_generic_path():
    problem = CartPoleProblem()
    settings_ = {**preset("cartpole-swingup", "log-mppi"), "num_samples": 64, "horizon": 30}
    cfg = MPPIConfig(**{**settings_, "sg_window": 11, "num_plot_rollouts": 8})
    controller = MPPIController(generic_problem(problem), cfg, seed=0)
    u = controller.command(np.zeros(4))
    assert u.shape == (1,) and np.all(np.abs(u) <= problem.control_high)
    assert controller.plan.sample_states.shape == (8, 31, 4)


def test_bench_prints_one_json_line_per_case():
    import io
    import json

    out = io.StringIO()
    bench.run(["cartpole-paper"], ["mppi"], repeats=2, warmup=1, out=out, peers=False)
    record = json.loads(out.getvalue().strip())
    assert record["case"] == "cartpole-paper" and record["M"] == 1000 and record["N"] == 100
    assert record["ms_median"] > 0 and record["ms_p95"] >= record["ms_median"]
    assert record["buffers_mb"] > 0


class _TwoPass:
    """A problem without ``lane_task``: the controller draws the samples in its own kernel and
    hands the problem's torch ``evaluate`` the control array."""

    def __init__(self, problem):
        self._problem = problem

    def __getattr__(self, name):
        if name == "lane_task":
            raise AttributeError(name)
        return getattr(self._problem, name)


def _controller(task, path, scheme, clip, noise_free, overflow=1.0, sampler=None):
    problem = _nav_problem() if task == "navigation" else CartPoleProblem()
    preset_name = "navigation" if task == "navigation" else "cartpole-swingup"
    # An odd horizon: the cartpole's Gaussian pairs then straddle the last step.
    cfg = {**preset(preset_name, scheme), "num_samples": 700, "horizon": 61, "sg_window": 11}
    if sampler is not None:
        cfg["sampler"] = sampler
    cfg.update(clip_perturbation=clip, noise_free_sample=noise_free, num_plot_rollouts=9)
    if overflow != 1.0:
        # Noise wide enough that many samples cross the bounds and are folded back.
        cfg.update(overflow_scale=overflow, noise_sigma=np.asarray(cfg["noise_sigma"]) * 400.0)
    cfg.update(dtype="float64", fused_kernels=not path.startswith("torch"))
    if path == "two-pass":
        problem = _TwoPass(problem)
    if path == "torch":
        problem.use_kernel = False
    return MPPIController(problem, MPPIConfig(**cfg), seed=4)


def _four_commands(controller, task):
    """``(4, m)``: the controller's actions at four states of ``task``, one after the other."""
    obs = bench._nav_obs(paper_costmap()) if task == "navigation" else None
    actions = []
    for k in range(4):
        if task == "navigation":
            obs["pose"] = np.array([0.1 * k, 0.05 * k, 0.2])
        else:
            obs = np.array([0.05 * k, 0.0, 0.3 * k, -0.1])
        actions.append(controller.command(obs))
    return np.array(actions)


@pytest.mark.parametrize("noise_free", [True, False])
@pytest.mark.parametrize(("clip", "overflow"), [(False, 1.0), (True, 1.0), (False, 0.6)])
@pytest.mark.parametrize("scheme", ["mppi", "log-mppi"])
@pytest.mark.parametrize("task", ["navigation", "cartpole"])
def test_problem_draws_in_its_kernel_as_the_controller_would(
    task, scheme, clip, overflow, noise_free
):
    """Same noise, same controls: the fused driver (draw, roll out and weigh in one pass), the
    two-pass kernels, the torch backend with the lane rollout and the torch reference agree,
    plan included, also with the authors' rule for samples over a bound (``overflow_scale``)."""
    runs = {}
    for path in ("one-pass", "two-pass", "torch-lanes", "torch"):
        controller = _controller(task, path, scheme, clip, noise_free, overflow)
        actions = _four_commands(controller, task)
        # The one-pass path never makes the (N m, M) arrays; the two-pass path does.
        assert (controller.backend.noise is None) == (path == "one-pass")
        runs[path] = (actions, controller.plan)
    u_one, plan_one = runs["one-pass"]
    if overflow != 1.0:
        # Not vacuous: some sampled controls sit at overflow x a bound, none beyond a bound.
        high = controller.problem.control_high
        v = plan_one.sample_controls.reshape(-1, len(high))
        assert np.isclose(np.abs(v), overflow * high, rtol=1e-6).any()
        assert np.all(np.abs(v) <= high + 1e-9)
    for path in ("two-pass", "torch-lanes", "torch"):
        u, plan = runs[path]
        # Costs reach 1e7 (crashes), so float64 rounding moves them by ~1e-9, the weights by
        # ~1e-9 / lambda, and after a few iterations U by ~1e-8.
        np.testing.assert_allclose(u_one, u, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(plan_one.sample_costs, plan.sample_costs, rtol=1e-7)
        np.testing.assert_allclose(plan_one.sample_controls, plan.sample_controls, atol=1e-6)
        assert plan_one.ess == pytest.approx(plan.ess, rel=1e-6)


@pytest.mark.parametrize(
    ("scheme", "sampler", "clip", "overflow"),
    [("mppi", "coloured", False, 1.0), ("mppi", "ou", True, 1.0), ("mppi", "coloured", False, 0.6),
     ("log-mppi", "coloured-nln", False, 1.0), ("log-mppi", "ou-nln", True, 0.6),
     ("mppi", "knots", False, 1.0)],
)  # fmt: skip
@pytest.mark.parametrize("task", ["navigation", "cartpole"])
def test_correlated_noise_is_drawn_alike_on_every_path(task, scheme, sampler, clip, overflow):
    """The filtered samplers: the fused driver, the two-pass kernels and the torch paths give
    the same controls, costs and plan samples (the draws of N + K steps, the filter's
    stationary start among them)."""
    runs = {}
    for path in ("one-pass", "two-pass", "torch"):
        controller = _controller(task, path, scheme, clip, True, overflow, sampler=sampler)
        runs[path] = (_four_commands(controller, task), controller.plan)
    u_one, plan_one = runs["one-pass"]
    for path in ("two-pass", "torch"):
        u, plan = runs[path]
        np.testing.assert_allclose(u_one, u, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(plan_one.sample_costs, plan.sample_costs, rtol=1e-7)
        np.testing.assert_allclose(plan_one.sample_controls, plan.sample_controls, atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(
    costs=st.lists(
        st.one_of(st.floats(-1e3, 1e6), st.just(math.nan), st.just(math.inf)),
        min_size=1,
        max_size=90,
    ),
    block=st.integers(1, 40),
    lambda_=st.floats(0.05, 50.0),
)
def test_block_updates_combine_to_the_single_pass_update(costs, block, lambda_):
    from logmppi_gym.agents.fused.sample_kernels import block_update
    from logmppi_gym.agents.kernels import combine_block_updates, importance_weights_into

    costs = np.array(costs)
    samples, rows = len(costs), 7
    e = np.random.default_rng(samples).normal(size=(rows, samples))
    blocks = -(-samples // block)
    shifts, norms, sums = np.empty(blocks), np.empty(blocks), np.empty((blocks, rows))
    for j in range(blocks):
        part = slice(j * block, min(samples, (j + 1) * block))
        block_update(costs[part], np.ascontiguousarray(e[:, part]), len(costs[part]), lambda_,
                     j, shifts, norms, sums)  # fmt: skip
    update = np.empty(rows)
    combine_block_updates(shifts, norms, sums, lambda_, update)
    weights = np.empty(samples)
    importance_weights_into(costs, lambda_, weights)
    np.testing.assert_allclose(update, e @ weights, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("nln", [False, True])
def test_sample_controls_draws_again_what_the_pass_drew(nln):
    from logmppi_gym.agents.fused.sample_kernels import sample_controls

    rows, samples = 40, 500
    nominal = np.linspace(-0.5, 0.5, rows).astype(np.float32)
    std = np.array([0.8, 0.3], np.float32)
    low, high = np.array([-1.0, -0.2], np.float32), np.array([1.0, 0.2], np.float32)
    key = iteration_key(8, 3)
    mu, sl = np.array([0.1, 0.2], np.float32), np.array([0.3, 0.4], np.float32)
    e, v = np.empty((rows, samples), np.float32), np.empty((rows, samples), np.float32)
    args = (nominal, nln, std, mu, sl, low, high, ONES, ONES)
    p = recipe(key, *args, True, True, 64)
    sample_perturbations(p, e, v, np.empty(samples, np.float32))
    picked = np.array([0, 17, 300, 301, 302, 499], np.int64)  # singles and a run
    out = np.empty((len(picked), rows), np.float32)
    sample_controls(p, samples, picked, out)
    # To the last bit but for a few elements: vectorised and scalar code round differently.
    np.testing.assert_allclose(out, v[:, picked].T, rtol=3e-7, atol=1e-7)


def test_weights_below_the_floor_are_zero_and_above_it_kept():
    """exp(WEIGHT_FLOOR) next to the best sample's 1 is far below float64 resolution; setting
    such weights to 0 keeps the update's products out of subnormal range."""
    from logmppi_gym.agents.fused.sample_kernels import WEIGHT_FLOOR, block_update
    from logmppi_gym.agents.kernels import importance_weights_into

    lambda_ = 0.5
    costs = np.array([0.0, -0.99 * WEIGHT_FLOOR * lambda_, -1.01 * WEIGHT_FLOOR * lambda_, 1.0])
    weights = np.empty(4)
    importance_weights_into(costs, lambda_, weights)
    assert weights[1] > 0 and weights[2] == 0
    e = np.ones((3, 4))
    shifts, norms, sums = np.empty(1), np.empty(1), np.empty((1, 3))
    block_update(costs, e, 4, lambda_, 0, shifts, norms, sums)
    assert norms[0] == pytest.approx(1.0 + math.exp(-2.0))  # the best one and cost 1.0
    assert sums[0].tolist() == pytest.approx([norms[0]] * 3)


@pytest.mark.parametrize("case", ["nav-episode", "forest-episode-20hz"])
def test_bench_times_the_controller_inside_an_episode(monkeypatch, case):
    env_id, _, kwargs = bench.EPISODE_CASES[case]
    monkeypatch.setitem(bench.EPISODE_CASES, case, (env_id, 3, kwargs))
    record = bench.episode_record(case, "log-mppi", warmup=1, device="cpu")
    assert record["steps"] == 3 and record["M"] == 2500 and record["N"] == 250
    assert record["env_id"] == env_id and record["env_kwargs"] == kwargs
    assert 0 < record["ms_median"] <= record["ms_p95"]
    assert record["real_time_factor"] > 0 and record["real_time_factor_overall"] > 0


@pytest.mark.skipif(numba_threads() < 2, reason="needs numba with 2 threads")
@pytest.mark.parametrize("scheme", ["mppi", "log-mppi"])
@pytest.mark.parametrize("task", ["navigation", "cartpole"])
def test_seeded_controls_do_not_depend_on_the_thread_count(task, scheme):
    """Bit for bit: the blocks (and so the rounding of the per-block sums) depend on the
    sample count only, so ``--workers`` and the core count cannot change a seeded episode."""
    import numba

    obs = bench._nav_obs(paper_costmap()) if task == "navigation" else np.array([0.1, 0, 0.4, 0])
    runs = []
    before = numba.get_num_threads()
    try:
        for threads in (2, 1):
            numba.set_num_threads(threads)
            controller = _controller(task, "one-pass", scheme, True, True)
            runs.append(np.array([controller.command(obs) for _ in range(3)]))
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize("scheme", ["mppi", "log-mppi"])
def test_seeded_forest_steps_are_the_same_with_the_footprint_windows_or_without(scheme):
    """The footprint lookups in 16 x 16 windows of the mask (AVX-512) or one by one: the same
    actions to the bit, at the paper's size in Forest #1 (where the samples' points do fit in
    windows: the window path runs)."""
    import gymnasium as gym

    from logmppi_gym.agents import make_agent

    runs = []
    for window in (True, False):
        env = gym.make("logmppi_gym/ForestNav-v0")
        obs, _ = env.reset(seed=4)
        agent = make_agent(scheme, env, seed=4)
        agent.controller.problem.window_lookups = window
        actions = []
        for _ in range(12):
            actions.append(agent.act(obs))
            obs, *_ = env.step(actions[-1])
        runs.append(np.array(actions))
        env.close()
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize(
    ("samples", "max_block", "tasks", "block"),
    [(2500, 1024, 4, 640), (1000, 1024, 4, 256), (2500, 256, 8, 160), (5, 256, 8, 16),
     (16384, 1024, 4, 1024)],
)  # fmt: skip
def test_block_size_depends_on_the_sample_count_only(samples, max_block, tasks, block):
    assert planning.sample_block_size(samples, max_block, tasks) == block
    with pytest.raises(ValueError, match="num_samples must be an integer >= 1, got 0"):
        planning.sample_block_size(0)


@pytest.mark.parametrize("scheme", ["mppi", "log-mppi"])
@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_the_recipe_and_the_lane_context_are_in_the_controls_dtype(dtype, scheme):
    """Perturbations and the navigation lane task promise their arrays in the controls' dtype:
    a constant in another one would make numba compile the driver for mixed types."""
    problem = _nav_problem()
    cfg = {**preset("navigation", scheme), "num_samples": 64, "horizon": 8, "sg_window": 5,
           "dtype": dtype, "num_plot_rollouts": 4}  # fmt: skip
    controller = MPPIController(problem, MPPIConfig(**cfg), seed=0)
    controller.command(bench._nav_obs(paper_costmap()))
    drawn_again = controller.plan.sample_controls  # the plan's samples, drawn from the recipe
    assert drawn_again.shape == (4, 8, 2) and drawn_again.dtype == np.dtype(dtype)
    recipe = controller.backend.recipe
    arrays = {k: v for k, v in recipe._asdict().items() if isinstance(v, np.ndarray)}
    assert sorted(arrays) == sorted(["nominal", "std", "mu_ln", "std_ln", "low", "high",
                                     "fold_low", "fold_high", "r_diag", "r_quad", "poles",
                                     "zeros", "gain", "start", "knot_matrix"])  # fmt: skip
    assert {k: v.dtype for k, v in arrays.items()} == dict.fromkeys(arrays, np.dtype(dtype))
    for asked in (np.float32, np.float64):  # lane_task takes any dtype, not only the bound one
        context = problem.lane_task(torch.zeros(3, dtype=torch.float64), np.dtype(asked)).context
        assert [a.dtype for a in context[:3]] == [np.dtype(asked)] * 3  # pose, params, mask


def test_an_iterations_weights_are_the_backends_when_given_else_made_from_the_costs():
    from logmppi_gym.agents.backends import Iteration
    from logmppi_gym.agents.kernels import importance_weights_into

    costs = torch.tensor([3.0, 1.0, float("nan"), 2.0, 1.0])
    weights = torch.full((5,), 0.2, dtype=torch.float64)
    given = Iteration(costs, torch.zeros(2, 2), None, 0.5, weights, 4.5, 3)
    assert given.weights is weights and (given.ess, given.best) == (4.5, 3)
    made = Iteration(costs, torch.zeros(2, 2), None, 0.5)
    expected = np.empty(5)
    ess, best = importance_weights_into(costs.numpy(), 0.5, expected)
    assert made.weights.tolist() == expected.tolist()
    assert (made.ess, made.best) == (ess, best) and made.best == 1
    assert made.weights is made.weights  # made once
