"""``usv tune`` (docs/tuning.md): search space, scores, the search, resume, tuned.yaml."""

from __future__ import annotations

import math
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.linalg import solve_continuous_lyapunov

from usv_control.config.scenario import load_scenario
from usv_control.params import ParamError
from usv_control.studies.tuning.evaluate import Unit, evaluate_start, simulate_unit
from usv_control.studies.tuning.search import (
    TrialScores,
    choose,
    completed,
    open_study,
    pareto_front,
    run_search,
    vessel_of,
)
from usv_control.studies.tuning.space import Dimension
from usv_control.studies.tuning.spec import load_tune

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config" / "scenarios" / "paper.yaml"


def _tune_file(tmp_path: Path, section: dict, name: str = "tune_me.yaml",
               controller: dict | None = None) -> Path:
    """The paper scenario at 100 Hz with force limits and the given usv_tune section."""
    doc = yaml.safe_load(PAPER.read_text())
    ctrl = doc["usv_controller"]["ros__parameters"]
    ctrl["rate_hz"] = 100.0
    ctrl["saturation"] = [10.0, 10.0, 5.0]
    ctrl.update(controller or {})
    doc["usv_experiment"]["ros__parameters"].pop("ablations", None)
    doc["usv_tune"] = {"ros__parameters": section}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


QUICK = {"controller": "afntsmc", "trials": 3, "starts": 2, "held_out_starts": 2,
         "duration_s": 3.0, "hold_s": 0.5, "position_band_m": 0.05, "heading_band_rad": 0.05,
         "parameters": ["afntsmc.alpha_r", "afntsmc.beta_r"]}


# ------------------------------------------------------------------------- the section


def test_section_resolves_starts_space_and_limits(tmp_path):
    path = _tune_file(tmp_path, {**QUICK, "starts": 4, "ranges": {"afntsmc.alpha_r": [0.5, 8.0]},
                                 "disturbance_scale": [0.5, 1.5]})
    spec = load_tune(path)
    sc = load_scenario(path)
    # the first search start is the scenario's own, then seeded ones
    assert spec.search_starts[0].eta0 == tuple(sc.simulator.initial_pose_ned)
    assert spec.search_starts[0].disturbance_scale == 1.0  # the file's 1.0 is within [0.5, 1.5]
    assert [s.index for s in spec.search_starts] == [0, 1, 2, 3]
    # a start does not depend on how many are drawn (common random numbers)
    more = load_tune(_tune_file(tmp_path, {**QUICK, "starts": 6,
                                           "disturbance_scale": [0.5, 1.5]}, "b.yaml"))
    assert more.search_starts[:4] == spec.search_starts
    x_r0 = np.array([0.1, 0.1])  # the paper circle's x_r(0)
    for s in spec.search_starts[1:]:
        d = math.hypot(s.eta0[0] - x_r0[0], s.eta0[1] - x_r0[1])
        assert d == pytest.approx(s.distance_m, rel=1e-12)
        assert 0.02 <= d <= 0.3 and 0.5 <= s.disturbance_scale <= 1.5
    assert {s.eta0 for s in spec.held_out_starts}.isdisjoint({s.eta0 for s in
                                                              spec.search_starts})
    alpha, beta = spec.space
    assert (alpha.low, alpha.high, alpha.log) == (0.5, 8.0, True)
    # no range given: the declared (0, 1000] narrowed to [v / 100, 100 v] around v = 2.3
    assert (beta.low, beta.high, beta.initial) == pytest.approx((0.023, 230.0, 2.3))
    assert spec.command_limit == (10.0, 10.0, 5.0)  # the controller's saturation


