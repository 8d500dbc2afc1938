"""ChiSquareDetector: statistics against direct formulas, calibration where theory holds
and where it does not, power, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from _detect_helpers import KnownVARX, one_blas_thread, simulate_flight, true_model  # noqa: F401
from scipy import stats

from detect._chi2 import ChiSquareDetector
from detect._threshold import empirical_threshold
from flightdata import CalibrationWarning, DetectionError, NotFittedError
from sysid import VARX

ALPHA = 0.05


def binomial_interval(n: int, p: float, level: float = 0.99) -> tuple[float, float]:
    lo, hi = stats.binom.interval(level, n, p)
    return lo / n, hi / n


@pytest.fixture(scope="module")
def healthy_long():
    # 3000 windows of 0.25 s at 200 Hz (50 samples, 48 residuals each)
    return [simulate_flight(250.0, 200.0, seed=s) for s in range(3)]


@pytest.fixture(scope="module")
def model():
    return true_model()


def windows_of(flights, length_s=0.25):
    from flightdata import Windows

    return Windows.stack([f.window_array(length_s) for f in flights])


def test_statistics_match_direct_formula(model):
    f = simulate_flight(2.0, 200.0, seed=11)
    w = f.window_array(0.5)
    det = ChiSquareDetector(model).fit()
    dec = det.decide_batch(w)
    sinv = np.linalg.inv(model.sigma_)
    for i, d in enumerate(dec):
        e = model.residuals(w[i])
        q_nis = sum(float(et @ sinv @ et) for et in e)
        assert d.statistic == pytest.approx(q_nis, rel=1e-10)
        df = e.size
        assert d.extras["df"] == df
        assert d.threshold == pytest.approx(stats.chi2.ppf(1 - ALPHA, df))
        assert d.p_value == pytest.approx(stats.chi2.sf(q_nis, df), rel=1e-9)
    det_m = ChiSquareDetector(model, mode="mean").fit()
    for i, d in enumerate(det_m.decide_batch(w)):
        e = model.residuals(w[i])
        eb = e.mean(axis=0)
        assert d.statistic == pytest.approx(len(e) * eb @ sinv @ eb, rel=1e-10)
        assert d.extras["df"] == 3
        assert d.threshold == pytest.approx(stats.chi2.ppf(1 - ALPHA, 3))


@pytest.mark.parametrize("mode", ["nis", "mean"])
def test_theoretical_false_alarms_inside_binomial_interval(model, healthy_long, mode):
    w = windows_of(healthy_long)
    assert len(w) == 3000
    dec = ChiSquareDetector(model, ALPHA, mode=mode).fit().decide_batch(w)
    rate = np.mean([d.is_fault for d in dec])
    lo, hi = binomial_interval(len(w), ALPHA)
    assert lo <= rate <= hi
    # p-values are uniform under H0: their mean is 1/2 within 4 standard errors
    p = np.array([d.p_value for d in dec])
    assert abs(p.mean() - 0.5) < 4 * np.sqrt(1 / 12 / len(p))


def test_empirical_threshold_is_conformal_order_statistic():
    s = np.arange(1.0, 100.0)  # n = 99
    # k = ceil(100 * 0.95) = 95 -> s_(95) = 95
    assert empirical_threshold(s, 0.05) == 95.0
    with pytest.raises(DetectionError, match="at least 19"):
        empirical_threshold(np.arange(10.0), 0.05)


def test_empirical_threshold_calibrates_a_mismatched_model(healthy_long):
    # a VARX(1, 1) fitted to data of the VARX(2, 2) system: residuals are coloured,
    # so the theoretical chi2(m) threshold of the mean test is off (the variance of the
    # window mean is not Sigma0 / N) but the empirical one holds
    fit_f = simulate_flight(60.0, 200.0, seed=50)
    wrong = KnownVARX(1, 1, 0).fit([fit_f])
    calib = [simulate_flight(150.0, 200.0, seed=s) for s in (60, 61)]
    kw = dict(mode="mean", window_s=0.25)
    emp = ChiSquareDetector(wrong, ALPHA, threshold="empirical", **kw).fit(calib)
    assert emp.threshold_kind_ == "empirical"
    assert emp.calibration_statistics_.size == 1200
    w = windows_of(healthy_long)
    rate_emp = np.mean([d.is_fault for d in emp.decide_batch(w)])
    lo, hi = binomial_interval(len(w), ALPHA)
    # calibration on 1200 windows adds its own sampling error: widen by the order
    # statistic's 99 % range, +- 2.58 sqrt(a (1 - a) / 1200)
    slack = 2.58 * np.sqrt(ALPHA * (1 - ALPHA) / 1200)
    assert lo - slack <= rate_emp <= hi + slack
    with pytest.warns(CalibrationWarning):
        theo = ChiSquareDetector(wrong, ALPHA, **kw).fit(calib)
    rate_theo = np.mean([d.is_fault for d in theo.decide_batch(w)])
    assert not lo <= rate_theo <= hi  # the gap users need to know about
    assert not lo <= theo.healthy_false_alarm_ <= hi


def test_power_rises_with_variance_inflation(model):
    rates = []
    for k, scale in enumerate((1.05, 1.1, 1.2)):
        f = simulate_flight(40.0, 200.0, seed=100 + k, noise_scale=scale, label="fault")
        dec = ChiSquareDetector(model).fit().decide_batch(f.window_array(1.0))
        rates.append(np.mean([d.is_fault for d in dec]))
    assert rates[0] < rates[1] < rates[2]
    assert rates[2] > 0.95


def test_mean_mode_power_matches_noncentral_chi2(model):
    mu = np.array([0.3, 0.0, 0.0])
    f = simulate_flight(100.0, 200.0, seed=7, mean_shift=mu, label="fault")
    w = f.window_array(1.0)
    det = ChiSquareDetector(model, mode="mean").fit()
    mean_rate = np.mean([d.is_fault for d in det.decide_batch(w)])
    nis_rate = np.mean([d.is_fault for d in ChiSquareDetector(model).fit().decide_batch(w)])
    # under the shift, q ~ noncentral chi2(m, lambda = N mu' Sigma0^-1 mu)
    N = 200 - model.max_lag_
    lam = N * mu @ np.linalg.solve(model.sigma_, mu)
    power = stats.ncx2.sf(stats.chi2.isf(ALPHA, 3), 3, lam)
    lo, hi = binomial_interval(len(w), power)
    assert lo <= mean_rate <= hi
    assert power > 0.95
    assert nis_rate < mean_rate


def test_bad_input(model):
    f = simulate_flight(2.0, 200.0, seed=3)
    with pytest.raises(DetectionError, match="alpha"):
        ChiSquareDetector(model, alpha=1.5).fit()
    with pytest.raises(DetectionError, match="alpha"):
        ChiSquareDetector(model, alpha=0.0).fit()
    with pytest.raises(DetectionError, match="mode"):
        ChiSquareDetector(model, mode="max").fit()
    with pytest.raises(DetectionError, match="healthy calibration flights"):
        ChiSquareDetector(model, threshold="empirical").fit()
    det = ChiSquareDetector(model).fit()
    short = f.slice_time(0.0, 0.005)  # 2 samples, lag is 2
    with pytest.raises(DetectionError, match="max_lag_"):
        det.decide(short)
    with pytest.raises(DetectionError, match="3 outputs"):
        det.decide(f.select(y=["y0", "y1"]))
    with pytest.raises(DetectionError, match="another motor count"):
        det.decide(f.select(u=["u0"]))
    with pytest.raises(NotFittedError):
        ChiSquareDetector(model).decide(f)
    with pytest.raises(NotFittedError):
        ChiSquareDetector(KnownVARX(2, 2)).fit()
    # a failed refit leaves the detector unfitted, never half fitted
    det.set_params(threshold="empirical")
    with pytest.raises(DetectionError):
        det.fit()
    with pytest.raises(NotFittedError):
        det.decide(f)
    emp = ChiSquareDetector(model, threshold="empirical", window_s=0.5, step_s=0.05).fit([f])
    with pytest.raises(DetectionError, match="calibrated on windows of 100 samples"):
        emp.decide(f.slice_time(0, 0.999))


# ---------------------------------------------------------------------------- simulator
SEVERITIES = (0.005, 0.01, 0.1, 0.2)  # thrust loss of rotor 1


@pytest.fixture(scope="module")
def mambo_set():
    """Simulated Mambo hovers: 8 calm healthy, 2 gusty healthy, one per thrust loss."""
    from flightdata import RotorFault, Wind, simulate_batch

    calm = Wind(mean_speed=0.5, turbulence=0.3)
    gusty = Wind(
        mean_speed=0.5,
        turbulence=0.3,
        gust_rate_per_min=30,
        gust_amplitude=3.0,
        gust_duration_s=1.0,
    )
    faults = [None] * 10 + [RotorFault(rotor=1, onset_s=6.0, thrust_loss=s) for s in SEVERITIES]
    winds = [calm] * 8 + [gusty] * 2 + [calm] * len(SEVERITIES)
    flights = simulate_batch("mambo", 14.0, 200.0, "hover", winds, faults, list(range(700, 714)))
    flights = [f.slice_time(1.0, None) for f in flights]  # controller start-up
    model = VARX(2, 2).fit(flights[:1])
    return {
        "model": model,
        "calib": flights[1:5],
        "test": flights[5:8],
        "gusty": flights[8:10],
        "faulty": dict(zip(SEVERITIES, flights[10:])),
    }


def fault_rate(det, flight, window_s=1.0):
    from detect._monitor import monitor

    tl = monitor(det, flight, window_s, window_s)
    sel = tl.truth != "healthy" if (tl.truth != "healthy").any() else slice(None)
    return float((tl.decision[sel] != "healthy").mean()), tl


def test_empirical_threshold_on_simulated_hover(mambo_set):
    s = mambo_set
    det = ChiSquareDetector(s["model"], ALPHA, threshold="empirical", step_s=0.25).fit(s["calib"])
    n_cal = det.calibration_statistics_.size
    rates = [fault_rate(det, f) for f in s["test"]]
    n = sum(len(tl) for _, tl in rates)
    k = sum(r * len(tl) for r, tl in rates)
    lo, hi = binomial_interval(n, ALPHA)
    slack = 2.58 * np.sqrt(ALPHA * (1 - ALPHA) / n_cal)
    assert lo - slack <= k / n <= hi + slack
    # the theoretical chi2(N m) threshold is far off on the simulator's healthy flights
    with pytest.warns(CalibrationWarning):
        theo = ChiSquareDetector(s["model"], ALPHA).fit(s["calib"])
    assert theo.healthy_false_alarm_ > hi + slack


def test_power_rises_with_thrust_loss(mambo_set):
    s = mambo_set
    det = ChiSquareDetector(s["model"], ALPHA, threshold="empirical", window_s=0.25)
    det.fit(s["calib"])
    rates, medians = [], []
    for sev in SEVERITIES:
        r, tl = fault_rate(det, s["faulty"][sev], window_s=0.25)
        rates.append(r)
        medians.append(float(tl.statistic[tl.truth != "healthy"].median()))
    # the simulated 10 % loss is already caught in (nearly) every window, so the rate
    # saturates; the statistic keeps growing with the loss (about x5 from 10 to 20 %)
    assert all(a <= b for a, b in zip(rates, rates[1:]))
    assert rates[0] < rates[-1]
    assert all(a < b for a, b in zip(medians, medians[1:]))
    assert rates[-1] > 0.95


def test_gusts_raise_false_alarms(mambo_set):
    s = mambo_set
    det = ChiSquareDetector(s["model"], ALPHA, threshold="empirical", step_s=0.25).fit(s["calib"])
    calm = [fault_rate(det, f) for f in s["test"]]
    gust = [fault_rate(det, f) for f in s["gusty"]]
    n_c, k_c = sum(len(t) for _, t in calm), sum(r * len(t) for r, t in calm)
    n_g, k_g = sum(len(t) for _, t in gust), sum(r * len(t) for r, t in gust)
    # direction, with the 99 % Wilson intervals apart
    from statsmodels.stats.proportion import proportion_confint

    _, hi_calm = proportion_confint(round(k_c), n_c, alpha=0.01, method="wilson")
    lo_gust, _ = proportion_confint(round(k_g), n_g, alpha=0.01, method="wilson")
    assert lo_gust > hi_calm


# ---------------------------------------------------------------------------- real flights
@pytest.mark.realdata
def test_theoretical_threshold_gap_on_real_healthy_hovers(shared_data):
    """The finding users need: on real logs the chi2(N m) threshold is far off.

    Measured here (VARX(2, 2) fitted on good_1, 2 s windows at 10 Hz, alpha = 0.05):
    theoretical false alarms ~21 % on the fitting flight and ~71 % on good_2; the
    empirical threshold calibrated on good_1 gives ~6 % on good_2.
    """
    from detect._monitor import monitor
    from flightdata import read_log

    hover = shared_data / "ardupilot-quad-props" / "hover"
    fit, unseen = (read_log(hover / f"good_{i}.bin").airborne().resample(10.0) for i in (1, 2))
    model = VARX(2, 2).fit(fit)
    with pytest.warns(CalibrationWarning):
        theo = ChiSquareDetector(model, ALPHA, window_s=2.0).fit([fit])
    emp = ChiSquareDetector(model, ALPHA, threshold="empirical", window_s=2.0, step_s=0.5)
    emp.fit([fit])
    r_theo = float((monitor(theo, unseen, 2.0, 2.0).decision != "healthy").mean())
    tl = monitor(emp, unseen, 2.0, 2.0)
    r_emp = float((tl.decision != "healthy").mean())
    _, hi = binomial_interval(len(tl), ALPHA)
    assert r_theo > hi
    assert r_emp < r_theo


def test_too_few_calibration_windows_say_how_much_flight_is_needed():
    """Issue 16: alpha = 0.01 needs ceil(1 / alpha) - 1 = 99 windows; 8 s of healthy
    flight in 1 s windows every 0.5 s gives 15."""
    model = true_model()
    f = simulate_flight(8.0, 100.0, seed=40)
    det = ChiSquareDetector(model, 0.01, threshold="empirical", window_s=1.0, step_s=0.5)
    with pytest.raises(DetectionError) as exc:
        det.fit([f])
    msg = str(exc.value)
    assert "needs at least 99 healthy calibration windows, got 15" in msg
    # 99 windows of 1 s every 0.5 s span 98 * 0.5 + 1 = 50 s; 15 span 8 s
    assert "(50 s of healthy flight in 1 s windows every 0.5 s" in msg
    assert "the flights gave about 8 s)" in msg
    # statistics of something other than windows carry no duration
    with pytest.raises(DetectionError, match=r"19 healthy calibration test runs, got 5;"):
        empirical_threshold(np.arange(5.0), 0.05, unit="test runs")
