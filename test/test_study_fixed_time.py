"""The fixed-time study (docs/fixed_time.md): sampling, minimum time, measured times, verdicts,
the study file's validation, and ``usv study fixed-time --quick`` end to end, locally and on a
Dask ``LocalCluster`` started here (identical numbers).
"""

from __future__ import annotations

import csv
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from usv_control.analysis.batch import LogRecorder, simulate_batch
from usv_control.analysis.fixed_time import (
    Bands,
    GroupResult,
    MinimumTimes,
    StartSampling,
    UnitResult,
    collect,
    fixed_time_verdict,
    max_accelerations,
    minimum_time_s,
    plan_units,
    reaching_verdict,
    run_unit,
    sample_starts,
    saturation_verdict,
    scaling_verdict,
    slope_per_decade,
    summarize_times,
    sweep_verdict,
)
from usv_control.analysis.report import NOT_SUPPORTED, NOT_TESTABLE, PARTLY, SUPPORTED
from usv_control.apps.study.executors import InlineExecutor, LocalExecutor
from usv_control.config.scenario import load_scenario
from usv_control.config.study import load_fixed_time_study
from usv_control.control.bounds import total_time_bound
from usv_control.params import ParamError
from usv_sim.cybership2 import CyberShip2
from usv_sim.parameters import parameter_set

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "config" / "scenarios" / "fixed_time.yaml"
SAMPLING = StartSampling((0.01, 100.0), math.pi, (0.5, 0.5, 0.5))
X_R0 = (0.1, 0.1, 0.0)
BOUND = 15.86
VERDICT = re.compile(r"^- \*\*(.+?)\*\* — (SUPPORTED|PARTLY SUPPORTED|NOT SUPPORTED|"
                     r"NOT TESTABLE): (.+)$")


# --------------------------------------------------------------------------------- sampling


def settling_time(t, err, band):
    """The band settling time, the test's own (not metrics.settling_time): walking back from
    the end, the time of the sample after the last one outside ``|err| <= band``; t[0] when
    none is outside, None when the last one is."""
    inside = [bool(abs(x) <= band) for x in err]  # NaN: outside
    if not inside[-1]:
        return None
    k = len(inside) - 1
    while k > 0 and inside[k - 1]:
        k -= 1
    return float(t[k])


def test_starts_are_log_uniform_within_their_bounds():
    st = sample_starts(4000, 7, SAMPLING, X_R0)
    d = st.position_error_m
    assert d.min() >= 0.01 and d.max() <= 100.0
    # four decades, a quarter each (binomial sd 0.0068)
    counts = np.histogram(np.log10(d), bins=[-2, -1, 0, 1, 2])[0] / d.size
    assert np.all(np.abs(counts - 0.25) < 0.03), counts
    # and uniform in log10 within a decade: the median is the geometric centre 1 m
    assert abs(np.log10(np.median(d))) < 0.1
    np.testing.assert_allclose(np.hypot(st.eta0[:, 0] - 0.1, st.eta0[:, 1] - 0.1), d,
                               rtol=1e-12)
    assert np.all(np.abs(st.heading_error_rad) <= math.pi)
    np.testing.assert_array_equal(st.eta0[:, 2], st.heading_error_rad)
    assert abs(np.mean(st.heading_error_rad)) < 0.1 and np.std(st.heading_error_rad) > 1.7
    assert np.all(np.abs(st.nu0) <= 0.5) and np.all(np.abs(st.nu0).max(axis=0) > 0.49)
    direction = np.arctan2(st.eta0[:, 1] - 0.1, st.eta0[:, 0] - 0.1)
    assert abs(np.mean(np.cos(direction))) < 0.05 and abs(np.mean(np.sin(direction))) < 0.05


def test_starts_are_seeded_and_a_prefix_of_a_larger_draw():
    a = sample_starts(50, 3, SAMPLING, X_R0)
    b = sample_starts(50, 3, SAMPLING, X_R0)
    big = sample_starts(500, 3, SAMPLING, X_R0)
    other = sample_starts(50, 4, SAMPLING, X_R0)
    np.testing.assert_array_equal(a.eta0, b.eta0)
    np.testing.assert_array_equal(a.nu0, b.nu0)
    np.testing.assert_array_equal(a.eta0, big.eta0[:50])
    np.testing.assert_array_equal(a.position_error_m, big.position_error_m[:50])
    assert not np.any(a.position_error_m == other.position_error_m)
    with pytest.raises(ValueError):
        StartSampling((1.0, 0.5))


# ---------------------------------------------------------------------------- minimum time

