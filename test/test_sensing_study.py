"""The sensing study (docs/sensing_study.md): the sensed closed loop, the study file's
validation, the verdicts, ``usv study sensing --quick`` end to end and its nominal point over
DDS (domain 7, localhost only).
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from usv_control.analysis.batch import LogRecorder, simulate_batch
from usv_control.analysis.sensing import seen_state_error, simulate_sensed
from usv_control.analysis.sensing_study import SensingSpec, best_controller, verdicts
from usv_control.config.nodes import make_reference
from usv_control.config.scenario import load_scenario
from usv_control.config.sensing_study import load_sensing_study
from usv_control.estimation import ObserverParams
from usv_control.params import ParamError
from usv_sim.parameters import parameter_set
from usv_sim.sensors import Sensor, SensorMode, SensorParams, sensor_preset

REPO = Path(__file__).resolve().parents[1]
STUDY = REPO / "config" / "scenarios" / "sensing.yaml"
PAPER = REPO / "config" / "scenarios" / "paper.yaml"


@pytest.fixture(scope="module")
def paper():
    sc = load_scenario(PAPER)
    return sc, make_reference(sc.trajectory)


def _sensed(paper, kind, duration, period, sensor=None, observer=None, timeout_s=0.5):
    sc, ref = paper
    sim = sc.simulator
    return simulate_sensed(sc.controller(kind), parameter_set(sim.parameter_set), sim.step_s,
                           sim.disturbance_scale, sim.initial_pose_ned, sim.initial_velocity,
                           ref, duration, period, sensor, observer, timeout_s=timeout_s)


@pytest.mark.parametrize("kind", ["rbf_ftfosmc", "afntsmc"])
def test_exact_state_loop_is_the_paper_loop_bit_for_bit(paper, kind):
    """No sensor: the same numbers as the offline experiment's runner (one vessel)."""
    sc, ref = paper
    sim = sc.simulator
    run = _sensed(paper, kind, 2.0, 1e-3)
    rec = LogRecorder(2001)
    simulate_batch(sc.controller(kind), parameter_set(sim.parameter_set), sim.step_s,
                   sim.disturbance_scale, np.asarray(sim.initial_pose_ned, float),
                   np.asarray(sim.initial_velocity, float), ref, 2.0, 1e-3, [rec])
    log = rec.log(kind)
    assert np.array_equal(run.log.tau, log.tau)
    assert np.array_equal(run.log.eta, log.eta)
    assert np.array_equal(run.log.f_hat, log.f_hat, equal_nan=True)
    assert run.stepped.all() and run.info["first_state_s"] == 0.0
    assert seen_state_error(run)["position_m"] == 0.0


def test_a_perfect_sensor_without_observer_is_the_exact_loop(paper):
    """1 kHz odometry without noise, latency or dropouts, held raw: the exact state."""
    perfect = SensorParams(rate_hz=1000.0, mode=SensorMode.ODOMETRY)
    a = _sensed(paper, "rbf_ftfosmc", 2.0, 1e-3, perfect)
    b = _sensed(paper, "rbf_ftfosmc", 2.0, 1e-3)
    assert np.array_equal(a.log.tau, b.log.tau)
    assert np.array_equal(a.log.eta, b.log.eta)
    assert a.info["samples"] == a.info["delivered"] == 2001


def test_a_pose_only_sensor_needs_the_observer(paper):
    with pytest.raises(ValueError, match="odometry"):
        _sensed(paper, "nftsmc", 0.1, 0.02, sensor_preset("lab_mocap"))