def test_a_law_block_gives_that_law_its_space(tmp_path):
    section = {**QUICK, "nftsmc": {"parameters": ["nftsmc.D"], "ranges": {"nftsmc.D": [0.1, 0.4]}}}
    path = _tune_file(tmp_path, section)
    assert [d.name for d in load_tune(path).space] == ["afntsmc.alpha_r", "afntsmc.beta_r"]
    (dim,) = load_tune(path, controller="nftsmc").space
    assert (dim.name, dim.low, dim.high, dim.log) == ("nftsmc.D", 0.1, 0.4, False)
    with pytest.raises(ParamError, match=r"usv_tune\.nftsmc\.parameter: unknown key"):
        load_tune(_tune_file(tmp_path, {**QUICK, "nftsmc": {"parameter": ["nftsmc.D"]}}, "c.yaml"))


@pytest.mark.parametrize("section, message", [
    ({"starts": 0}, "usv_tune.starts"),
    ({"parameters": ["ftfosmc.alpha_r"]}, "no parameter of afntsmc"),
    ({"ranges": {"afntsmc.alpha_r": [0.0, 5.0]}}, "ranges.afntsmc.alpha_r"),
    ({"ranges": {"afntsmc.gamma_k": [1.0, 2.0]}}, "not among usv_tune.parameters"),
    ({"wrong_key": 1}, "usv_tune.wrong_key"),
    ({"hold_s": 5.0}, "hold_s"),
])
def test_bad_sections_are_refused_with_the_key(tmp_path, section, message):
    path = _tune_file(tmp_path, {**QUICK, **section})
    with pytest.raises(ParamError, match=message) as err:
        load_tune(path)
    assert str(path) in str(err.value)


# ------------------------------------------------------------------------- one start


def test_a_start_is_scored_as_its_log_says(tmp_path):
    spec = load_tune(_tune_file(tmp_path, {**QUICK, "starts": 2}))
    unit = Unit(vessel_of(spec), spec.base, spec.search_starts[1], 1.5)
    score = evaluate_start(unit)
    whole = simulate_unit(unit, stop_settled=False).log
    t, e = whole.t, whole.error
    # settling: the first sample after the last one outside either band, computed here by hand
    inside = (np.hypot(e[:, 0], e[:, 1]) <= 0.05) & (np.abs(e[:, 2]) <= 0.05)
    outside = np.flatnonzero(~inside)
    ts = t[outside[-1] + 1] if outside.size else t[0]
    assert score.settled and ts <= 3.0 - 0.5  # this start settles, so the run stops early
    assert score.settling_s == ts and score.ratio == pytest.approx(ts / 1.5, rel=1e-12)
    # the run ended once it had held both bands for hold_s = 0.5 s, one step after
    assert score.end_s == pytest.approx(ts + 0.5, abs=0.011) and score.end_s < 3.0
    run = simulate_unit(unit).log
    n = run.t.size
    assert run.t[-1] == score.end_s and np.array_equal(run.tau, whole.tau[:n])  # a prefix
    tau = whole.tau[:n]
    tv = sum(abs(tau[k + 1, i] - tau[k, i]) / (2.0 * lim)
             for k in range(n - 1) for i, lim in enumerate((10.0, 10.0, 5.0)))
    assert score.total_variation == pytest.approx(tv, rel=1e-9)
    sq = (tau**2).sum(axis=1)
    assert score.energy == pytest.approx(np.trapezoid(sq, t[:n]), rel=1e-9)
    assert score.excess == 0.0 and np.abs(tau).max() <= 10.0  # clipped by the saturation


def test_a_start_that_never_settles_is_ranked_by_its_last_error(tmp_path):
    # bands far too narrow to reach in 3 s: not settled, scored by the tail error
    spec = load_tune(_tune_file(tmp_path, {**QUICK, "position_band_m": 1e-6,
                                           "heading_band_rad": 1e-6}))
    unit = Unit(vessel_of(spec), spec.base, spec.search_starts[1], 2.0)
    score = evaluate_start(unit)
    log = simulate_unit(unit).log
    e, t = log.error, log.t
    assert t[-1] == pytest.approx(3.0)  # it never held the bands: the whole duration
    tail = t >= t[-1] - 0.5
    worst = np.maximum(np.hypot(e[tail, 0], e[tail, 1]), np.abs(e[tail, 2])) / 1e-6
    expected = (3.0 + 0.5 * math.log2(1.0 + math.sqrt(np.mean(worst**2)))) / 2.0
    assert not score.settled and score.settling_s == math.inf
    assert score.ratio == pytest.approx(expected, rel=1e-12)
    assert score.ratio > 3.0 / 2.0  # after every start that settles within the run