def test_minimum_time_of_a_hand_computed_case():
    # point mass a = 1: 4 m rest to rest = 2 s accelerating to 2 m/s, 2 s braking
    assert minimum_time_s(4.0, 0.0, 1.0, 1.0) == pytest.approx(4.0)
    # rotation 2 rad at 0.5 rad/s^2: 2 sqrt(4) = 4 s, longer than 1 m at 1 m/s^2 (2 s)
    assert minimum_time_s(1.0, -2.0, 1.0, 0.5) == pytest.approx(4.0)
    np.testing.assert_allclose(minimum_time_s(np.array([0.0, 1.0, 9.0]), 0.0, 4.0, 1.0),
                               [0.0, 1.0, 3.0])
    # diagonal inertia: the box corner gives hypot(2/10, 2/20) planar, 0.5/2 yaw
    a_xy, a_psi = max_accelerations(np.diag([10.0, 20.0, 2.0]), [2.0, 2.0, 0.5])
    assert a_xy == pytest.approx(math.hypot(0.2, 0.1)) and a_psi == pytest.approx(0.25)
    # CyberShip II (m11 = 25.8, the sway-yaw block couples the yaw moment into sway):
    # |X|/m11 = 0.077519; max |i22 Y + i23 N| = 2 * 0.029971 + 1.5 * 0.011888 = 0.077774
    a_xy, a_psi = max_accelerations(CyberShip2(parameter_set("B_completed")).M,
                                    [2.0, 2.0, 1.5])
    assert a_xy == pytest.approx(math.hypot(2 / 25.8, 0.077774), rel=1e-4)
    assert a_psi == pytest.approx(2 * 0.011888 + 1.5 * 0.367035, rel=1e-4)
    with pytest.raises(ValueError):
        max_accelerations(np.eye(3), [2.0, 0.0, 1.0])


# ------------------------------------------------------------------------------- summaries

def test_time_summary_counts_censored_and_excludes_diverged():
    t = np.array([1.0, 2.0, np.inf, 4.0, np.nan, 3.0])
    d0 = np.array([0.1, 1.0, 50.0, 3.0, 80.0, 2.0])
    div = np.array([np.nan, np.nan, np.nan, np.nan, 0.02, np.nan])
    s = summarize_times(t, d0, div, 40.0, limit_s=2.5)
    assert (s.runs, s.settled, s.censored, s.diverged) == (6, 4, 1, 1)
    assert s.median_s == 3.0 and s.worst_s == math.inf and s.worst_settled_s == 4.0
    assert s.above == 3  # 3.0, 4.0 and the censored run (the horizon exceeds the limit)
    assert s.diverged_at_s == (0.02, 0.02, 0.02) and s.diverged_min_error_m == 80.0
    assert s.settled_max_error_m == 3.0 and s.text(s.worst_s) == "> 40 s"
    short = summarize_times(t, d0, div, 2.0, limit_s=2.5)
    assert short.above == 2 and short.undetermined == 1
    b, n = slope_per_decade(np.array([5.0, 7.0, 9.0, np.inf]), np.array([1.0, 10.0, 100.0,
                                                                           1000.0]))
    assert n == 3 and b == pytest.approx(2.0)


def _summaries(times, d0=None, diverged=None, horizon=40.0):
    times = np.asarray(times, dtype=float)
    d0 = np.logspace(-2, 2, times.size) if d0 is None else np.asarray(d0)
    div = np.full(times.size, np.nan) if diverged is None else np.asarray(diverged)
    return summarize_times(times, d0, div, horizon, BOUND)


def test_fixed_time_verdict_on_synthetic_results():
    ok = _summaries([2.0, 5.0, 9.0, 12.0])
    v = fixed_time_verdict("rbf_ftfosmc", ok, ok, BOUND)
    assert v.status == SUPPORTED and "within 12.00 s" in v.reason and "0.76" in v.reason
    div = _summaries([2.0, 5.0, 9.0, np.nan], diverged=[np.nan, np.nan, np.nan, 0.011])
    v = fixed_time_verdict("rbf_ftfosmc", div, div, BOUND)
    assert v.status == PARTLY and "1 of 4 starts diverged" in v.reason
    assert "initial error >= 100 m" in v.reason and "t = 0.011" in v.reason
    late = _summaries([2.0, 5.0, 17.5, 12.0])
    v = fixed_time_verdict("rbf_ftfosmc", late, late, BOUND)
    assert v.status == NOT_SUPPORTED and "worst 17.50 s" in v.reason and v.reason.startswith("1 of")
    heading = _summaries([2.0, np.inf, np.inf, 12.0])
    pos = _summaries([2.0, 3.0, 4.0, 5.0])
    v = fixed_time_verdict("ftfosmc", heading, pos, BOUND)
    assert v.status == NOT_SUPPORTED and "> 40 s" in v.reason and "heading" in v.reason
    short = _summaries([1.0, np.inf], horizon=3.0)
    assert fixed_time_verdict("ftfosmc", short, short, BOUND).status == NOT_TESTABLE
    assert v.markdown().startswith("- **fixed-time (ftfosmc)")


