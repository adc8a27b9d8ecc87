"""The lab-vessel scenario end to end, shortened: allocator, actuator model, anti-windup."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from usv_control.apps.experiment import plan_runs, run_experiment, simulate_run
from usv_control.config.scenario import load_scenario

SCENARIO = Path(__file__).resolve().parents[1] / "config" / "scenarios" / "lab_vessel.yaml"


def _short(tmp_path: Path, seconds: float, controllers: list[str]) -> Path:
    doc = yaml.safe_load(SCENARIO.read_text())
    exp = doc["usv_experiment"]["ros__parameters"]
    exp.update(duration_s=seconds, steady_window_s=1.0, controllers=controllers,
               anti_windup=["none", "freeze"])
    path = tmp_path / "lab_short.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _capability_by_slsqp() -> np.ndarray:
    """Largest |X|, |Y|, |N| met alone at rest, by a second method: SLSQP on the force model.

    Per axis and sign, maximise that component of ``CyberShip2Actuators.wrench`` over the
    actuator box with the other two components held at zero, from 10 seeded starts (the
    problem is not convex; 6, 10 and 30 starts give the same optimum here); the project computes
    it by bisection on the allocator's feasibility instead.
    """
    from scipy.optimize import minimize

    from usv_sim.actuators import CS2_ACTUATORS, CyberShip2Actuators

    model = CyberShip2Actuators()
    lo, hi = np.asarray(CS2_ACTUATORS.lower), np.asarray(CS2_ACTUATORS.upper)
    rng = np.random.default_rng(0)
    best = np.zeros(3)
    for i in range(3):
        others = [j for j in range(3) if j != i]
        cons = [{"type": "eq", "fun": lambda x, j=j: model.wrench(x, 0.0)[j]} for j in others]
        for sign in (1.0, -1.0):
            for _ in range(10):
                r = minimize(lambda x, i=i, sign=sign: -sign * model.wrench(x, 0.0)[i],
                             lo + rng.random(5) * (hi - lo), method="SLSQP",
                             bounds=list(zip(lo, hi)), constraints=cons,
                             options={"maxiter": 500, "ftol": 1e-12})
                if r.success and np.abs(model.wrench(r.x, 0.0)[others]).max() < 1e-7:
                    best[i] = max(best[i], -r.fun)
    return best


def test_lab_vessel_scenario_plans_every_controller_and_mode():
    runs = plan_runs(load_scenario(SCENARIO))
    assert len(runs) == 12
    assert all(r.actuators is not None and r.allocator is not None for r in runs)
    assert {r.controller.common.anti_windup.value for r in runs} == {
        "none", "freeze", "back_calculation"}


def test_short_lab_vessel_run_end_to_end(tmp_path):
    sc = load_scenario(_short(tmp_path, 3.0, ["rbf_ftfosmc", "nftsmc"]))
    out = tmp_path / "out"
    result = run_experiment(sc, out, progress=None, plots=True)
    names = ["rbf_ftfosmc", "rbf_ftfosmc+freeze", "nftsmc", "nftsmc+freeze"]
    assert [k for k in result if k in names] == names
    # the capability the report states (docs table: 11.34 N, 1.37 N, 0.81 N m), against a
    # second method; the project's bisection stops at 1e-4 relative, below the optimum
    cap = np.asarray(result["rbf_ftfosmc"]["actuator_capability"])
    best = _capability_by_slsqp()
    assert np.all(cap <= best * (1 + 1e-6)) and np.all(cap >= best * (1 - 3e-4)), (cap, best)
    for name in names:
        a = result[name]["actuators"]
        assert len(a["peak"]) == 5 and all(0.0 <= f <= 1.0 + 1e-12 for f in a["peak_fraction"])
        assert 0.0 <= a["saturated_time_s"] <= 3.0
        assert result[name]["minimum_time_s"] > 0.0
        # the time-optimal manoeuvre (docs/minimum_time.md), or the box bound it falls back
        # to; the capability box (rest to rest, bang-bang: 2 sqrt(d / a) at the box's
        # largest accelerations) stays beside it as a lower bound
        m = result[name]
        assert m["minimum_time_source"] in ("time-optimal", "capability box")
        assert m["minimum_time_box_s"] == pytest.approx(1.13, abs=0.01)
        if m["minimum_time_source"] == "capability box":
            assert m["minimum_time_s"] == m["minimum_time_box_s"]
        else:
            assert m["minimum_time_s"] > m["minimum_time_box_s"]
    # the paper's disturbance exceeds the yaw capability: the yaw request is not met at once
    assert result["rbf_ftfosmc"]["actuators"]["saturated_time_axes_s"][2] > 1.0
    report = (out / "report.md").read_text()
    assert "## Real actuators" in report and "rbf_ftfosmc+freeze" in report
    assert "ratio to capability-box lower bound" in report and "Minimum time of the start" in report
    assert (out / "actuators_rbf_ftfosmc.png").stat().st_size > 0
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "lab_short"


def test_actuated_run_respects_limits_and_feeds_back(tmp_path):
    sc = load_scenario(_short(tmp_path, 1.0, ["rbf_ftfosmc"]))
    run = plan_runs(sc)[1]  # rbf_ftfosmc+freeze
    from usv_control.apps.experiment import reference_for

    log, trace = simulate_run(run, reference_for(sc), 1.0, 0.01, progress=None)
    assert len(log) == 101 and trace.commands.shape == (101, 5)
    lo, hi = np.asarray(run.actuators.lower), np.asarray(run.actuators.upper)
    assert np.all(trace.commands >= lo - 1e-12) and np.all(trace.commands <= hi + 1e-12)
    assert np.all(trace.actuators >= lo - 1e-12) and np.all(trace.actuators <= hi + 1e-12)
    assert np.array_equal(log.tau, trace.requested)
    assert not trace.feasible.all()
    # the reported energy, by hand: each achieved wrench held over its step, the last not
    from usv_control.analysis.actuated import actuator_metrics

    m = actuator_metrics(trace, run.actuators)
    by_hand = sum(float(trace.achieved[k] @ trace.achieved[k]) * (trace.t[k + 1] - trace.t[k])
                  for k in range(len(trace.t) - 1))
    assert m["achieved_energy"] == pytest.approx(by_hand, rel=1e-12) and by_hand > 0.1
    assert m["saturated_time_s"] == pytest.approx(
        0.01 * np.count_nonzero(~trace.feasible[:-1]), abs=1e-12)