def test_a_sensed_start_runs_through_its_own_sensor_seed_and_noise(tmp_path):
    import dataclasses

    from usv_control.analysis.sensing import simulate_sensed
    from usv_control.estimation import ObserverParams
    from usv_sim.parameters import parameter_set
    from usv_sim.sensors import sensor_preset

    spec = load_tune(_tune_file(tmp_path, {**QUICK, "sensor": "lab_mocap", "starts": 3,
                                           "sensor_noise_scale": [0.5, 2.0]}))
    a, b = spec.search_starts[1:3]
    assert a.sensor_seed != b.sensor_seed and 0.5 <= a.noise_scale <= 2.0
    run = simulate_unit(Unit(vessel_of(spec), spec.base, a, None), stop_settled=False).log
    # the same loop built here from the preset, the start's seed and noise factor
    mocap = sensor_preset("lab_mocap")
    sensor = dataclasses.replace(mocap, seed=a.sensor_seed,
                                 position_sigma_m=mocap.position_sigma_m * a.noise_scale,
                                 heading_sigma_rad=mocap.heading_sigma_rad * a.noise_scale)
    ref = simulate_sensed(spec.base, parameter_set("B_completed"), 1e-3, a.disturbance_scale,
                          a.eta0, a.nu0, spec.reference, 3.0, 0.01, sensor,
                          ObserverParams()).log
    assert np.array_equal(run.eta, ref.eta) and np.array_equal(run.tau, ref.tau)
    exact = simulate_unit(Unit(dataclasses.replace(vessel_of(spec), sensor=None,
                                                   observer=None), spec.base, a, None),
                          stop_settled=False).log
    assert np.abs(exact.tau - run.tau).max() > 1e-3  # the sensor really is in the loop


def test_excess_over_a_command_limit_is_measured(tmp_path):
    # limits below the controller's own saturation: the command exceeds them
    spec = load_tune(_tune_file(tmp_path, {**QUICK, "command_limit": [1.0, 1.0, 0.5]}))
    unit = Unit(vessel_of(spec), spec.base, spec.search_starts[1], None)
    run = simulate_unit(unit)
    expected = max(np.abs(run.log.tau[:, i]).max() / lim - 1.0
                   for i, lim in enumerate((1.0, 1.0, 0.5)))
    assert expected > 0.1
    assert evaluate_start(unit).excess == pytest.approx(expected, rel=1e-12)


# ------------------------------------------------------------------------- the search


def _lqr_cost(k1: float, k2: float, r: float, starts: np.ndarray) -> float:
    """Sum over starts of x0' P x0, the cost int (x^2 + r u^2) dt of u = -k1 x - k2 v."""
    a = np.array([[0.0, 1.0], [-k1, -k2]])
    if np.linalg.eigvals(a).real.max() >= 0.0:
        return math.inf
    k = np.array([[k1, k2]])
    p = solve_continuous_lyapunov(a.T, -(np.diag([1.0, 0.0]) + r * k.T @ k))
    return float(sum(x @ p @ x for x in starts))


