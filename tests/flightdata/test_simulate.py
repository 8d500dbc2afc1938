"""The simulator: physics against closed forms and scipy, sensors and faults, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from flightdata import FDIError, RotorFault, SimulationError, Wind, simulate, simulate_batch
from flightdata.sim._airframes import AIRFRAMES, G, get_airframe
from flightdata.sim._control import Mixer
from flightdata.sim._dynamics import Plant, euler_angles, hover_state, rotation_matrices
from flightdata.sim._faults import fault_arrays
from flightdata.sim._sensors import imu_noise, vibration
from flightdata.sim._wind import dryden_scales, wind_field


def _block_mean_bound(x: np.ndarray, n_blocks: int, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean of x per column and its two-sided (1 - alpha) t bound from block means."""
    N = (x.shape[0] // n_blocks) * n_blocks
    means = x[:N].reshape(n_blocks, -1, x.shape[1]).mean(1)
    se = means.std(0, ddof=1) / math.sqrt(n_blocks)
    return means.mean(0), stats.t.ppf(1 - alpha / 2, n_blocks - 1) * se


# ---------------------------------------------------------------- kinematics / rigid body
def test_rotation_matrices_match_scipy():
    rng = np.random.default_rng(0)
    q = rng.standard_normal((4, 50))
    q /= np.linalg.norm(q, axis=0)
    R = rotation_matrices(q)
    ref = Rotation.from_quat(np.column_stack([q[1], q[2], q[3], q[0]])).as_matrix()
    np.testing.assert_allclose(R.transpose(2, 0, 1), ref, atol=1e-12)
    eul = euler_angles(R)
    ref_eul = Rotation.from_quat(np.column_stack([q[1], q[2], q[3], q[0]])).as_euler("ZYX")
    np.testing.assert_allclose(eul.T[:, ::-1], ref_eul, atol=1e-9)


def _frictionless(name: str):
    af = get_airframe(name).with_changes(drag=(0.0, 0.0, 0.0), rot_damping=(0.0, 0.0, 0.0))
    return af, Plant(af)


def test_spin_about_principal_axis_matches_closed_form():
    af, plant = _frictionless("mambo")
    X, w, ang = hover_state(af, 1, 1.0)
    r = 2.0
    X[10:13, 0] = (0.0, 0.0, r)
    w[:] = 0.0
    zero = np.zeros((3, 1))
    kT = np.full((4, 1), af.k_thrust)
    kQ = np.full((4, 1), af.k_torque)
    for _ in range(500):
        X, w, ang = plant.advance(X, w, ang, w, kT, kQ, zero, zero, 1 / 500, 2)
    # q(t) = (cos(r t / 2), 0, 0, sin(r t / 2)) after t = 1 s; free fall z = z0 + g t^2 / 2
    np.testing.assert_allclose(X[6:10, 0], [math.cos(r / 2), 0, 0, math.sin(r / 2)], atol=1e-10)
    np.testing.assert_allclose(X[2, 0], -1.0 + 0.5 * G, atol=1e-9)


def test_torque_free_tumbling_conserves_energy_and_momentum():
    af, plant = _frictionless("ardrone")
    X, w, ang = hover_state(af, 1, 1.0)
    X[10:13, 0] = (3.0, 0.2, 1.0)  # near the unstable intermediate axis: a hard case
    w[:] = 0.0
    J = af.J
    zero = np.zeros((3, 1))
    kT = np.full((4, 1), af.k_thrust)
    kQ = np.full((4, 1), af.k_torque)

    def invariants(X):
        om = X[10:13, 0]
        R = rotation_matrices(X[6:10])[:, :, 0]
        return 0.5 * om @ (J * om), R @ (J * om)

    E0, H0 = invariants(X)
    for _ in range(1000):
        X, w, ang = plant.advance(X, w, ang, w, kT, kQ, zero, zero, 1 / 500, 1)
    E1, H1 = invariants(X)
    assert abs(E1 - E0) / E0 < 1e-8
    np.testing.assert_allclose(H1, H0, rtol=0, atol=1e-8 * np.linalg.norm(H0))


def test_motor_speed_and_angle_are_exact_first_order_responses():
    af = get_airframe("mambo")
    plant = Plant(af)
    X, w, ang = hover_state(af, 2, 1.0)
    wc = np.full((4, 2), 2000.0)
    zero = np.zeros((3, 2))
    kT = np.full((4, 2), af.k_thrust)
    kQ = np.full((4, 2), af.k_torque)
    dt, w0, tau = 0.005, af.hover_speed, af.motor_tau_s
    _, w1, a1 = plant.advance(X, w, ang, wc, kT, kQ, zero, zero, dt, 3)
    np.testing.assert_allclose(w1, 2000.0 + (w0 - 2000.0) * math.exp(-dt / tau), rtol=1e-13)
    integral = 2000.0 * dt + (w0 - 2000.0) * tau * (1 - math.exp(-dt / tau))
    np.testing.assert_allclose(a1, integral, rtol=1e-12)


@pytest.mark.parametrize("name", sorted(AIRFRAMES))
def test_hover_state_is_an_equilibrium(name):
    af = get_airframe(name)
    plant = Plant(af)
    X, w, _ = hover_state(af, 1, 2.0)
    FM = plant.forces(w, np.full_like(w, af.k_thrust), np.full_like(w, af.k_torque))
    dX = plant.derivative(X, FM, np.zeros((3, 1)), np.zeros((3, 1)))
    np.testing.assert_allclose(dX[:, 0], 0.0, atol=1e-12)


@pytest.mark.parametrize("name", sorted(AIRFRAMES))
def test_mixer_is_the_minimum_norm_inverse_of_the_allocation(name):
    af = get_airframe(name)
    A = af.allocation()
    FM = np.array([[af.mass_kg * G * 1.1], [0.02 * af.mass_kg], [-0.01 * af.mass_kg], [1e-4]])
    w = Mixer(af)(FM)
    np.testing.assert_allclose(A @ (af.k_thrust * w**2), FM, rtol=1e-9, atol=1e-12)
    ref, *_ = np.linalg.lstsq(A, FM, rcond=None)  # minimum-norm solution
    np.testing.assert_allclose(af.k_thrust * w**2, ref, rtol=1e-9)


# ---------------------------------------------------------------- closed loop
@pytest.fixture(scope="module")
def calm_hovers():
    """3 s calm hovers of every airframe (hexa logged at 10 Hz)."""
    return {
        name: simulate(name, duration_s=4.0, fs=10.0 if name == "hexa680" else 200.0, seed=1)
        for name in sorted(AIRFRAMES)
    }


@pytest.mark.parametrize("name", sorted(AIRFRAMES))
def test_hover_rotor_thrusts_sum_to_the_weight(calm_hovers, name):
    af = get_airframe(name)
    f = calm_hovers[name].slice_time(1.0, None)
    u = f.u
    if af.u_kind == "pwm":
        lo, hi = af.pwm_range
        u = af.w_min + (u - lo) * (af.w_max - af.w_min) / (hi - lo)
    thrust = af.k_thrust * (u**2).sum(1)
    assert abs(thrust.mean() / (af.mass_kg * G) - 1.0) < 0.01


def test_healthy_hover_rates_are_zero_mean():
    f = simulate("mambo", duration_s=12.0, wind=Wind(mean_speed=1.0, turbulence=0.5), seed=4)
    y = f.slice_time(2.0, None).y
    mean, bound = _block_mean_bound(y, 10, alpha=0.001)
    assert np.all(np.abs(mean) < bound), (mean, bound)
    assert np.all(y.std(0) > 0)


def test_thrust_loss_raises_the_faulty_rotor_command():
    fault = RotorFault(rotor=1, onset_s=3.0, thrust_loss=0.2)
    f = simulate("mambo", duration_s=9.0, fault=fault, seed=2)
    before = f.slice_time(1.0, 3.0).u.mean(0)
    after = f.slice_time(6.0, 9.0).u.mean(0)
    # the motor delivers 0.8 x command, so steady state needs command / 0.8 on rotor 1
    assert after[0] / before[0] == pytest.approx(1 / 0.8, rel=0.02)
    np.testing.assert_allclose(after[1:] / before[1:], 1.0, atol=0.01)
    assert f.meta["fault_onset_s"] == 3.0
    assert f.meta["fault"]["thrust_loss"] == 0.2


def test_tip_loss_coefficients_and_hexa_compensation():
    fa = fault_arrays([RotorFault(rotor=3, tip_loss=1 / 6)], 6)
    assert fa.kt_factor[2, 0] == pytest.approx((5 / 6) ** 4)
    assert fa.kq_factor[2, 0] == pytest.approx((5 / 6) ** 5)
    assert np.all(fa.kt_factor[[0, 1, 3, 4, 5], 0] == 1.0)
    fl = simulate_batch(
        "hexa680", 8.0, 10.0, faults=[None, RotorFault(rotor=3, tip_loss=1 / 6)], seeds=[5, 5]
    )
    healthy, faulty = (f.slice_time(2.0, None).u.mean(0) for f in fl)
    assert np.argmax(faulty - healthy) == 2  # motor 3 works hardest
    assert faulty[2] - healthy[2] > 50.0  # us: half its thrust is gone


def test_one_per_rev_peak_grows_with_blade_mass_loss():
    losses = (0.0, 0.05, 0.10, 0.15)
    faults = [None] + [RotorFault(rotor=1, mass_loss=m, blades=(1, 2)) for m in losses[1:]]
    fl = simulate_batch("ardrone", 5.0, 200.0, faults=faults, seeds=[3] * 4)
    f1p = get_airframe("ardrone").hover_speed / (2 * math.pi)
    peaks = []
    for f in fl:
        y = f.slice_time(1.0, None).y
        freq = np.fft.rfftfreq(y.shape[0], 1 / 200)
        P = np.abs(np.fft.rfft(y - y.mean(0), axis=0)) ** 2
        band = np.abs(freq - f1p) < 2.0
        peaks.append(P[band].max(0))
    peaks = np.array(peaks)
    assert np.all(np.diff(peaks, axis=0) > 0), peaks


def test_mambo_one_per_rev_is_seen_aliased():
    f = simulate("mambo", duration_s=4.0, fault=RotorFault(rotor=1, mass_loss=0.15), seed=6)
    y = f.slice_time(1.0, None).y
    f1p = get_airframe("mambo").hover_speed / (2 * math.pi)
    alias = abs(f1p - 200.0 * round(f1p / 200.0))
    assert f1p > 100.0  # above Nyquist
    freq = np.fft.rfftfreq(y.shape[0], 1 / 200)
    P = (np.abs(np.fft.rfft(y - y.mean(0), axis=0)) ** 2).sum(1)
    hi = freq > 20
    assert abs(freq[hi][np.argmax(P[hi])] - alias) < 2.0


def test_turbulence_raises_rate_variance():
    winds = [Wind(mean_speed=1.0, turbulence=s) for s in (0.0, 0.6, 1.5)]
    fl = simulate_batch("mambo", 8.0, 200.0, wind=winds, seeds=[8] * 3)
    var = np.array([f.slice_time(2.0, None).y[:, :2].var(0) for f in fl])
    assert np.all(np.diff(var, axis=0) > 0), var


def test_forward_flight_and_turn_follow_their_references():
    fwd = simulate("mambo", duration_s=8.0, maneuver="forward", speed_mps=1.0, seed=0)
    turn = simulate("mambo", duration_s=8.0, maneuver="turn", speed_mps=1.0, radius_m=2.0, seed=0)
    # the coordinated turn yaws at v / R: the mean measured yaw rate in the steady part
    r = turn.slice_time(6.0, None).y[:, 2].mean()
    assert r == pytest.approx(0.5, rel=0.1)
    assert abs(fwd.slice_time(6.0, None).y[:, 2].mean()) < 0.05


# ---------------------------------------------------------------- sensors and wind
def test_imu_noise_density_and_averaging():
    rng = np.random.default_rng(0)
    logged, averaged = imu_noise(1e-3, 0.0, 20000, 200.0, rng, oversample=5)
    sigma = 1e-3 * math.sqrt(5 * 200 / 2)
    # chi-square bounds on the variance of 60000 samples
    n = logged.size
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], n - 1) / (n - 1)
    assert lo < logged.var() / sigma**2 < hi
    assert lo < averaged.var() / (sigma**2 / 5) < hi
    # corr(last, mean of 5) = 1/sqrt(5); Fisher z bound
    rho = np.corrcoef(logged.ravel(), averaged.ravel())[0, 1]
    z = math.atanh(rho) - math.atanh(1 / math.sqrt(5))
    assert abs(z) < 3.3 / math.sqrt(n - 3)


