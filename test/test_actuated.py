"""The simulator's actuator input mode in the core (usv_sim.actuated) and the actuator and
allocator parameter schemas (usv_control.config.nodes): pure numpy, no ROS.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usv_control.config.nodes import (
    ActuatorLimitsConfig,
    actuators_from_values,
    allocator_param_specs,
    allocator_settings,
    simulator_actuator_param_specs,
)
from usv_control.params import ParamError
from usv_sim.actuated import ActuatedSimulation
from usv_sim.actuators import CS2_ACTUATORS, ActuatorServos, CyberShip2Actuators
from usv_sim.simulation import VesselSimulation

CMD = np.array([150.0, 120.0, -80.0, 0.3, 0.25])


def _sim(**kw) -> ActuatedSimulation:
    return ActuatedSimulation(VesselSimulation(None, 1e-3, 0.0, (0.0, 0.0, 0.0),
                                               kw.pop("nu0", (0.3, 0.0, 0.0))), **kw)


def test_same_numbers_as_the_parts_stepped_by_hand():
    """Per step: the wrench of the actuators now, held over the step; then the servos move."""
    sim = _sim()
    sim.set_command(CMD)
    sim.advance(0.3)
    hull = VesselSimulation(None, 1e-3, 0.0, (0.0, 0.0, 0.0), (0.3, 0.0, 0.0))
    servos, model = ActuatorServos(), CyberShip2Actuators()
    for _ in range(300):
        hull.set_command(model.wrench(servos.values, hull.nu[0]))
        hull.advance(1e-3)
        servos.step(CMD, 1e-3)
    assert sim.t == hull.t
    np.testing.assert_array_equal(sim.eta, hull.eta)
    np.testing.assert_array_equal(sim.nu, hull.nu)
    np.testing.assert_array_equal(sim.actuators, servos.values)
    np.testing.assert_array_equal(sim.tau, model.wrench(servos.values, hull.nu[0]))
    assert abs(sim.tau[0]) > 0.5 and abs(sim.tau[2]) > 0.05  # it really pushes and turns


def test_first_step_from_rest_applies_nothing_then_the_servos_lag():
    sim = _sim(nu0=(0.0, 0.0, 0.0))
    assert np.all(sim.tau == 0.0)
    small = np.array([30.0, 25.0, -80.0, 0.2, 0.25])  # slopes within the rate limits
    sim.set_command(small)
    sim.advance(1e-3)
    assert np.all(sim.nu == 0.0) and np.all(sim.eta == 0.0)  # the actuators were at rest
    a = sim.actuators
    tc = CS2_ACTUATORS.time_constants
    np.testing.assert_allclose(a, small * (1.0 - np.exp(-1e-3 / tc)), rtol=1e-12)
    np.testing.assert_array_equal(sim.tau, CyberShip2Actuators().wrench(a, 0.0))


def test_commands_clipped_to_the_limits_and_bad_ones_refused():
    sim = _sim()
    sim.set_command([1e4, -1e4, 0.0, 2.0, -2.0])
    np.testing.assert_array_equal(sim.command, [CS2_ACTUATORS.n_main_max,
                                                CS2_ACTUATORS.n_main_min, 0.0,
                                                CS2_ACTUATORS.delta_max, CS2_ACTUATORS.delta_min])
    held = sim.command
    for bad in ([0.0, 0.0, math.nan, 0.0, 0.0], [1.0, 2.0, 3.0]):
        with pytest.raises(ValueError, match="5 finite"):
            sim.set_command(bad)
        np.testing.assert_array_equal(sim.command, held)
    with pytest.raises(ValueError, match="multiple"):
        sim.advance(0.0015)
    with pytest.raises(ValueError, match="one vessel"):
        ActuatedSimulation(VesselSimulation(None, 1e-3, 0.0, np.zeros((2, 3))))


def test_reset_and_the_initial_actuators():
    start = [50.0, 50.0, 0.0, 0.0, 0.0]
    sim = _sim(initial=start)
    assert sim.tau[0] > 0.3  # propellers spinning from the start
    sim.set_command(CMD)
    sim.advance(0.1)
    sim.reset()
    assert sim.t == 0.0 and np.all(sim.command == 0.0)
    np.testing.assert_array_equal(sim.actuators, start)
    np.testing.assert_array_equal(sim.nu, [0.3, 0.0, 0.0])


def test_watchdog_style_zero_runs_the_servos_down_at_their_rates():
    sim = _sim(initial=[200.0, 200.0, 200.0, 0.5, -0.5])
    sim.set_command(np.zeros(5))
    prev = sim.actuators
    for _ in range(100):
        sim.advance(1e-3)
        a = sim.actuators
        assert np.all(np.abs(a - prev) <= CS2_ACTUATORS.rates * 1e-3 * (1 + 1e-12))
        prev = a
    # the first-order slope 200/0.2 s exceeds the rate limit all the way: a straight ramp
    np.testing.assert_allclose(prev[:3], 200.0 - 0.1 * CS2_ACTUATORS.rates[:3], rtol=1e-12)


# ------------------------------------------------------------------ parameter schemas


def test_actuator_limits_default_to_the_2004_set_and_validate_like_it():
    assert ActuatorLimitsConfig().params() == CS2_ACTUATORS
    assert actuators_from_values({}) == CS2_ACTUATORS
    got = actuators_from_values({"actuators.n_main_max": 100.0, "other": 1}, "usv_simulator.")
    assert got == dataclasses.replace(CS2_ACTUATORS, n_main_max=100.0)
    names = [s.name for s in simulator_actuator_param_specs()]
    assert names == [f"actuators.{f.name}" for f in dataclasses.fields(ActuatorLimitsConfig)]
    assert set(names) < {s.name for s in allocator_param_specs()}


@pytest.mark.parametrize(("key", "value", "message"), [
    ("n_main_min", 0.0, "n_main_min < 0 < n_main_max"),  # the dataclass's rule
    ("delta_min", 0.0, "delta_min < 0 < delta_max"),
    ("n_main_min", 10.0, r"n_main_min: invalid value 10.0; expected \[-10000, 0\]"),
    ("n_bow_max", -1.0, r"n_bow_max: invalid value -1.0; expected \(0, 10000\]"),
    ("delta_max", 1.58, "delta_max: invalid value 1.58"),
    ("tau_rudder", 0.0, r"tau_rudder: invalid value 0.0; expected \(0, 1000\]"),
    ("n_main_rate", -5.0, "n_main_rate: invalid value -5.0"),
    ("tau_main", 5, "a float"),
    ("bogus", 1.0, "unknown parameter"),
])
def test_bad_actuator_limits_one_line_naming_the_field(key, value, message):
    for where in ("usv_simulator.", "usv_allocator."):
        with pytest.raises(ParamError, match=message) as info:
            if where == "usv_simulator.":
                actuators_from_values({f"actuators.{key}": value}, where)
            else:
                allocator_settings({f"actuators.{key}": value}, where)
        text = str(info.value)
        assert "\n" not in text and text.startswith(where + "actuators")


def test_allocator_settings_split_the_sections():
    node, weights, actuators = allocator_settings(
        {"input_timeout_s": 0.2, "allocation.error_weights": (1.0, 2.0, 3.0),
         "actuators.delta_max": 0.5, "use_sim_time": True}, "usv_allocator.")
    assert node.input_timeout_s == 0.2 and weights.error_weights == (1.0, 2.0, 3.0)
    assert actuators.delta_max == 0.5
    with pytest.raises(ParamError, match="usv_allocator.rate_window_s"):
        allocator_settings({"rate_window_s": 0.0}, "usv_allocator.")
    with pytest.raises(ParamError, match="usv_allocator.allocation.bogus: unknown"):
        allocator_settings({"allocation.bogus": 1.0}, "usv_allocator.")
