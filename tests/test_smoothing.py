import numpy as np
import pytest
import scipy.signal
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from logmppi_gym.agents import SavitzkyGolay
from logmppi_gym.agents.smoothing import savgol_coefficients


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