def test_dryden_vertical_intensity_matches_the_specification():
    sigma_u, h = 1.0, 3.0
    _, _, L_w, sigma_w = dryden_scales(h, sigma_u)
    rng = np.random.default_rng(1)
    v, _ = wind_field(Wind(mean_speed=5.0, turbulence=sigma_u), 200_000, 50.0, h, 0.5, rng)
    w = v[5000:, 2]
    # standard error of the variance from 40 block variances (blocks >> L_w / V)
    blocks = w[: (w.size // 40) * 40].reshape(40, -1).var(1)
    se = blocks.std(ddof=1) / math.sqrt(40)
    assert abs(w.var() - sigma_w**2) < 4 * se
    assert sigma_w == pytest.approx(sigma_u * (0.177 + 0.000823 * 10.0) ** 0.4)


def test_vibration_amplitude_matches_the_rigid_body_closed_form():
    af = get_airframe("ardrone").with_changes(mode_hz=1e6)  # rigid mount
    n, W = af.n_rotors, 450.0
    t = np.arange(0, 0.2, 1e-5)
    w = np.full((t.size, n), W)
    eps = np.zeros(n, complex)
    eps[0] = 1e-5
    rates, acc = vibration(af, w, W * t[:, None] * np.ones(n), eps)
    x, y = af.rotor_xy[0]
    h = af.rotor_height_m
    F = 1e-5 * W**2
    expected = F * np.array([h, h, math.hypot(x, y)]) / (af.J * W)
    np.testing.assert_allclose(np.abs(rates).max(0), expected, rtol=1e-3)
    np.testing.assert_allclose(np.abs(acc[:, :2]).max(0), F / af.mass_kg, rtol=1e-3)


# ---------------------------------------------------------------- determinism and errors
def test_same_seed_is_bit_identical_and_different_seeds_differ():
    kw = dict(duration_s=1.0, wind=Wind(turbulence=0.5), fault=RotorFault(mass_loss=0.1))
    a, b, c = (
        simulate("mambo", seed=3, **kw),
        simulate("mambo", seed=3, **kw),
        simulate("mambo", seed=4, **kw),
    )
    assert np.array_equal(a.y, b.y) and np.array_equal(a.u, b.u)
    assert not np.array_equal(a.y, c.y)
    assert a.meta == b.meta


def test_batch_flights_draw_independent_streams():
    fl = simulate_batch("mambo", 1.0, 200.0, wind=Wind(turbulence=0.5), seeds=0, n_flights=3)
    assert not np.array_equal(fl[0].y, fl[1].y)
    again = simulate_batch("mambo", 1.0, 200.0, wind=Wind(turbulence=0.5), seeds=0, n_flights=3)
    assert all(np.array_equal(p.y, q.y) for p, q in zip(fl, again))


def test_flight_conventions():
    f = simulate("hexa680", duration_s=3.0, fs=10.0, fault=RotorFault(rotor=6, tip_loss=0.1))
    assert f.y_names == ["p", "q", "r"] and f.y_units == ["rad/s"] * 3
    assert f.u_names == [f"C{i}" for i in range(1, 7)] and f.u_units == ["us"] * 6
    assert np.all((f.u >= 1100) & (f.u <= 1900))
    assert f.label == "rotor6" and f.meta["fault_onset_s"] == 0.0
    seg = f.airborne()
    assert seg.t[0] == pytest.approx(1.0) and seg.t[-1] == f.t[-1]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(airframe="crazyflie"), r"\['ardrone', 'hexa680', 'mambo'\]"),
        (dict(duration_s=-1.0), "duration_s"),
        (dict(fs=0.0), "'fs'"),
        (dict(maneuver="loop"), r"\['forward', 'hover', 'turn'\]"),
        (dict(fault=RotorFault(rotor=5)), "1..4"),
        (dict(fault=RotorFault(rotor=1, thrust_loss=1.5)), "thrust_loss"),
        (dict(fault=RotorFault(rotor=1, onset_s=-2.0)), "onset_s"),
        (dict(fault=RotorFault(rotor=2)), r"labelled rotor2 with no fault.*fault=None"),
        (dict(fault=RotorFault(rotor=1, blades=(1, 2), onset_s=0.5)), "set a severity"),
        (dict(wind=Wind(turbulence=-1.0)), "turbulence"),
        (dict(seed=-1), "seed"),
    ],
)
def test_bad_input_raises_a_clear_simulation_error(kwargs, match):
    kw = dict(airframe="mambo", duration_s=1.0)
    kw.update(kwargs)
    with pytest.raises(SimulationError, match=match) as exc:
        simulate(**kw)
    assert isinstance(exc.value, FDIError) and isinstance(exc.value, ValueError)


