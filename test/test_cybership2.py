"""Tests of the CyberShip II plant, the eq. 48 disturbance and the planar kinematics."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usv_sim import (
    PARAMETER_SETS,
    SET_A,
    SET_B_COMPLETED,
    CyberShip2,
    CyberShip2Params,
    NoDisturbance,
    PaperDisturbance,
    parameter_set,
    rotation,
    skew_yaw,
    wrap_angle,
)

ZERO3 = np.zeros(3)


@pytest.fixture(scope="module")
def ship() -> CyberShip2:
    return CyberShip2()


def random_nu(rng: np.random.Generator) -> np.ndarray:
    """A body velocity in the plausible CS2 envelope (|u| <= 2 m/s, |v|, |r| <= 1)."""
    return rng.uniform([-2.0, -1.0, -1.0], [2.0, 1.0, 1.0])


def simulate(model, eta, nu, tau, dt, n, t0=0.0, disturbance=None):
    t = t0
    for _ in range(n):
        eta, nu = model.rk4_step(eta, nu, tau, dt, t, disturbance)
        t += dt
    return eta, nu


# ----------------------------------------------------------------------------- parameters, M


def test_parameter_sets_registry():
    assert set(PARAMETER_SETS) == {"B_completed", "A"}
    assert parameter_set("B_completed") is SET_B_COMPLETED
    assert parameter_set("A") is SET_A
    assert CyberShip2().params is SET_B_COMPLETED
    with pytest.raises(ValueError, match="B_completed") as err:
        parameter_set("B")
    assert "'A'" in str(err.value)


def test_sets_differ_in_damping_and_agree_on_mass():
    mass_terms = ["m", "Iz", "xg", "X_udot", "Y_vdot", "Y_rdot", "N_vdot", "N_rdot"]
    # The seven coefficients missing from the paper's Table 2 are completed with Set A values.
    completed = ["Y_rv", "Y_vr", "Y_rr", "N_r", "N_vr", "N_rv", "N_rr"]
    for name in mass_terms + completed:
        assert getattr(SET_A, name) == getattr(SET_B_COMPLETED, name), name
    for name in ["Y_v", "Y_vv", "Y_r", "N_v", "N_vv"]:
        assert getattr(SET_A, name) != getattr(SET_B_COMPLETED, name), name
    assert SET_B_COMPLETED.Y_v == -0.8612 and SET_A.Y_v == -0.88965
    assert SET_B_COMPLETED.Y_r == 0.1079 and SET_A.Y_r == -7.25
    assert SET_B_COMPLETED.xg == 0.046
    np.testing.assert_array_equal(SET_A.mass_matrix(), SET_B_COMPLETED.mass_matrix())


@pytest.mark.parametrize("params", [SET_B_COMPLETED, SET_A], ids=lambda p: p.name)
def test_mass_matrix_spd(params: CyberShip2Params):
    M = CyberShip2(params).M
    np.testing.assert_array_equal(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0.0)


def test_mass_matrix_numbers(ship: CyberShip2):
    expected = np.array([[25.8, 0.0, 0.0], [0.0, 33.8, 1.0948], [0.0, 1.0948, 2.76]])
    np.testing.assert_allclose(ship.M, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(SET_B_COMPLETED.mass_matrix(), expected, atol=1e-12)
    expected_inv = np.array(
        [[0.038760, 0.0, 0.0], [0.0, 0.029971, -0.011888], [0.0, -0.011888, 0.367035]]
    )
    np.testing.assert_allclose(ship.M_inv, expected_inv, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ship.M_inv @ ship.M, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(np.linalg.eigvalsh(ship.M), [2.721, 25.8, 33.839], atol=5e-4)
    assert ship.M[1, 1] * ship.M[2, 2] - ship.M[1, 2] ** 2 == pytest.approx(92.09, abs=5e-3)
    with pytest.raises(ValueError):
        ship.M[0, 0] = 1.0  # read-only


def test_paper_xg_rejected():
    bad = dataclasses.replace(SET_B_COMPLETED, xg=0.46)
    eig = np.linalg.eigvalsh(bad.mass_matrix())
    np.testing.assert_allclose(eig, [-0.713, 25.8, 37.27], atol=5e-3)
    with pytest.raises(ValueError, match="positive definite"):
        CyberShip2(bad)


def test_asymmetric_added_mass_rejected():
    bad = dataclasses.replace(SET_B_COMPLETED, Y_rdot=0.5)
    with pytest.raises(ValueError, match="symmetric"):
        CyberShip2(bad)


# ----------------------------------------------------------------------------- C and D


def test_coriolis_skew_and_matches_crb_plus_ca(ship: CyberShip2):
    p = ship.params
    rng = np.random.default_rng(1)
    for _ in range(50):
        nu = random_nu(rng)
        u, v, r = nu
        C = ship.coriolis(nu)
        np.testing.assert_allclose(C, -C.T, atol=0)
        assert abs(nu @ C @ nu) < 1e-12
        # Independent construction from Fossen's C_RB and C_A.
        a = p.m * (p.xg * r + v)
        c_rb = np.array([[0, 0, -a], [0, 0, p.m * u], [a, -p.m * u, 0]])
        b = p.Y_vdot * v + 0.5 * (p.N_vdot + p.Y_rdot) * r
        c_a = np.array([[0, 0, b], [0, 0, -p.X_udot * u], [-b, p.X_udot * u, 0]])
        np.testing.assert_allclose(C, c_rb + c_a, atol=1e-12)


def test_damping_entries(ship: CyberShip2):
    # At nu = [1, 0, 0] only d11 and the linear terms are active.
    D = ship.damping([1.0, 0.0, 0.0])
    assert D[0, 0] == pytest.approx(0.7225 + 1.3274 + 5.8664)
    assert D[1, 1] == pytest.approx(0.8612)
    assert D[1, 2] == pytest.approx(-0.1079)
    assert D[2, 1] == pytest.approx(-0.1052)
    assert D[2, 2] == pytest.approx(1.9)
    # nu = [-0.5, -0.2, 0.3]: |.| terms, sign-independent.
    D = ship.damping([-0.5, -0.2, 0.3])
    assert D[0, 0] == pytest.approx(0.7225 + 1.3274 * 0.5 + 5.8664 * 0.25)
    assert D[1, 1] == pytest.approx(0.8612 + 36.2823 * 0.2 + 0.805 * 0.3)
    assert D[1, 2] == pytest.approx(-0.1079 + 0.845 * 0.2 + 3.45 * 0.3)
    assert D[2, 1] == pytest.approx(-0.1052 - 5.0437 * 0.2 - 0.13 * 0.3)
    assert D[2, 2] == pytest.approx(1.9 - 0.08 * 0.2 + 0.75 * 0.3)
    assert D[0, 1] == D[0, 2] == D[1, 0] == D[2, 0] == 0.0


@pytest.mark.parametrize("params", [SET_B_COMPLETED, SET_A], ids=lambda p: p.name)
def test_fast_path_matches_matrix_forms(params: CyberShip2Params):
    model = CyberShip2(params)
    rng = np.random.default_rng(2)
    for _ in range(50):
        eta = rng.uniform(-5, 5, 3)
        nu = random_nu(rng)
        tau = rng.uniform(-2, 2, 3)
        delta = rng.uniform(-1, 1, 3)
        eta_dot, nu_dot = model.state_derivative(eta, nu, tau, delta)
        rhs = tau + delta - (model.coriolis(nu) + model.damping(nu)) @ nu
        np.testing.assert_allclose(eta_dot, rotation(eta[2]) @ nu, atol=1e-14)
        np.testing.assert_allclose(nu_dot, np.linalg.solve(model.M, rhs), atol=1e-12)
        # delta enters exactly like tau; None means zero.
        _, nu_dot2 = model.state_derivative(eta, nu, tau + delta)
        np.testing.assert_allclose(nu_dot, nu_dot2, atol=1e-14)
        # Plain lists work too.
        _, nu_dot3 = model.state_derivative(list(eta), list(nu), list(tau), list(delta))
        np.testing.assert_array_equal(nu_dot, nu_dot3)


def test_set_b_damping_dissipative_set_a_not_at_low_speed():
    rng = np.random.default_rng(3)
    b = CyberShip2(SET_B_COMPLETED)
    for _ in range(200):
        nu = random_nu(rng)
        assert nu @ b.damping(nu) @ nu > 0.0
    # Set A's linear damping (Y_r = -7.25, N_v = 0.0313) has an indefinite symmetric part, so
    # energy monotonicity is only claimed for Set B-completed; Set A is still stable.
    a = CyberShip2(SET_A)
    d0 = a.damping(ZERO3)
    assert np.linalg.eigvalsh(0.5 * (d0 + d0.T))[0] < 0.0
    assert np.all(np.linalg.eigvals(-a.M_inv @ d0).real < 0.0)


# ----------------------------------------------------------------------------- energy


def test_kinetic_energy_monotone_without_input(ship: CyberShip2):
    eta, nu = ZERO3, np.array([0.8, -0.3, 0.6])
    ke = [ship.kinetic_energy(nu)]
    assert ke[0] == pytest.approx(
        0.5 * (25.8 * 0.64 + 33.8 * 0.09 + 2.76 * 0.36 + 2 * 1.0948 * (-0.3) * 0.6)
    )
    for _ in range(2000):  # 20 s at 10 ms
        eta, nu = ship.rk4_step(eta, nu, ZERO3, 0.01)
        ke.append(ship.kinetic_energy(nu))
    ke = np.array(ke)
    assert np.all(np.diff(ke) < 0.0)
    assert ke[-1] < 0.1 * ke[0]


def test_energy_rate_equals_minus_damping_power(ship: CyberShip2):
    rng = np.random.default_rng(4)
    h = 1e-4
    for _ in range(20):
        eta, nu = rng.uniform(-1, 1, 3), random_nu(rng)
        _, nu_p = ship.rk4_step(eta, nu, ZERO3, h)
        _, nu_m = ship.rk4_step(eta, nu, ZERO3, -h)
        rate_fd = (ship.kinetic_energy(nu_p) - ship.kinetic_energy(nu_m)) / (2 * h)
        rate = -nu @ ship.damping(nu) @ nu
        assert rate < 0.0
        assert rate_fd == pytest.approx(rate, rel=1e-6, abs=1e-9)


def test_work_energy_balance(ship: CyberShip2):
    dist = PaperDisturbance()
    tau = np.array([1.5, -0.4, 0.3])
    dt, n = 1e-3, 3000
    eta, nu = ZERO3, np.array([0.1, 0.05, -0.1])
    ke0 = ship.kinetic_energy(nu)
    power = []
    t = 0.0
    for k in range(n + 1):
        power.append(nu @ (tau + dist(t) - ship.damping(nu) @ nu))
        if k < n:
            eta, nu = ship.rk4_step(eta, nu, tau, dt, t, dist)
            t += dt
    p = np.array(power)
    work = dt * (p[0] / 2 + p[1:-1].sum() + p[-1] / 2)  # trapezoid, O(dt^2)
    delta_ke = ship.kinetic_energy(nu) - ke0
    assert delta_ke > 0.1  # the run does gain energy
    assert delta_ke == pytest.approx(work, rel=1e-5)


# ----------------------------------------------------------------------------- RK4


def test_rk4_convergence_order(ship: CyberShip2):
    dist = PaperDisturbance()
    # A steady turn (tau = [2, 0, 0.5] settles at nu = [0.213, -0.203, 0.264]) entered with
    # extra speed; |u|, |v|, |r| terms are only C^1 at zero, so avoid lingering near zero.
    tau = np.array([2.0, 0.0, 0.5])
    eta0, nu0 = np.array([0.0, 0.0, 0.3]), np.array([0.51, -0.30, 0.56])
    T, dt = 4.0, 0.2

    def run(h):
        n = round(T / h)
        eta, nu = simulate(ship, eta0, nu0, tau, h, n, disturbance=dist)
        return np.concatenate([eta, nu])

    ref = run(dt / 64)
    e1 = np.linalg.norm(run(dt) - ref)
    e2 = np.linalg.norm(run(dt / 2) - ref)
    order = math.log2(e1 / e2)
    assert 3.7 < order < 4.3, order


def test_rk4_disturbance_paths_agree(ship: CyberShip2):
    dist = PaperDisturbance(scale=1.7)
    eta, nu, tau = np.array([1.0, 2.0, 0.5]), np.array([0.3, -0.1, 0.2]), np.array([1, 0, 0.2])
    fast = ship.rk4_step(eta, nu, tau, 0.05, 3.0, dist)
    slow = ship.rk4_step(eta, nu, tau, 0.05, 3.0, lambda t: list(dist(t)))
    for a, b in zip(fast, slow):
        np.testing.assert_array_equal(a, b)
    none = ship.rk4_step(eta, nu, tau, 0.05, 3.0, None)
    zero = ship.rk4_step(eta, nu, tau, 0.05, 3.0, NoDisturbance())
    for a, b in zip(none, zero):
        np.testing.assert_array_equal(a, b)
    assert not np.allclose(fast[1], none[1])
    # Inputs are not modified and outputs are fresh arrays.
    assert fast[0] is not eta and nu.tolist() == [0.3, -0.1, 0.2]


def test_rk4_constant_disturbance_equals_tau_shift(ship: CyberShip2):
    eta, nu = np.array([0.0, 0.0, 1.0]), np.array([0.2, 0.1, -0.1])
    tau, delta = np.array([0.5, 0.2, -0.1]), np.array([0.3, -0.2, 0.4])
    a = ship.rk4_step(eta, nu, tau, 0.1, 0.0, lambda t: delta)
    b = ship.rk4_step(eta, nu, tau + delta, 0.1)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, atol=1e-15)


# ----------------------------------------------------------------------------- disturbance


def test_paper_disturbance_values():
    d = PaperDisturbance()
    np.testing.assert_allclose(d(0.0), [11 / 12, 25 / 179 * 1.3, 950 / 636], rtol=1e-15)
    np.testing.assert_allclose(d(0.0), [0.916667, 0.181564, 1.493711], atol=1e-6)
    t = np.linspace(0.0, 20 * np.pi, 40001)  # one common period of all three components
    vals = np.array([d(ti) for ti in t])
    np.testing.assert_allclose(vals.max(axis=0), [1.008333, 0.181564, 2.091195], atol=1e-6)
    np.testing.assert_allclose(vals.min(axis=0), [0.825, 0.097765, 0.896226], atol=1e-6)
    np.testing.assert_allclose(vals[:-1].mean(axis=0), [0.9167, 0.1397, 1.4937], atol=1e-4)
    assert t[vals[:, 2].argmax()] == pytest.approx(5 * np.pi, abs=2e-3)
    accel = vals @ CyberShip2().M_inv.T
    assert accel[:, 0].max() == pytest.approx(0.0391, abs=1e-4)
    assert accel[:, 2].max() == pytest.approx(0.765, abs=1e-3)


def test_paper_disturbance_scale():
    np.testing.assert_array_equal(PaperDisturbance(scale=0.0)(12.3), ZERO3)
    np.testing.assert_allclose(PaperDisturbance(2.5)(7.0), 2.5 * PaperDisturbance()(7.0))
    np.testing.assert_array_equal(NoDisturbance()(1.0), ZERO3)
    assert PaperDisturbance().components(4.0) == tuple(PaperDisturbance()(4.0))


# ----------------------------------------------------------------------------- f_u


def test_lumped_uncertainty_second_order_form(ship: CyberShip2):
    dist = PaperDisturbance()
    rng = np.random.default_rng(5)
    h = 1e-5
    for _ in range(10):
        t = rng.uniform(0, 60)
        eta, nu = rng.uniform(-3, 3, 3), random_nu(rng)
        tau = rng.uniform(-2, 2, 3)
        eta_p, nu_p = ship.rk4_step(eta, nu, tau, h, t, dist)
        eta_m, nu_m = ship.rk4_step(eta, nu, tau, -h, t, dist)
        x2_dot_fd = (rotation(eta_p[2]) @ nu_p - rotation(eta_m[2]) @ nu_m) / (2 * h)
        R = rotation(eta[2])
        f_u = ship.lumped_uncertainty(eta, nu, dist(t))
        model = skew_yaw(nu[2]) @ R @ nu + R @ ship.M_inv @ tau + f_u
        np.testing.assert_allclose(x2_dot_fd, model, rtol=1e-6, atol=1e-8)
        # Definition with the matrix forms.
        explicit = R @ ship.M_inv @ (dist(t) - (ship.coriolis(nu) + ship.damping(nu)) @ nu)
        np.testing.assert_allclose(f_u, explicit, atol=1e-13)
    np.testing.assert_array_equal(
        ship.lumped_uncertainty(eta, nu, None), ship.lumped_uncertainty(eta, nu, ZERO3)
    )


# ----------------------------------------------------------------------------- kinematics


def test_wrap_angle_edges():
    assert wrap_angle(np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-np.pi) == pytest.approx(np.pi)
    assert wrap_angle(3 * np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-3 * np.pi) == pytest.approx(np.pi)
    assert wrap_angle(2 * np.pi) == pytest.approx(0.0, abs=1e-15)
    for a in (0.0, 1e-9, -1e-9, 0.5, -3.0, 3.1):  # unchanged up to the rounding of pi - a
        assert wrap_angle(a) == pytest.approx(a, rel=0, abs=1e-15)
    assert wrap_angle(0.0) == 0.0
    assert wrap_angle(np.pi + 0.1) == pytest.approx(-np.pi + 0.1)
    out = wrap_angle(np.array([0.0, 4.0, -4.0]))
    np.testing.assert_allclose(out, [0.0, 4.0 - 2 * np.pi, -4.0 + 2 * np.pi])


def test_rotation_and_skew():
    rng = np.random.default_rng(6)
    for psi in rng.uniform(-10, 10, 20):
        R = rotation(psi)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
        assert np.linalg.det(R) == pytest.approx(1.0)
        S = skew_yaw(rng.uniform(-1, 1))
        np.testing.assert_allclose(R.T @ S @ R, S, atol=1e-15)
        # dR/dpsi * r = R S(r)
        r, h = 0.7, 1e-6
        dR = (rotation(psi + h) - rotation(psi - h)) / (2 * h) * r
        np.testing.assert_allclose(dR, R @ skew_yaw(r), atol=1e-9)
    # Heading 90 deg (east): body surge maps to +y (east).
    np.testing.assert_allclose(rotation(np.pi / 2) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
