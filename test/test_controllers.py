"""Controllers: start-up values (docs/paper.md#initialisation), inversion, options, loops."""

import numpy as np
import pytest
from paper_config import paper_common, paper_config

from usv_control.control.controllers import (
    Afntsmc,
    AfntsmcGains,
    Compensation,
    ControllerConfig,
    controller_config,
    make_controller,
)
from usv_control.control.rbf import RbfConfig, RbfEstimator
from usv_control.control.trajectories import Circle
from usv_control.params import ParamError
from usv_sim.cybership2 import CyberShip2
from usv_sim.disturbance import PaperDisturbance

DT = 1e-3
REF = Circle()


def first_command(**values):
    c = make_controller(paper_config("ftfosmc", values), DT)
    r = REF.sample(0.0)
    return c.step(0.0, np.zeros(3), np.zeros(3), r.x_r, r.x_r_dot, r.x_r_ddot)


def test_start_up_command_matches_the_documented_values():
    # literal RL initialisation gives an impulsive start (docs/paper.md#initialisation)
    rl_r1 = first_command(**{"ftfosmc_options.initialisation": "rl"})
    assert rl_r1 == pytest.approx([12764, 16718, 542], rel=2e-3)
    rl_r2 = first_command(**{"ftfosmc_options.initialisation": "rl",
                             "ftfosmc_options.reading": "R2"})
    assert rl_r2 == pytest.approx([1.32e5, 1.73e5, 5.6e3], rel=1e-2)
    caputo = first_command()
    assert caputo == pytest.approx([2.6, 0.06, 0.14], abs=0.025)  # M x_r_ddot(0), 2 digits


def closed_loop(config: ControllerConfig, duration: float, disturbance_scale: float = 1.0):
    plant = CyberShip2()
    dist = PaperDisturbance(scale=disturbance_scale)
    c = make_controller(config, DT)
    eta, nu = np.zeros(3), np.zeros(3)
    errors, taus = [], []
    for k in range(int(duration / DT)):
        t = k * DT
        r = REF.sample(t)
        tau = c.step(t, eta, nu, r.x_r, r.x_r_dot, r.x_r_ddot)
        errors.append(c.state.error.copy())
        taus.append(tau)
        eta, nu = plant.rk4_step(eta, nu, tau, DT, t, dist)
    return c, np.array(errors), np.array(taus)


def world_velocity(eta, nu):
    """``R(psi) nu`` written out (world NED), independent of the code under test."""
    c, s = np.cos(eta[2]), np.sin(eta[2])
    return np.array([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2]])


def plant_world_acceleration(plant, eta, nu, tau):
    """``d/dt (R(psi) nu) = S(r) R nu + R nu_dot`` with the plant's ``nu_dot`` (no disturbance).

    ``S(r) R nu = [-r y_dot, r x_dot, 0]`` is ``dR/dt nu`` (``psi_dot = r``), written out here.
    """
    _, nu_dot = plant.state_derivative(eta, nu, tau)
    x2 = world_velocity(eta, nu)
    return np.array([-nu[2] * x2[1], nu[2] * x2[0], 0.0]) + world_velocity(eta, nu_dot)


def integrated_world_acceleration(plant, eta, nu, tau, h=1e-5):
    """``d/dt (R(psi) nu)`` by a central difference of RK4 steps of ``+-h`` [s].

    Truncation error ``h^2/6 |d^3 x2/dt^3|``: ~2e-9 at the baselines' commands, and ~5e-7
    of ``max |x2_dot|`` at FTFOSMC's largest (|a_cmd| ~ 8e4 after jumps between random states).
    """
    eta_p, nu_p = plant.rk4_step(eta, nu, tau, h)
    eta_m, nu_m = plant.rk4_step(eta, nu, tau, -h)
    return (world_velocity(eta_p, nu_p) - world_velocity(eta_m, nu_m)) / (2.0 * h)