def test_reaching_verdict_counts_runs_within_the_eq_27_bound():
    def reach(times, horizon=40.0):
        t = np.asarray(times, dtype=float)
        return summarize_times(t, np.ones(t.size), np.full(t.size, np.nan), horizon, 2.86)

    assert reaching_verdict("rbf_ftfosmc", reach([0.0, 1.0, 2.5]), 2.86, 0.05).status == \
        SUPPORTED
    v = reaching_verdict("rbf_ftfosmc", reach([0.0, 1.0, 9.0, np.inf]), 2.86, 0.05)
    assert v.status == NOT_SUPPORTED and v.reason.startswith("2 of 4")
    assert "worst > 40 s" in v.reason and "|s| into 0.05" in v.claim
    assert reaching_verdict("x", reach([0.0, 1.0, 9.0]), 2.86, 0.05).status == PARTLY
    assert reaching_verdict("x", reach([0.0, np.inf], 2.0), 2.86, 0.05).status == NOT_TESTABLE


def test_scaling_saturation_and_sweep_verdicts():
    decades = {k: [] for k in ("rbf_ftfosmc", "afntsmc", "nftsmc")}
    grow = {"rbf_ftfosmc": (0.5, 100), "afntsmc": (3.0, 100), "nftsmc": (2.0, 100)}
    assert scaling_verdict(grow, decades).status == SUPPORTED
    assert "afntsmc: +3.00 s/decade" in scaling_verdict(grow, decades).reason
    some = {**grow, "nftsmc": (0.1, 100)}
    assert scaling_verdict(some, decades).status == PARTLY
    none = {**grow, "afntsmc": (0.2, 100), "nftsmc": (0.1, 100)}
    assert scaling_verdict(none, decades).status == NOT_SUPPORTED

    fine = {"afntsmc": _summaries([3.0, 4.0])}
    slow = {"afntsmc": _summaries([3.0, 40.0]), "rbf_ftfosmc": _summaries([np.inf, 2.0])}
    ratio = {"afntsmc": np.array([2.0, 4.0, np.inf])}
    v = saturation_verdict("saturated", fine, fine, ratio, BOUND, 6.9)
    assert v.status == SUPPORTED and "1.50 km" not in v.reason and "2.00–4.00" in v.reason
    v = saturation_verdict("saturated", slow, slow, ratio, BOUND, 6.9)
    assert v.status == NOT_SUPPORTED and "from 6.9 m on" in v.reason
    assert "rbf_ftfosmc: 1 of 2 not settled within 40 s" in v.reason

    rows = [{"name": "nominal", "bound_s": 15.86, "worst_s": 9.0, "diverged": 2},
            {"name": "alpha_s x3.16", "bound_s": 9.99, "worst_s": 11.0, "diverged": 0}]
    v = sweep_verdict(rows)
    assert v.status == PARTLY and "valid at 1 of 2" in v.reason and "0.57" in v.reason
    assert "alpha_s x3.16 (worst 11.00 s > 9.99 s)" in v.reason and "2 diverged" in v.reason
    assert sweep_verdict(rows[:1]).status == SUPPORTED
    assert sweep_verdict(rows[1:]).status == NOT_SUPPORTED
    open_ = [{"name": "x", "bound_s": 15.86, "worst_s": math.inf, "horizon_s": 3.0}]
    assert sweep_verdict(open_).status == NOT_TESTABLE


# ---------------------------------------------------------------------- measured times

def _tiny_spec(starts: int, chunk: int, horizon: float, exact: bool = True):
    import dataclasses

    spec = load_fixed_time_study(STUDY)
    paper = dataclasses.replace(spec.primary, starts=starts, horizon_s=horizon,
                                controllers={"rbf_ftfosmc":
                                             spec.primary.controllers["rbf_ftfosmc"]})
    return dataclasses.replace(spec, variants=(paper,), sweep=(), chunk=chunk, exact=exact)


def test_unit_times_are_those_of_the_metrics_on_the_logged_runs():
    spec = _tiny_spec(2, 2, 2.5)
    (unit,) = plan_units(spec)
    res = run_unit(unit)
    rec = LogRecorder(int(round(unit.horizon_s / unit.control_period_s)) + 1, (2, 3))
    simulate_batch(unit.controller, parameter_set(unit.plant), unit.step_s,
                   unit.disturbance_scale, unit.eta0, unit.nu0, unit.reference,
                   unit.horizon_s, unit.control_period_s, [rec], exact=unit.exact)
    settled_any = False
    for i in range(2):
        log = rec.log("v", vessel=i)
        e = log.error
        pos = settling_time(log.t, np.hypot(e[:, 0], e[:, 1]), spec.bands.position_m)
        hdg = settling_time(log.t, e[:, 2], spec.bands.heading_rad)
        reach = settling_time(log.t, np.abs(log.surface).max(axis=1), spec.bands.surface)
        for got, want in ((res.settling_position_s[i], pos), (res.settling_heading_s[i], hdg),
                          (res.reaching_s[i], reach)):
            assert got == (math.inf if want is None else want)
            settled_any |= want is not None
        assert res.settling_s[i] == max(res.settling_position_s[i], res.settling_heading_s[i])
    assert settled_any  # the comparison saw a finite time
    assert np.isnan(res.diverged_at_s).all()


