"""CyberShip II actuator model (usv_sim/actuators.py, docs/actuators.md).

Reference numbers are computed here from the published formulas and coefficients, written out
by hand, not through the model's helpers.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usv_sim.actuators import CS2_ACTUATORS, ActuatorServos, CyberShip2Actuators

TWO_PI = 2.0 * math.pi
MODEL = CyberShip2Actuators()
# 8 / (pi rho D^2) with rho = 1014 kg/m^3, D = 0.060 m
SLIP = 8.0 / (math.pi * 1014.0 * 0.060 ** 2)


def rps(n_rev_per_s: float) -> float:
    return n_rev_per_s * TWO_PI


def test_forward_and_reverse_thrust_by_hand():
    # forward: T = 3.65034e-3 * 20 * 20 - 1.52468e-4 * 20 * 0.5
    assert MODEL.thrust(rps(20.0), 0.5) == pytest.approx(1.460136 - 0.00152468, rel=1e-12)
    # reverse in forward motion: T = 5.10256e-3 * 15 * (-15) - 4.55822e-2 * 15 * 0.4
    assert MODEL.thrust(rps(-15.0), 0.4) == pytest.approx(-1.148076 - 0.2734932, rel=1e-12)
    # forward going astern: T = 3.65034e-3 * 10 * 10 + 1.52468e-4 * 10 * 0.3
    assert MODEL.thrust(rps(10.0), -0.3) == pytest.approx(0.365034 + 0.000457404, rel=1e-12)
    # bow: T3 = 1.56822e-4 * 25 * 25, odd in n3
    assert MODEL.bow_thrust(rps(25.0)) == pytest.approx(0.09801375, rel=1e-12)
    assert MODEL.bow_thrust(rps(-25.0)) == pytest.approx(-0.09801375, rel=1e-12)


def test_dead_zone_between_the_two_laws():
    # u = 0.5: forward law from n_u = 1.52468e-4 / 3.65034e-3 * 0.5 = 0.020884 rev/s
    assert MODEL.thrust(rps(0.02), 0.5) == 0.0
    assert MODEL.thrust(rps(0.03), 0.5) > 0.0
    # u = -0.5: reverse law below n_l = 4.55822e-2 / 5.10256e-3 * (-0.5) = -4.4666 rev/s
    assert MODEL.thrust(rps(-4.4), -0.5) == 0.0
    assert MODEL.thrust(rps(-4.5), -0.5) < 0.0
    assert MODEL.thrust(rps(3.0), -0.5) > 0.0


@pytest.mark.parametrize("u", [-0.6, -0.1, 0.2, 0.9])
def test_thrust_is_continuous_at_the_dead_zone_edges(u):
    edges = [max(0.0, 1.52468e-4 / 3.65034e-3 * u), min(0.0, 4.55822e-2 / 5.10256e-3 * u)]
    for edge in edges:
        for eps in (1e-4, 1e-7):
            below, above = MODEL.thrust(rps(edge - eps), u), MODEL.thrust(rps(edge + eps), u)
            # |dT/dn| <= 2 T_nn |n| + T_nu |u| near the edge (rev/s units)
            slope = 2 * 5.10256e-3 * (abs(edge) + eps) + 4.55822e-2 * abs(u)
            assert abs(above - below) <= 2 * slope * eps + 1e-15
        assert MODEL.thrust(rps(edge), u) == pytest.approx(0.0, abs=1e-15)


def test_rudder_lift_with_slipstream_by_hand():
    thrust = 1.460136 - 0.00152468  # 20 rev/s at u = 0.5
    far = math.sqrt(SLIP * thrust + 0.5 ** 2)
    u_rud = 0.5 + 0.5 * (far - 0.5)
    assert MODEL.rudder_inflow(thrust, 0.5) == pytest.approx(u_rud, rel=1e-12)
    shape = 6.43306 * 0.3 - 5.83594 * 0.3 * 0.3
    assert MODEL.rudder_lift(0.3, thrust, 0.5) == pytest.approx(shape * u_rud ** 2, rel=1e-12)
    # at rest the inflow is the slipstream alone: u_rud = 0.5 sqrt(8 T / (pi rho D^2))
    assert MODEL.rudder_inflow(1.0, 0.0) == pytest.approx(0.5 * math.sqrt(SLIP), rel=1e-12)
    # astern: u_rud = u, reverse coefficients, L = (3.19573 d - 2.34356 |d| d) |u| u
    expected = (3.19573 * 0.2 - 2.34356 * 0.04) * (-0.09)
    assert MODEL.rudder_lift(0.2, 2.0, -0.3) == pytest.approx(expected, rel=1e-12)
    # strong reverse thrust in forward motion: the slipstream term is cut at zero
    assert MODEL.rudder_inflow(-5.0, 0.4) == pytest.approx(0.4 * 0.5, rel=1e-12)


def test_wrench_at_an_operating_point_by_hand():
    u = 0.5
    a = [rps(20.0), rps(-15.0), rps(25.0), 0.3, -0.1]
    t1 = 3.65034e-3 * 400 - 1.52468e-4 * 20 * u
    t2 = -5.10256e-3 * 225 - 4.55822e-2 * 15 * u
    t3 = 1.56822e-4 * 625
    w1 = u + 0.5 * (math.sqrt(SLIP * t1 + u * u) - u)
    w2 = u + 0.5 * (math.sqrt(max(0.0, SLIP * t2 + u * u)) - u)
    l1 = (6.43306 * 0.3 - 5.83594 * 0.09) * w1 * w1
    l2 = (6.43306 * -0.1 + 5.83594 * 0.01) * w2 * w2
    expected = [t1 + t2, t3 + l1 + l2,
                0.078 * t1 - 0.078 * t2 + 0.466 * t3 - 0.549 * (l1 + l2)]
    np.testing.assert_allclose(MODEL.wrench(a, u), expected, rtol=1e-12, atol=1e-15)


def test_positive_rudder_angle_turns_to_port():
    t = MODEL.thrust(rps(25.0), 0.3)
    x, y, n = MODEL.wrench([rps(25.0), rps(25.0), 0.0, 0.2, 0.2], 0.3)
    assert y > 0.0 and n < 0.0  # starboard lift at the stern: bow swings to port
    assert x == pytest.approx(2 * t, rel=1e-12)


def test_zero_force_at_rest():
    for u in (-0.4, 0.0, 0.7):
        assert np.all(MODEL.wrench(np.zeros(5), u) == 0.0)


def test_port_starboard_mirror_symmetry():
    rng = np.random.default_rng(3)
    p = CS2_ACTUATORS
    for _ in range(200):
        a = rng.uniform(p.lower, p.upper)
        u = float(rng.uniform(-0.5, 1.2))
        mirror = [a[1], a[0], -a[2], -a[4], -a[3]]
        x, y, n = MODEL.wrench(a, u)
        np.testing.assert_allclose(MODEL.wrench(mirror, u), [x, -y, -n], rtol=1e-12,
                                   atol=1e-14)


def test_inverses_round_trip():
    for u in (-0.5, 0.0, 0.3, 1.0):
        for n in np.linspace(CS2_ACTUATORS.n_main_min, CS2_ACTUATORS.n_main_max, 41):
            t = MODEL.thrust(n, u)
            if t != 0.0:
                assert MODEL.speed_for_thrust(t, u) == pytest.approx(n, rel=1e-10)
    for d in np.linspace(-MODEL.peak_angle(True), MODEL.peak_angle(True), 21):
        assert MODEL.angle_for_shape(MODEL.lift_shape(d, True), True) == \
            pytest.approx(d, abs=1e-7)
    assert MODEL.peak_angle(True) == pytest.approx(6.43306 / (2 * 5.83594))


# ---------------------------------------------------------------------------- servos
def test_servos_never_exceed_limits_or_rates():
    rng = np.random.default_rng(7)
    p = CS2_ACTUATORS
    servos = ActuatorServos()
    x = servos.values
    for k in range(3000):
        dt = float(rng.choice([1e-3, 1e-2, 0.05]))
        command = rng.uniform(-3.0, 3.0, 5) * p.upper  # often far beyond the limits
        new = servos.step(command, dt)
        assert np.all(new >= p.lower) and np.all(new <= p.upper)
        assert np.all(np.abs(new - x) <= p.rates * dt * (1 + 1e-12)), k
        x = new


@pytest.mark.parametrize("index, step", [(0, 10.0), (2, -8.0), (3, 0.01)])
def test_first_order_step_response(index, step):
    p = CS2_ACTUATORS
    tc = p.time_constants[index]
    assert abs(step) / tc < p.rates[index]  # small step: the rate limit stays inactive
    servos = ActuatorServos()
    command = np.zeros(5)
    command[index] = step
    dt = tc / 50
    for _ in range(50):
        x = servos.step(command, dt)
    assert x[index] == pytest.approx(step * (1.0 - math.exp(-1.0)), rel=1e-9)  # 63.2 %
    assert x[index] / step == pytest.approx(0.6321, abs=1e-4)
    others = np.delete(x, index)
    assert np.all(others == 0.0)


def test_large_step_is_rate_limited():
    p = CS2_ACTUATORS
    servos = ActuatorServos()
    x = servos.step([p.n_main_max, 0, 0, p.delta_max, 0], 0.01)
    assert x[0] == pytest.approx(p.n_main_rate * 0.01)
    assert x[3] == pytest.approx(p.delta_rate * 0.01)


def test_servos_refuse_bad_input():
    servos = ActuatorServos()
    with pytest.raises(ValueError, match="5 finite"):
        servos.step([0, 0, math.nan, 0, 0], 0.01)
    with pytest.raises(ValueError, match="dt must be > 0"):
        servos.step(np.zeros(5), 0.0)
    with pytest.raises(ValueError, match="outside the limits"):
        servos.reset([0, 0, 0, 1.0, 0])


# ---------------------------------------------------------------------------- parameters
@pytest.mark.parametrize("change, message", [
    ({"T_nn_fwd": -1.0}, "T_nn_fwd: must be > 0"),
    ({"tau_rudder": 0.0}, "tau_rudder: must be > 0"),
    ({"k_u": 1.5}, "k_u: must be in"),
    ({"n_main_min": 5.0}, "n_main_min < 0 < n_main_max"),
    ({"delta_max": 2.0}, "delta_min < 0 < delta_max"),
    ({"rho": math.inf}, "rho: expected a finite number"),
    ({"L_dd_rev": -0.1}, "L_dd_rev: must be >= 0"),
])
def test_parameter_validation(change, message):
    with pytest.raises(ValueError, match=message) as info:
        dataclasses.replace(CS2_ACTUATORS, **change)
    assert "\n" not in str(info.value)


def test_published_figures():
    p = CS2_ACTUATORS
    assert (p.main_x, p.main_y, p.rudder_x, p.bow_x) == (-0.499, 0.078, -0.549, 0.466)
    assert (p.T_nn_fwd, p.T_nu_fwd, p.T_nn_rev, p.T_nu_rev, p.T_nn_bow) == \
        (3.65034e-3, 1.52468e-4, 5.10256e-3, 4.55822e-2, 1.56822e-4)
    assert (p.L_d_fwd, p.L_dd_fwd, p.L_d_rev, p.L_dd_rev) == (6.43306, 5.83594, 3.19573, 2.34356)
    assert (p.prop_diameter, p.k_u, p.rho) == (0.060, 0.5, 1014.0)
    assert p.delta_max == pytest.approx(math.radians(35.0))
