"""Thrust allocation (usv_control/control/allocation.py, docs/actuators.md#allocation)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import differential_evolution

from usv_control.control.allocation import AllocatorConfig, ThrustAllocator
from usv_control.params import ParamError, build
from usv_sim.actuators import CS2_ACTUATORS, CyberShip2Actuators

MODEL = CyberShip2Actuators()
P = CS2_ACTUATORS
LO, HI, RATES = P.lower, P.upper, P.rates


def weighted_error(a, tau, u, w=(1.0, 1.0, 1.0)):
    e = np.asarray(tau) - MODEL.wrench(a, u)
    return float(e @ (np.asarray(w) * e))


def global_best(tau, u, lo=LO, hi=HI, w=(1.0, 1.0, 1.0)):
    """Smallest weighted squared wrench error over the command box (differential evolution)."""
    res = differential_evolution(weighted_error, list(zip(lo, hi)), args=(tau, u, w), seed=1,
                                 tol=1e-12, maxiter=1500, popsize=25, polish=True)
    return res.fun


@pytest.mark.parametrize("u", [-0.25, 0.0, 0.3, 1.0])
def test_every_feasible_wrench_of_a_grid_is_reproduced(u):
    """Wrenches made by the model from a grid of commands are attainable by construction."""
    allocator = ThrustAllocator()
    speeds = (-160.0, -40.0, 0.0, 70.0, 205.0)
    worst = 0.0
    for n1, n2, n3, d1, d2 in itertools.product(speeds, speeds, (-120.0, 0.0, 150.0),
                                                (-0.5, 0.0, 0.3), (-0.2, 0.45)):
        tau = MODEL.wrench([n1, n2, n3, d1, d2], u)
        allocator.reset()
        r = allocator.allocate(tau, u)
        rel = np.linalg.norm(MODEL.wrench(r.commands, u) - tau) / max(np.linalg.norm(tau), 1e-3)
        worst = max(worst, rel)
        assert r.feasible and not r.refused, (n1, n2, n3, d1, d2)
        assert np.all(r.commands >= LO) and np.all(r.commands <= HI)
    assert worst <= 1e-6


def test_result_reports_the_model_applied_to_the_commands():
    allocator = ThrustAllocator()
    r = allocator.allocate([1.2, 0.3, -0.2], 0.4)
    np.testing.assert_array_equal(r.achieved, MODEL.wrench(r.commands, 0.4))
    np.testing.assert_array_equal(r.forces, MODEL.forces(r.commands, 0.4))
    assert r.feasible and np.allclose(r.achieved, [1.2, 0.3, -0.2], rtol=1e-9, atol=1e-12)


def test_zero_request_gives_zero_commands():
    r = ThrustAllocator().allocate([0.0, 0.0, 0.0], 0.5)
    assert r.feasible and np.all(r.commands == 0.0)


@pytest.mark.parametrize("tau, u", [
    ([10.0, 0.0, 0.0], 0.0),     # beyond both propellers at full speed
    ([0.0, 0.0, 4.0], 0.0),      # pure yaw at rest
    ([-8.0, 1.0, 1.0], 0.4),     # hard braking with side force
    ([0.0, 3.0, 0.0], 0.4),      # sway beyond rudders and bow thruster
    ([1.0, 0.0, 2.5], -0.2),     # astern: no slipstream on the rudders
])
def test_infeasible_requests_saturate_with_the_smallest_error(tau, u):
    r = ThrustAllocator().allocate(tau, u)
    assert not r.feasible and not r.refused
    mine = weighted_error(r.commands, tau, u)
    best = global_best(tau, u)
    assert best > 1e-3  # really infeasible
    assert mine <= best * (1 + 1e-5) + 1e-10  # effort_weight 1e-6 costs ~1e-6 of error


def test_rate_limited_infeasible_request_matches_a_global_search():
    allocator = ThrustAllocator()
    dt = 0.01
    for _ in range(30):  # settle on a forward-motion allocation
        allocator.allocate([1.5, 0.2, -0.3], 0.3, dt)
    prev = allocator.last.commands
    tau = [-3.0, -0.6, 1.2]  # a sudden reversal: far outside one step's reach
    r = allocator.allocate(tau, 0.3, dt)
    lo, hi = np.maximum(LO, prev - RATES * dt), np.minimum(HI, prev + RATES * dt)
    assert np.all(r.commands >= lo - 1e-12) and np.all(r.commands <= hi + 1e-12)
    assert not r.feasible
    mine = weighted_error(r.commands, tau, 0.3)
    assert mine <= global_best(tau, 0.3, lo, hi) * (1 + 1e-5) + 1e-10


def test_rate_limited_saturation_along_a_run_matches_a_global_search():
    """Sampled steps of a 100 Hz run whose requests often exceed the vessel (yaw 0.8 N m)."""
    allocator = ThrustAllocator()
    dt = 0.01
    samples, prev = [], np.zeros(5)
    for k, tk in enumerate(np.arange(0.0, 40.0, dt)):
        tau = [1.0 + 0.8 * math.sin(0.2 * tk), 0.3 * math.sin(0.5 * tk), 0.8 * math.sin(0.3 * tk)]
        u = 0.3 + 0.2 * math.sin(0.1 * tk)
        r = allocator.allocate(tau, u, dt)
        if not r.feasible and k % 250 == 0 and k > 0:
            samples.append((tau, u, prev, r.commands))
        prev = r.commands
    assert len(samples) >= 4
    for tau, u, prev, commands in samples[:4]:
        lo, hi = np.maximum(LO, prev - RATES * dt), np.minimum(HI, prev + RATES * dt)
        best = global_best(tau, u, lo, hi)
        assert weighted_error(commands, tau, u) <= best * (1 + 1e-5) + 1e-10


def test_limits_and_rates_are_never_violated():
    rng = np.random.default_rng(11)
    allocator = ThrustAllocator()
    dt = 0.01
    prev = np.zeros(5)
    for k in range(1500):
        tau = rng.normal(0.0, [3.0, 1.0, 1.5])
        if k % 97 == 0:
            tau = [math.nan, 0.0, 0.0]  # refused requests must obey the rates too
        u = float(rng.uniform(-0.3, 1.0))
        r = allocator.allocate(tau, u, dt)
        c = r.commands
        assert np.all(c >= LO) and np.all(c <= HI), k
        assert np.all(np.abs(c[3:]) <= math.radians(35.0) + 1e-12)
        assert np.all(np.abs(c - prev) <= RATES * dt * (1 + 1e-12) + 1e-12), k
        prev = c


def smooth_request(tk: float) -> np.ndarray:
    return np.array([1.0 + 0.5 * math.cos(tk), 0.1 * math.sin(tk), 0.1 * math.sin(2 * tk)])


def test_smooth_sequence_gives_continuous_commands():
    """Forward motion without rate limits: bounded steps, and no step is a jump.

    Stated bound per step for |d tau| <= 3.2e-3 (N, N m): 5 rad/s on a main propeller, 30
    rad/s on the bow thruster, 0.25 rad on a rudder. They are not Lipschitz bounds: the
    commands are continuous but have infinite slope where n ~ sqrt(T) (zero thrust) and
    where the slipstream sets in (``T = -u^2 / c``), both crossed here. That the largest steps
    are no jumps is shown by refining them: split into 100 sub-steps, the largest sub-step
    is below 0.3 of the step (a discontinuity would not shrink).
    """
    allocator = ThrustAllocator()
    t = np.linspace(0.0, 2 * math.pi, 2001)
    results = [allocator.allocate(smooth_request(tk), 0.3) for tk in t]
    assert all(r.feasible for r in results)
    commands = np.array([r.commands for r in results])
    steps = np.abs(np.diff(commands, axis=0))
    assert np.abs(np.diff([smooth_request(tk) for tk in t], axis=0)).max() <= 3.2e-3
    assert np.all(steps.max(axis=0) <= [5.0, 5.0, 30.0, 0.25, 0.25]), steps.max(axis=0)
    for column in (1, 2, 3):  # a main propeller, the bow thruster, a rudder
        k = int(np.argmax(steps[:, column]))
        refine = ThrustAllocator()
        refine.last = results[k]
        sub = [refine.allocate(smooth_request(tk), 0.3).commands[column]
               for tk in np.linspace(t[k], t[k + 1], 101)[1:]]
        largest = np.abs(np.diff([commands[k, column]] + sub)).max()
        assert largest <= 0.3 * steps[k, column], (column, largest, steps[k, column])
        # same end point up to the path dependence of the smoothing term
        assert sub[-1] == pytest.approx(commands[k + 1, column], rel=1e-3, abs=1e-3)


def test_rate_limited_sequence_never_jumps():
    """The same kind of sequence through branch switches: steps bounded by the rates."""
    allocator = ThrustAllocator()
    dt = 0.01
    prev = np.zeros(5)
    met = 0
    for tk in np.arange(0.0, 40.0, dt):
        tau = [0.8 * math.cos(0.3 * tk), 0.4 * math.sin(0.3 * tk), 0.25 * math.sin(0.6 * tk)]
        r = allocator.allocate(tau, 0.3, dt)
        assert np.all(np.abs(r.commands - prev) <= RATES * dt * (1 + 1e-12) + 1e-12)
        met += r.feasible
        prev = r.commands
    assert met > 0.6 * 4000  # branch switches through the dead zone take a while


def test_mirrored_request_gives_mirrored_commands():
    allocator = ThrustAllocator()
    a = allocator.allocate([0.9, 0.25, -0.3], 0.35).commands
    allocator.reset()
    b = allocator.allocate([0.9, -0.25, 0.3], 0.35).commands
    np.testing.assert_allclose(b, [a[1], a[0], -a[2], -a[4], -a[3]], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("tau, u, reason", [
    ([math.nan, 0.0, 0.0], 0.3, "finite"),
    ([math.inf, 0.0, 0.0], 0.3, "finite"),
    ([1e6, 0.0, 0.0], 0.3, "beyond"),
    ([1.0, 0.0], 0.3, "3 finite"),
    ([1.0, 0.0, 0.0], math.nan, "surge speed"),
    ([1.0, 0.0, 0.0], 50.0, "surge speed beyond"),
])
def test_bad_requests_never_reach_an_actuator(tau, u, reason):
    allocator = ThrustAllocator()
    first = allocator.allocate(tau, u)
    assert first.refused and not first.feasible and reason in first.reason
    assert np.all(first.commands == 0.0)  # nothing safe yet: zero
    good = allocator.allocate([1.0, 0.1, 0.1], 0.3)
    assert good.feasible and not good.refused
    again = allocator.allocate(tau, u, 0.01)
    assert again.refused
    np.testing.assert_array_equal(again.commands, good.commands)  # last safe command
    assert allocator.last is good


def test_bad_previous_state_is_refused():
    r = ThrustAllocator().allocate([1.0, 0.0, 0.0], 0.3, 0.01, [0, math.nan, 0, 0, 0])
    assert r.refused and "previous" in r.reason


def test_config_is_validated():
    assert build(AllocatorConfig, {"tolerance": 1e-8}).tolerance == 1e-8
    with pytest.raises(ParamError, match="tolerance"):
        build(AllocatorConfig, {"tolerance": -1.0})
    with pytest.raises(ParamError, match="error_weights"):
        build(AllocatorConfig, {"error_weights": (1.0, 0.0, 1.0)})


#: The lab-vessel files' error weights: X, Y, N errors of 1 N, 1 N, 1 N m cost 1, 10, 1000.
LAB_WEIGHTS = (1.0, 10.0, 1000.0)


@pytest.mark.parametrize(("tau", "u"), [([0.0, 3.0, 0.0], 0.4), ([1.0, 0.0, 2.5], -0.2),
                                        ([-8.0, 1.0, 1.0], 0.4)])
def test_weighted_infeasible_requests_minimise_the_weighted_error(tau, u):
    """With the lab files' weights the saturated allocation is the global minimum of the
    *weighted* error, which is not the unweighted one's (the weights are used)."""
    weighted = ThrustAllocator(config=AllocatorConfig(error_weights=LAB_WEIGHTS))
    r = weighted.allocate(tau, u)
    assert not r.feasible and not r.refused
    best = global_best(tau, u, w=LAB_WEIGHTS)
    assert best > 1e-3
    assert weighted_error(r.commands, tau, u, LAB_WEIGHTS) <= best * (1 + 1e-5) + 1e-10
    plain = ThrustAllocator().allocate(tau, u)
    assert weighted_error(plain.commands, tau, u, LAB_WEIGHTS) > best * (1 + 1e-3)