def test_actuated_unit_times_are_those_of_the_metrics_on_its_logged_runs():
    """An actuated unit runs each start alone through the allocator and the actuator model;
    its times are metrics.settling_time of that run's log."""
    import dataclasses

    from usv_control.analysis.actuated import capability, simulate_actuated
    from usv_sim.actuators import CS2_ACTUATORS

    spec = load_fixed_time_study(STUDY)
    calm = next(v for v in spec.variants if v.name == "actuators_calm")
    assert calm.actuated and calm.control_period_s == pytest.approx(0.01)
    np.testing.assert_allclose(calm.limits, capability(CS2_ACTUATORS), rtol=1e-12)
    assert calm.limits[2] == pytest.approx(0.81, abs=0.01)  # docs/actuators.md#capability
    config = calm.controllers["afntsmc"]
    # the lab vessel's working settings (controller_file: lab_vessel.yaml), not the study's
    lab = load_scenario(STUDY.parent / "lab_vessel.yaml").controller("afntsmc")
    assert config == lab and config.common.auxiliary_system
    assert config.common.auxiliary_frequency != load_scenario(STUDY).controller(
        "afntsmc").common.auxiliary_frequency
    assert tuple(config.common.saturation) == (12.0, 3.0, 2.0)
    tiny = dataclasses.replace(calm, starts=3, horizon_s=22.0, chunk=2,
                               controllers={"afntsmc": config})
    spec = dataclasses.replace(spec, variants=(spec.primary, tiny), sweep=())
    plan = [u for u in plan_units(spec) if u.group == "actuators_calm"]
    units = [u for u in plan if not u.minimum_time]
    assert [(u.first, u.size, u.actuated) for u in units] == [(0, 2, True), (2, 1, True)]
    # and the same starts once more, for their time-optimal minimum times, after every run
    minimum = [u for u in plan if u.minimum_time]
    assert [(u.first, u.size, u.kind) for u in minimum] == [(0, 2, "minimum_time"),
                                                           (2, 1, "minimum_time")]
    assert min(u.index for u in minimum) > max(u.index for u in plan_units(spec)
                                                if not u.minimum_time)
    assert units[0].control_period_s == pytest.approx(0.01)
    # AFNTSMC from start 2's pose (0.137 m, 0.458 rad) at rest settles within the 22 s
    unit = dataclasses.replace(units[1], nu0=np.zeros((1, 3)))
    res = run_unit(unit)
    log, _, info = simulate_actuated(config, unit.plant, unit.step_s, 0.0, unit.eta0[0],
                                     unit.nu0[0], unit.reference, unit.horizon_s, 0.01,
                                     unit.actuators, unit.allocator)
    assert info["diverged_at_s"] is None and len(log.t) == 2201
    e = log.error
    pos = settling_time(log.t, np.hypot(e[:, 0], e[:, 1]), spec.bands.position_m)
    hdg = settling_time(log.t, e[:, 2], spec.bands.heading_rad)
    reach = settling_time(log.t, np.abs(log.surface).max(axis=1), spec.bands.surface)
    for got, want in ((res.settling_position_s[0], pos), (res.settling_heading_s[0], hdg),
                      (res.reaching_s[0], reach)):
        assert got == (math.inf if want is None else want)
    assert 1.0 < res.settling_s[0] < 22.0  # a finite time was compared
    assert res.settling_s[0] == max(pos, hdg) and np.isnan(res.diverged_at_s).all()


def test_results_depend_on_neither_chunking_nor_executor():
    one = _tiny_spec(3, 3, 0.6)
    three = _tiny_spec(3, 1, 0.6)
    units_one, units_three = plan_units(one), plan_units(three)
    assert [u.first for u in units_three] == [0, 1, 2]
    np.testing.assert_array_equal(np.concatenate([u.eta0 for u in units_three]),
                                  units_one[0].eta0)
    a = collect(one, units_one, InlineExecutor().run(run_unit, units_one))
    order = [2, 0, 1]
    seen = []
    b_results = InlineExecutor().run(run_unit, units_three, lambda i, r: seen.append(i), order)
    assert seen == order
    b = collect(three, units_three, b_results)
    ga, gb = a["paper"]["rbf_ftfosmc"], b["paper"]["rbf_ftfosmc"]
    for name in ("settling_s", "settling_position_s", "settling_heading_s", "reaching_s"):
        np.testing.assert_array_equal(getattr(ga, name), getattr(gb, name))
    np.testing.assert_array_equal(ga.starts.eta0, units_one[0].eta0)
    with pytest.raises(ValueError):
        collect(one, units_one, [UnitResult(5, 0, *(np.zeros(3),) * 5)])


