"""The batch axis: N vessels stepped together give, per vessel, the numbers of N single runs.

Every run of the paper scenario (controllers and ablations) is simulated for a short horizon as
single runs (the offline experiment's path, ``(3,)`` vectors) and as batches of four vessels
(``(4, 3)`` arrays through the same controller and plant code), from identical and from
different starts; every logged series must agree to 1e-9. A diverging or non-finite vessel is
marked at its time and frozen, and must not change a single bit of the other rows.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from usv_control.analysis.batch import LogRecorder, run_batch, simulate_batch
from usv_control.analysis.runlog import RunLog
from usv_control.apps.experiment import plan_runs, reference_for
from usv_control.config.scenario import load_scenario
from usv_control.control import elementwise
from usv_control.control.controllers import controller_config, make_controller
from usv_control.control.smc import PatchedPower
from usv_sim.cybership2 import CyberShip2
from usv_sim.disturbance import PaperDisturbance
from usv_sim.parameters import parameter_set
from usv_sim.simulation import VesselSimulation

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = load_scenario(ROOT / "config" / "scenarios" / "paper.yaml")
RUNS = {run.name: run for run in plan_runs(SCENARIO)}
REFERENCE = reference_for(SCENARIO)
DT = 1.0 / SCENARIO.controller_node.rate_hz
HORIZON = 1.0  # s: long enough for the fractional operators to fold their windows 7 times
SERIES = ("eta", "nu", "tau", "error", "surface", "f_hat", "f_u", "delta", "x_r")
STARTS = (  # (eta0, nu0): the paper's start and three others (metres, radians, m/s, rad/s)
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    ((0.6, -0.4, 0.3), (0.1, 0.0, 0.0)),
    ((-1.2, 0.9, -0.8), (0.0, -0.1, 0.05)),
    ((2.5, 1.5, 2.0), (0.3, 0.1, -0.1)),
)


def _single(name: str, eta0, nu0, horizon: float = HORIZON) -> RunLog:
    run = RUNS[name]
    sim = run.simulator
    rec = LogRecorder(int(round(horizon / DT)) + 1)
    simulate_batch(run.controller, parameter_set(sim.parameter_set), sim.step_s,
                   sim.disturbance_scale, np.array(eta0, float), np.array(nu0, float),
                   REFERENCE, horizon, DT, [rec])
    return rec.log(name)


def _batch(name: str, eta0: np.ndarray, nu0: np.ndarray, horizon: float = HORIZON,
           recorders=()) -> tuple[list[RunLog], np.ndarray]:
    run = RUNS[name]
    sim = run.simulator
    n = eta0.shape[0]
    rec = LogRecorder(int(round(horizon / DT)) + 1, (n, 3))
    res = simulate_batch(run.controller, parameter_set(sim.parameter_set), sim.step_s,
                         sim.disturbance_scale, eta0, nu0, REFERENCE, horizon, DT,
                         [rec, *recorders])
    return [rec.log(name, vessel=i, diverged_at_s=res.diverged_at_s[i]) for i in range(n)], \
        res.diverged_at_s


def _max_diff(a: RunLog, b: RunLog) -> float:
    assert a.t.shape == b.t.shape
    worst = 0.0
    for key in SERIES:
        x, y = getattr(a, key), getattr(b, key)
        assert np.array_equal(np.isnan(x), np.isnan(y)), key
        finite = ~np.isnan(x)
        if finite.any():
            worst = max(worst, float(np.abs(x[finite] - y[finite]).max()))
    return worst


@pytest.fixture(params=["scalar", "vector"])
def kernel_mode(request, monkeypatch):
    """Element-wise kernels on Python floats (small batches) or forced onto arrays."""
    if request.param == "vector":
        monkeypatch.setattr(elementwise, "SCALAR_MAX", 0)
    return request.param


@pytest.mark.parametrize("name", list(RUNS))
def test_batch_of_four_matches_four_single_runs(name, kernel_mode):
    singles = [_single(name, eta0, nu0) for eta0, nu0 in STARTS]
    assert singles[0].t.shape == (int(round(HORIZON / DT)) + 1,)
    # different starts, one per vessel
    eta0 = np.array([s[0] for s in STARTS], float)
    nu0 = np.array([s[1] for s in STARTS], float)
    logs, diverged = _batch(name, eta0, nu0)
    # equal lengths included: a vessel that diverges (reading R2 from the fourth start) stops
    # its log at the same step as its single run does
    diffs = [_max_diff(log, single) for log, single in zip(logs, singles)]
    assert max(diffs) == 0.0, diffs  # required: <= 1e-9; the batch is bit for bit
    assert np.isnan(diverged[:3]).all()
    # the starts really differ: the batch is not four copies of one vessel
    assert np.abs(logs[2].eta[:100] - logs[0].eta[:100]).max() > 0.5
    # four identical starts (the paper's)
    logs, _ = _batch(name, np.tile(eta0[0], (4, 1)), np.tile(nu0[0], (4, 1)))
    diffs = [_max_diff(log, singles[0]) for log in logs]
    assert max(diffs) == 0.0, diffs  # required: <= 1e-9; the batch is bit for bit


@pytest.mark.parametrize("name", ["rbf_ftfosmc", "afntsmc", "full_memory"])
def test_fast_batch_agrees_in_the_states(name, monkeypatch):
    """``exact=False``: numpy's power, one product for all vessels; last-bit differences."""
    monkeypatch.setattr(elementwise, "SCALAR_MAX", 0)
    singles = [_single(name, eta0, nu0) for eta0, nu0 in STARTS]
    run = RUNS[name]
    sim = run.simulator
    rec = LogRecorder(int(round(HORIZON / DT)) + 1, (4, 3))
    res = simulate_batch(run.controller, parameter_set(sim.parameter_set), sim.step_s,
                         sim.disturbance_scale, np.array([s[0] for s in STARTS], float),
                         np.array([s[1] for s in STARTS], float), REFERENCE, HORIZON, DT,
                         [rec], exact=False)
    for i, single in enumerate(singles):
        log = rec.log(name, vessel=i, diverged_at_s=res.diverged_at_s[i])
        assert log.t.shape == single.t.shape
        # docs/batch.md: states to ~1e-14 and tau to ~1e-9 over a second (measured 5.1e-14
        # and 1.7e-9 at most); the bounds leave 20-60x for other processors' kernels
        for key in ("eta", "nu", "error", "surface", "f_hat"):
            a, b = getattr(log, key), getattr(single, key)
            assert np.allclose(a, b, rtol=0.0, atol=1e-12, equal_nan=True), key
        # the command is ill-conditioned near the surface: a looser bound
        assert np.abs(log.tau - single.tau).max() <= 1e-7


