"""The samplers with noise correlated over the horizon (``sampler="coloured"``, ``"ou"``, their
NLN forms, and ``"knots"``): the knots' interpolation at and between the knots, the spectrum
against ``-beta`` and against an independent generator (``colorednoise``), each step's variance,
the AR(1) autocorrelation, the filter's recursion on a hand-worked sequence, the controller's use
of them on every task, and bad settings named."""

from __future__ import annotations

import math

import colorednoise
import gymnasium as gym
import numpy as np
import pytest
import torch

from logmppi_gym.agents.config import SAMPLERS, MPPIConfig
from logmppi_gym.agents.controller import MPPIController
from logmppi_gym.agents.factory import make_agent
from logmppi_gym.agents.noise_filters import (
    KnotInterpolation,
    ar1_filter,
    coloured_filter,
    knot_matrix,
)
from logmppi_gym.agents.sampling import (
    CounterNoise,
    FilteredGaussianSampler,
    FilteredNLNSampler,
    KnotSampler,
    NLNSampler,
    NoiseStreams,
)
from logmppi_gym.envs.navigation.problem import NavigationProblem
from tests.registry import SMALL

HORIZON = 256
SAMPLES = 2000


def periodogram_slope(x: np.ndarray) -> float:
    """The least-squares slope of the log of the sample-averaged periodogram of ``x``
    ``(M, N)`` over the log frequency, on ``0 < f <= 1/4`` cycles per step."""
    spectrum = (np.abs(np.fft.rfft(x, axis=1)) ** 2).mean(axis=0)
    f = np.fft.rfftfreq(x.shape[1])
    band = (f > 0) & (f <= 0.25)
    return float(np.polyfit(np.log(f[band]), np.log(spectrum[band]), 1)[0])


def coloured_draw(beta: float, std: float = 1.0, samples: int = SAMPLES, seed: int = 0):
    sampler = FilteredGaussianSampler(std, coloured_filter(np.array([beta]), HORIZON), 1)
    source = CounterNoise()
    source.seed(seed)
    return sampler.sample(torch.empty(samples, HORIZON, 1), source)[..., 0].double().numpy()


@pytest.mark.parametrize("beta", [0.5, 1.0, 1.5, 2.0])
def test_coloured_noise_has_the_spectrum_of_its_exponent(beta):
    ours = periodogram_slope(coloured_draw(beta))
    # The same estimator on an independent generator (FFT synthesis) reads -beta too.
    theirs = periodogram_slope(
        colorednoise.powerlaw_psd_gaussian(beta, (SAMPLES, HORIZON), random_state=1)
    )
    assert ours == pytest.approx(-beta, abs=0.08)
    assert theirs == pytest.approx(-beta, abs=0.08)
    assert ours == pytest.approx(theirs, abs=0.1)


def test_beta_zero_is_white_noise():
    # No section at all: the filter passes the normals through, the Gaussian sampler's draws.
    x = coloured_draw(0.0)
    assert coloured_filter(np.array([0.0]), HORIZON).sections == 0
    assert periodogram_slope(x) == pytest.approx(0.0, abs=0.05)
    lag1 = np.mean(x[:, 1:] * x[:, :-1])
    assert lag1 == pytest.approx(0.0, abs=0.01)