def test_local_processes_gather_in_item_order():
    calls = []
    with LocalExecutor(2) as ex:
        out = ex.run(math.sqrt, [4.0, 9.0, 16.0, 25.0], lambda i, r: calls.append((i, r)),
                     order=[3, 1, 0, 2])
    assert out == [2.0, 3.0, 4.0, 5.0]
    assert sorted(calls) == [(0, 2.0), (1, 3.0), (2, 4.0), (3, 5.0)]


# -------------------------------------------------------------------------- study file

@pytest.mark.parametrize("old, new, message", [
    ("      paper:\n        starts: 1000\n", "      paper:\n        starts: 0\n",
     "usv_study.variants.paper.starts"),
    ("      saturated:\n        starts: 150\n", "      saturated:\n        starts: 150\n"
     "        colour: red\n", "variants.saturated.colour: unknown parameter"),
    ("        disturbance_scale: 3.0\n        controllers: [rbf_ftfosmc, afntsmc, nftsmc]",
     "        disturbance_scale: 3.0\n        controllers: [rbf_ftfosmc, smc]",
     "variants.disturbance_3.controllers: 'smc' is not one of"),
    ("    surface_band: 0.05", "    surface_band: -1.0", "usv_study.surface_band"),
    ("      gains: [alpha_r, beta_r, surface]", "      gains: [alpha_r, m9]",
     "usv_study.sweep.gains: 'm9' is not one of"),
    ("    controllers: [rbf_ftfosmc, ftfosmc, afntsmc, nftsmc]\n    position_error_m",
     "    controllers: [rbf_ftfosmc, pid]\n    position_error_m",
     "usv_study.controllers: 'pid' is not one of"),
    ("    position_error_m: [0.01, 100.0]", "    position_error_m: [10.0, 1.0]",
     "position_error_m: min 10 > max 1"),
    ("      saturated:\n        starts: 150\n", "      saturated:\n        starts: 150\n"
     "        anti_windup: freeze\n",
     "variants.saturated.anti_windup: only for a variant with actuators: true"),
    ("        control_rate_hz: 100.0\n        controller_file: lab_vessel.yaml\n"
     "        disturbance_scale: 0.0",
     "        control_rate_hz: 300.0\n        controller_file: lab_vessel.yaml\n"
     "        disturbance_scale: 0.0", "variants.actuators_calm.control_rate_hz: the period"),
    ("        controller_file: lab_vessel.yaml\n        disturbance_scale: 0.0",
     "        controller_file: lab_vessel.yaml\n        anti_windup: clamp\n"
     "        disturbance_scale: 0.0", "variants.actuators_calm.anti_windup"),
    ("        controller_file: ../vessel.yaml", "        controller_file: ../nowhere.yaml",
     "nowhere.yaml: scenario file not found"),
    ("      paper:\n        starts: 1000\n", "      paper:\n        starts: 1000\n"
     "        saturation: [2.0, 2.0, 1.5]\n", "must be unsaturated"),
])
def test_bad_study_files_fail_with_one_line(tmp_path, old, new, message):
    text = STUDY.read_text()
    assert text.count(old) == 1, old
    (tmp_path / "scenarios").mkdir()
    bad = tmp_path / "scenarios" / "bad.yaml"
    bad.write_text(text.replace(old, new))
    # the controller_file variants' files, at their places relative to the study file
    shutil.copy(STUDY.parent / "lab_vessel.yaml", tmp_path / "scenarios")
    shutil.copy(STUDY.parent.parent / "vessel.yaml", tmp_path)
    with pytest.raises(ParamError) as info:
        load_fixed_time_study(bad)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert str(bad) in str(info.value)