def test_effort_weights_move_the_effort_between_actuators():
    """A feasible request met either way; a bow thruster 100 times as expensive is used less
    and the main propellers and rudders make up for it."""
    tau, u = [1.0, 0.3, 0.2], 0.3
    cheap = ThrustAllocator().allocate(tau, u)
    dear = ThrustAllocator(config=AllocatorConfig(effort_weights=(1.0, 100.0, 1.0))
                           ).allocate(tau, u)
    assert cheap.feasible and dear.feasible
    np.testing.assert_allclose(dear.achieved, tau, atol=1e-6)
    assert abs(dear.forces[2]) < 0.5 * abs(cheap.forces[2])  # T3, the bow thrust [N]
    assert abs(dear.forces[3]) + abs(dear.forces[4]) > abs(cheap.forces[3]) + abs(
        cheap.forces[4])  # more rudder lift


def test_smoothing_weight_holds_the_forces_near_the_last_ones():
    """Between two feasible requests the allocation trades effort for change: with a large
    smoothing weight the forces move less from the last ones (in the effort's own norm
    ``sum q_i df_i^2``) and cost more effort than with none; each request is met."""
    moved, effort = {}, {}
    for lam in (0.0, 100.0):
        allocator = ThrustAllocator(config=AllocatorConfig(smoothing_weight=lam))
        first = allocator.allocate([1.0, 0.3, 0.2], 0.3)
        second = allocator.allocate([1.0, 0.1, 0.25], 0.3)
        assert first.feasible and second.feasible
        q = allocator._q  # the effort normalisation, the same for both weights
        d = second.forces - first.forces
        moved[lam], effort[lam] = float(q @ (d * d)), float(q @ second.forces ** 2)
    assert moved[100.0] < 0.9 * moved[0.0], moved  # measured 0.0149 against 0.0207
    assert effort[100.0] > effort[0.0], effort


def test_a_failed_qp_holds_the_last_command(monkeypatch):
    """DAQP failing on every piece: the allocator holds its last command within the limits,
    says why, and reports the request as not met (nothing new reaches an actuator)."""
    import daqp

    allocator = ThrustAllocator()
    good = allocator.allocate([1.0, 0.3, 0.2], 0.3)
    assert good.feasible
    monkeypatch.setattr(daqp, "solve", lambda *a, **k: (np.zeros(7), 0.0, -1, {}))
    r = allocator.allocate([-2.0, 0.5, 0.5], 0.3, 0.01)
    assert not r.feasible and not r.refused
    assert r.reason == "allocation QP failed; holding the last command"
    np.testing.assert_array_equal(r.commands, good.commands)