@pytest.mark.parametrize("beta", [1.0, 2.0])
def test_every_step_of_coloured_noise_has_the_documented_variance(beta):
    # The filter starts in its stationary state: the first step spreads like the last.
    x = coloured_draw(beta, std=0.3, samples=8000)
    for step in (0, 1, HORIZON // 2, HORIZON - 1):
        assert x[:, step].std() == pytest.approx(0.3, rel=0.04)


@pytest.mark.parametrize("tau", [0.1, 0.5])
def test_ou_noise_is_ar1_with_its_time_constant(tau):
    dt, std = 0.02, 0.2
    c = math.exp(-dt / tau)
    sampler = FilteredGaussianSampler(std, ar1_filter(np.array([c])), 1)
    source = CounterNoise()
    source.seed(3)
    x = sampler.sample(torch.empty(8000, 100, 1), source)[..., 0].double().numpy()
    for step in (0, 50, 99):
        assert x[:, step].std() == pytest.approx(std, rel=0.04)
    for lag in (1, 5, 20):
        correlation = np.mean(x[:, lag:] * x[:, :-lag]) / std**2
        assert correlation == pytest.approx(c**lag, abs=0.02)


def test_the_filter_is_the_recursion_of_its_sections():
    # One AR(1) section at c = 0.5 from rest: y = (1, 0.5, 0.25) sqrt(1 - c^2) for an impulse.
    f = ar1_filter(np.array([0.5]))
    y = f.apply(np.array([1.0, 0.0, 0.0])[:, None, None], np.zeros((1, 1, 1)))[:, 0, 0]
    np.testing.assert_allclose(y, np.array([1.0, 0.5, 0.25]) * math.sqrt(0.75))
    # Two sections, pole a and zero b: y_t = a y_{t-1} + x_t - b x_{t-1}, worked by hand.
    g = coloured_filter(np.array([1.0]), 8)
    a, b = g.poles[0], g.zeros[0]
    x = np.array([1.0, -2.0, 0.5, 3.0])
    expected = x.copy()
    for i in range(g.sections):
        out, previous_in, previous_out = np.empty_like(expected), 0.0, 0.0
        for t, value in enumerate(expected):
            out[t] = a[i] * previous_out + value - b[i] * previous_in
            previous_in, previous_out = value, out[t]
        expected = out
    y = g.apply(x[:, None, None], np.zeros((1, g.sections, 1)))[:, 0, 0]
    np.testing.assert_allclose(y, g.gain[0] * expected, rtol=1e-12)


def test_the_torch_path_draws_what_the_reference_filter_makes():
    f = coloured_filter(np.array([1.0, 2.0]), 64)
    sampler = FilteredGaussianSampler(np.array([0.5, 2.0]), f, 2)
    source = CounterNoise()
    source.seed(11)
    out = sampler.sample(torch.empty(300, 64, 2), source).numpy()
    # The same iteration's white normals, N + K steps: the first N drive, the last K start.
    drawn = torch.empty(300, 64 + f.sections, 2)
    source.normal(drawn)
    white = drawn[:, :64].numpy().transpose(1, 2, 0)
    start = drawn[:, 64:].numpy().transpose(2, 1, 0)
    reference = f.apply(white, start) * np.array([0.5, 2.0])[None, :, None]
    np.testing.assert_allclose(out, reference.transpose(2, 0, 1), atol=1e-4)


@pytest.mark.parametrize("source_kind", ["counter", "streams"])
def test_nln_with_a_filtered_normal_factor_keeps_nlns_variance(source_kind):
    nln = NLNSampler(np.array([0.1, 0.3]), 2)
    sampler = FilteredNLNSampler(nln, ar1_filter(np.array([0.9, 0.5])))
    source = CounterNoise() if source_kind == "counter" else NoiseStreams(torch.device("cpu"))
    source.seed(5)
    x = sampler.sample(torch.empty(20000, 40, 2), source).double()
    np.testing.assert_allclose(x.var(dim=0)[[0, 20, 39]].numpy(),
                               np.tile(nln.variance, (3, 1)), rtol=0.06)  # fmt: skip
    # The normal factor is correlated from step to step; the product is too, by less.
    factor = x[..., 0] / nln.std_n[0]
    assert float((factor[:, 1:] * factor[:, :-1]).mean()) > 0.5


def test_counter_nln_factors_are_nlns_product_taken_apart():
    source = CounterNoise()
    source.seed(2)
    mu, std = torch.tensor([0.3, -0.2]), torch.tensor([0.5, 1.5])
    normal, factor = torch.empty(50, 6, 2), torch.empty(50, 6, 2)
    source.nln_factors(normal, factor, mu, std)
    product = torch.empty(50, 6, 2)
    source.nln_product(product, mu, std)
    torch.testing.assert_close(product, normal * factor, rtol=2e-7, atol=1e-8)
    assert float(factor.min()) > 0 and abs(float(normal.mean())) < 0.2


def test_linear_knots_halfway_are_the_mean_of_their_neighbours_at_unit_variance():
    # Three knots over five steps: the knots at steps 0, 2, 4; steps 1 and 3 halfway, where
    # (a + b) / 2 has variance 1/2, so the weights are 1/sqrt(2) each.
    h = 1 / math.sqrt(2)
    expected = np.array([[1, 0, 0], [h, h, 0], [0, 1, 0], [0, h, h], [0, 0, 1]])
    np.testing.assert_allclose(knot_matrix(3, 5, "linear"), expected, atol=1e-15)


def test_cubic_knots_pass_through_the_knots_and_take_catmull_roms_weights_between():
    w = knot_matrix(5, 9, "cubic")  # knots at steps 0, 2, 4, 6, 8
    np.testing.assert_allclose(w[::2], np.eye(5), atol=1e-15)
    # Halfway along the interior piece from knot 1 to knot 2: (-1, 9, 9, -1) / 16, normalised.
    taps = np.array([-1.0, 9.0, 9.0, -1.0, 0.0]) / 16
    np.testing.assert_allclose(w[3], taps / np.linalg.norm(taps), atol=1e-15)
    # Halfway along the first piece the knot before the first is the first, repeated.
    first = np.array([-1.0 + 9.0, 9.0, -1.0, 0.0, 0.0]) / 16
    np.testing.assert_allclose(w[1], first / np.linalg.norm(first), atol=1e-15)


def test_knot_noise_is_its_knots_at_the_knots_and_spreads_sigma_everywhere():
    std = np.array([0.2, 0.5])
    sampler = KnotSampler(std, KnotInterpolation(knot_matrix(4, 31, "cubic")), 2)
    source = CounterNoise()
    source.seed(9)
    x = sampler.sample(torch.empty(6000, 31, 2), source).double().numpy()
    knots = torch.empty(6000, 4, 2)
    source.normal(knots)  # the same iteration's draw: knot k of channel j is row k m + j
    np.testing.assert_allclose(x[:, ::10], knots.double().numpy() * std, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(x.std(axis=0), np.tile(std, (31, 1)), rtol=0.05)


@pytest.mark.parametrize("sampler", SAMPLERS)
@pytest.mark.parametrize("env_id", list(SMALL))
def test_every_sampler_drives_every_task(env_id, sampler):
    env = gym.make(env_id, **SMALL[env_id])
    agent = make_agent("mppi", env, seed=0, num_samples=32, horizon=60, sampler=sampler)
    obs, _ = env.reset(seed=0)
    agent.reset(seed=0)
    for _ in range(2):
        action = agent.act(obs)
        assert np.all(np.isfinite(action)) and env.action_space.contains(action)
        obs, *_ = env.step(action)


def test_a_seed_gives_the_same_correlated_draws():
    env = gym.make("logmppi_gym/ClutteredNav-v0", **SMALL["logmppi_gym/ClutteredNav-v0"])
    actions = []
    for _ in range(2):
        agent = make_agent("mppi", env, seed=7, num_samples=32, horizon=60, sampler="coloured")
        obs, _ = env.reset(seed=0)
        agent.reset(seed=7)
        actions.append(np.stack([agent.act(obs) for _ in range(3)]))
    np.testing.assert_array_equal(actions[0], actions[1])


def test_correlated_channels_take_the_torch_path_on_the_cpu():
    problem = NavigationProblem(1.0)
    config = MPPIConfig(num_samples=16, horizon=60, noise_sigma=[[0.02, 0.01], [0.01, 0.03]])
    controller = MPPIController(problem, config, seed=0)
    assert type(controller.backend).__name__ == "TorchBackend"


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"sampler": "coloured", "noise_beta": 2.5}, r"noise_beta must be in \[0, 2\]"),
        ({"sampler": "coloured", "noise_beta": [1.0, 1.0, 1.0]}, "noise_beta must have one"),
        ({"sampler": "gaussian", "noise_beta": 1.0}, "noise_beta applies only to sampler"),
        ({"sampler": "ou", "noise_time_constant": 0.0}, "noise_time_constant must be > 0"),
        ({"sampler": "nln", "noise_time_constant": 1.0}, "noise_time_constant applies only"),
        (
            {"sampler": "ou", "noise_sigma": [[0.02, 0.01], [0.01, 0.03]]},
            "noise_sigma for sampler='ou' must be diagonal",
        ),
        ({"sampler": "coloured", "nln_shared": True}, "nln_\\* settings apply only"),
        ({"sampler": "pink"}, "sampler must be one of"),
        ({"sampler": "knots", "noise_knots": 1}, r"noise_knots must be an integer in \[2, "),
        ({"sampler": "knots", "noise_knots": 61}, r"noise_knots must be an integer in \[2, "),
        ({"sampler": "knots", "noise_interpolation": "spline"}, "noise_interpolation must be"),
        ({"sampler": "gaussian", "noise_knots": 4}, "noise_knots applies only to sampler"),
    ],
)
def test_bad_sampler_settings_are_named(settings, message):
    with pytest.raises(ValueError, match=message):
        MPPIController(NavigationProblem(1.0), MPPIConfig(num_samples=8, horizon=60, **settings))
