"""The time-optimal manoeuvre (docs/minimum_time.md): the generic solver on analytic cases, the
symbolic CyberShip II model against the numpy one, and the lab-vessel start replayed."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

from usv_control.analysis.minimum_time import (  # noqa: E402
    EXACT,
    MinimumTimeProblem,
    Smoothing,
    TerminalTolerances,
    actuator_forces,
    minimum_time_actuated,
    paper_disturbance,
    replay_commands,
    rk4_step,
    servo_response,
    ship_transition,
    terminal_errors,
)
from usv_control.control.trajectories import Circle  # noqa: E402
from usv_sim.actuators import CS2_ACTUATORS, ActuatorServos, CyberShip2Actuators  # noqa: E402
from usv_sim.cybership2 import CyberShip2  # noqa: E402
from usv_sim.disturbance import PaperDisturbance  # noqa: E402
from usv_sim.parameters import parameter_set  # noqa: E402

LAB_REFERENCE = Circle(radius=2.0, rate=0.1, ramp_time=2.0, origin=(0.1, 0.1))


# ---------------------------------------------------------------------- the generic solver

def _double_integrator(accel: float, intervals: int) -> MinimumTimeProblem:
    """x'' = u, |u| <= accel, from the given start to rest at p[0]."""
    return MinimumTimeProblem(
        rk4_step(lambda x, u, t, p: ca.vertcat(x[1], u[0])), 2, 1, intervals,
        ([-np.inf, -np.inf], [np.inf, np.inf]), ([-accel], [accel]), (1e-3, 100.0),
        n_parameters=1, terminal=(lambda x, T, p: ca.vertcat(x[0] - p[0], x[1]), [0, 0], [0, 0]))


@pytest.mark.parametrize(("distance", "accel"), [(1.0, 1.0), (0.3, 2.5), (5.0, 0.2)])
def test_double_integrator_rest_to_rest_is_the_bang_bang_time(distance, accel):
    # T* = 2 sqrt(d / A), accelerating for T/2 and braking for T/2. With an even number of
    # intervals the switch lies on a node, and RK4 is exact for the quadratic motion under a
    # constant control, so the discrete optimum is the continuous one: only IPOPT's
    # tolerance (1e-8) is left.
    sol = _double_integrator(accel, 20).solve([0.0, 0.0], [1.0, 5.0], parameters=[distance])
    assert sol.success and all(a.success for a in sol.attempts)
    assert sol.time_s == pytest.approx(2.0 * math.sqrt(distance / accel), rel=1e-6)
    np.testing.assert_allclose(sol.controls[:10, 0], accel, rtol=1e-5)
    np.testing.assert_allclose(sol.controls[10:, 0], -accel, rtol=1e-5)
    assert sol.t[-1] == pytest.approx(sol.time_s) and sol.states.shape == (21, 2)
    np.testing.assert_allclose(sol.states[-1], [distance, 0.0], atol=1e-7)
    assert sol.wall_time_s > 0.0 and sol.iterations > 0


@pytest.mark.parametrize(("distance", "accel", "speed"), [(1.0, 1.0, 0.5), (2.0, 0.5, 0.8)])
def test_double_integrator_with_initial_speed_within_the_discretisation(distance, accel, speed):
    # moving towards the target (v0^2 < 2 A d): accelerate to v_m = sqrt(A d + v0^2 / 2), then
    # brake: T* = (2 v_m - v0) / A. The switch is off the grid, so the discrete time can only
    # be longer (a piecewise-constant control is an admissible continuous one), by less than
    # 1 % with 20 intervals (one interval holds an intermediate value).
    sol = _double_integrator(accel, 20).solve([0.0, speed], [1.0, 5.0], parameters=[distance])
    exact = (2.0 * math.sqrt(accel * distance + 0.5 * speed**2) - speed) / accel
    assert sol.success
    assert exact * (1.0 - 1e-6) <= sol.time_s <= exact * 1.01


def test_planar_point_mass_under_a_norm_bound_uses_the_path_constraint():
    # p'' = u, ||u|| <= A (a path constraint), rest to rest over d along the diagonal: the
    # optimum pushes along the line, T* = 2 sqrt(d / A); a box |u_i| <= A would allow
    # sqrt(2) A along the diagonal and give 2 sqrt(d / (sqrt(2) A)) instead.
    accel, d = 0.5, 2.0
    target = d / math.sqrt(2.0)
    problem = MinimumTimeProblem(
        rk4_step(lambda x, u, t, p: ca.vertcat(x[2], x[3], u[0], u[1])), 4, 2, 20,
        ([-np.inf] * 4, [np.inf] * 4), ([-accel, -accel], [accel, accel]), (1e-3, 50.0),
        path=(lambda x, xe, u, t, h, p: u[0] ** 2 + u[1] ** 2, [-np.inf], [accel**2]),
        terminal=(lambda x, T, p: ca.vertcat(x[0] - target, x[1] - target, x[2], x[3]),
                  [0.0] * 4, [0.0] * 4))
    sol = problem.solve([0.0] * 4, [3.0])
    assert sol.success
    assert sol.time_s == pytest.approx(2.0 * math.sqrt(d / accel), rel=1e-6)
    np.testing.assert_allclose(np.hypot(sol.controls[:, 0], sol.controls[:, 1]), accel,
                               rtol=1e-5)


def test_solver_keeps_the_shortest_converged_attempt_and_reports_failure():
    problem = _double_integrator(1.0, 10)
    sol = problem.solve([0.0, 0.0], [0.5, 2.0, 8.0], parameters=[1.0])
    assert len(sol.attempts) == 3
    converged = [a.time_s for a in sol.attempts if a.success]
    assert sol.time_s == min(converged)
    # rest to rest over 1 m needs 2 s: infeasible below T_max = 1.5 s
    short = MinimumTimeProblem(
        rk4_step(lambda x, u, t, p: ca.vertcat(x[1], u[0])), 2, 1, 10,
        ([-np.inf] * 2, [np.inf] * 2), ([-1.0], [1.0]), (1e-3, 1.5),
        terminal=(lambda x, T, p: ca.vertcat(x[0] - 1.0, x[1]), [0, 0], [0, 0]),
        ipopt={"max_iter": 100})
    bad = short.solve([0.0, 0.0], [1.0])
    assert not bad.success and math.isnan(bad.time_s) and bad.status != "Solve_Succeeded"
    # a warm start from a converged solution converges again, to the same time
    again = problem.solve([0.0, 0.0], (), parameters=[1.0], warm_start=sol)
    assert again.success and again.time_s == pytest.approx(sol.time_s, rel=1e-6)
    np.testing.assert_allclose(problem.simulate([0.0, 0.0], sol.controls, sol.time_s, [1.0]),
                               sol.states, atol=1e-7)


# ------------------------------------------------------------ the symbolic CyberShip II model

def _function(expr_of, n_in):
    args = [ca.SX.sym(f"a{i}", n) for i, n in enumerate(n_in)]
    return ca.Function("f", args, [expr_of(*args)])


def _random_actuator_points(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(CS2_ACTUATORS.lower), np.asarray(CS2_ACTUATORS.upper)
    a = lo + (hi - lo) * rng.random((n, 5))
    a[: n // 4, :3] *= 0.01  # slow propellers: the dead zone and the reverse law
    u = rng.uniform(-1.0, 1.5, n)
    u[: n // 10] = 0.0
    u[n // 10: n // 5] *= 0.01
    return a, u


def test_exact_symbolic_forces_are_the_numpy_model():
    f = _function(lambda a, u: ca.vertcat(*actuator_forces(
        CS2_ACTUATORS, [a[i] for i in range(5)], u, EXACT)), (5, 1))
    a, u = _random_actuator_points(4000, 1)
    got = np.asarray(f.map(len(u))(a.T, u[None, :])).T
    model = CyberShip2Actuators()
    want = np.array([model.forces(a[i], u[i]) for i in range(len(u))])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    wrench = got @ model.B.T
    np.testing.assert_allclose(wrench, [model.wrench(a[i], u[i]) for i in range(len(u))],
                               rtol=1e-12, atol=1e-12)


def test_smoothed_forces_stay_close_outside_the_smoothing_bands():
    smooth = Smoothing()
    f = _function(lambda a, u: ca.vertcat(*actuator_forces(
        CS2_ACTUATORS, [a[i] for i in range(5)], u, smooth)), (5, 1))
    a, u = _random_actuator_points(4000, 2)
    keep = (u <= 0.0) | (u >= 8.0 * smooth.ahead_m_s)  # outside the ahead/astern band
    a, u = a[keep], u[keep]
    got = np.asarray(f.map(len(u))(a.T, u[None, :])).T
    model = CyberShip2Actuators()
    want = np.array([model.forces(a[i], u[i]) for i in range(len(u))])
    # the pos() smoothing moves a thrust by at most T_nn (e r_max + e^2 / 4) ~ 1.3e-3 N (e =
    # 0.01 rev/s, r_max = 33 rev/s), the lift by the same relative amount plus the switch's
    # 3.4e-4 of the lift and the slipstream root's sqrt(e_s / 2) = 7 mm/s of inflow
    np.testing.assert_allclose(got, want, rtol=2e-3, atol=3e-3)
    # inside the band the smoothed lift is below the plant's (less inflow, never more)
    a2, u2 = _random_actuator_points(2000, 3)
    u2 = np.abs(u2) % (8.0 * smooth.ahead_m_s)
    a2[:, 3:] = np.abs(a2[:, 3:])
    a2[:, :2] = np.abs(a2[:, :2])
    got2 = np.asarray(f.map(len(u2))(a2.T, u2[None, :])).T
    want2 = np.array([model.forces(a2[i], u2[i]) for i in range(len(u2))])
    assert np.all(got2[:, 3:] <= want2[:, 3:] + 3e-3)


def test_symbolic_disturbance_and_hull_are_the_numpy_ones():
    d = _function(lambda s, t: ca.vertcat(*paper_disturbance(s, t)), (1, 1))
    for t in np.linspace(0.0, 100.0, 41):
        np.testing.assert_allclose(np.asarray(d(1.7, t)).ravel(), PaperDisturbance(1.7)(t),
                                   rtol=1e-15, atol=1e-15)
    # one interval with the servos at rest and no command change: the hull alone under the
    # disturbance, against the plant's own RK4 with the same step and forces
    plant = parameter_set("B_completed")
    step = ship_transition(plant, CS2_ACTUATORS, EXACT, 1)
    f = _function(lambda x, c, t, h, p: step(x, c, t, h, p), (11, 5, 1, 1, 6))
    hull = CyberShip2(plant)
    rng = np.random.default_rng(4)
    for _ in range(20):
        eta, nu = rng.normal(size=3), 0.5 * rng.normal(size=3)
        x = np.concatenate([eta, nu, np.zeros(5)])
        got = np.asarray(f(x, np.zeros(5), 3.0, 0.01, [1.0, 0, 0, 0, 0, 0])).ravel()
        want_eta, want_nu = hull.rk4_step(eta, nu, CyberShip2Actuators().wrench(
            np.zeros(5), nu[0]), 0.01, 3.0, PaperDisturbance(1.0))
        np.testing.assert_allclose(got[:6], np.concatenate([want_eta, want_nu]), rtol=1e-12,
                                   atol=1e-13)


def test_servo_response_is_the_numpy_servo_in_the_limit_of_small_steps():
    s = _function(lambda a0, c, t: servo_response(a0, c, t, 0.2, 400.0), (1, 1, 1))
    rng = np.random.default_rng(5)
    params = dataclasses.replace(CS2_ACTUATORS, n_main_rate=400.0, tau_main=0.2)
    dt = 1e-4
    for _ in range(12):
        a0, c = rng.uniform(-200.0, 200.0, 2)
        steps = int(rng.integers(100, 12000))
        servos = ActuatorServos(params, [a0, 0, 0, 0, 0])
        for _ in range(steps):
            servos.follow([c, 0.0, 0.0, 0.0, 0.0], dt)
        # the numpy servo's exact lag step, clipped to rate dt, switches from the ramp to the
        # lag within one step of the continuous solution: at most rate dt apart
        assert float(s(a0, c, steps * dt)) == pytest.approx(servos.values[0], abs=400.0 * dt)


# --------------------------------------------------------------------- the lab-vessel start

@pytest.fixture(scope="module")
def lab_start():
    return minimum_time_actuated(LAB_REFERENCE, [0.0, 0.0, 0.0], t_max=20.0)


def test_lab_vessel_start_minimum_time_and_replay(lab_start):
    r = lab_start
    assert r.success and r.solution is not None, r.status
    # the capability box (each axis alone, all corners at once) says 1.1 s; the largest pure
    # sway acceleration, 1.37 N over m22 = 33.8 kg, closes even the 0.1 m east error alone rest
    # to rest in no less than 2 sqrt(0.09 m / 0.041 m/s^2) = 3.0 s
    assert r.box_time_s == pytest.approx(1.09, abs=0.02)
    assert r.time_s > 3.0 > 2.0 * r.box_time_s
    assert r.time_s < 4.5  # docs/minimum_time.md: 3.62 s
    # the commands, held on the grid, through the numpy plant at 1 ms end in the terminal set
    assert r.replay_in_band, r.replay_error
    assert np.all(r.replay_error <= 2.0 * r.tolerances.limits)
    lo, hi = np.asarray(CS2_ACTUATORS.lower), np.asarray(CS2_ACTUATORS.upper)
    assert np.all(r.commands >= lo - 1e-9) and np.all(r.commands <= hi + 1e-9)
    assert r.commands.shape == (len(r.solution.t) - 1, 5)


def test_the_replay_catches_a_wrong_model(lab_start):
    # the same commands on a plant whose propellers give 15 % less thrust miss the bands
    r = lab_start
    weak = dataclasses.replace(CS2_ACTUATORS, T_nn_fwd=0.85 * CS2_ACTUATORS.T_nn_fwd,
                               T_nn_rev=0.85 * CS2_ACTUATORS.T_nn_rev)
    eta, nu, t_end = replay_commands(r.commands, r.solution.t, [0, 0, 0], [0, 0, 0],
                                     actuators=weak)
    x_r, x_r_dot, _ = (v[0] for v in LAB_REFERENCE.sample_many(np.array([t_end])))
    error = terminal_errors(eta, nu, x_r, x_r_dot, r.heading_offset_rad)
    assert np.any(error > 2.0 * r.tolerances.limits)


def test_a_start_inside_the_terminal_set_needs_no_time():
    x_r, x_r_dot, _ = (v[0] for v in LAB_REFERENCE.sample_many(np.array([0.0])))
    r = minimum_time_actuated(LAB_REFERENCE, x_r + [0.003, -0.004, 0.005], [0.0, 0.0, 0.0])
    assert r.time_s == 0.0 and r.success and r.solution is None
    tol = TerminalTolerances()
    assert r.replay_error[0] == pytest.approx(0.005) and r.replay_error[1] == pytest.approx(0.005)
    assert np.all(r.replay_error <= tol.limits)
