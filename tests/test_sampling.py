import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from logmppi_gym.agents import GaussianSampler, NLNSampler, nln_parameters
from logmppi_gym.agents.sampling import NoiseStreams


def test_nln_parameters_paper_check_numbers():
    mu, s2, var = nln_parameters(np.sqrt(0.002))
    assert mu == pytest.approx([1.0226], abs=5e-5)
    assert s2 == pytest.approx([0.0478], abs=5e-5)
    assert var == pytest.approx([0.0170], abs=5e-5)


def test_nln_parameters_per_channel_navigation():
    _, _, var = nln_parameters(np.sqrt([0.002, 0.0022]))
    assert var == pytest.approx([0.0170, 0.0189], abs=2e-4)


def test_nln_shared_pair_matches_authors_code():
    sampler = NLNSampler(np.sqrt([0.002, 0.0022]), 2, shared=True)
    assert sampler.variance == pytest.approx([0.01708, 0.01878], abs=5e-5)


def test_cartpole_sigma_n_gives_paper_sigma_u():
    assert nln_parameters(np.sqrt(0.0225))[2] == pytest.approx([0.283], abs=5e-4)


@pytest.mark.parametrize("bad", [0.0, -0.1, np.nan, [[0.1]]])
def test_nln_parameters_rejects_bad_std(bad):
    with pytest.raises(ValueError, match=r"^std_n must be "):
        nln_parameters(bad)


@settings(max_examples=10, deadline=None)
@given(var_n=st.floats(0.0005, 0.05), seed=st.integers(0, 2**31 - 1))
def test_nln_draw_has_formula_mean_and_variance(var_n, seed):
    sampler = NLNSampler(np.sqrt([var_n]), 1)
    sampler.bind(torch.device("cpu"), torch.float64)
    streams = NoiseStreams("cpu")
    streams.seed(seed)
    out = torch.empty(400_000, 1, 1, dtype=torch.float64)
    x = sampler.sample(out, streams).numpy().ravel()
    var = sampler.variance[0]
    n = x.size
    # Sampling error: mean ~ sqrt(var/n); variance ~ sqrt((kurtosis - 1) var^2 / n). The NLN
    # fourth moment is 3 sigma_n^4 E[Y^4] = 3 sigma_n^4 exp(4 mu + 8 s2).
    fourth = 3 * var_n**2 * np.exp(4 * sampler.mu_ln[0] + 8 * sampler.sigma_ln_sq[0])
    assert abs(x.mean()) < 5 * np.sqrt(var / n)
    assert abs(x.var() - var) < 5 * np.sqrt((fourth - var**2) / n)


def test_gaussian_full_covariance_is_sampled():
    cov = np.array([[0.04, 0.01], [0.01, 0.02]])
    sampler = GaussianSampler(cov, 2)
    streams = NoiseStreams("cpu")
    streams.seed(1)
    sampler.bind(torch.device("cpu"), torch.float64)
    x = sampler.sample(torch.empty(200_000, 1, 2, dtype=torch.float64), streams).numpy()
    assert np.cov(x.reshape(-1, 2).T) == pytest.approx(cov, abs=1e-3)


@pytest.mark.parametrize(
    "cov", [np.zeros((3, 3)), np.ones(3), [[1.0, 2.0], [0.0, 1.0]], [[1.0, 2.0], [2.0, 1.0]]]
)
def test_gaussian_rejects_bad_covariance(cov):
    with pytest.raises(ValueError, match="noise_sigma"):
        GaussianSampler(cov, 2)


def test_noise_streams_are_reproducible_and_thread_count_free():
    a, b = NoiseStreams("cpu"), NoiseStreams("cpu")
    a.seed(3)
    b.seed(3)
    x, y = torch.empty(5000, 20, 2), torch.empty(5000, 20, 2)
    a.normal(x)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        b.normal(y)
    finally:
        torch.set_num_threads(threads)
    assert torch.equal(x, y)
    a.normal(x)
    assert not torch.equal(x, y)


def test_noise_streams_state_round_trips_and_rejects_another_stream_count():
    a = NoiseStreams("cpu")
    a.seed(5)
    state = a.get_state()
    first = a.normal(torch.empty(100, 3, 2)).clone()
    a.set_state(state)
    assert torch.equal(a.normal(torch.empty(100, 3, 2)), first)
    with pytest.raises(ValueError):  # a state of 3 streams cannot restore 4
        a.set_state(state[:3])
    for shape in ((2, 3, 2), (2, 20000, 2)):  # fewer samples than streams, serial and threaded
        few = a.normal(torch.empty(shape))
        assert torch.isfinite(few).all() and few.std() > 0