def test_batch_of_one_is_the_single_run():
    single = _single("rbf_ftfosmc", *STARTS[1])
    (log,), _ = _batch("rbf_ftfosmc", np.array([STARTS[1][0]]), np.array([STARTS[1][1]]))
    assert _max_diff(log, single) == 0.0


class _Inject:
    """Recorder that poisons vessel ``row``'s pose with NaN at control step ``k``."""

    def __init__(self, row: int, k: int, vessels: list) -> None:
        self.row, self.k, self.vessels = row, k, vessels

    def __call__(self, step) -> None:
        if step.k == self.k and self.vessels:
            self.vessels[0].eta[self.row] = np.nan


@pytest.mark.parametrize("name", ["rbf_ftfosmc", "afntsmc", "model_comp"])
def test_nan_vessel_is_frozen_and_poisons_no_other_row(name, kernel_mode):
    run = RUNS[name]
    sim = run.simulator
    eta0 = np.array([s[0] for s in STARTS], float)
    nu0 = np.array([s[1] for s in STARTS], float)
    steps = 1000
    results = {}
    for poisoned in (False, True):
        vessels = VesselSimulation(parameter_set(sim.parameter_set), sim.step_s,
                                   sim.disturbance_scale, eta0, nu0)
        controller = make_controller(run.controller, DT, batch=4)
        rec = LogRecorder(steps + 1, (4, 3))
        inject = _Inject(2, 400, [vessels] if poisoned else [])
        res = run_batch(controller, vessels, REFERENCE, steps * DT, DT, [inject, rec])
        results[poisoned] = (rec, res)
    (clean, clean_res), (bad, bad_res) = results[False], results[True]
    assert np.isnan(clean_res.diverged_at_s).all()
    # vessel 2 diverged at the step whose integration carried the NaN, t = 0.4 s
    assert bad_res.diverged_at_s[2] == pytest.approx(0.4)
    assert np.isnan(bad_res.diverged_at_s[[0, 1, 3]]).all()
    assert bad_res.steps == steps  # the batch went on to the end
    # the other rows are bit for bit those of the clean batch, in every series
    for key in SERIES:
        a, b = clean._series[key], bad._series[key]
        assert np.array_equal(a[:, [0, 1, 3]], b[:, [0, 1, 3]], equal_nan=True), key
    # the poisoned vessel is frozen (held, zero command) after its divergence
    log = bad.log(name, vessel=2, diverged_at_s=bad_res.diverged_at_s[2])
    assert log.t[-1] == pytest.approx(0.4)
    assert np.array_equal(bad._series["tau"][401:, 2], np.zeros((steps - 400, 3)))
    held = bad._series["nu"][401:, 2]
    assert np.isfinite(held).all() and (held == clean._series["nu"][400, 2]).all()