def test_stale_state_means_zero_thrust_and_the_law_waits(paper):
    """Long outages: the controller is stepped exactly when the newest delivered measurement is
    at most the timeout old (replayed from the same seeded sensor), else tau is exactly zero."""
    sensor = sensor_preset("lab_mocap", seed=5, dropout_probability=0.4, dropout_burst_s=1.0)
    run = _sensed(paper, "afntsmc", 12.0, 0.02, sensor, ObserverParams(), timeout_s=0.5)
    # replay the sensor on a dummy state: its samples, losses and delays do not depend on it
    replay = Sensor(sensor)
    newest = -math.inf
    expected = []
    delivered = replay.sample(0.0, [0, 0, 0], [0, 0, 0])
    for k in range(len(run.log)):
        t = k * 0.02
        for m in delivered:
            newest = max(newest, m.stamp)
        expected.append(t - newest <= 0.5)
        delivered = []
        for i in range(1, 21):
            delivered += replay.sample(round(t / 1e-3) * 1e-3 + i * 1e-3, [0, 0, 0], [0, 0, 0])
    expected = np.array(expected)
    assert run.info["dropped"] > 0.2 * run.info["samples"]
    assert np.array_equal(run.stepped, expected)
    assert (~expected).sum() > 50  # outages happened
    assert np.all(run.log.tau[~run.stepped] == 0.0)
    assert np.isnan(run.seen_eta[~run.stepped]).all()
    assert np.abs(run.log.tau[run.stepped]).max() > 0.0


def test_the_observer_compensates_the_latency(paper):
    """100 ms late measurements: the held raw state lags the vessel (about speed x latency),
    the observer's estimate predicted to the present does not."""
    late = dict(seed=3, latency_s=0.1, jitter_s=0.0)
    raw = sensor_preset("lab_mocap", mode="odometry", velocity_sigma_mps=0.005,
                        yaw_rate_sigma_radps=0.005, **late)
    held = _sensed(paper, "afntsmc", 20.0, 0.02, raw)
    ekf = _sensed(paper, "afntsmc", 20.0, 0.02, sensor_preset("lab_mocap", **late),
                  ObserverParams())
    window = held.log.t >= 10.0
    e_held = seen_state_error(held, window)["position_m"]
    e_ekf = seen_state_error(ekf, ekf.log.t >= 10.0)["position_m"]
    speed = np.hypot(held.log.nu[window, 0], held.log.nu[window, 1]).mean()
    assert e_held == pytest.approx(0.1 * speed, rel=0.5)  # the lag of a 100 ms old pose
    assert e_ekf < 0.25 * e_held


# ---------------------------------------------------------------------- the study file

def test_study_file_resolves_every_factor():
    spec = load_sensing_study(STUDY)
    assert list(spec.levels) == ["rate", "noise", "latency", "dropouts", "observer"]
    nominal = spec.condition("nominal")
    assert nominal.rate_hz == 50.0 and nominal.observer
    assert nominal.sensor.mode is SensorMode.POSE
    assert nominal.sensor.position_sigma_m == 0.001 and nominal.sensor.latency_s == 0.01
    for factor, keys in spec.levels.items():
        assert keys.count("nominal") == 1, factor  # the nominal level is shared
    assert spec.condition("rate=10 Hz").sensor.rate_hz == 10.0
    assert spec.condition("noise=rtk_gnss").sensor.position_sigma_m == 0.02
    assert spec.condition("latency=100 ms").sensor.latency_s == 0.1
    burst = spec.condition("dropouts=bursts_500ms").sensor
    assert (burst.dropout_probability, burst.dropout_burst_s) == (0.05, 0.5)
    off = spec.condition("observer=off")
    assert not off.observer and off.sensor.mode is SensorMode.ODOMETRY
    assert off.sensor.velocity_sigma_mps == 0.005
    assert spec.condition("ideal").sensor is None
    assert len(spec.conditions) == 15 and spec.seeds == (1, 2, 3)


def _study_with(tmp_path: Path, **changes) -> Path:
    doc = yaml.safe_load(STUDY.read_text())
    params = doc["usv_study"]["ros__parameters"]
    for key, value in changes.items():
        node, _, leaf = key.partition("__")
        if leaf:
            params[node][leaf] = value
        else:
            params[key] = value
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(("changes", "message"), [
    ({"seeds": [1, 1]}, r"usv_study\.seeds: invalid value \[1, 1\]"),
    ({"seeds": [1.5]}, r"usv_study\.seeds: invalid value"),
    ({"rate_hz": [300.0]}, r"rate_hz: 300 Hz is not a whole number of simulator steps"),
    ({"rate_hz": [2000.0]}, r"usv_study\.rate_hz: invalid value"),
    ({"nominal__preset": "sonar"}, r"nominal\.preset: 'sonar' is not one of"),
    ({"noise__bad": [0.1]}, r"noise\.bad: invalid value"),
    ({"dropouts__all": [1.0, 0.0]}, r"fraction lost must be < 1"),
    ({"bogus": 1.0}, r"usv_study\.bogus: unknown parameter"),
    ({"controllers": ["pid"]}, r"controllers: 'pid' is not one of"),
])
def test_bad_study_settings_fail_in_one_line(tmp_path, changes, message):
    with pytest.raises(ParamError, match=message) as info:
        load_sensing_study(_study_with(tmp_path, **changes))
    assert "\n" not in str(info.value) and str(tmp_path) in str(info.value)


