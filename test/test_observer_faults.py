"""The observer against sensor faults: innovation gate, lost filter, plausibility.

The gate is checked against a chi-square tail written out here (closed forms for 3 and 6 degrees
of freedom) and against innovations computed by hand; the faults on the usv_sim plant under a
known wrench and the paper's disturbance, seen by a seeded 50 Hz motion-capture pose (1 mm,
0.1 deg), with 50 m jumps (multipath, a marker swap) put into the stream.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usv_control.estimation import EkfObserver, ObserverParams, PlausibilityCheck
from usv_sim import CyberShip2, PaperDisturbance
from usv_sim.sensors import Sensor, SensorMode, SensorParams

DT = 1e-3
LAB = SensorParams(rate_hz=50.0, mode=SensorMode.POSE, position_sigma_m=0.001,
                   heading_sigma_rad=math.radians(0.1), seed=5)


def chi2_tail(x: float, k: int) -> float:
    """P(X > x) for a chi-square X with k = 3 or 6 degrees of freedom (closed forms)."""
    if k == 3:
        return math.erfc(math.sqrt(x / 2.0)) + math.sqrt(2.0 * x / math.pi) * math.exp(-x / 2.0)
    if k == 6:
        return math.exp(-x / 2.0) * (1.0 + x / 2.0 + x * x / 8.0)
    raise ValueError(k)


@pytest.mark.parametrize("k", [3, 6])
@pytest.mark.parametrize("p", [1e-3, 1e-9])
def test_the_gate_is_the_chi_square_quantile(k, p) -> None:
    gate = ObserverParams(outlier_probability=p).gate(k)
    assert chi2_tail(gate, k) == pytest.approx(p, rel=1e-6)
    assert ObserverParams(outlier_probability=0.0).gate(k) == math.inf


def _at_rest(p_sigma: float = 0.01) -> tuple[EkfObserver, float]:
    """A filter at the origin with pose sigma ``p_sigma``, and its 3-dof gate."""
    obs = EkfObserver(ObserverParams(outlier_probability=1e-6))
    cov = np.diag([p_sigma ** 2] * 3 + [0.01] * 3 + [1.0] * 3)
    obs.initialize(1.0, [0.0, 0.0, 0.0], covariance=cov)
    return obs, obs.params.gate(3)


@pytest.mark.parametrize("factor, fused", [(0.98, True), (1.02, False)])
def test_a_measurement_is_refused_exactly_beyond_the_gate(factor, fused) -> None:
    """At the filter's own stamp (no prediction) the innovation is the measurement: along x
    with prior 1 cm and measured 1 cm sigma, NIS = dx^2 / (2e-4 m^2)."""
    obs, gate = _at_rest()
    dx = math.sqrt(factor * gate * (1e-4 + 1e-4))
    assert obs.add_pose(1.0, [dx, 0.0, 0.0], np.diag([1e-4] * 3), 1.0) is fused
    assert obs.rejected["outlier"] == (0 if fused else 1)
    e = obs.estimate(1.0)
    # fused: halfway (equal variances), refused: untouched
    assert e.eta[0] == pytest.approx(dx / 2 if fused else 0.0, abs=1e-12)


def _plant_stream(duration: float, jumps: dict[int, np.ndarray]):
    """(t, true eta, tau, measurements) every 1 ms; ``jumps``: sample index -> pose offset."""
    plant, dist, sensor = CyberShip2(), PaperDisturbance(), Sensor(LAB)
    eta, nu = np.array([0.0, 0.0, 1.0]), np.zeros(3)
    count = 0
    for k in range(round(duration / DT) + 1):
        t = k * DT
        tau = np.array([1.5, 0.2, 0.3 * math.sin(0.5 * t)])
        ms = []
        for m in sensor.sample(t, eta, nu):
            if count in jumps:
                m = dataclasses.replace(m, pose=m.pose + jumps[count])
            ms.append(m)
            count += 1
        yield t, eta.copy(), tau, ms
        eta, nu = plant.rk4_step(eta, nu, tau, DT, t, dist)


def _run(duration: float, jumps: dict[int, np.ndarray], params: ObserverParams | None = None):
    obs = EkfObserver(params)
    fused, errors, times = [], [], []
    for t, eta, tau, ms in _plant_stream(duration, jumps):
        obs.add_wrench(t, tau, t)
        for m in ms:
            fused.append(obs.add_measurement(m, t))
        if obs.initialized and round(t / DT) % 10 == 0:
            e = obs.estimate(t)
            errors.append(math.hypot(*(e.eta[:2] - eta[:2])))
            times.append(t)
    return obs, np.array(fused), np.array(times), np.array(errors)


def test_three_50_m_outliers_are_refused_and_the_estimate_never_leaves_the_vessel() -> None:
    """Samples 150, 300 and 301 (3 s, 6 s, 6.02 s) jump 50 m with the sensor's 1 mm covariance:
    all three refused, every other sample fused, no restart, and after the first second every
    estimate stays within 5 mm of the truth (without the gate one such sample makes it diverge).
    """
    jump = np.array([50.0, -30.0, 0.0])
    jumps = {150: jump, 300: jump, 301: -jump}
    obs, fused, t, err = _run(10.0, jumps)
    assert obs.rejected["outlier"] == 3 and obs.lost_restarts == 0
    assert [i for i, ok in enumerate(fused) if not ok] == sorted(jumps)
    assert err[t >= 1.0].max() < 0.005
    _, _, t0, err0 = _run(4.0, {150: jump}, ObserverParams(outlier_probability=0.0))
    # the same sample ungated: the prediction blows up (1e17 m within 20 ms, then NaN)
    assert not np.all(err0[(t0 > 3.0) & (t0 < 3.1)] < 1.0)


def test_a_persistent_shift_restarts_the_filter_after_lost_after_outliers() -> None:
    """From sample 200 (4 s) on every pose is 0.3 m off (a marker swap): samples 200-209 are
    refused (lost_after_outliers 10), sample 210 restarts the filter at the shifted pose, and
    from then on the shifted stream is fused."""
    shift = np.array([0.3, 0.0, 0.0])
    jumps = {i: shift for i in range(200, 500)}
    obs, fused, t, err = _run(8.0, jumps)
    refused = [i for i, ok in enumerate(fused) if not ok]
    assert refused == list(range(200, 210))
    assert obs.lost_restarts == 1 and obs.rejected["outlier"] == 10
    late = t >= 5.0
    assert np.all(np.abs(err[late] - 0.3) < 0.01)  # it tracks the (shifted) measurements


def test_a_late_outlier_is_refused_and_changes_nothing() -> None:
    """A 50 m sample delivered 60 ms late (after three newer ones) is gated against the prior at
    its stamp: refused, and the estimate is bit for bit that of the stream without it."""
    clean = list(_plant_stream(3.0, {}))
    late_m = None

    def feed(obs: EkfObserver, hold: bool) -> None:
        nonlocal late_m
        pending = []
        for t, _, tau, ms in clean:
            obs.add_wrench(t, tau, t)
            for m in ms:
                obs.add_measurement(m, t)
            if hold and abs(t - 2.0) < DT / 2:
                m0 = ms[0] if ms else None
                assert m0 is not None
                late_m = dataclasses.replace(m0, stamp=m0.stamp - 0.005,
                                             pose=m0.pose + np.array([50.0, 0.0, 0.0]))
                pending.append(late_m)
            if hold and abs(t - 2.06) < DT / 2:
                assert not obs.add_measurement(pending.pop(), t)

    a, b = EkfObserver(), EkfObserver()
    feed(a, hold=False)
    feed(b, hold=True)
    assert b.rejected["outlier"] == 1 and a.rejected["outlier"] == 0
    ea, eb = a.estimate(3.0), b.estimate(3.0)
    assert ea.eta.tobytes() == eb.eta.tobytes() and ea.covariance.tobytes() == \
        eb.covariance.tobytes()


def test_a_dropout_widens_the_gate_so_the_vessel_is_found_again() -> None:
    """2 s without samples (from 4 s): the predicted covariance grows, so the first samples after
    the gap are fused, not refused (the dead-reckoned estimate is a few mm off)."""
    obs = EkfObserver()
    for t, _, tau, ms in _plant_stream(8.0, {}):
        obs.add_wrench(t, tau, t)
        for m in ms:
            if not 4.0 <= m.stamp < 6.0:
                assert obs.add_measurement(m, t)
    assert obs.rejected["outlier"] == 0 and obs.lost_restarts == 0


# ----------------------------------------------------------------------------- plausibility

def test_plausibility_by_hand() -> None:
    c = PlausibilityCheck(max_speed_m_s=2.0, max_yaw_rate_rad_s=1.0, max_position_jump_m=0.5)
    assert c.check(0.0, [0.0, 0.0, 0.0], [1.0, 1.0, 0.5]) is None  # 1.41 m/s
    assert c.check(0.1, [0.0, 0.0, 0.0], [1.5, 1.5, 0.0]) == "speed"  # 2.12 m/s
    assert c.check(0.1, [0.0, 0.0, 0.0], [0.0, 0.0, -1.1]) == "yaw_rate"
    assert c.check(0.1, [float("nan"), 0.0, 0.0], [0.0, 0.0, 0.0]) == "non_finite"
    # from (0, 0) at t = 0: 2 m/s x 1 s + 0.5 m = 2.5 m of reach at t = 1
    assert c.check(1.0, [2.0, 1.6, 0.0], [0.0, 0.0, 0.0]) == "position_jump"  # 2.56 m
    assert c.check(1.0, [2.0, 1.4, 0.0], [0.0, 0.0, 0.0]) is None  # 2.44 m, now remembered
    assert c.check(1.01, [4.0, 1.4, 0.0], [0.0, 0.0, 0.0]) == "position_jump"
    c.reset()  # a restarted filter: its first output may be anywhere
    assert c.check(1.02, [400.0, 1.4, 0.0], [0.0, 0.0, 0.0]) is None
    with pytest.raises(ValueError):
        PlausibilityCheck(0.0, 1.0, 1.0)