def test_accelerometer_reads_minus_g_in_hover_and_leaves_the_gyro_unchanged():
    kw = dict(duration_s=4.0, wind=Wind(turbulence=0.3), seed=9)
    f = simulate("ardrone", accel=True, **kw)
    g = simulate("ardrone", **kw)
    assert f.y_names == ["p", "q", "r", "ax", "ay", "az"] and f.y_units[3:] == ["m/s^2"] * 3
    assert np.array_equal(f.y[:, :3], g.y)
    az = f.slice_time(1.0, None).y[:, 5]
    mean, bound = _block_mean_bound(az[:, None] + G, 10, alpha=0.001)
    assert abs(mean[0]) < max(bound[0], 0.005 * G)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        (dict(spin=(1, 1, -1)), "spin"),
        (dict(mass_kg=-1.0), "mass_kg"),
        (dict(w_max=500.0), "cannot hover"),
        (dict(w_min=3000.0), "w_min"),
        (dict(u_kind="duty"), "u_kind"),
    ],
)
def test_inconsistent_custom_airframe_is_refused(changes, match):
    af = AIRFRAMES["mambo"].with_changes(**changes)
    with pytest.raises(SimulationError, match=match):
        simulate(af, duration_s=1.0)


def test_custom_airframe_simulates():
    heavy = AIRFRAMES["mambo"].with_changes(name="mambo_heavy", mass_kg=0.07)
    f = simulate(heavy, duration_s=2.0)
    assert f.meta["airframe"] == "mambo_heavy"
    assert f.u.mean() == pytest.approx(heavy.hover_speed, rel=0.02)


