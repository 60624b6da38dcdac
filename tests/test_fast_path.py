"""The fused CPU path: its noise generator, its kernels against the torch references, and the
generic path against the built-in one."""

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from logmppi_gym import planning
from logmppi_gym.agents import NLNSampler
from logmppi_gym.agents.kernels import (
    iteration_key,
    sample_perturbations,
    standard_noise,
)
from logmppi_gym.agents.mppi import MPPIConfig, MPPIController
from logmppi_gym.agents.presets import preset
from logmppi_gym.agents.sampling import CounterNoise
from logmppi_gym.envs.cartpole_kernels import PolynomialMath
from logmppi_gym.envs.cartpole_swingup import CartPoleProblem
from logmppi_gym.envs.navigation import NavigationProblem
from logmppi_gym.evaluation import bench
from logmppi_gym.evaluation.bench import paper_costmap
from logmppi_gym.evaluation.peers import generic_problem

ONES = np.ones(2, np.float32)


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
    sample_perturbations(key, *args, False, True, 64, e, v, cost)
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
    sample_perturbations(key, *args, True, True, 64, e, v, cost)  # clipping
    np.testing.assert_allclose(e, v - nominal[:, None], atol=1e-6)
    expected = (r[channel][:, None] * (0.25 * e**2 + nominal[:, None] * e)).sum(0)
    np.testing.assert_allclose(cost, expected, rtol=1e-4, atol=1e-4)


@settings(max_examples=200, deadline=None)
@given(x=st.floats(-1e3, 1e3))
def test_polynomial_sin_cos(x):
    assert PolynomialMath.sin(x) == pytest.approx(math.sin(x), abs=1e-13)
    assert PolynomialMath.cos(x) == pytest.approx(math.cos(x), abs=1e-13)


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
    fast = problem.evaluate(x0, view).cost
    ref = problem.evaluate_reference(x0, view.contiguous()).cost
    tol = 1e-5 if dtype == torch.float32 else 1e-10
    torch.testing.assert_close(fast, ref, rtol=tol, atol=tol)
    assert (ref > 1e5).any() and (ref < 1e5).any()  # some rollouts hit trees, some do not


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
    b = problem.evaluate_reference(x0, controls)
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