@pytest.mark.parametrize("kind", ["rbf_ftfosmc", "ftfosmc", "afntsmc", "nftsmc"])
def test_inversion_gives_commanded_world_acceleration(kind):
    """Nominal model = plant, no disturbance: the plant accelerates as commanded.

    The plant's world acceleration ``eta_ddot`` under the controller's ``tau`` comes from the
    plant's ``nu_dot`` (and, as a check of that formula, from integrating the plant). Even
    without a disturbance it contains the plant's own ``f_u`` (C and D act), which is its
    acceleration under ``tau = 0`` less ``S(r) R nu``. ``eta_ddot - f_u`` must be the
    controller's ``a_cmd`` (for the baselines, ``a_cmd`` is checked by hand in
    test_baselines.py).
    """
    plant = CyberShip2()  # the default plant, set B_completed
    c = make_controller(paper_config(kind, {"nominal_model": "B_completed"}), DT)
    rng = np.random.default_rng(3)
    worst = 0.0
    for k in range(50):
        eta = rng.normal(0, [0.3, 0.3, 1.0])
        nu = rng.normal(0, [0.2, 0.1, 0.2])
        r = REF.sample(k * 0.1)
        tau = c.step(k * DT, eta, nu, r.x_r, r.x_r_dot, r.x_r_ddot)
        x2 = world_velocity(eta, nu)
        kinematic = np.array([-nu[2] * x2[1], nu[2] * x2[0], 0.0])
        f_u = plant_world_acceleration(plant, eta, nu, np.zeros(3)) - kinematic
        x1_ddot = plant_world_acceleration(plant, eta, nu, tau)
        assert x1_ddot - f_u == pytest.approx(c.state.acceleration, rel=1e-9, abs=1e-9)
        fd_error = np.abs(integrated_world_acceleration(plant, eta, nu, tau) - x1_ddot).max()
        assert fd_error <= 1e-5 * np.abs(x1_ddot).max() + 1e-6
        worst = max(worst, float(np.abs(kinematic).max()))
    assert worst > 0.02  # S(r) R nu is far above the tolerance, so its sign is tested


def test_model_compensation_cancels_known_dynamics():
    plant = CyberShip2()
    c = make_controller(paper_config("ftfosmc", {"compensation": "model"}), DT)
    eta, nu = np.array([1.0, -2.0, 0.4]), np.array([0.3, -0.1, 0.2])
    r = REF.sample(3.0)
    c.step(0.0, eta, nu, r.x_r, r.x_r_dot, r.x_r_ddot)
    assert c.state.f_hat == pytest.approx(plant.lumped_uncertainty(eta, nu, np.zeros(3)),
                                          abs=1e-12)


def test_saturation_limits_every_axis():
    config = paper_config("ftfosmc", {"saturation": [2.0, 2.0, 1.5],
                                      "ftfosmc_options.initialisation": "rl"})
    c = make_controller(config, DT)
    r = REF.sample(0.0)
    tau = c.step(0.0, np.zeros(3), np.zeros(3), r.x_r, r.x_r_dot, r.x_r_ddot)
    assert np.abs(tau) == pytest.approx([2.0, 2.0, 1.5])
    assert c.state.saturated.all()
    assert np.abs(c.state.tau_unsaturated).min() > 500.0


def test_reset_reproduces_a_fresh_controller():
    c = make_controller(paper_config(), DT)
    def run():
        out = []
        eta = np.array([0.02, -0.01, 0.05])
        for k in range(300):
            r = REF.sample(k * DT)
            out.append(c.step(k * DT, eta, np.array([0.01, 0.0, 0.0]), r.x_r, r.x_r_dot,
                              r.x_r_ddot))
        return np.array(out)
    first = run()
    c.reset()
    assert np.array_equal(run(), first)


def test_rbf_ftfosmc_tracks_and_rejects_the_disturbance():
    c, err, tau = closed_loop(paper_config(), 20.0)
    planar = np.linalg.norm(err[:, :2], axis=1)
    outside = np.nonzero(planar > 0.01)[0]
    settle = (outside[-1] + 1) * DT
    # the eps patch makes the last decade exponential (docs/paper.md#closed-loop-consequences)
    assert 1.0 < settle < 3.0
    assert np.abs(err[-5000:]).max() < 2e-3
    assert np.isfinite(c.state.f_hat).all()