def test_propeller_seeds_fix_the_imbalance_and_leave_the_other_draws_alone():
    # 5 % mass loss on rotor 1: its total imbalance |0.02 e^{ja} + 0.05 e^{jb}| lies in
    # [3 %, 7 %] of a blade's mass; the other rotors keep the residual 2 % exactly.
    af = "ardrone"
    fault = RotorFault(rotor=1, mass_loss=0.05)
    kw = dict(faults=[fault] * 3, seeds=[1, 2, 1], airframe=af, duration_s=0.5)
    free = simulate_batch(**kw)
    fixed = simulate_batch(**kw, propeller_seeds=[7, 7, 8])
    base = get_airframe(af).baseline_imbalance * 100
    for f in free + fixed:
        pct = np.asarray(f.meta["imbalance_pct"])
        assert np.allclose(pct[1:], base, rtol=1e-12)
        assert abs(5.0 - base) - 1e-9 <= pct[0] <= 5.0 + base + 1e-9
    # same propeller seed, same imbalance, whatever the flight's own seed
    assert fixed[0].meta["imbalance_pct"] == fixed[1].meta["imbalance_pct"]
    assert fixed[0].meta["imbalance_pct"] != fixed[2].meta["imbalance_pct"]
    assert fixed[0].meta["propeller_seed"] == 7 and free[0].meta["propeller_seed"] is None
    # without propeller seeds the imbalance follows the flight seed (as before the option)
    assert free[0].meta["imbalance_pct"] == free[2].meta["imbalance_pct"]
    assert np.array_equal(free[0].y, free[2].y)
    # the propellers change only the vibration: the closed loop (commands) is untouched
    assert np.array_equal(free[1].u, fixed[1].u)
    assert not np.array_equal(free[1].y, fixed[1].y)


