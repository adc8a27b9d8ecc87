"""Tests of the seeded sensor model (usv_sim/sensors.py).

Statistical checks use seeded streams and bounds of six standard deviations of the sampling
distribution, so they test the model and cannot be flaky.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usv_sim.sensors import (
    SENSOR_PRESETS,
    Sensor,
    SensorMode,
    SensorParams,
    sensor_preset,
)


def wrap(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def run(params: SensorParams, duration_s: float, step_s: float, eta_of=None, nu_of=None):
    """Feed a sensor a state at every step; return (measurements, call time of each)."""
    eta_of = eta_of or (lambda t: np.array([t, 0.5 * t, 0.1]))
    nu_of = nu_of or (lambda t: np.array([1.0, 0.0, 0.0]))
    sensor = Sensor(params)
    out, when = [], []
    n = round(duration_s / step_s)
    for k in range(n + 1):
        t = k * step_s
        got = sensor.sample(t, eta_of(t), nu_of(t))
        out += got
        when += [t] * len(got)
    return sensor, out, np.array(when)


# ----------------------------------------------------------------------------- parameters


def test_parameters_are_validated_with_one_line_messages():
    for field, value in [("rate_hz", 0.5), ("rate_hz", 1001.0), ("position_sigma_m", -1e-3),
                         ("latency_s", math.nan), ("dropout_probability", 1.0),
                         ("seed", -1), ("seed", 1.5), ("allow_reorder", 1), ("mode", "lidar"),
                         ("jitter_s", "0.1"), ("heading_sigma_rad", True)]:
        with pytest.raises(ValueError) as err:
            SensorParams(**{field: value})
        msg = str(err.value)
        assert msg.startswith(f"sensor {field}: invalid value") and "\n" not in msg
    p = SensorParams(rate_hz=20, mode="pose", latency_s=0)
    assert p.rate_hz == 20.0 and isinstance(p.rate_hz, float)
    assert p.mode is SensorMode.POSE and p.latency_s == 0.0


def test_presets_and_lookup():
    assert set(SENSOR_PRESETS) == {"ideal", "lab_mocap", "rtk_gnss"}
    lab = sensor_preset("lab_mocap")
    assert (lab.rate_hz, lab.mode, lab.position_sigma_m, lab.latency_s) == \
        (50.0, SensorMode.POSE, 0.001, 0.010)
    assert lab.heading_sigma_rad == pytest.approx(math.radians(0.1))
    gnss = sensor_preset("rtk_gnss", seed=3)
    assert (gnss.rate_hz, gnss.position_sigma_m, gnss.seed) == (10.0, 0.02, 3)
    assert gnss.heading_sigma_rad == pytest.approx(math.radians(0.5))
    with pytest.raises(ValueError, match="'lab_mocap'"):
        sensor_preset("vicon")
    with pytest.raises(ValueError, match="rate_hz"):
        sensor_preset("ideal", rate_hz=0.0)


def test_declarations_build_through_usv_control_params():
    """The fields carry the metadata of usv_control.params.param: nodes declare them as is."""
    from usv_control.params import ParamError, build, specs_of

    specs = {s.name: s for s in specs_of(SensorParams, "sensor.")}
    assert set(specs) == {f"sensor.{f.name}" for f in dataclasses.fields(SensorParams)}
    assert specs["sensor.mode"].choices == ("odometry", "pose")
    assert specs["sensor.rate_hz"].low == 1.0 and specs["sensor.rate_hz"].high == 1000.0
    p = build(SensorParams, {"mode": "pose", "rate_hz": 20.0}, "sensor.")
    assert p.mode is SensorMode.POSE and p.rate_hz == 20.0
    with pytest.raises(ParamError, match="sensor.rate_hz"):
        build(SensorParams, {"rate_hz": 5000.0}, "sensor.")


# ----------------------------------------------------------------------------- rate


@pytest.mark.parametrize("rate, step", [(1.0, 1e-3), (7.0, 1e-3), (50.0, 1e-3),
                                        (333.0, 1e-3), (1000.0, 1e-3), (50.0, 0.0025),
                                        (1000.0, 0.01), (30.0, 1.0 / 70.0)])
def test_rate_is_independent_of_the_integration_step(rate, step):
    duration = 4.0
    sensor, ms, _ = run(SensorParams(rate_hz=rate), duration, step)
    n_expected = math.floor(duration * rate + 1e-9) + 1  # samples at k / rate in [0, 4] s
    assert len(ms) == n_expected == sensor.samples
    seqs = np.array([m.seq for m in ms])
    stamps = np.array([m.stamp for m in ms])
    assert np.array_equal(seqs, np.arange(n_expected))
    np.testing.assert_allclose(stamps, seqs / rate, rtol=0, atol=1e-12)
    # the true state at the stamp, interpolated between steps (exact for this linear motion)
    poses = np.array([m.pose for m in ms])
    np.testing.assert_allclose(poses[:, 0], stamps, atol=1e-12)
    np.testing.assert_allclose(poses[:, 1], 0.5 * stamps, atol=1e-12)
    np.testing.assert_allclose(np.diff(stamps), 1.0 / rate, atol=1e-9)


def test_heading_is_interpolated_along_the_short_arc_and_reported_wrapped():
    # true heading passes through +pi while the caller hands in wrapped values
    def eta_of(t):
        return np.array([0.0, 0.0, float(wrap(math.pi - 0.05 + 0.1 * t))])
    _, ms, _ = run(SensorParams(rate_hz=7.0), 1.0, 0.1, eta_of=eta_of)
    for m in ms:
        assert -math.pi < m.pose[2] <= math.pi
        assert abs(float(wrap(m.pose[2] - (math.pi - 0.05 + 0.1 * m.stamp)))) < 1e-12


def test_time_must_not_go_backwards():
    s = Sensor()
    s.sample(1.0, np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="backwards"):
        s.sample(0.5, np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        s.sample(math.inf, np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="3 components"):
        s.sample(2.0, np.zeros(2), np.zeros(3))


# ----------------------------------------------------------------------------- noise


def test_noise_mean_and_sigma_from_many_samples():
    sig = dict(position_sigma_m=0.02, heading_sigma_rad=0.01, velocity_sigma_mps=0.05,
               yaw_rate_sigma_radps=0.03)
    p = SensorParams(rate_hz=1000.0, seed=11, **sig)
    truth_eta = np.array([3.0, -2.0, math.pi - 0.005])  # noise wraps the heading often
    truth_nu = np.array([0.4, -0.1, 0.2])
    s = Sensor(p)
    ms = []
    for k in range(40000):
        ms += s.sample(k * 1e-3, truth_eta, truth_nu)
    n = len(ms)
    assert n == 40000
    pose = np.array([m.pose for m in ms])
    twist = np.array([m.twist for m in ms])
    assert np.all((pose[:, 2] > -math.pi) & (pose[:, 2] <= math.pi))
    err = np.column_stack([pose[:, :2] - truth_eta[:2], wrap(pose[:, 2] - truth_eta[2]),
                           twist - truth_nu])
    sigmas = np.array([0.02, 0.02, 0.01, 0.05, 0.05, 0.03])
    # mean: 6 standard errors; sample sigma: 6 standard errors sigma / sqrt(2 n)
    assert np.all(np.abs(err.mean(axis=0)) < 6.0 * sigmas / math.sqrt(n))
    assert np.all(np.abs(err.std(axis=0, ddof=1) - sigmas) < 6.0 * sigmas / math.sqrt(2 * n))
    # independent components: correlation within 6 / sqrt(n)
    corr = np.corrcoef(err.T)
    assert np.all(np.abs(corr[np.triu_indices(6, 1)]) < 6.0 / math.sqrt(n))


def test_the_covariance_applied_is_exposed_and_carried():
    p = SensorParams(position_sigma_m=0.02, heading_sigma_rad=0.01, velocity_sigma_mps=0.05,
                     yaw_rate_sigma_radps=0.03)
    s = Sensor(p)
    np.testing.assert_array_equal(s.pose_covariance, np.diag([4e-4, 4e-4, 1e-4]))
    np.testing.assert_allclose(s.twist_covariance, np.diag([2.5e-3, 2.5e-3, 9e-4]), rtol=1e-15)
    with pytest.raises(ValueError):
        s.pose_covariance[0, 0] = 1.0  # read-only
    m = s.sample(0.0, np.zeros(3), np.zeros(3))[0]
    np.testing.assert_array_equal(m.pose_covariance, s.pose_covariance)
    np.testing.assert_array_equal(m.twist_covariance, s.twist_covariance)
    assert np.all(Sensor().pose_covariance == 0.0)  # a noiseless sensor says so


def test_pose_only_mode_reports_no_twist():
    p = SensorParams(mode=SensorMode.POSE, position_sigma_m=0.01, velocity_sigma_mps=0.1,
                     seed=5)
    _, ms, _ = run(p, 1.0, 1e-3)
    assert len(ms) == 51
    assert all(m.twist is None and m.twist_covariance is None for m in ms)
    # same seed in odometry mode: the very same pose noise, and a twist besides
    _, mo, _ = run(dataclasses.replace(p, mode=SensorMode.ODOMETRY), 1.0, 1e-3)
    np.testing.assert_array_equal([m.pose for m in ms], [m.pose for m in mo])
    assert all(m.twist is not None and m.twist.shape == (3,) for m in mo)


# ----------------------------------------------------------------------------- latency


def test_latency_is_exact_and_nothing_arrives_early():
    p = SensorParams(rate_hz=50.0, latency_s=0.037)
    sensor, ms, when = run(p, 2.0, 1e-3)
    stamps = np.array([m.stamp for m in ms])
    avail = np.array([m.available_s for m in ms])
    np.testing.assert_allclose(avail - stamps, 0.037, rtol=0, atol=1e-12)
    # returned by the first call at or after availability, never before
    assert np.all(when >= avail - 1e-9)
    assert np.all(when - avail < 1e-3 - 1e-9)
    assert stamps[-1] <= 2.0 - 0.037 + 1e-9 and sensor.pending == 2  # 1.98 and 2.00 s wait
    # zero latency: available in the call that samples it
    _, m0, w0 = run(SensorParams(rate_hz=50.0), 1.0, 1e-3)
    np.testing.assert_allclose(w0, [m.stamp for m in m0], atol=1e-9)


def test_jitter_without_reordering_keeps_stamp_order():
    lat, jit = 0.02, 0.05  # jitter of five periods
    p = SensorParams(rate_hz=100.0, latency_s=lat, jitter_s=jit, seed=2)
    _, ms, when = run(p, 20.0, 1e-3)
    stamps = np.array([m.stamp for m in ms])
    delay = np.array([m.available_s for m in ms]) - stamps
    assert np.all(np.diff(stamps) > 0.0)                      # delivered in stamp order
    assert np.all(np.diff([m.available_s for m in ms]) >= 0.0)
    assert np.all(delay >= lat - 1e-12) and np.all(delay < lat + jit)
    assert np.all(when >= stamps + delay - 1e-9)
    assert np.mean(delay - lat) > jit / 2  # a FIFO link holds samples back behind late ones


def test_jitter_with_reordering_is_uniform_and_reorders():
    lat, jit = 0.02, 0.05
    p = SensorParams(rate_hz=100.0, latency_s=lat, jitter_s=jit, allow_reorder=True, seed=2)
    _, ms, _ = run(p, 20.0, 1e-3)
    n = len(ms)
    stamps = np.array([m.stamp for m in ms])
    delay = np.array([m.available_s for m in ms]) - stamps
    assert np.all(delay >= lat - 1e-12) and np.all(delay < lat + jit)
    extra = delay - lat  # uniform on [0, jit): mean jit/2, sigma jit/sqrt(12)
    assert abs(extra.mean() - jit / 2) < 6.0 * jit / math.sqrt(12 * n)
    assert np.sum(np.diff(stamps) < 0.0) > 100          # overtaking happens
    assert np.all(np.diff([m.available_s for m in ms]) >= 0.0)  # in order of availability
    assert sorted(m.seq for m in ms) == list(range(n))


# ----------------------------------------------------------------------------- dropouts


def lost_runs(seqs: np.ndarray, total: int) -> np.ndarray:
    """Lengths of the maximal runs of missing sequence numbers in 0..total-1."""
    have = np.zeros(total, dtype=bool)
    have[seqs] = True
    lost = np.concatenate(([False], ~have, [False])).astype(int)
    edges = np.diff(lost)
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


def test_single_sample_dropouts_hit_the_configured_fraction():
    f = 0.05
    p = SensorParams(rate_hz=1000.0, dropout_probability=f, seed=4)
    sensor, ms, _ = run(p, 200.0, 0.01)
    n = sensor.samples
    assert n == 200001 and sensor.dropped + len(ms) == n
    frac = sensor.dropped / n
    assert abs(frac - f) < 6.0 * math.sqrt(f * (1 - f) / n)  # Bernoulli: 6 standard errors


def test_dropout_bursts_have_the_configured_length_and_fraction():
    f, burst_s, rate = 0.2, 0.1, 100.0
    p = SensorParams(rate_hz=rate, dropout_probability=f, dropout_burst_s=burst_s, seed=9)
    assert p.burst_samples == 10
    sensor, ms, _ = run(p, 3000.0, 0.1)
    n = sensor.samples
    assert n == 300001
    runs = lost_runs(np.array([m.seq for m in ms]), n)
    assert runs.sum() == sensor.dropped
    assert np.all(runs % 10 == 0)          # whole bursts of 10 samples (0.1 s)
    assert np.mean(runs == 10) > 0.7        # mostly single bursts; some back to back
    # lost fraction: bursts are a renewal process; 6 standard errors of L * (burst count)
    frac = sensor.dropped / n
    assert abs(frac - f) < 6.0 * math.sqrt(10 * f / n)
    # a burst starts with p = f / (L (1 - f) + f) at a sample outside a burst
    p_start = p.burst_start_probability
    assert p_start == pytest.approx(0.2 / (10 * 0.8 + 0.2))
    starts = sensor.dropped // 10
    eligible = n - sensor.dropped + starts  # samples outside a burst, burst starts included
    assert abs(starts / eligible - p_start) < 6.0 * math.sqrt(p_start * (1 - p_start) / eligible)


# ----------------------------------------------------------------------------- seeds


def test_same_seed_same_measurements_and_reset_replays():
    p = SensorParams(rate_hz=50.0, position_sigma_m=0.01, latency_s=0.01, jitter_s=0.03,
                     dropout_probability=0.1, dropout_burst_s=0.1, seed=123)

    def trace(sensor):
        out = []
        for k in range(3000):
            out += [(m.seq, m.stamp, m.available_s, *m.pose, *m.twist)
                    for m in sensor.sample(k * 1e-3, np.array([0.0, 1.0, 0.2]), np.ones(3))]
        return out

    a, b = Sensor(p), Sensor(p)
    ta, tb = trace(a), trace(b)
    assert ta == tb and len(ta) > 100
    a.reset()
    assert trace(a) == ta
    tc = trace(Sensor(dataclasses.replace(p, seed=124)))
    assert tc != ta


def test_dropouts_and_jitter_leave_the_noise_of_each_sample_unchanged():
    base = SensorParams(rate_hz=100.0, position_sigma_m=0.01, heading_sigma_rad=0.01, seed=8)
    lossy = dataclasses.replace(base, dropout_probability=0.3, dropout_burst_s=0.05,
                                jitter_s=0.02)
    _, clean, _ = run(base, 5.0, 1e-3)
    _, lost, _ = run(lossy, 5.0, 1e-3)
    by_seq = {m.seq: m.pose for m in clean}
    assert 0 < len(lost) < len(clean)
    for m in lost:
        np.testing.assert_array_equal(m.pose, by_seq[m.seq])