def test_without_estimator_the_heading_disturbance_is_not_rejected():
    _, err_rbf, _ = closed_loop(paper_config(), 20.0)
    _, err_plain, _ = closed_loop(paper_config("ftfosmc"), 20.0)
    assert np.abs(err_plain[-2000:, 2]).max() > 0.01
    assert np.abs(err_rbf[-2000:, 2]).max() < 0.1 * np.abs(err_plain[-2000:, 2]).max()
    # without any disturbance, the plain controller tracks too
    _, err_clean, _ = closed_loop(paper_config("ftfosmc"), 20.0, 0.0)
    assert np.abs(err_clean[-2000:, 2]).max() < 0.01


def test_bounded_and_full_memory_controllers_agree():
    bounded, _, tau_b = closed_loop(paper_config(), 3.0)
    full, _, tau_f = closed_loop(paper_config(values={"ftfosmc_options.memory": "full"}), 3.0)
    assert np.abs(tau_b - tau_f).max() < 1e-6 * np.abs(tau_f).max()


def test_afntsmc_gain_adapts_monotonically_within_bound():
    c = Afntsmc(DT, AfntsmcGains(gamma_k=50.0, k_max=0.5), paper_common())
    gains = []
    for k in range(2000):
        r = REF.sample(k * DT)
        c.step(k * DT, np.array([0.5, -0.5, 0.3]), np.zeros(3), r.x_r, r.x_r_dot, r.x_r_ddot)
        gains.append(c.k_hat.copy())
    gains = np.array(gains)
    assert (np.diff(gains, axis=0) >= 0).all()
    assert gains.max() == pytest.approx(0.5)
    c.reset()
    assert c.k_hat.tolist() == [0.0, 0.0, 0.0]


def test_rbf_estimator_sign_projection_and_basis():
    est = RbfEstimator(RbfConfig(gain=100.0, weight_max=1.0), DT)
    h = est.basis(np.array([-1.5, 0.0, 1.5]), np.array([-1.5, 0.0, 1.5]))
    assert h[0, 0] == pytest.approx(1.0) and h[2, -1] == pytest.approx(1.0)
    d2 = 2 * (0.0 - est.centers[0]) ** 2
    assert h[1, 0] == pytest.approx(np.exp(-d2 / (2 * 3.0**2)))
    # a positive adaptation signal (under-estimate) raises the estimate
    e = np.zeros(3)
    for _ in range(100):
        f, h = est.estimate(e, e)
        est.adapt(h, np.array([1.0, -1.0, 0.0]))
    f, _ = est.estimate(e, e)
    assert f[0] > 0 > f[1] and f[2] == 0.0
    for _ in range(5000):
        est.adapt(h, np.array([1.0, -1.0, 0.0]))
    assert np.linalg.norm(est.weights, axis=1).max() == pytest.approx(1.0)


def test_config_refuses_unknown_and_out_of_range_values():
    with pytest.raises(ParamError, match="ftfosmc.alpha_z"):
        controller_config({"ftfosmc.alpha_z": 0.3})
    with pytest.raises(ParamError, match=r"ftfosmc.m2.*\(0, 1\]"):
        controller_config({"ftfosmc.m2": 1.5})
    with pytest.raises(ParamError, match="write 2.0"):
        controller_config({"rbf.gain": 2})
    with pytest.raises(ParamError, match="controller"):
        controller_config({"controller": "pid"})
    config = controller_config({"controller": "nftsmc", "compensation": "rbf"})
    assert config.common.compensation is Compensation.RBF
    assert make_controller(config, DT).estimator is not None


@pytest.mark.parametrize(("reading", "order"), [("R1", -0.7), ("R2", -1.7)])
def test_eq44_weight_law_uses_the_controllers_fractional_order(reading, order):
    """The literal weight law integrates with D^{d-2}: d = 1.3 (R1) or 0.3 (R2)."""
    c = make_controller(paper_config(values={"ftfosmc_options.reading": reading,
                                             "rbf.law": "fractional_eq44"}), DT)
    assert c.estimator is not None
    assert c.estimator.fractional_order == pytest.approx(order)