# ----------------------------------------------------------------- issue 15, item 7
def test_unknown_option_names_it_and_lists_the_accepted_ones_sorted():
    from flightdata.sim._simulate import SIMULATE_OPTIONS

    with pytest.raises(SimulationError) as exc:
        simulate("mambo", altitude=3.0)
    msg = str(exc.value)
    assert "unknown parameter(s) ['altitude'] ('altitude': did you mean 'altitude_m'?)" in msg
    assert msg.endswith(f"keyword options {sorted(SIMULATE_OPTIONS)}")
    assert list(SIMULATE_OPTIONS) == sorted(SIMULATE_OPTIONS)
    assert {"altitude_m", "accel", "label", "name", "decimation"} <= set(SIMULATE_OPTIONS)
    assert not {"labels", "names", "n_flights", "durations_s"} & set(SIMULATE_OPTIONS)


@pytest.mark.parametrize(
    ("fault", "match"),
    [
        (RotorFault(rotor=1, onset_s=100.0, thrust_loss=0.2), r"onset_s=100.0\) of flight 0"),
        (RotorFault(rotor=2, onset_s=2.0, mass_loss=0.1), r"last sample is at 1.995 s"),
        ([RotorFault(rotor=1, onset_s=0.5, thrust_loss=0.1),
          RotorFault(rotor=3, onset_s=7.0, tip_loss=0.1)], r"RotorFault\(rotor=3, onset_s=7.0"),
    ],
)  # fmt: skip
def test_fault_onset_after_the_flight_is_refused(fault, match):
    """A 2 s flight labelled 'rotor1' with its fault at 100 s has no fault in it."""
    with pytest.raises(SimulationError, match=match):
        simulate("mambo", duration_s=2.0, fault=fault, seed=0)


def test_fault_onset_at_the_last_sample_and_per_flight_durations():
    f = simulate("mambo", duration_s=1.0, fault=RotorFault(onset_s=0.995, thrust_loss=0.2))
    assert f.label == "rotor1" and f.window_array(0.5).labels[-1] == "rotor1"
    with pytest.raises(SimulationError, match=r"of flight 'short' starts after .* 0.495 s"):
        simulate_batch("mambo", 2.0, 200.0, faults=[None, RotorFault(onset_s=1.0, mass_loss=0.1)],
                       seeds=[0, 1], durations_s=[2.0, 0.5], names=["long", "short"])  # fmt: skip