def test_the_study_file_resolves_the_paper_setting():
    spec = load_fixed_time_study(STUDY)
    assert spec.primary.name == "paper" and spec.primary.starts >= 1000
    assert set(spec.primary.controllers) == {"rbf_ftfosmc", "ftfosmc", "afntsmc", "nftsmc"}
    names = {v.name: v for v in spec.variants}
    assert names["saturated"].saturation == (2.0, 2.0, 1.5)
    assert names["saturated"].controllers["nftsmc"].common.saturation == (2.0, 2.0, 1.5)
    assert names["model_mismatch"].plant == "A"
    assert names["model_mismatch"].controllers["rbf_ftfosmc"].nominal_model == "B_completed"
    assert {names[n].disturbance_scale for n in ("disturbance_0", "disturbance_3")} == {0, 3}
    assert spec.bands == Bands(0.01, 0.01, 0.05)
    assert total_time_bound(spec.primary.controllers["rbf_ftfosmc"].ftfosmc)["total"] == \
        pytest.approx(15.856, abs=1e-3)
    points = {(p.gain, round(p.factor, 3)): p for p in spec.sweep}
    assert {("alpha_r", 0.316), ("surface", 3.162), ("", 1.0)} <= set(points)
    surface = points[("surface", 0.316)]
    assert surface.controller.ftfosmc.alpha_s == surface.controller.ftfosmc.beta_s == \
        pytest.approx(0.2 * 0.316, rel=1e-3)
    # each point runs longer than its bound; the nominal one reuses the primary's runs
    assert all(p.horizon_s >= 1.25 * p.bound_s["total"] for p in spec.sweep)
    assert spec.reuses_primary(points[("", 1.0)]) and not spec.reuses_primary(surface)
    assert set(names["disturbance_3"].controllers) == {"rbf_ftfosmc", "afntsmc", "nftsmc"}
    # the actuator variants: the same first starts, 100 Hz, the capability as their limits
    for name, scale in (("actuators_calm", 0.0), ("actuators", 1.0)):
        v = names[name]
        assert v.actuated and v.saturated and v.disturbance_scale == scale
        assert v.starts <= names["paper"].starts and 1 <= v.chunk <= 10
        assert v.control_period_s == pytest.approx(0.01) and v.horizon_s > BOUND
        assert v.limits == v.capability and v.limits[0] > 11.0 and v.limits[2] < 0.82
        assert v.allocator.error_weights == (1.0, 10.0, 1000.0)
    assert not names["saturated"].actuated and names["saturated"].limits == (2.0, 2.0, 1.5)
    assert names["actuators_calm"].starts >= 40
    quick = load_fixed_time_study(STUDY, quick=True)
    assert all(v.starts <= 5 and v.horizon_s <= 5.0 for v in quick.variants)
    units = plan_units(quick)
    actuated = [u for u in units if u.actuated]
    assert {u.group for u in actuated} == {"actuators_calm", "actuators"}
    assert max(u.size for u in actuated) < max(v.starts for v in quick.variants)  # >1 unit


def test_a_minimum_time_unit_solves_each_start():
    import dataclasses

    spec = load_fixed_time_study(STUDY, quick=True)
    unit = next(u for u in plan_units(spec) if u.minimum_time and u.group == "actuators_calm")
    assert unit.quick and unit.kind == "minimum_time"
    quick = run_unit(unit).minimum_time
    assert np.isnan(quick.time_s).all() and all(x.startswith("not solved") for x in quick.status)
    assert np.all(quick.box_s > 0.0)
    # the lab vessel's start (at rest, 0.141 m from x_r(0)) and one far beyond reach
    full = dataclasses.replace(unit, quick=False, eta0=np.array([[0.0, 0.0, 0.0],
                                                                [90.0, 0.0, 0.0]]),
                               nu0=np.zeros((2, 3)))
    res = run_unit(full)
    m = res.minimum_time
    assert res.size == 2 and np.isnan(res.settling_s).all()
    assert m.status[0] == "converged" and m.status[1].startswith("not solved")
    # docs/minimum_time.md: 3.62 s on 30 intervals; the study's 20 give a little more
    assert 3.0 < m.time_s[0] < 4.5 and m.time_s[0] > 2.0 * m.box_s[0]
    assert m.replay_in_band[0] and np.isnan(m.time_s[1])
    # at x1 the eq. 48 yaw moment (>= 1.49 N m over the first 31 s) exceeds the 0.81 N m
    # capability at every instant: no run holds its heading, nothing is solved
    disturbed = next(u for u in plan_units(spec) if u.minimum_time and u.group == "actuators")
    assert disturbed.disturbance_scale == 1.0
    held = run_unit(dataclasses.replace(disturbed, quick=False)).minimum_time
    assert all(x.startswith("not solved: the disturbance's yaw moment") for x in held.status)
    assert np.isnan(held.time_s).all()


