"""VesselSimulation: the stateful plant shared by the offline runner and the node."""

import math

import numpy as np
import pytest

from usv_sim.cybership2 import CyberShip2
from usv_sim.disturbance import PaperDisturbance
from usv_sim.simulation import VesselSimulation


def test_advance_matches_direct_rk4_with_held_command():
    sim = VesselSimulation(step_s=1e-3, nu0=(0.1, 0.0, 0.0))
    sim.set_command(np.array([1.0, 0.2, -0.1]))
    sim.advance(0.25)
    plant, dist = CyberShip2(), PaperDisturbance()
    eta, nu = np.zeros(3), np.array([0.1, 0.0, 0.0])
    for k in range(250):
        eta, nu = plant.rk4_step(eta, nu, np.array([1.0, 0.2, -0.1]), 1e-3, k * 1e-3, dist)
    assert sim.t == pytest.approx(0.25, abs=1e-15)
    assert np.array_equal(sim.eta, eta) and np.array_equal(sim.nu, nu)


def test_clock_has_no_drift_and_step_multiples_are_enforced():
    sim = VesselSimulation(step_s=1e-3)
    for _ in range(10000):
        sim.advance(1e-3)
    assert sim.t == 10.0
    with pytest.raises(ValueError, match="multiple"):
        sim.advance(1.5e-3)


def test_commands_are_validated_and_reset_restores_start():
    sim = VesselSimulation(eta0=(1.0, 2.0, 0.5))
    with pytest.raises(ValueError):
        sim.set_command(np.array([np.nan, 0.0, 0.0]))
    sim.set_command(np.array([2.0, 0.0, 0.0]))
    sim.advance(0.5)
    assert sim.nu[0] > 0.0
    sim.reset()
    assert sim.t == 0.0 and sim.eta.tolist() == [1.0, 2.0, 0.5] and sim.tau.tolist() == [0, 0, 0]


def test_ground_truth_is_the_plant_lumped_uncertainty():
    """``f_u`` as defined by ``x1_ddot = S(r) x2 + R M^-1 tau + f_u`` (x2 = R nu).

    Definition: docs/paper.md#lumped-uncertainty.

    ``x1_ddot`` is measured on the simulated trajectory under a known held ``tau`` by a central
    difference of ``x2`` over one RK4 step ``h`` either side. Its error is
    ``h^2/6 |d^3 x2/dt^3|`` (measured 1.5e-8 at h = 1e-3 and 1.5e-10 at h = 1e-4: it scales
    as h^2), so 1e-8 at h = 1e-4 leaves a 60x margin; getting ``delta`` one step late would
    already move ``f_u`` by ~2e-6.
    """
    h = 1e-4
    # inertia of set B_completed written out (m - X_udot, m - Y_vdot, m xg, Iz - N_rdot)
    M = np.array([[25.8, 0.0, 0.0], [0.0, 33.8, 23.8 * 0.046], [0.0, 23.8 * 0.046, 2.76]])
    tau = np.array([1.5, -0.8, 0.4])
    sim = VesselSimulation(step_s=h, eta0=(0.5, -0.3, 0.7), nu0=(0.3, -0.1, 0.2))
    sim.set_command(tau)

    def x2():
        c, s = math.cos(sim.eta[2]), math.sin(sim.eta[2])
        u, v, r = sim.nu
        return np.array([c * u - s * v, s * u + c * v, r])

    sim.advance(1.0 - h)
    before = x2()
    sim.advance(h)
    assert sim.t == pytest.approx(1.0)
    psi, r, now, f_u = sim.eta[2], sim.nu[2], x2(), sim.lumped_uncertainty()
    sim.advance(h)
    x1_ddot = (x2() - before) / (2.0 * h)
    R = np.array([[math.cos(psi), -math.sin(psi), 0.0], [math.sin(psi), math.cos(psi), 0.0],
                  [0.0, 0.0, 1.0]])
    expected = x1_ddot - np.array([-r * now[1], r * now[0], 0.0]) - R @ np.linalg.solve(M, tau)
    assert f_u == pytest.approx(expected, abs=1e-8)
    assert np.abs(f_u).max() > 0.05  # not trivially small: damping and eq. 48 act
    assert sim.healthy
