"""One registry of laws: names, parameter sections, configs and the factory come from it, so a
fifth law is one module (test/toy_law.py) and one line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_control.control.controllers import (
    CONTROLLER_NAMES,
    LAWS,
    ControllerConfig,
    Law,
    controller_config,
    controller_param_specs,
    make_controller,
)
from usv_control.control.controllers.registry import section_types
from usv_control.params import ParamError


@pytest.fixture
def toy(monkeypatch):
    from toy_law import ToyPd, ToyPdGains

    monkeypatch.setitem(LAWS, "toy_pd", Law(ToyPd, {"toy_pd": ToyPdGains}))  # the one line
    return ToyPd


def test_the_built_in_laws_are_the_registry():
    assert tuple(CONTROLLER_NAMES) == ("rbf_ftfosmc", "ftfosmc", "afntsmc", "nftsmc")
    assert list(section_types()) == ["", "ftfosmc", "ftfosmc_options", "afntsmc", "nftsmc",
                                     "rbf"]
    for name in CONTROLLER_NAMES:
        law = make_controller(controller_config({"controller": name}), 0.01)
        assert law.name == name


def test_a_fifth_law_takes_one_module_and_one_line(toy):
    assert "toy_pd" in CONTROLLER_NAMES and CONTROLLER_NAMES[-1] == "toy_pd"
    names = {s.name for s in controller_param_specs()}
    assert {"toy_pd.kp", "toy_pd.kd"} <= names  # its YAML / ROS parameters
    config = controller_config({"controller": "toy_pd", "toy_pd.kp": 4.0, "toy_pd.kd": 3.0})
    assert (config.toy_pd.kp, config.toy_pd.kd) == (4.0, 3.0)
    law = make_controller(config, 0.01)
    assert isinstance(law, toy)
    # the law by hand: psi = 0, at rest, a 1 m surge error against a reference at rest:
    # a = -kp e = -4 m/s^2 in x, tau = M a (no velocity terms at rest), then the common
    # options' force limits (the working defaults, [2, 2, 1.5])
    eta, nu, zero = np.array([1.0, 0.0, 0.0]), np.zeros(3), np.zeros(3)
    tau = law.step(0.0, eta, nu, zero, zero, zero)
    want = law.model.M @ np.array([-4.0, 0.0, 0.0])
    assert np.allclose(law.state.tau_unsaturated, want, rtol=0, atol=1e-12)
    limits = np.array(config.common.saturation)
    assert np.array_equal(tau, np.clip(want, -limits, limits))
    assert law.state.surface[0] == pytest.approx(4.0 / 3.0)
    with pytest.raises(ParamError, match="toy_pd.kp"):
        controller_config({"controller": "toy_pd", "toy_pd.kp": -1.0})


def test_a_fifth_law_runs_the_closed_loop(toy):
    """Offline, through the same runner as the paper's laws: PD settles a 0.5 m offset."""
    from usv_sim.cybership2 import CyberShip2
    from usv_sim.parameters import parameter_set

    law = make_controller(controller_config({"controller": "toy_pd"}), 0.01)
    plant = CyberShip2(parameter_set("B_completed"))
    eta, nu, zero = np.array([0.5, 0.0, 0.0]), np.zeros(3), np.zeros(3)
    for k in range(2000):  # 20 s, explicit Euler at the control period
        tau = law.step(0.01 * k, eta, nu, zero, zero, zero)
        nu = nu + 0.01 * plant.M_inv @ (tau - plant.coriolis(nu) @ nu - plant.damping(nu) @ nu)
        c, s = math.cos(eta[2]), math.sin(eta[2])
        eta = eta + 0.01 * np.array([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2]])
    assert np.linalg.norm(eta[:2]) < 1e-3


def test_unknown_and_conflicting_laws_are_refused(monkeypatch):
    from toy_law import ToyPd, ToyPdGains

    with pytest.raises(ParamError, match="unknown law 'nope'"):
        make_controller(ControllerConfig(kind="nope"), 0.01)
    monkeypatch.setitem(LAWS, "clash", Law(ToyPd, {"ftfosmc": ToyPdGains}))
    with pytest.raises(ValueError, match="section 'ftfosmc'"):
        section_types()