def test_actuated_ratios_divide_by_the_time_optimal_minimum_time():
    """Synthetic times through collect, evaluate, starts_rows and the report: an actuated
    variant's ratio is its settling time over each start's time-optimal minimum time (where
    one converged), the capability-box ratio stays beside it."""
    from usv_control.analysis.fixed_time_report import evaluate, report_markdown, starts_rows

    spec = load_fixed_time_study(STUDY, quick=True)
    calm = next(v for v in spec.variants if v.name == "actuators_calm")
    assert calm.starts == 3
    units = plan_units(spec)
    settle = np.array([8.0, np.inf, 12.0])
    position = np.array([6.0, np.inf, 9.0])
    optimal = {0: 4.0, 1: np.nan, 2: 3.0}
    status = {0: "converged", 1: "not converged: Maximum_Iterations_Exceeded", 2: "converged"}
    results = []
    for u in units:
        idx = np.arange(u.first, u.first + u.size)
        nan = np.full(u.size, np.nan)
        if u.minimum_time:
            mt = MinimumTimes(np.array([optimal[i] for i in idx]), np.full(u.size, 1.0),
                              [status[i] for i in idx], np.ones(u.size, bool),
                              np.zeros((u.size, 4)), np.zeros(u.size))
            results.append(UnitResult(u.index, u.first, nan, nan, nan, nan, nan,
                                      minimum_time=mt))
        elif u.group == "actuators_calm":
            results.append(UnitResult(u.index, u.first, settle[idx], position[idx],
                                      settle[idx], settle[idx], nan))
        else:
            inf = np.full(u.size, np.inf)
            results.append(UnitResult(u.index, u.first, inf, inf, inf, inf, nan))
    groups = collect(spec, units, results)
    for kind in calm.controllers:
        g = groups["actuators_calm"][kind]
        assert isinstance(g, GroupResult) and g.minimum_time is not None
        np.testing.assert_array_equal(g.minimum_time.time_s, [4.0, np.nan, 3.0])
    assert groups["saturated"]["afntsmc"].minimum_time is None
    summary = evaluate(spec, groups)
    row = summary["groups"]["actuators_calm"]["afntsmc"]
    assert row["minimum_time_ratio"] == {"count": 2, "min": 2.0, "median": 3.0, "max": 4.0}
    a_xy, a_psi = max_accelerations(CyberShip2(parameter_set(calm.plant)).M, calm.limits)
    st = spec.starts(3)
    box = [minimum_time_s(max(st.position_error_m[i] - 0.01, 0.0),
                          max(abs(st.heading_error_rad[i]) - 0.01, 0.0), a_xy, a_psi)
           for i in (0, 2)]
    assert row["minimum_time_box_ratio"]["count"] == 2
    assert row["minimum_time_box_ratio"]["min"] == pytest.approx(
        min(6.0 / box[0], 9.0 / box[1]), rel=1e-12)
    m = summary["saturation"]["actuators_calm"]["minimum_time"]
    assert (m["starts"], m["converged"], m["not_converged"], m["not_solved"]) == (3, 2, 1, 0)
    assert m["median_s"] == pytest.approx(3.5) and m["over_box"]["median"] == pytest.approx(3.5)
    rows = [r for r in starts_rows(spec, groups) if r[0] == "actuators_calm"]
    assert [r[14] for r in rows[:3]] == [4.0, pytest.approx(np.nan, nan_ok=True), 3.0]
    assert [r[16] for r in rows[:3]] == [status[0], status[1], status[2]]
    report = report_markdown(summary)
    assert "converged for 2 of 3 starts, 1 did not converge" in report
    assert "settling / time-optimal minimum time" in report
    assert "capability-box lower bound" in report
    verdict = next(v for v in summary["verdicts_markdown"]
                   if "real actuators (actuators_calm)" in v)
    assert "settling/time-optimal minimum time 2.00–4.00" in verdict


# -------------------------------------------------------------------------- end to end

def _study(out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "usv_control.apps.cli", "study", "fixed-time",
                           str(STUDY), "--quick", "--out", str(out), *extra],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)