def test_non_finite_start_and_runaway_vessel_are_marked_at_their_times():
    name = "nftsmc"
    eta0 = np.array([STARTS[0][0], (np.nan, 0.0, 0.0), STARTS[1][0]], float)
    nu0 = np.array([STARTS[0][1], (0.0, 0.0, 0.0), (1e4, 0.0, 0.0)], float)
    logs, diverged = _batch(name, eta0, nu0, horizon=0.5)
    # a NaN pose gives a NaN command at t = 0; 10 km/s blows the RK4 step up at once
    assert diverged[1] == 0.0 and diverged[2] == 0.0
    assert math.isnan(diverged[0])
    assert len(logs[1].t) == 1 and len(logs[0].t) == 501
    single = _single(name, *STARTS[0], horizon=0.5)
    assert _max_diff(logs[0], single) == 0.0


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
def test_single_run_with_a_non_finite_command_is_marked_not_raised():
    run = RUNS["rbf_ftfosmc"]
    sim = run.simulator
    res = simulate_batch(run.controller, parameter_set(sim.parameter_set), sim.step_s,
                         sim.disturbance_scale, np.array([0.0, np.inf, 0.0]), np.zeros(3),
                         REFERENCE, 1.0, DT)
    assert res.diverged_at_s == 0.0
    assert res.steps == 0


def test_single_vessel_api_keeps_its_shapes():
    c = make_controller(controller_config({"controller": "afntsmc"}), DT)
    r = REFERENCE.sample(0.0)
    tau = c.step(0.0, np.array([0.2, -0.1, 0.05]), np.zeros(3), r.x_r, r.x_r_dot, r.x_r_ddot)
    assert tau.shape == (3,) and c.k_hat.shape == (3,) and c.state.error.shape == (3,)
    b = make_controller(controller_config({"controller": "rbf_ftfosmc"}), DT, batch=5)
    tau = b.step(0.0, np.zeros((5, 3)), np.zeros((5, 3)), r.x_r, r.x_r_dot, r.x_r_ddot)
    assert tau.shape == (5, 3) and b.estimator.weights.shape == (5, 3, 8)
    assert b.state.f_hat.shape == (5, 3)
    with pytest.raises(ValueError, match="shape"):
        b.step(0.0, np.zeros(3), np.zeros(3), r.x_r, r.x_r_dot, r.x_r_ddot)
    with pytest.raises(ValueError, match="batch"):
        make_controller(controller_config({}), DT, batch=0)