def test_nln_pdf_is_a_density_matching_the_sampler():
    import scipy.integrate

    from logmppi_gym.evaluation.figures import nln_pdf

    std = np.sqrt(0.002)
    mu, s2, var = (float(v[0]) for v in nln_parameters(std))
    # Simpson's rule on a grid 50x finer than the NLN's standard deviation (0.13), out to 11 of
    # them; the pdf at each point is one quadrature over w.
    z = np.linspace(-1.5, 1.5, 1201)
    pdf = nln_pdf(z, std, mu, np.sqrt(s2))
    assert scipy.integrate.simpson(pdf, x=z) == pytest.approx(1.0, abs=1e-4)
    assert scipy.integrate.simpson(z * z * pdf, x=z) == pytest.approx(var, rel=1e-3)
    # Against draws of the product itself: the share of 4e6 draws per 0.02 wide bin.
    rng = np.random.default_rng(0)
    draws = rng.normal(0.0, std, 4_000_000) * np.exp(rng.normal(mu, np.sqrt(s2), 4_000_000))
    for centre in (0.0, 0.05, -0.1):
        share = np.mean(np.abs(draws - centre) < 0.01) / 0.02
        density = nln_pdf(np.array([centre]), std, mu, np.sqrt(s2))[0]
        assert density == pytest.approx(share, rel=0.02)


def test_counter_noise_iteration_t_draws_from_key_t_and_restores():
    # The documented contract: iteration t of a seeded source draws from iteration_key(base, t),
    # so that one iteration of an episode can be drawn again from (seed, t) alone.
    from logmppi_gym.agents.fused.sample_kernels import iteration_key
    from logmppi_gym.agents.sampling import CounterNoise

    source = CounterNoise()
    source.seed(11)
    assert source.base == int(np.random.SeedSequence(11).generate_state(1, dtype=np.uint64)[0])
    keys = []
    for t in range(3):
        assert source.key == iteration_key(source.base, t)
        keys.append(source.key)
        source.advance()
    assert len(set(keys)) == 3
    state = source.get_state()
    first = source.normal(torch.empty(64, 5, 2)).clone()
    source.advance()
    source.set_state(state)
    assert torch.equal(source.normal(torch.empty(64, 5, 2)), first)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: GaussianSampler([np.nan, 1.0], 2), r"^noise_sigma must be finite"),
        (lambda: NLNSampler([np.nan, 0.1], 2), r"^noise_sigma \(std of the normal factor\) must"),
        (lambda: NLNSampler([0.0, 0.1], 2), r"^noise_sigma must be > 0 per channel"),
        (lambda: NLNSampler(0.1, 2, mu_ln=[np.nan, 0], sigma_ln_sq=[0, 0]), r"^nln_mu_ln must"),
        (lambda: NLNSampler(0.1, 2, mu_ln=[0, 0], sigma_ln_sq=[np.inf, 0]), r"^nln_sigma_ln_sq "),
        (lambda: NLNSampler(0.1, 2, mu_ln=[0, 0], sigma_ln_sq=[-1, 0]), r"^nln_sigma_ln_sq must"),
    ],
)
def test_sampler_errors_name_the_parameter(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_samplers_report_their_covariance_and_per_channel_rule():
    cov = np.array([[0.04, 0.01], [0.01, 0.09]])
    np.testing.assert_array_equal(GaussianSampler(cov, 2).covariance, cov)
    np.testing.assert_allclose(GaussianSampler([0.04, 0.09], 2).std, [0.2, 0.3])
    # The paper's rule per channel by default; one shared pair only when asked.
    own = NLNSampler([0.1, 0.3], 2)
    np.testing.assert_allclose(own.mu_ln, nln_parameters([0.1, 0.3])[0])
    shared = NLNSampler([0.1, 0.3], 2, shared=True)
    np.testing.assert_allclose(shared.mu_ln, nln_parameters([0.2, 0.2])[0])
    np.testing.assert_allclose(own.covariance, np.diag(own.variance))
    np.testing.assert_allclose(own.std, np.sqrt(own.variance))
    assert own.control_dim == 2 and GaussianSampler(cov, 2).control_dim == 2
    # sigma_ln^2 = 0: a constant log-normal factor exp(mu_ln), allowed.
    constant = NLNSampler(0.1, 2, mu_ln=[0.5, 0.0], sigma_ln_sq=[0.0, 0.0])
    np.testing.assert_allclose(constant.variance, 0.01 * np.exp([1.0, 0.0]))
