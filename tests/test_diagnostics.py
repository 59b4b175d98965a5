"""Tests of :mod:`trms.identify.diagnostics` on residuals whose truth is known by construction.

White Gaussian noise must pass every check at about the nominal rate; a residual with a hidden
sinusoid must fail whiteness, show the spectral peak at the right frequency and depend on the
sinusoid's phase when binned; the noise estimator must recover a known sigma, the quantisation
floor q/sqrt(12) and see through a sample-and-hold sensor.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from trms.identify import diagnostics as D
from trms.identify.diagnostics import DiagnosticsError

N = 4000
DT = 0.01


@pytest.fixture()
def t() -> np.ndarray:
    return np.arange(N) * DT


def white(seed: int, sigma: float = 0.1, n: int = N) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, sigma, n)


# ----------------------------------------------------------------------------------------------
# fit metrics
# ----------------------------------------------------------------------------------------------


def test_fit_percent_and_rmse_by_hand() -> None:
    y = np.array([1.0, 2.0, 3.0, 4.0])
    yhat = np.array([1.1, 1.9, 3.2, 3.7])
    # ||y - yhat|| = sqrt(0.01 + 0.01 + 0.04 + 0.09); ||y - mean y|| = sqrt(2.25 + 0.25 + 0.25 + 2.25)
    assert D.fit_percent(y, yhat) == pytest.approx(100.0 * (1.0 - math.sqrt(0.15) / math.sqrt(5.0)))
    assert D.rmse(y, yhat) == pytest.approx(math.sqrt(0.15 / 4.0))
    m = D.fit_metrics(y, yhat)
    assert m.bias == pytest.approx(np.mean(y - yhat)) and m.n == 4
    assert D.fit_percent(y, y) == 100.0
    assert D.fit_percent(y, np.full(4, y.mean())) == pytest.approx(0.0)


def test_fit_percent_of_constant_measurement_is_an_error() -> None:
    with pytest.raises(DiagnosticsError, match="constant measurement"):
        D.fit_percent(np.ones(5), np.zeros(5))


def test_non_finite_and_mismatched_inputs_are_named() -> None:
    bad = np.ones(10)
    bad[7] = np.nan
    with pytest.raises(DiagnosticsError, match="index 7"):
        D.rmse(bad, np.ones(10))
    with pytest.raises(DiagnosticsError, match="10 samples but y_model has 9"):
        D.rmse(np.ones(10), np.ones(9))


# ----------------------------------------------------------------------------------------------
# whiteness
# ----------------------------------------------------------------------------------------------


def test_autocorrelation_matches_direct_sum() -> None:
    x = white(0, n=300)
    r = D.autocorrelation(x, 5)
    xc = x - x.mean()
    direct = [np.dot(xc[: x.size - k], xc[k:]) / np.dot(xc, xc) for k in range(6)]
    assert r == pytest.approx(direct, abs=1e-12)


def test_ljung_box_statistic_by_formula_and_dof_correction() -> None:
    x = white(1, n=500)
    lb = D.ljung_box(x, lags=10, n_params=3)
    r = D.autocorrelation(x, 10)[1:]
    q = 500 * 502 * sum(r[k - 1] ** 2 / (500 - k) for k in range(1, 11))
    assert lb.statistic == pytest.approx(q)
    assert lb.dof == 7 and lb.lags == 10
    with pytest.raises(DiagnosticsError, match="more lags than fitted parameters"):
        D.ljung_box(x, lags=3, n_params=3)


def test_white_noise_passes_whiteness_at_the_nominal_rate() -> None:
    w = D.whiteness(white(2))
    assert w.passed and w.n_outside <= 4
    assert w.band == pytest.approx(1.959964 / math.sqrt(N), rel=1e-5)
    rejections = [not D.whiteness(white(seed, n=1000)).passed for seed in range(300)]
    assert 0.02 <= np.mean(rejections) <= 0.09  # about 5 %


def test_ar1_residual_fails_whiteness_and_inflates_errors() -> None:
    e = white(3)
    for k in range(1, N):
        e[k] += 0.8 * e[k - 1]
    assert not D.whiteness(e).passed
    assert D.ar1_inflation(e) == pytest.approx(math.sqrt(1.8 / 0.2), rel=0.1)
    assert D.ar1_inflation(white(4)) == pytest.approx(1.0, abs=0.05)


# ----------------------------------------------------------------------------------------------
# cross-correlation
# ----------------------------------------------------------------------------------------------


def test_cross_correlation_finds_a_missed_input_term_at_its_lag() -> None:
    u = white(5, sigma=1.0)
    e = white(6) + 0.05 * np.roll(u, 3)
    cc = D.cross_correlation(e, u, name="u_m")
    assert not cc.passed and cc.lag_of_max == 3 and cc.max_abs > cc.band


def test_cross_correlation_false_alarm_rate_with_coloured_residual() -> None:
    """Bartlett's covariance keeps the test at its level when the residual is not white."""
    n = 2000
    p = []
    for seed in range(120):
        rng = np.random.default_rng(100 + seed)
        e = rng.normal(size=n) + 0.7 * np.sin(2 * np.pi * 1.3 * np.arange(n) * DT + rng.uniform(0, 6))
        p.append(D.cross_correlation(e, rng.normal(size=n)).p_value)
    assert 0.01 <= np.mean(np.array(p) < 0.05) <= 0.1