@pytest.fixture(scope="module")
def quick_local(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("quick_local")
    proc = _study(out)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (out / "stderr.txt").write_text(proc.stderr)
    (out / "stdout.txt").write_text(proc.stdout)
    return out


def test_quick_study_end_to_end(quick_local):
    out = quick_local
    for name in ("report.md", "results.json", "starts.csv", "run.json",
                 "settling_vs_error.png", "reaching_vs_error.png", "sweep.png",
                 "histograms.png", "saturation_ratio_saturated.png",
                 "settling_vs_error_actuators_calm.png", "saturation_ratio_actuators.png"):
        assert (out / name).stat().st_size > 200, name
    stderr = (out / "stderr.txt").read_text()
    units = json.loads((out / "run.json").read_text())["units"]
    assert f"[{units}/{units}]" in stderr and "ETA" in stderr
    assert "local processes x" in stderr
    report = (out / "report.md").read_text()
    verdicts = [VERDICT.match(line) for line in report.splitlines() if line.startswith("- **")]
    assert len(verdicts) >= 5 and all(verdicts)
    claims = " ".join(m.group(1) for m in verdicts)
    assert "fixed-time (rbf_ftfosmc)" in claims and "saturation" in claims
    assert "baselines" in claims and "gain sweep" in claims
    assert "fixed-time under the real actuators (actuators_calm)" in claims
    assert "fixed-time under the real actuators (actuators)" in claims
    # the printed verdicts are the report's
    assert [m.group(0) for m in verdicts] == (out / "stdout.txt").read_text().splitlines()
    m = re.search(r"Eq\. 24 bound \(Table 3 gains\): ([\d.]+) s = ([\d.]+) s reaching "
                  r"\(eq\. 27\) \+ ([\d.]+) s sliding", report)
    total, reach, slide = map(float, m.groups())
    assert total == pytest.approx(15.86) and reach + slide == pytest.approx(total, abs=0.011)
    # table rows: counts add up and agree with the per-run table
    with open(out / "starts.csv") as fh:
        rows = list(csv.DictReader(fh))
    table = [line.split("|")[1:-1] for line in report.splitlines()
             if re.match(r"^\| \w+ \| (rbf_ftfosmc|ftfosmc|afntsmc|nftsmc) \| \d", line)]
    summary = json.loads((out / "results.json").read_text())
    assert len(table) == sum(len(v["controllers"]) for v in summary["study"]["variants"])
    for cells in table:
        group, kind, runs, settled, censored = (c.strip() for c in cells[:5])
        diverged = int(cells[5].split()[0])
        mine = [r for r in rows if r["group"] == group and r["controller"] == kind]
        assert int(runs) == len(mine) == int(settled) + int(censored) + diverged
        assert int(censored) == sum(r["status"] == "censored" for r in mine)
        for cell in cells[6:9]:  # median, p90, worst: a number of seconds or "> horizon"
            assert re.fullmatch(r"(\d+\.\d\d s|> [\d.]+ s|–)", cell.strip()), cell
    assert len(rows) == summary["study"]["runs"]
    # the actuator variants: every start of the quick plan, minimum time from the capability
    sat = summary["saturation"]["actuators"]
    assert sat["actuated"] and sat["limits"][2] == pytest.approx(0.81, abs=0.01)
    assert sat["disturbance_mean_yaw_n_m"] > sat["limits"][2]
    assert summary["saturation"]["actuators_calm"]["disturbance_mean_yaw_n_m"] == 0.0
    quick = load_fixed_time_study(STUDY, quick=True)
    calm = next(v for v in quick.variants if v.name == "actuators_calm")
    a_xy, a_psi = max_accelerations(CyberShip2(parameter_set(calm.plant)).M, calm.limits)
    assert summary["saturation"]["actuators_calm"]["a_xy_m_s2"] == pytest.approx(a_xy)
    mine = [r for r in rows if r["group"] == "actuators_calm"]
    assert len(mine) == calm.starts * len(calm.controllers)
    for r in mine:
        want = minimum_time_s(max(float(r["position_error_m"]) - 0.01, 0.0),
                              max(abs(float(r["heading_error_rad"])) - 0.01, 0.0), a_xy, a_psi)
        assert float(r["minimum_time_box_s"]) == pytest.approx(float(want), rel=1e-12)
        # the time-optimal minimum time: known exactly where IPOPT converged
        status = r["minimum_time_status"]
        assert status == "converged" or status.startswith(("not converged", "not solved"))
        assert math.isfinite(float(r["minimum_time_s"])) == (status == "converged")
    # both controllers divide by the same per-start minimum times
    by_start = {}
    for r in mine:
        by_start.setdefault(r["start"], set()).add((r["minimum_time_s"], r["minimum_time_status"]))
    assert all(len(v) == 1 for v in by_start.values())
    assert "Time-optimal minimum time per start" in report
    # the other saturated variants keep the box bound as their minimum time
    for r in rows:
        if r["group"] == "saturated":
            assert r["minimum_time_s"] == r["minimum_time_box_s"]
            assert r["minimum_time_status"] == "saturation box"
    assert "time-optimal manoeuvres" in stderr
    assert "thrust allocator and CyberShip II actuator model, 100 Hz control" in report
    for r in rows:
        for key in ("position_error_m", "settling_s", "reaching_s", "diverged_at_s"):
            float(r[key])
        assert (r["status"] == "censored") == math.isinf(float(r["settling_s"]))
        assert 0.01 <= float(r["position_error_m"]) <= 100.0


def test_quick_study_on_a_dask_local_cluster_gives_the_local_numbers(quick_local, tmp_path):
    distributed = pytest.importorskip("distributed")
    # one worker thread in this process, reached over TCP on the loopback by the command line
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp://", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        proc = _study(tmp_path, "--scheduler", cluster.scheduler_address)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "dask tcp://127.0.0.1" in proc.stderr
    assert (tmp_path / "starts.csv").read_text() == (quick_local / "starts.csv").read_text()
    assert json.loads((tmp_path / "results.json").read_text()) == \
        json.loads((quick_local / "results.json").read_text())
    assert proc.stdout == (quick_local / "stdout.txt").read_text()


def test_unreachable_scheduler_fails_in_one_line(tmp_path):
    pytest.importorskip("distributed")
    # (the connect timeout shortened from its 10 s: the refusal is tested, not the wait)
    proc = subprocess.run([sys.executable, "-m", "usv_control.apps.cli", "study", "fixed-time",
                           str(STUDY), "--quick", "--out", str(tmp_path), "--scheduler",
                           "tcp://127.0.0.1:9", "--connect-timeout", "1"], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines()[-1].startswith("usv: error: cannot reach the Dask")
