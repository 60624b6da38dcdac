import numpy as np
import pytest
import scipy.signal
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from logmppi_gym.agents import SavitzkyGolay
from logmppi_gym.agents.kernels import update_nominal
from logmppi_gym.agents.smoothing import band_of, savgol_coefficients, savgol_matrix


@settings(max_examples=25, deadline=None)
@given(
    half=st.integers(0, 20),
    order=st.integers(0, 6),
    extra=st.integers(0, 60),
    seed=st.integers(0, 1000),
)
def test_matches_scipy_mirror_mode(half, order, extra, seed):
    window = 2 * half + 1
    if order >= window:
        order = window - 1
    horizon = window + extra
    x = np.random.default_rng(seed).normal(size=(horizon, 2))
    ours = SavitzkyGolay(window, order, horizon)
    ours.bind(torch.device("cpu"), torch.float64)
    got = ours(torch.as_tensor(x)).numpy()
    want = np.stack(
        [scipy.signal.savgol_filter(x[:, i], window, order, mode="mirror") for i in range(2)], 1
    )
    np.testing.assert_allclose(got, want, atol=1e-10)


@pytest.mark.parametrize(
    ("window", "order", "horizon", "match"),
    [
        (50, 3, 100, "sg_window"),
        (0, 0, 10, "sg_window"),
        (5, 5, 10, "sg_order"),
        (51, 3, 20, "longer than the horizon"),
        (5, -1, 10, "sg_order"),
        (5.0, 2, 10, "sg_window"),  # odd and positive, but not an integer
        (5, 2.0, 10, "sg_order"),
    ],
)
def test_rejects_bad_parameters(window, order, horizon, match):
    with pytest.raises(ValueError, match=match):
        SavitzkyGolay(window, order, horizon)


@pytest.mark.parametrize(("window", "order"), [(1, 0), (5, 2), (51, 3), (51, 5), (21, 4)])
def test_coefficients_match_scipy(window, order):
    np.testing.assert_allclose(
        savgol_coefficients(window, order),
        scipy.signal.savgol_coeffs(window, order, use="dot"),
        atol=1e-12,
    )


@settings(max_examples=25, deadline=None)
@given(
    half=st.integers(0, 20),
    order=st.integers(0, 6),
    extra=st.integers(0, 60),
    smooth=st.booleans(),
    seed=st.integers(0, 1000),
)
def test_the_cpu_nominal_update_is_the_torch_one(half, order, extra, smooth, seed):
    # The fused path's one-call update of U (kernels.update_nominal) against the controller's
    # torch steps: clamp(S (U + update)), S as its band, or no smoothing (a band of ones).
    window = 2 * half + 1
    order = min(order, window - 1)
    horizon = window + extra
    rng = np.random.default_rng(seed)
    nominal = rng.normal(size=(horizon, 2)).astype(np.float32)
    update = rng.normal(size=(horizon, 2)).astype(np.float32)
    low, high = np.float32([-0.5, -1.0]), np.float32([1.0, 0.7])
    smoother = SavitzkyGolay(window, order, horizon)
    smoother.bind(torch.device("cpu"), torch.float64)
    summed = torch.as_tensor(nominal, dtype=torch.float64) + torch.as_tensor(update)
    want = smoother(summed) if smooth else summed
    want = torch.clamp(want, torch.as_tensor(low), torch.as_tensor(high)).numpy()
    first, band = smoother.band if smooth else (np.arange(horizon), np.ones((horizon, 1)))
    update_nominal(nominal, update, first, band, low, high)
    np.testing.assert_allclose(nominal, want, rtol=1e-6, atol=1e-6)
    assert np.all((low <= nominal) & (nominal <= high))


def test_the_cpu_nominal_update_keeps_a_nan():
    # As torch.clamp does: a NaN is not a bound (the controller's finite-weight guard is the
    # one that keeps NaN out of U).
    nominal = np.zeros((7, 2), np.float32)
    update = np.zeros((7, 2), np.float32)
    update[3, 1] = np.nan
    first, band = SavitzkyGolay(3, 1, 7).band
    update_nominal(nominal, update, first, band, np.float32([-1, -1]), np.float32([1, 1]))
    assert np.isnan(nominal[:, 1]).tolist() == [False, False, True, True, True, False, False]
    assert not np.isnan(nominal[:, 0]).any()


@pytest.mark.parametrize(("window", "order", "horizon"), [(1, 0, 4), (5, 2, 5), (51, 3, 250)])
def test_the_band_holds_the_whole_matrix(window, order, horizon):
    first, band = band_of(savgol_matrix(window, order, horizon), window)
    rebuilt = np.zeros((horizon, horizon))
    for i in range(horizon):
        rebuilt[i, first[i] : first[i] + window] = band[i]
    np.testing.assert_array_equal(rebuilt, savgol_matrix(window, order, horizon))


@pytest.mark.parametrize("width", [0, 2, 6])
def test_a_band_too_narrow_or_too_wide_is_refused(width):
    with pytest.raises(ValueError, match="band"):
        band_of(savgol_matrix(5, 2, 5), width)