def test_cross_correlation_with_constant_input_is_not_applicable() -> None:
    cc = D.cross_correlation(white(7), np.zeros(N))
    assert not cc.applicable and cc.passed
    assert D.cross_correlation_curve(white(7), np.zeros(N)) is None


def test_cross_correlation_curve_is_the_tests_ccf_and_band_without_the_matrix() -> None:
    """The plots' curve (two FFTs) against the test's (Bartlett's full covariance), on a coloured
    residual and a step input, where the band is wider than z/sqrt(N): the same numbers."""
    e = np.convolve(white(8), np.ones(20) / 20, mode="same")
    u = np.sign(np.sin(np.arange(N) / 50.0))
    full, curve = D.cross_correlation(e, u, 120), D.cross_correlation_curve(e, u, 120)
    assert curve is not None and full.band > 2 * D.confidence_band(N)
    np.testing.assert_allclose(curve.ccf, full.ccf, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(curve.lags, full.lags)
    assert curve.band == pytest.approx(full.band, rel=1e-12)


# ----------------------------------------------------------------------------------------------
# spectrum and binning
# ----------------------------------------------------------------------------------------------


def test_white_noise_spectrum_has_no_dominant_peak() -> None:
    assert not D.residual_spectrum(white(8), DT).has_dominant_peak


def test_sinusoid_contaminated_residual_fails_and_is_located(t: np.ndarray) -> None:
    f0 = 1.3
    phase = np.sin(2 * np.pi * f0 * t)
    e = white(9) + 0.1 * phase
    spectrum = D.residual_spectrum(e, DT)
    assert spectrum.has_dominant_peak
    resolution = 1.0 / (spectrum.nperseg * DT)
    assert spectrum.peaks[0].frequency == pytest.approx(f0, abs=resolution)
    assert not D.whiteness(e).passed
    b = D.bin_residual(e, phase, "phase")
    assert b.significant and b.state_dependent
    assert b.mean[0] < 0.0 < b.mean[-1]  # the residual follows the hidden state
    unrelated = D.bin_residual(e, np.random.default_rng(10).uniform(size=N), "unrelated")
    assert not unrelated.state_dependent


def test_binned_bias_is_significant_but_not_state_dependent() -> None:
    x = np.random.default_rng(11).uniform(-1, 1, N)
    b = D.bin_residual(white(12) + 0.02, x, "x")
    assert b.significant and not b.state_dependent
    assert np.nansum(b.counts) == N and b.edges.size == 11


def test_binary_input_gets_one_bin_per_value_and_constant_none() -> None:
    u = (np.random.default_rng(13).uniform(size=N) > 0.5).astype(float)
    b = D.bin_residual(white(14) + 0.05 * u, u, "u")
    assert b.applicable and b.counts.tolist() == [int(np.sum(u == 0)), int(np.sum(u == 1))]
    assert b.state_dependent
    assert not D.bin_residual(white(15), np.ones(N), "const").applicable


# ----------------------------------------------------------------------------------------------
# noise level
# ----------------------------------------------------------------------------------------------


def test_noise_sigma_of_white_noise_on_a_smooth_signal(t: np.ndarray) -> None:
    y = 0.5 * np.sin(0.7 * t) + white(16, sigma=0.02)
    est = D.noise_estimate(y, DT)
    assert est.sigma == pytest.approx(0.02, rel=0.06)
    assert est.quantum is None and est.hold == 1


def test_noise_sigma_of_quantised_signal_is_the_rounding_floor(t: np.ndarray) -> None:
    q = 2 * math.pi / 2048  # encoder quantum
    y = np.round(0.5 * np.sin(0.7 * t) / q) * q
    est = D.noise_estimate(y, DT)
    assert est.quantum == pytest.approx(q, rel=1e-9)
    assert est.sigma == pytest.approx(q / math.sqrt(12.0), rel=0.15)


def test_noise_sigma_sees_through_sample_and_hold() -> None:
    dt = 0.001
    tt = np.arange(20000) * dt
    updates = 50.0 * (1 - np.exp(-tt[::10] / 0.5)) + white(17, sigma=0.8, n=2000)
    held = np.repeat(updates, 10)
    est = D.noise_estimate(held, dt)
    assert est.hold == 10 and est.update_interval == pytest.approx(0.01)
    assert est.sigma == pytest.approx(0.8, rel=0.1)
    assert D.detect_hold(white(18)) == 1


# ----------------------------------------------------------------------------------------------
# channel report and the false-discovery guard
# ----------------------------------------------------------------------------------------------


def test_channel_report_of_noise_is_consistent_with_noise(t: np.ndarray) -> None:
    y = 0.5 * np.sin(0.7 * t)
    u = np.where(t > 10.0, 1.0, 0.0)
    report = D.channel_report(t, y + white(19, sigma=0.02), y, {"u": u}, {"y": y}, n_params=3)
    verdict = D.is_consistent_with_noise(report)
    assert verdict, verdict.reasons
    assert report.whiteness.ljung_box.dof == 22
    assert "channel y" in report.summary() and "white" in report.summary()


def test_channel_report_of_a_missed_oscillation_is_not_noise(t: np.ndarray) -> None:
    y = 0.5 * np.sin(0.7 * t)
    hidden = 0.05 * np.sin(2 * np.pi * 1.3 * t)
    report = D.channel_report(t, y + hidden + white(20, sigma=0.02), y, {}, {"hidden": hidden})
    verdict = D.is_consistent_with_noise(report)
    assert not verdict
    text = " ".join(verdict.reasons)
    assert "not white" in text and "spectral peak" in text and "hidden" in text
    assert verdict.n_tests == 2 and verdict.alpha_per_test == pytest.approx(0.025)


# ----------------------------------------------------------------------------------------------
# quantised measurements
# ----------------------------------------------------------------------------------------------

Q = 2 * math.pi / 4096  # 4096-count encoder


def slow_angle(n: int = 1500) -> np.ndarray:
    """A swing of about a hundred quanta, sampled at 100 Hz: a fraction of a quantum per sample."""
    tt = np.arange(n) * DT
    return 0.1 * np.sin(0.3 * tt) + 0.03 * np.sin(0.93 * tt + 1.0)


def encoder(y: np.ndarray, sigma: float, seed: int) -> np.ndarray:
    return Q * np.round((y + np.random.default_rng(seed).normal(0.0, sigma, y.size)) / Q)


def quantised_reports(seeds: range, sigma: float, model_error: np.ndarray | None = None) -> list:
    y = slow_angle()
    tt = np.arange(y.size) * DT
    reports = []
    for seed in seeds:
        meas = encoder(y + (0.0 if model_error is None else model_error), sigma, seed)
        reports.append(D.channel_report(tt, meas, y, {}, {"angle": y}, name="angle"))
    return reports


def upper_binomial(rate: float, n: int) -> float:
    """Rejection fraction a test of size ``rate`` stays below with 99.9 % probability (normal
    approximation, z = 3.1)."""
    return rate + 3.1 * math.sqrt(rate * (1.0 - rate) / n)


def test_noise_scale_of_quantised_data_is_the_total_measurement_error() -> None:
    """Once the noise dithers the rounding (sigma >= q/2) the rounding error is white and the
    estimate is the total error; below that the rounding error of a slow angle changes slowly,
    its differences miss part of it, and the estimate is held at the floor q/sqrt(12)."""
    y = slow_angle(3000)
    for sigma in (2e-4, 1e-3, 3e-3):
        est = D.noise_estimate(encoder(y, sigma, 1), DT)
        truth = math.sqrt(sigma**2 + Q**2 / 12.0)
        assert est.quantum == pytest.approx(Q, rel=1e-9)
        # 3000 samples: the sample spread of a standard deviation estimate is about 1/sqrt(2*3000)
        # = 1.3 %, and the clipped RMS of Gaussian differences loses 0.1 % at 4 sigma: 3 spreads
        if sigma >= Q / 2:
            assert est.sigma == pytest.approx(truth, rel=0.04), sigma
        else:
            assert est.sigma_quantisation == pytest.approx(Q / math.sqrt(12.0), rel=1e-9)
            assert est.sigma_quantisation <= est.sigma <= truth * 1.04, sigma


def test_quantised_noise_null_has_its_nominal_size_where_chi2_does_not() -> None:
    """Pure encoder error on a slowly moving angle (noise 0.13 quanta): chi2 calls it structure
    far more often than 5 %; the quantised-noise null keeps both tests at their size."""
    y, n = slow_angle(), 150
    chi2, white, binned = [], [], []
    for seed in range(n):
        e = encoder(y, 2e-4, seed) - y
        null = D.quantised_noise_null(y, e, Q, float(e[0] + y[0]))
        chi2.append(D.ljung_box(e).p_value < 0.05)
        white.append(D.whiteness(e, null=null).p_value < 0.05)
        binned.append(D.bin_residual(e, y, null=null).p_zero < 0.05)
    assert np.mean(chi2) > 0.5, np.mean(chi2)
    assert np.mean(white) <= upper_binomial(0.05, n), np.mean(white)
    assert np.mean(binned) <= upper_binomial(0.05, n), np.mean(binned)
    report = quantised_reports(range(1), 2e-4)[0]
    assert report.whiteness.null == "quantised noise"


def test_quantised_noise_null_keeps_its_power() -> None:
    """A missed oscillation of 1.5 quanta under the same encoder is still found."""
    tt = np.arange(slow_angle().size) * DT
    missed = 1.5 * Q * np.sin(2 * np.pi * 0.7 * tt)
    for r in quantised_reports(range(5), 2e-4, missed):
        verdict = D.is_consistent_with_noise(r)
        assert not verdict and "quantised noise null" in " ".join(verdict.reasons)


def test_quantised_noise_null_is_reproducible_and_checks_its_arguments() -> None:
    y = slow_angle()
    e = encoder(y, 2e-4, 3) - y
    a = D.quantised_noise_null(y, e, Q, 0.0, replicates=50)
    np.testing.assert_array_equal(a, D.quantised_noise_null(y, e, Q, 0.0, replicates=50))
    assert a.shape == (50, y.size)
    np.testing.assert_allclose(np.round((a[0] + y) / Q) * Q, a[0] + y, atol=1e-12)  # on the lattice
    with pytest.raises(DiagnosticsError, match="quantum must be > 0"):
        D.quantised_noise_null(y, e, 0.0, 0.0)


# ----------------------------------------------------------------------------------------------
# nuisance directions: parameters estimated on other data
# ----------------------------------------------------------------------------------------------


def _drifting(t: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A prediction whose amplitude and frequency are off by an estimation error: the residual
    is noise plus ``S @ delta``, S the sensitivities to amplitude and frequency."""
    y = 0.5 * np.sin(0.7 * t)
    s = np.column_stack([np.sin(0.7 * t), 0.5 * t * np.cos(0.7 * t)])
    return y, s, y + s @ np.array([0.01, 2e-4]) + white(seed, sigma=0.02)


def test_estimation_error_along_the_nuisance_directions_is_not_structure(t: np.ndarray) -> None:
    y, s, meas = _drifting(t, 21)
    raw = D.is_consistent_with_noise(D.channel_report(t, meas, y, {}, {"y": y}))
    assert not raw
    allowed = D.is_consistent_with_noise(D.channel_report(t, meas, y, {}, {"y": y}, nuisance=s))
    assert allowed, allowed.reasons
    hidden = 0.05 * np.sin(2 * np.pi * 1.3 * t)
    missed = D.is_consistent_with_noise(D.channel_report(t, meas + hidden, y, {}, {"hidden": hidden}, nuisance=s))
    assert not missed and "not white" in " ".join(missed.reasons)


def test_nuisance_directions_keep_the_nominal_size(t: np.ndarray) -> None:
    """Pure noise with two directions removed: the verdict test still rejects at about its level."""
    y, s, _ = _drifting(t, 0)
    n = 200
    rejected = [not D.is_consistent_with_noise(D.channel_report(t, y + white(100 + k, sigma=0.02), y, {},
                                                                {"y": y}, nuisance=s), alpha=0.05)
                for k in range(n)]
    assert np.mean(rejected) <= upper_binomial(0.05, n), np.mean(rejected)


def test_nuisance_directions_are_checked(t: np.ndarray) -> None:
    y = np.sin(t)
    with pytest.raises(DiagnosticsError, match="nuisance must have shape"):
        D.channel_report(t, y, y, {}, {}, nuisance=np.ones((t.size - 1, 2)))
    with pytest.raises(DiagnosticsError, match="non-finite"):
        D.channel_report(t, y, y, {}, {}, nuisance=np.full((t.size, 1), np.nan))


def test_quantum_of_a_multi_turn_angle_written_with_nine_decimals() -> None:
    """A yaw that turns once (4096 counts per turn) written to 9 decimals: the smallest step is
    rounded, and at k = 4000 counts its error puts the samples 0.002 q off its lattice; the
    refined quantum finds the lattice (and the noise floor q / sqrt(12) with it)."""
    q = 2 * np.pi / 4096
    counts = np.round(np.linspace(0.0, -4000.0, 12001) + 0.3 * np.sin(np.arange(12001)))
    written = np.round(counts * q, 9)
    found = D.detect_quantum(written)
    assert found is not None and found == pytest.approx(q, rel=1e-8)
