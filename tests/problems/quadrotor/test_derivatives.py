"""Derivative estimation: Savitzky-Golay against SciPy and exact polynomials, splines, noise."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
from numpy.testing import assert_allclose

from problems.quadrotor.physics.derivatives import (
    DerivativeSettings,
    candidate_settings,
    difference_noise_std,
    parse_derivatives,
    sampling_interval,
    savgol_coefficients,
    smooth_signal,
)


@pytest.mark.parametrize(("window", "order", "deriv"), [(11, 3, 0), (11, 3, 1), (15, 5, 2)])
def test_savgol_coefficients_match_scipy_for_short_windows(window, order, deriv):
    expected = scipy.signal.savgol_coeffs(window, order, deriv=deriv, delta=0.01, use="dot")
    assert_allclose(savgol_coefficients(window, order, deriv, 0.01), expected, atol=1e-9)


def test_long_windows_stay_exact_on_polynomials_of_their_order():
    # where scipy's unscaled fit loses all accuracy (window 201, order 7), a degree-7 polynomial
    # must still be differentiated exactly
    dt = 0.005
    t = np.arange(1201) * dt
    c = np.array([0.3, -1.0, 0.5, 0.2, -0.05, 0.01, -0.002, 0.0003])
    p = np.polynomial.Polynomial(c)
    x = p(t)[:, None]
    s = smooth_signal(t, x, DerivativeSettings("savgol", window=201, order=7))
    tk = t[s.keep]
    for k in range(3):
        exact = p.deriv(k)(tk) if k else p(tk)
        assert_allclose(s.values[k, :, 0], exact, rtol=1e-7, atol=1e-7 * np.abs(exact).max())


def test_spline_on_irregular_sampling_gives_the_derivatives_of_a_sine():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 10, 800))
    x = np.sin(t)[:, None]
    s = smooth_signal(t, x, DerivativeSettings("spline"))
    tk = t[s.keep]
    assert s.keep.sum() == 800 - 2 * 16
    assert_allclose(s.values[1, :, 0], np.cos(tk), atol=1e-3)
    assert_allclose(s.values[2, :, 0], -np.sin(tk), atol=2e-2)


def test_savgol_refuses_irregular_sampling_naming_the_interval():
    t = np.arange(100) * 0.01
    t[40:] += 0.003
    assert sampling_interval(t) is None
    with pytest.raises(ValueError, match="interval after row 39 is 0.013"):
        smooth_signal(t, np.zeros((100, 1)), DerivativeSettings("savgol", window=11, order=3))
    # the automatic choice then offers the smoothing spline only
    assert candidate_settings(100, None) == [DerivativeSettings("spline")]


def test_settings_parse_and_print_back():
    for text in ("auto", "spline", "spline:lam=1e-06", "savgol:window=81,order=5"):
        assert parse_derivatives(text).spec() == text
    assert parse_derivatives("savgol:window=81").order == 5


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("median", "must be one of auto, savgol, spline"),
        ("savgol:window=80,order=5", "odd number of samples"),
        ("savgol:window=5,order=5", r"> order \(5\)"),
        ("savgol:order=3", "window must be"),
        ("spline:window=9", "savgol options"),
        ("spline:lam=-1", "positive number"),
        ("savgol:width=5", "key window, order, lam or seconds"),
        ("savgol:seconds=0", "positive number of seconds"),
        ("savgol:seconds=0.2,window=9", "given instead of window"),
        ("savgol:window=x", "not a number"),
    ],
)
def test_bad_settings_are_named(text, needle):
    with pytest.raises(ValueError, match=needle):
        parse_derivatives(text)


def test_candidates_are_odd_windows_within_the_flight():
    cands = candidate_settings(3200, 0.005)
    windows = {c.window for c in cands if c.method == "savgol"}
    assert all(w % 2 == 1 and w <= 640 for w in windows)
    assert min(windows) == 21 and max(windows) == 321
    assert cands[-1] == DerivativeSettings("spline")


def test_difference_noise_estimate_recovers_the_noise_of_a_smooth_signal():
    rng = np.random.default_rng(1)
    t = np.arange(4000) * 0.005
    smooth = np.column_stack([np.sin(2 * np.pi * 0.5 * t), 3 * np.cos(2 * np.pi * 0.3 * t)])
    sigma = np.array([1e-3, 0.03])
    est = difference_noise_std(smooth + rng.normal(0, sigma, smooth.shape))
    assert_allclose(est, sigma, rtol=0.05)


@pytest.mark.parametrize("text", ["auto", "savgol:window=11,order=3", "spline", "spline:lam=0.5"])
def test_settings_round_trip_through_their_dict(text):
    settings = parse_derivatives(text)
    recorded = {**settings.to_dict(), "spec": settings.spec(), "chosen_by": "given"}
    assert DerivativeSettings.from_dict(recorded) == settings
