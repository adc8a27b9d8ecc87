"""Tests of the state observer (usv_control/estimation): an EKF on the CyberShip II model.

The truth is the usv_sim plant under a known wrench and the paper's disturbance, integrated at
1 kHz; the observer sees seeded noisy pose samples (usv_sim.sensors) and the wrench, as the
observer node will. Every bound is stated with the number it guards.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usv_control.estimation import (
    MEASUREMENT_REASONS,
    WRENCH_REASONS,
    EkfObserver,
    ObserverParams,
    ProcessModel,
)
from usv_sim import SET_A, CyberShip2, PaperDisturbance
from usv_sim.sensors import Sensor, SensorMode, SensorParams

DT = 1e-3
#: Motion capture in a basin: 50 Hz, 1 mm, 0.1 deg (the nominal lab sensor).
LAB = SensorParams(rate_hz=50.0, mode=SensorMode.POSE, position_sigma_m=0.001,
                   heading_sigma_rad=math.radians(0.1), seed=3)
#: GNSS-grade noise (2 cm, 0.5 deg) at 50 Hz: the noisy pose of the velocity test.
NOISY = dataclasses.replace(LAB, position_sigma_m=0.02, heading_sigma_rad=math.radians(0.5))


def wrap(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def manoeuvre(t: float) -> np.ndarray:
    """Known body wrench [N, N, N m]: surge thrust with a slow yaw moment (turns, wraps psi)."""
    return np.array([2.0 + 0.5 * math.sin(0.3 * t), 0.3, 0.5 * math.sin(0.5 * t)])


@dataclasses.dataclass
class Run:
    obs: EkfObserver
    t: np.ndarray          # estimate times (every 10 ms)
    eta: np.ndarray        # true pose
    nu: np.ndarray         # true velocity
    est_eta: np.ndarray
    est_nu: np.ndarray
    sigma: np.ndarray      # sqrt of the covariance diagonal (9,)
    raw_t: np.ndarray      # stamps of the fused measurements
    raw_err: np.ndarray    # measured pose minus truth at those stamps (heading wrapped)
    est_err_at_raw: np.ndarray  # estimate minus truth at the same stamps

    def pose_error(self) -> np.ndarray:
        e = self.est_eta - self.eta
        e[:, 2] = wrap(e[:, 2])
        return e


def simulate(duration: float, sensor: SensorParams = LAB, params: ObserverParams | None = None,
             init=None, gap=None, model=None, eta0=(0.0, 0.0, 3.0)) -> Run:
    """True plant + sensor + observer; ``init = (d_eta, d_nu)`` starts the filter off truth."""
    plant, dist = CyberShip2(), PaperDisturbance()
    sens = Sensor(sensor)
    obs = EkfObserver(params, model)
    eta, nu = np.array(eta0, dtype=float), np.zeros(3)
    if init is not None:
        obs.initialize(0.0, eta + init[0], nu + init[1])
    truth_at = {}
    rows, raw = [], []
    for k in range(round(duration / DT) + 1):
        t = k * DT
        tau = manoeuvre(t)
        truth_at[k] = eta
        obs.add_wrench(t, tau, t)
        for m in sens.sample(t, eta, nu):
            if gap is not None and gap[0] <= m.stamp < gap[1]:
                continue
            assert obs.add_measurement(m, t)
            e = obs.estimate(m.stamp)
            true = truth_at[round(m.stamp / DT)]
            raw.append((m.stamp, *(m.pose - true), *(e.eta - true)))
        if k % 10 == 0 and obs.initialized:
            e = obs.estimate(t)
            rows.append((t, *eta, *nu, *e.eta, *e.nu, *np.sqrt(np.diag(e.covariance))))
        eta, nu = plant.rk4_step(eta, nu, tau, DT, t, dist)
    a, r = np.array(rows), np.array(raw)
    r[:, 3] = wrap(r[:, 3])
    r[:, 6] = wrap(r[:, 6])
    return Run(obs, a[:, 0], a[:, 1:4], a[:, 4:7], a[:, 7:10], a[:, 10:13], a[:, 13:22],
               r[:, 0], r[:, 1:4], r[:, 4:7])


def rms(a, axis=0):
    return np.sqrt(np.mean(np.asarray(a) ** 2, axis=axis))


# ----------------------------------------------------------------------------- model


def test_jacobian_matches_finite_differences_of_the_plant():
    model = ProcessModel()
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = np.concatenate([rng.uniform(-3, 3, 3), rng.uniform([-1.5, -0.8, -0.8], [1.5, 0.8, 0.8]),
                            rng.uniform(-2, 2, 3)])
        tau = rng.uniform(-2, 2, 3)
        A = model.jacobian(x)
        num = np.empty((9, 9))
        for j in range(9):
            h = 1e-6
            dx = np.zeros(9)
            dx[j] = h
            num[:, j] = (model.derivative(x + dx, tau) - model.derivative(x - dx, tau)) / (2 * h)
        np.testing.assert_allclose(A, num, rtol=1e-6, atol=1e-7)


def _rk4(f, x: np.ndarray, h: float) -> np.ndarray:
    """One classical Runge-Kutta step of ``x' = f(x)`` (the test's own, not the plant's)."""
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def test_prediction_follows_the_plant_exactly_without_noise():
    """With zero initial covariance the mean is the model's flow under the held wrench + bias.

    Judged against the model's right-hand side integrated two ways that share nothing with the
    filter's code path: the test's own RK4 at the filter's 0.02 s step (to round-off), and
    scipy's DOP853 at 1e-12 tolerance (to RK4's truncation error over 0.2 s: 1.3e-11).
    """
    from scipy.integrate import solve_ivp

    obs = EkfObserver()
    obs.initialize(0.0, [1.0, 2.0, 0.5], [0.3, 0.05, 0.1], [0.5, 0.1, 0.2],
                   covariance=np.zeros((9, 9)))
    obs.add_wrench(0.0, [1.0, 0.2, 0.1], 0.0)
    obs.add_wrench(0.1, [0.5, 0.0, -0.3], 0.1)
    e = obs.estimate(0.2)
    plant = CyberShip2()

    def rhs(tau):
        return lambda x: np.concatenate(plant.state_derivative(x[:3], x[3:], tau))

    x0 = np.array([1.0, 2.0, 0.5, 0.3, 0.05, 0.1])
    held = [(0.1, [1.5, 0.3, 0.3]), (0.1, [1.0, 0.1, -0.1])]  # wrench + bias, switched at 0.1 s
    x = x0
    for span, tau in held:
        for _ in range(round(span / 0.02)):  # max_step 0.02 s: five steps each
            x = _rk4(rhs(tau), x, 0.02)
    np.testing.assert_allclose(e.eta, x[:3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(e.nu, x[3:], rtol=0, atol=1e-12)
    exact = x0
    for span, tau in held:
        f = rhs(tau)
        exact = solve_ivp(lambda _t, y, f=f: f(y), (0.0, span), exact, method="DOP853",
                          rtol=1e-12, atol=1e-14).y[:, -1]
    gap = np.abs(np.concatenate([e.eta, e.nu]) - exact).max()
    print(f"EKF mean against DOP853: {gap:.2e}")
    assert gap < 1e-9
    np.testing.assert_allclose(e.bias, [0.5, 0.1, 0.2])
    # the covariance comes from the process noise alone: the bias (a random walk) gets
    # exactly Qc * 0.2 s; pose and velocity get some, the damping takes a part back
    qc = obs.params.process_noise_density()
    np.testing.assert_allclose(np.diag(e.covariance)[6:], 0.2 * qc[6:], rtol=1e-12)
    assert np.all(np.diag(e.covariance)[:6] > 0.5 * 0.2 * qc[:6])


# ----------------------------------------------------------------------------- behaviour


def test_converges_from_a_wrong_initial_state():
    """Start 0.64 m, 0.3 rad (17 deg), 0.2 m/s and 0.1 rad/s off, with zero bias (truth about
    0.9 N, 0.14 N, 1.5 N m): within 1 s (measured 0.17 s) the errors are below 3 mm, 0.2 deg,
    1.5 cm/s and 0.02 rad/s and stay there."""
    run = simulate(20.0, init=(np.array([0.5, -0.4, 0.3]), np.array([0.2, -0.1, 0.1])))
    pe = run.pose_error()
    ve = run.est_nu - run.nu
    bad = (np.hypot(pe[:, 0], pe[:, 1]) > 0.003) | (np.abs(pe[:, 2]) > math.radians(0.2)) \
        | (np.abs(ve[:, :2]).max(axis=1) > 0.015) | (np.abs(ve[:, 2]) > 0.02)
    last_bad = run.t[bad].max()
    assert last_bad < 1.0, f"still off at {last_bad} s"
    # and from far away: 2.8 m, 1.5 rad (86 deg), 0.5 m/s off
    far = simulate(20.0, init=(np.array([2.0, -2.0, 1.5]), np.array([0.5, -0.3, 0.3])))
    pe = far.pose_error()
    late = far.t > 1.0
    assert np.abs(pe[late, :2]).max() < 0.003 and np.abs(pe[late, 2]).max() < math.radians(0.2)


def test_attenuates_the_measurement_noise():
    """Lab sensor: RMS error of the estimate at the measurement stamps over that of the raw
    measurement: position and heading both below 0.6 (measured about 0.47)."""
    run = simulate(40.0)
    sel = run.raw_t > 5.0
    ratio = rms(run.est_err_at_raw[sel]) / rms(run.raw_err[sel])
    assert np.all(ratio < 0.6), ratio
    assert np.all(ratio > 0.2), ratio  # no free lunch: it is a filter, not an oracle
    # raw noise is what the sensor says (1 mm, 0.1 deg), within 10 %
    np.testing.assert_allclose(rms(run.raw_err[sel]), [1e-3, 1e-3, math.radians(0.1)], rtol=0.1)


def test_velocity_is_unbiased_on_a_known_manoeuvre():
    """Pose only, 2 cm / 0.5 deg at 50 Hz, while the vessel turns (surge 0.35 m/s, yaw rate up
    to 0.9 rad/s) under the known wrench and the paper's disturbance. Over 10-60 s the mean
    velocity error is below 2 mm/s (surge, sway) and 2 mrad/s (yaw rate) (measured 0.3, 0.2,
    0.7); RMS below 1.5 cm/s and 0.02 rad/s (measured 0.9, 0.7 cm/s, 0.010 rad/s); the heading
    has wrapped many times."""
    run = simulate(60.0, sensor=NOISY)
    sel = run.t >= 10.0
    ve = (run.est_nu - run.nu)[sel]
    assert run.nu[sel, 0].max() > 0.3 and run.nu[sel, 2].max() > 0.8
    assert np.ptp(run.eta[:, 2]) > 6 * math.pi  # three turns: wrapped measurements
    assert np.all(np.abs(ve.mean(axis=0)) < [0.002, 0.002, 0.002]), ve.mean(axis=0)
    assert np.all(rms(ve) < [0.015, 0.015, 0.02]), rms(ve)
    # the estimate's heading is continuous: no 2 pi jumps between outputs 10 ms apart
    assert np.abs(np.diff(run.est_eta[:, 2])).max() < 0.05


def test_covariance_is_honest():
    """Normalised squared errors: pose about 0.75 (below 1: slightly conservative), velocity
    about 0.25: never overconfident (< 1.5), never absurdly cautious (> 0.1)."""
    run = simulate(40.0)
    sel = run.t > 5.0
    err = np.column_stack([run.pose_error(), run.est_nu - run.nu])[sel]
    nees = np.mean((err / run.sigma[sel, :6]) ** 2, axis=0)
    assert np.all(nees < 1.5) and np.all(nees > 0.1), nees
    assert np.all(nees[:3] > 0.4), nees


def test_no_divergence_over_a_two_second_dropout():
    """No measurement in [20, 22) s: the pose covariance grows monotonically, the estimate
    dead-reckons on the model and the wrench and stays within 2 cm and 5 deg (measured 7 mm and
    2.9 deg: the yaw-moment bias error integrates twice), always inside 4 sigma, and from 0.1 s
    after the first new sample on it is back below 3 mm and 0.2 deg."""
    run = simulate(30.0, gap=(20.0, 22.0))
    pe = run.pose_error()
    gap = (run.t >= 20.0) & (run.t < 22.0)
    sig = run.sigma[gap]
    assert np.all(np.diff(sig[:, 0]) > 0) and np.all(np.diff(sig[:, 1]) > 0)
    assert np.all(np.diff(sig[:, 2]) > 0)
    assert sig[-1, 0] > 5 * sig[0, 0]
    assert np.hypot(pe[gap, 0], pe[gap, 1]).max() < 0.02
    assert np.abs(pe[gap, 2]).max() < math.radians(5.0)
    # the filter knows: the error stays within 4 sigma all through the gap
    assert np.all(np.abs(pe[gap]) < 4 * sig[:, :3])
    after = run.t >= 22.1
    assert np.hypot(pe[after, 0], pe[after, 1]).max() < 0.003
    assert np.abs(pe[after, 2]).max() < math.radians(0.2)
    assert run.obs.time_since_valid(30.0) < 0.021


# ----------------------------------------------------------------------------- time handling


def _stream(duration=4.0, sensor=NOISY):
    """Pre-computed (stamp, measurement) and wrench samples of one run."""
    plant, dist = CyberShip2(), PaperDisturbance()
    sens = Sensor(sensor)
    eta, nu = np.array([0.0, 0.0, 3.0]), np.zeros(3)
    events = []  # (now, kind, payload)
    for k in range(round(duration / DT) + 1):
        t = k * DT
        tau = manoeuvre(t)
        events.append((t, "w", (t, tau)))
        for m in sens.sample(t, eta, nu):
            events.append((t, "m", m))
        eta, nu = plant.rk4_step(eta, nu, tau, DT, t, dist)
    return events


def _feed(obs, events):
    for now, kind, payload in events:
        if kind == "w":
            assert obs.add_wrench(payload[0], payload[1], now)
        else:
            assert obs.add_measurement(payload, now)


def _state(obs, t):
    e = obs.estimate(t)
    return np.concatenate([e.eta, e.nu, e.bias, e.covariance.ravel()])


def test_late_measurement_is_fused_by_its_stamp():
    """A measurement held back by 0.1 s (the four newer samples of 2.02-2.08 s are fused before
    it) gives the same estimate as on time, to 1e-9 relative; the re-run is counted."""
    events = _stream()
    ontime = EkfObserver()
    _feed(ontime, events)
    i = next(k for k, e in enumerate(events) if e[1] == "m" and e[2].stamp >= 2.0)
    late_m = events[i][2]
    delayed = [e for k, e in enumerate(events) if k != i]
    j = next(k for k, e in enumerate(delayed) if e[0] >= late_m.stamp + 0.1)
    delayed.insert(j, (delayed[j][0], "m", late_m))
    late = EkfObserver()
    _feed(late, delayed)
    assert late.replays >= 1 and late.replayed_updates == 4 and ontime.replays == 0
    t_end = events[-1][0]
    a, b = _state(ontime, t_end), _state(late, t_end)
    np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-15)
    assert late.accepted == ontime.accepted


def test_reordered_and_jittered_delivery_equals_stamp_order():
    """Latency 30 ms, jitter 60 ms (three periods), reordering allowed: fed in arrival order the
    observer ends where it ends when fed in stamp order, on time."""
    sensor = dataclasses.replace(NOISY, latency_s=0.03, jitter_s=0.06, allow_reorder=True)
    events = _stream(sensor=sensor)
    stamps = [e[2].stamp for e in events if e[1] == "m"]
    assert any(b < a for a, b in zip(stamps, stamps[1:]))  # really out of order
    arrival = EkfObserver()
    _feed(arrival, events)
    ordered = [e for e in events if e[1] == "w"]
    for m in sorted((e[2] for e in events if e[1] == "m"), key=lambda m: m.stamp):
        k = next(k for k, e in enumerate(ordered) if e[0] >= m.stamp)
        ordered.insert(k + 1, (m.stamp, "m", m))
    ontime = EkfObserver()
    _feed(ontime, ordered)
    assert arrival.replays > 0
    t_end = events[-1][0]
    np.testing.assert_allclose(_state(arrival, t_end), _state(ontime, t_end), rtol=1e-9,
                               atol=1e-15)


def test_late_wrench_is_applied_from_its_stamp():
    events = _stream(duration=2.0)
    ontime = EkfObserver()
    _feed(ontime, events)
    # the wrench samples of 1.000-1.049 s arrive at 1.15 s, after measurements up to 1.14 s
    held = [e for e in events if e[1] == "w" and 1.0 <= e[2][0] < 1.05]
    rest = [e for e in events if not (e[1] == "w" and 1.0 <= e[2][0] < 1.05)]
    k = next(k for k, e in enumerate(rest) if e[0] >= 1.15)
    late_events = rest[:k] + [(1.15, "w", e[2]) for e in held] + rest[k:]
    late = EkfObserver()
    _feed(late, late_events)
    assert late.replays >= 1
    np.testing.assert_allclose(_state(late, 2.0), _state(ontime, 2.0), rtol=1e-9, atol=1e-15)


def test_a_long_outage_restarts_from_the_next_measurement():
    obs = EkfObserver(ObserverParams(reinit_after_s=5.0))
    cov = np.diag([1e-6, 1e-6, 1e-6])
    obs.initialize(0.0, [0.0, 0.0, 0.0], [0.5, 0.0, 0.0])
    assert obs.add_pose(4.9, [2.4, 0.0, 0.0], cov, 4.9)   # 4.9 s: predicted across
    assert obs.reinitialisations == 0
    assert obs.add_pose(10.0, [7.0, 1.0, 0.5], cov, 10.0)  # 5.1 s later: restarted
    assert obs.reinitialisations == 1
    e = obs.estimate(10.0)
    np.testing.assert_array_equal(e.eta, [7.0, 1.0, 0.5])
    np.testing.assert_array_equal(e.nu, [0.0, 0.0, 0.0])
    assert obs.history_start == 10.0
    assert not obs.add_pose(9.9, [7.0, 1.0, 0.5], cov, 10.0)  # before the restart: too old
    assert obs.rejected["too_old"] == 1


def test_history_horizon_and_estimate_time():
    obs = EkfObserver(ObserverParams(history_s=0.2))
    cov = np.diag([1e-6, 1e-6, 1e-6])
    for k in range(51):
        assert obs.add_pose(k * 0.02, [0.0, 0.0, 0.0], cov, k * 0.02)
    assert obs.history_start <= 1.0 - 0.2
    assert obs.history_start >= 1.0 - 0.2 - 0.02 - 1e-12  # at most one period more
    assert obs.add_pose(0.8, [0.0, 0.0, 0.0], cov, 1.0)        # within the horizon: fused
    assert not obs.add_pose(0.7, [0.0, 0.0, 0.0], cov, 1.0)    # beyond it: rejected
    assert obs.rejected["too_old"] == 1
    with pytest.raises(ValueError, match="before the history"):
        obs.estimate(0.5)
    assert obs.estimate(1.5).age_s == pytest.approx(0.5)


# ----------------------------------------------------------------------------- bad input


def test_bad_input_is_counted_rejected_and_never_propagated():
    events = _stream(duration=1.0)
    clean = EkfObserver()
    _feed(clean, events)
    dirty = EkfObserver()
    good = np.diag([4e-4, 4e-4, 7.6e-5])
    bad_measurements = [
        ("non_finite", dict(stamp=0.5, pose=[0.0, math.nan, 0.0], covariance=good)),
        ("non_finite", dict(stamp=math.inf, pose=[0.0, 0.0, 0.0], covariance=good)),
        ("non_finite", dict(stamp=0.5, pose=[0.0, 0.0, 0.0],
                            covariance=np.diag([1e-4, math.inf, 1e-4]))),
        ("malformed", dict(stamp=0.5, pose=[0.0, 0.0], covariance=good)),
        ("malformed", dict(stamp=0.5, pose=[0.0, 0.0, 0.0], covariance=np.eye(2))),
        ("malformed", dict(stamp="0.5", pose=[0.0, 0.0, 0.0], covariance=good)),
        ("bad_covariance", dict(stamp=0.5, pose=[0.0, 0.0, 0.0],
                                covariance=[[1e-4, 1e-5, 0], [0, 1e-4, 0], [0, 0, 1e-4]])),
        ("bad_covariance", dict(stamp=0.5, pose=[0.0, 0.0, 0.0],        # eigenvalue -1e-4
                                covariance=[[1e-4, 2e-4, 0], [2e-4, 1e-4, 0], [0, 0, 1e-4]])),
        ("bad_covariance", dict(stamp=0.5, pose=[0.0, 0.0, 0.0],
                                covariance=np.diag([1e-4, -1e-6, 1e-4]))),
        ("future", dict(stamp=10.0, pose=[0.0, 0.0, 0.0], covariance=good)),
    ]
    bad_wrenches = [
        ("non_finite", (0.5, [1.0, math.nan, 0.0])),
        ("non_finite", (math.nan, [1.0, 0.0, 0.0])),
        ("malformed", (0.5, [1.0, 0.0])),
        ("malformed", (0.5, "abc")),
        ("future", (5.0, [1.0, 0.0, 0.0])),
    ]
    injected = False
    for now, kind, payload in events:
        if kind == "w":
            assert dirty.add_wrench(payload[0], payload[1], now)
        else:
            assert dirty.add_measurement(payload, now)
        if not injected and now >= 0.5:
            injected = True
            for _, bad in bad_measurements:
                assert not dirty.add_pose(now=now, **bad)
            for _, (stamp, tau) in bad_wrenches:
                assert not dirty.add_wrench(stamp, tau, now)
    # out of order beyond the history (0.5 s): too old, for both kinds
    assert not dirty.add_pose(0.1, [0.0, 0.0, 0.0], good, 1.0)
    assert not dirty.add_wrench(0.1, [9.0, 9.0, 9.0], 1.0)
    expected = dict.fromkeys(MEASUREMENT_REASONS, 0)
    for reason, _ in bad_measurements:
        expected[reason] += 1
    expected["too_old"] += 1
    assert dirty.rejected == expected
    expected_w = dict.fromkeys(WRENCH_REASONS, 0)
    for reason, _ in bad_wrenches:
        expected_w[reason] += 1
    expected_w["too_old"] += 1
    assert dirty.rejected_wrench == expected_w
    assert dirty.accepted == clean.accepted
    np.testing.assert_array_equal(_state(dirty, 1.0), _state(clean, 1.0))  # bit for bit


def test_the_future_stamp_limit_is_future_tolerance_s():
    """A stamp up to ``future_tolerance_s`` (10 ms) past ``now`` is taken, one beyond is not
    (a sensor clock slightly ahead is fine, one far ahead would shift the estimate)."""
    good = np.diag([1e-6, 1e-6, 3e-6])
    obs = EkfObserver()
    assert obs.params.future_tolerance_s == 0.01
    assert obs.add_pose(1.0, [0.0, 0.0, 0.0], good, 1.0)
    assert obs.add_pose(1.0099, [0.0, 0.0, 0.0], good, 1.0)  # 9.9 ms ahead: taken
    assert not obs.add_pose(1.0301, [0.0, 0.0, 0.0], good, 1.02)  # 10.1 ms ahead
    assert obs.rejected["future"] == 1 and obs.accepted == 2
    assert obs.add_wrench(1.0299, [1.0, 0.0, 0.0], 1.02)  # 9.9 ms ahead: taken
    assert not obs.add_wrench(1.0301, [1.0, 0.0, 0.0], 1.02)
    assert obs.rejected_wrench["future"] == 1
    wide = EkfObserver(dataclasses.replace(obs.params, future_tolerance_s=0.05))
    assert wide.add_pose(1.0, [0.0, 0.0, 0.0], good, 1.0)
    assert wide.add_pose(1.049, [0.0, 0.0, 0.0], good, 1.0)


def test_health_and_initialisation_from_the_first_measurement():
    obs = EkfObserver()
    assert not obs.initialized and obs.estimate(1.0) is None
    assert obs.time_since_valid(1.0) == math.inf
    cov = np.diag([1e-6, 1e-6, 3e-6])
    assert obs.add_pose(1.0, [1.0, 2.0, 3.1], cov, 1.01)
    e = obs.estimate(1.0)
    np.testing.assert_array_equal(e.eta, [1.0, 2.0, 3.1])
    np.testing.assert_array_equal(e.nu, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(e.pose_covariance, cov)
    assert e.twist_covariance[0, 0] == obs.params.initial_velocity_sigma ** 2
    assert obs.time_since_valid(1.5) == pytest.approx(0.5)
    # a measurement with zero covariance (a noiseless simulator) is floored, not divided by
    assert obs.add_pose(1.02, [1.0, 2.0, 3.1], np.zeros((3, 3)), 1.03)
    assert np.all(np.isfinite(obs.estimate(1.02).covariance))


def test_noisy_odometry_improves_the_velocity():
    """Fed noisy odometry (pose + twist, 1 cm/s and 0.01 rad/s) the velocity RMS error is below
    0.8 of that from the pose alone (measured about 0.5)."""
    odo = dataclasses.replace(NOISY, mode=SensorMode.ODOMETRY, velocity_sigma_mps=0.01,
                              yaw_rate_sigma_radps=0.01)
    pose_only = simulate(20.0, sensor=NOISY)
    with_twist = simulate(20.0, sensor=odo)
    sel = pose_only.t > 5.0
    a = rms((pose_only.est_nu - pose_only.nu)[sel])
    b = rms((with_twist.est_nu - with_twist.nu)[sel])
    assert np.all(b < 0.8 * a), (a, b)


def test_wrong_nominal_model_stays_bounded():
    """Nominal model Set A on the Set B plant (Y_r 0.108 vs -7.25): the bias state absorbs the
    error; velocity RMS stays below 2.5 cm/s, its mean below 5 mm/s (measured 1.4 cm/s and
    2.5 mm/s in sway)."""
    run = simulate(40.0, sensor=NOISY, model=SET_A)
    sel = run.t > 10.0
    ve = (run.est_nu - run.nu)[sel]
    assert np.all(rms(ve) < 0.025), rms(ve)
    assert np.all(np.abs(ve.mean(axis=0)) < 0.005), ve.mean(axis=0)