def test_bad_observer_tuning_fails_in_one_line(tmp_path):
    doc = yaml.safe_load(STUDY.read_text())
    doc["usv_observer"]["ros__parameters"]["ekf"]["max_step_s"] = -1.0
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ParamError, match=r"usv_observer\.ekf\.max_step_s: invalid value -1.0"):
        load_sensing_study(path)


# ---------------------------------------------------------------------- verdicts

def _entry(ts, rmse):
    return {"median": {"settling_time_s": ts, "rmse_position_m": rmse}, "runs": 1,
            "never_settled": int(ts is None), "diverged": 0}


def test_verdicts_name_where_the_subject_stops_being_best():
    spec = load_sensing_study(STUDY)
    spec = SensingSpec(spec.name, spec.setup, spec.controllers, spec.conditions,
                       {"rate": ("rate=100 Hz", "nominal", "rate=20 Hz", "rate=10 Hz")},
                       spec.seeds)
    summary = {
        "ideal": {"rbf_ftfosmc": _entry(2.0, 1e-4), "nftsmc": _entry(None, 1e-2)},
        "rate=100 Hz": {"rbf_ftfosmc": _entry(2.1, 1e-4), "nftsmc": _entry(None, 1e-2)},
        "nominal": {"rbf_ftfosmc": _entry(2.9, 1e-3), "nftsmc": _entry(5.0, 1e-2)},
        "rate=20 Hz": {"rbf_ftfosmc": _entry(None, 2e-2), "nftsmc": _entry(None, 1e-2)},
        "rate=10 Hz": {"rbf_ftfosmc": _entry(3.5, 1e-2), "nftsmc": _entry(3.0, 1e-2)},
    }
    v = verdicts(spec, summary)["rate"]
    assert v["stops_being_best_at"] == "20 Hz"  # never settles there, nftsmc has less RMSE
    assert v["within_tolerance"] == ["100 Hz", "50 Hz (nominal)"]  # 2.9 <= 1.5 x 2.0
    assert v["outside_tolerance"] == ["20 Hz", "10 Hz"]
    assert dict(v["best"])["10 Hz"] == "nftsmc"
    assert "stops being the best at 20 Hz" in v["text"]
    assert best_controller(summary["nominal"]) == "rbf_ftfosmc"


# ---------------------------------------------------------------------- end to end

def _best_by_hand(by_controller: dict, variants) -> str:
    """The best controller of one level, the test's own ranking (not best_controller): the
    shortest median settling time, a run that never settled counting as longest, then the
    lowest steady RMSE; the study's variants are not ranked."""
    def key(kind: str) -> tuple[float, float]:
        med = by_controller[kind]["median"]
        ts, rmse = med["settling_time_s"], med["rmse_position_m"]
        return (math.inf if ts is None else ts, math.inf if rmse is None else rmse)
    return sorted((k for k in by_controller if k not in variants), key=key)[0]


def _run_quick(tmp_path: Path, *extra: str, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "usv_control.apps.cli", "study", "sensing",
                           str(STUDY), "--quick", "--out", str(tmp_path / "out"), *extra],
                          capture_output=True, text=True, timeout=600, env=env, cwd=REPO)


