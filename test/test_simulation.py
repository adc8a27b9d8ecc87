"""VesselSimulation: the stateful plant shared by the offline runner and the node."""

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
    sim = VesselSimulation(nu0=(0.3, -0.1, 0.2))
    sim.advance(0.1)
    expected = CyberShip2().lumped_uncertainty(sim.eta, sim.nu, PaperDisturbance()(0.1))
    assert sim.lumped_uncertainty() == pytest.approx(expected, abs=1e-15)
    assert sim.healthy