def test_plant_batch_is_the_single_plant_bit_for_bit():
    plant = CyberShip2(parameter_set("A"))
    rng = np.random.default_rng(7)
    eta = rng.normal(size=(6, 3))
    nu = rng.normal(scale=0.5, size=(6, 3))
    tau = rng.normal(size=(6, 3))
    dist = PaperDisturbance(2.0)
    be, bn = plant.rk4_step(eta, nu, tau, 0.01, 3.0, dist)
    fu = plant.lumped_uncertainty(eta, nu, dist(3.0))
    ed, nd = plant.state_derivative(eta, nu, tau, dist(3.0))
    c = plant.coriolis(nu) + plant.damping(nu)
    for i in range(6):
        se, sn = plant.rk4_step(eta[i], nu[i], tau[i], 0.01, 3.0, dist)
        assert np.array_equal(be[i], se) and np.array_equal(bn[i], sn)
        assert np.array_equal(fu[i], plant.lumped_uncertainty(eta[i], nu[i], dist(3.0)))
        sd = plant.state_derivative(eta[i], nu[i], tau[i], dist(3.0))
        assert np.array_equal(ed[i], sd[0]) and np.array_equal(nd[i], sd[1])
        assert np.array_equal(c[i], plant.coriolis(nu[i]) + plant.damping(nu[i]))


def test_patched_power_kernel_agrees_on_floats_and_arrays():
    lam = PatchedPower(5 / 3, 3 / 5, 0.1)
    e = np.concatenate([np.linspace(-3, 3, 2001), [0.0, 0.1, -0.1, 1.0, -1.0, 0.1 + 1e-12]])
    scalar = np.array([lam.scalar(x) for x in e.tolist()])
    value, slope = lam.kernel(e, np.abs(e))
    # the same formula: equal up to the last bit of pow (numpy's and the C library's)
    assert np.allclose(value, scalar[:, 0], rtol=5e-16, atol=0.0)
    assert np.allclose(slope, scalar[:, 1], rtol=5e-16, atol=0.0)
    assert np.isfinite(slope).all()
    # and the branches: the patch at |e| <= eps, exponent 5/3 at |e| >= 1
    assert lam.scalar(0.05)[0] == pytest.approx(lam.kappa * 0.05 + lam.g * 0.05 * 0.05)
    assert lam.scalar(-2.0)[0] == pytest.approx(-(2.0 ** (5 / 3)))
    assert lam.scalar(0.5)[0] == pytest.approx(0.5 ** 0.6)


def test_heading_remainder_is_math_remainder_on_arrays():
    x = np.concatenate([np.linspace(-40.0, 40.0, 20001), [0.0, -0.0, 3.0, -3.1, 7.0]])
    x = x[np.abs(np.abs(np.fmod(x, 2 * np.pi)) - np.pi) > 1e-9]  # away from exact ties
    wrapped = elementwise.remainder_2pi(x)
    assert np.array_equal(wrapped, [math.remainder(v, 2 * math.pi) for v in x.tolist()])
    assert np.abs(wrapped).max() <= math.pi


def test_c_library_power_on_arrays():
    rng = np.random.default_rng(3)
    a = rng.uniform(0.0, 5.0, 5000)
    p = rng.uniform(0.3, 2.0, 5000)
    assert np.array_equal(elementwise.power(a, p), [x**y for x, y in zip(a.tolist(), p.tolist())])
    # results that would overflow a float power come from numpy (inf), without raising
    big = elementwise.power(np.array([1e300, 2.0, np.nan, np.inf]), 1.8)
    assert np.isinf(big[0]) and big[1] == 2.0**1.8 and np.isnan(big[2]) and np.isinf(big[3])