def test_search_lands_on_the_lqr_gains(tmp_path):
    """A known optimum: the double integrator's LQR gains minimise the cost from any start."""
    r = 0.25
    k_star = (1.0 / math.sqrt(r), math.sqrt(2.0) * r ** -0.25)  # (2, 2 sqrt 2): by hand
    starts = np.array([[1.0, 0.0], [0.0, 1.0], [-0.5, 0.8]])
    j_star = _lqr_cost(*k_star, r, starts)
    space = (Dimension("k1", "float", 0.05, 50.0, True, (), 1.0),
             Dimension("k2", "float", 0.05, 50.0, True, (), 1.0))

    def evaluate(values, label):
        j = _lqr_cost(values["k1"], values["k2"], r, starts)
        ok = math.isfinite(j)
        return TrialScores((j if ok else 1e9, 0.0, 0.0), (0.0 if ok else 1.0, 0.0, 0.0),
                           1, 1, j, j, (j,), (j,))

    study = open_study("lqr", f"sqlite:///{tmp_path / 'lqr.db'}", seed=3, trials=80)
    run_search(study, space, 80, evaluate, smoothness_weight=0.0, stream=sys.stdout)
    best = choose(study, smoothness_weight=0.0)
    assert len(completed(study)) == 80
    assert study.trials[0].params == {"k1": 1.0, "k2": 1.0}  # the starting values first
    # within 1 % of the optimal cost, and the gains within 10 % of the LQR gains
    assert best.values[0] <= 1.01 * j_star
    assert best.params["k1"] == pytest.approx(k_star[0], rel=0.10)
    assert best.params["k2"] == pytest.approx(k_star[1], rel=0.10)


def test_pareto_front_and_choice():
    class T:
        def __init__(self, n, values, feasible=True):
            self.number, self.values = n, values
            self.constraints = [0.0, 0.0, 0.0] if feasible else [1.0, 0.0, 0.0]

    trials = [T(0, (2.0, 5.0, 1.0)), T(1, (2.05, 1.0, 1.0)), T(2, (3.0, 0.5, 1.0)),
              T(3, (2.5, 6.0, 2.0)), T(4, (1.0, 0.1, 0.1), feasible=False)]
    assert [t.number for t in pareto_front(trials)] == [0, 1, 2]  # 3 is dominated by 0
    assert choose(trials, 0.05).number == 1  # within 5 % of the best ratio 2.0, smoother
    assert choose(trials, 0.0).number == 0


# ------------------------------------------------------------------------- the command


def _usv(*args: str) -> list[str]:
    return [sys.executable, "-m", "usv_control.apps.cli", *args]


def _complete(db: Path) -> list[tuple[int, float]]:
    with sqlite3.connect(db) as con:
        rows = con.execute(
            "SELECT t.number, v.value FROM trials t JOIN trial_values v ON v.trial_id = "
            "t.trial_id WHERE t.state = 'COMPLETE' AND v.objective = 0 ORDER BY t.number"
        ).fetchall()
    return [(int(n), float(v)) for n, v in rows]