def test_quick_study_end_to_end(tmp_path):
    proc = _run_quick(tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = tmp_path / "out"
    spec = load_sensing_study(STUDY, quick=True)
    runs = list(csv.DictReader((out / "runs.csv").open()))
    # 2 controllers and the 2 RBF-FTFOSMC variants x (ideal + nominal + 5 degraded levels)
    assert len(runs) == 4 * (1 + 6)
    assert "[28/28]" in proc.stderr and "ETA" in proc.stderr  # progress
    results = json.loads((out / "results.json").read_text())
    summary = results["summary"]
    # the ideal run is the exact loop: the same settling time as a direct run
    sc = load_scenario(STUDY)
    direct = _sensed((sc, make_reference(sc.trajectory)), "rbf_ftfosmc", 4.0, 1e-3)
    from usv_control.analysis.metrics import compute_metrics

    m = compute_metrics(direct.log, 0.01, 0.01, 2.0)
    assert summary["ideal"]["rbf_ftfosmc"]["median"]["settling_time_s"] == \
        pytest.approx(m["settling_time_s"], abs=1e-12)
    # verdicts: one per factor, consistent with the table's best controller
    report = (out / "report.md").read_text()
    for factor, keys in spec.levels.items():
        assert f"- **{factor}**:" in report
        best = results["verdicts"][factor]["best"]
        assert [b[1] for b in best] == [_best_by_hand(summary[k], spec.variants)
                                        for k in keys]
        assert all(b[1] != "rbf_ftfosmc_lp" for b in best)  # a variant is never ranked
    for factor in spec.levels:
        png = out / f"degradation_{factor}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"degradation_{factor}.png" in report
    assert "## Verdicts" in report


def test_nominal_point_over_dds_reproduces_the_offline_numbers(tmp_path):
    """The real nodes (simulator with its sensor, observer, controller at 50 Hz) in lockstep on
    simulated time give the offline nominal run's numbers: the same settling time to one
    control period (measured: equal, 1.98 s) and steady RMSE within 1 % (measured: 8 digits
    alike), whatever the machine's load; the study's own check (25 %, a factor 2) holds."""
    pytest.importorskip("rclpy")
    from rostest import ros_env

    proc = _run_quick(tmp_path, "--dds", "rbf_ftfosmc", "--domain", "7", "--no-plots",
                      env=ros_env(7, tmp_path))
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    dds = results["dds"]
    assert proc.returncode == 0, "\n".join(dds["lines"]) + proc.stderr[-2000:]
    offline = results["summary"]["nominal"]["rbf_ftfosmc"]["median"]
    got = dds["metrics"]
    assert dds["ok"] and got["lockstep"]
    assert got["settling_time_s"] == pytest.approx(offline["settling_time_s"], abs=0.021)
    assert got["rmse_position_m"] == pytest.approx(offline["rmse_position_m"], rel=1e-2)
    assert got["rows"] >= 200  # of 201: 4 s of ground truth at 50 Hz
    assert "## The nominal point over DDS" in (tmp_path / "out" / "report.md").read_text()


def test_reaching_filter_calms_the_noisy_command_and_keeps_the_settling(paper):
    """The optional low-pass on RBF-FTFOSMC's fractional reaching term (docs/sensing_study.md):
    under the lab sensor it at least halves the command's total variation and keeps the
    settling time; on the exact state it changes the settling time by under 1 %."""
    from usv_control.analysis.metrics import compute_metrics

    sc, ref = paper
    sim = sc.simulator
    lab = sensor_preset("lab_mocap", seed=1)

    def run(config, sensor, period):
        r = simulate_sensed(config, parameter_set(sim.parameter_set), sim.step_s,
                            sim.disturbance_scale, sim.initial_pose_ned, sim.initial_velocity,
                            ref, 20.0, period, sensor, ObserverParams() if sensor else None)
        m = compute_metrics(r.log, 0.01, 0.01, 10.0)
        return m["settling_time_s"], sum(m["tau_total_variation"])

    plain = sc.controller("rbf_ftfosmc")
    lp = sc.controller("rbf_ftfosmc", {"ftfosmc_options.reaching_filter_hz": 5.0})
    ts_plain, tv_plain = run(plain, lab, 0.02)
    ts_lp, tv_lp = run(lp, lab, 0.02)
    assert tv_lp < 0.5 * tv_plain
    assert ts_lp == pytest.approx(ts_plain, rel=0.05)
    ts_exact, _ = run(plain, None, 1e-3)
    ts_exact_lp, _ = run(lp, None, 1e-3)
    assert ts_exact_lp == pytest.approx(ts_exact, rel=0.01)