def test_killed_tune_resumes_and_writes_a_tuned_file(tmp_path):
    path = _tune_file(tmp_path, {**QUICK, "trials": 40})
    out = tmp_path / "out"
    cmd = _usv("tune", str(path), "--out", str(out), "--workers", "1", "--no-plots")
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    db = out / "study.db"
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and proc.poll() is None:  # did it happen at all
        if db.exists():
            try:
                if len(_complete(db)) >= 3:
                    break
            except sqlite3.OperationalError:  # tables not created yet
                pass
        time.sleep(0.2)
    assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = _complete(db)
    assert len(before) >= 3
    # the same command with a smaller budget than it had: it goes on from what is stored
    target = len(before) + 2
    done = subprocess.run([*cmd, "--trials", str(target)], cwd=ROOT, capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    after = _complete(db)
    assert len(after) == target
    assert after[:len(before)] == before  # the stored trials carried over, values included
    assert f"{len(before)} of {target} trials done" in done.stderr
    assert min(v for _, v in after) <= min(v for _, v in before)
    # tuned.yaml: the chosen trial's gains in the usv_controller section, as the loader reads
    # them, and the tuned law alone in usv_experiment
    tuned = out / "tuned.yaml"
    sc = load_scenario(tuned)
    cfg = sc.controller("afntsmc")
    report = (out / "report.md").read_text()
    summary = yaml.safe_load((out / "tune.json").read_text())
    assert sc.controllers == ("afntsmc",)
    assert cfg.afntsmc.alpha_r == summary["chosen"]["afntsmc.alpha_r"]
    assert cfg.afntsmc.beta_r == summary["chosen"]["afntsmc.beta_r"]
    assert cfg.common.saturation == (10.0, 10.0, 5.0)  # the rest of the section is kept
    assert "## Found against held-out" in report and "held-out starts" in report
    run_ = subprocess.run(_usv("experiment", str(tuned), "--out", str(tmp_path / "exp"),
                               "--duration", "1.0", "--no-plots"), cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert run_.returncode == 0, run_.stderr[-2000:]


def test_the_scenario_sensor_is_read_and_checked(tmp_path):
    sc = load_scenario(ROOT / "config" / "scenarios" / "vessel_mocap.yaml")
    assert (sc.simulator_sensor.rate_hz, sc.simulator_sensor.mode.value) == (50.0, "pose")
    assert sc.simulator_sensor.position_sigma_m == 0.001
    spec = load_tune(ROOT / "config" / "scenarios" / "vessel_mocap.yaml", quick=True)
    assert spec.sensor == sc.simulator_sensor and spec.observer is not None
    doc = yaml.safe_load((ROOT / "config" / "scenarios" / "vessel_mocap.yaml").read_text())
    doc["usv_simulator"]["ros__parameters"]["sensor"]["rate_hz"] = 5000.0
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(doc))
    with pytest.raises(ParamError, match="sensor.rate_hz"):
        load_scenario(bad)


@pytest.mark.parametrize("sensed", [False, True])
def test_an_early_end_is_a_prefix_of_the_whole_run(sensed):
    """Actuated (the lab vessel) and sensed (motion capture, EKF) runs end once settled."""
    import dataclasses

    name = "vessel_mocap.yaml" if sensed else "lab_vessel.yaml"
    spec = load_tune(ROOT / "config" / "scenarios" / name, quick=True)
    vessel = dataclasses.replace(vessel_of(spec), duration_s=12.0, hold_s=1.0)
    unit = Unit(vessel, spec.base, spec.search_starts[0], None)
    early, whole = simulate_unit(unit), simulate_unit(unit, stop_settled=False)
    n = early.log.t.size
    assert early.log.t[-1] < 11.0  # it settled and held the bands for 1 s, then stopped
    assert np.array_equal(early.log.eta, whole.log.eta[:n])
    assert np.array_equal(early.commands, whole.commands[:n])
    e = early.log.error[-101:]  # the last second: inside both bands
    assert np.hypot(e[:, 0], e[:, 1]).max() <= 0.01 and np.abs(e[:, 2]).max() <= 0.01


def test_minimum_times_are_reused_only_for_the_same_starts(tmp_path):
    from usv_control.studies.tuning.minimum import fingerprint, minimum_time_items

    spec = load_tune(_tune_file(tmp_path, QUICK))
    items = minimum_time_items(spec, spec.search_starts)
    assert len(items) == 2 and fingerprint(items) == fingerprint(list(items))
    other = load_tune(_tune_file(tmp_path, {**QUICK, "position_error_m": [0.02, 0.4]}, "b.yaml"))
    assert fingerprint(minimum_time_items(other, other.search_starts)) != fingerprint(items)
    # two laws tuned on one file with one storage: the second takes the first one's times
    path = _tune_file(tmp_path, {**QUICK, "trials": 1, "parameters": None}, "c.yaml")
    storage = f"sqlite:///{tmp_path / 'shared.db'}"
    outs = []
    for law in ("afntsmc", "nftsmc"):
        done = subprocess.run(_usv("tune", str(path), "--controller", law, "--out",
                                   str(tmp_path / law), "--storage", storage, "--workers", "1",
                                   "--no-plots"), cwd=ROOT, capture_output=True, text=True,
                              timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
        outs.append(done.stderr)
    assert "minimum times of" in outs[0] and "from another study" not in outs[0]
    assert "from another study" in outs[1] and "minimum times of" not in outs[1]
    first = yaml.safe_load((tmp_path / "afntsmc" / "tune.json").read_text())
    second = yaml.safe_load((tmp_path / "nftsmc" / "tune.json").read_text())
    assert first["minimum_times"] == second["minimum_times"]
