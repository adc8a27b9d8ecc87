"""Vessel models from YAML: loading, the physical check, the lookup, and a second hull's dynamics.

The shoebox hull of ``config/vessels/shoebox_24kg.yaml`` is checked against the independent
implementation of the same hull in ``test/foreign_ned_vessel.py`` (diagonal mass, its own
Coriolis and damping), so the generic model is tested on a vessel that is not CyberShip II.
"""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from usv_sim.cybership2 import CyberShip2
from usv_sim.parameters import (
    SET_A,
    SET_B_COMPLETED,
    VesselModelError,
    load_vessel_file,
    parameter_set,
    physical_problems,
    write_vessel_file,
)

REPO = Path(__file__).resolve().parents[1]
SHOEBOX = REPO / "config" / "vessels" / "shoebox_24kg.yaml"


def foreign():
    spec = importlib.util.spec_from_file_location("foreign_ned_vessel",
                                                  REPO / "test" / "foreign_ned_vessel.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_shoebox_file_is_the_foreign_stacks_hull():
    hull = foreign()
    plant = CyberShip2(parameter_set(str(SHOEBOX)))
    np.testing.assert_allclose(plant.M, hull.M, rtol=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = np.concatenate([rng.uniform(-5, 5, 2), rng.uniform(-3, 3, 1),
                            rng.uniform(-1, 1, 2), rng.uniform(-0.5, 0.5, 1)])
        tau = rng.uniform(-2, 2, 3)
        eta_dot, nu_dot = plant.state_derivative(x[:3], x[3:], tau)
        np.testing.assert_allclose(np.concatenate([eta_dot, nu_dot]), hull.derivative(x, tau),
                                   rtol=1e-10, atol=1e-13)


def test_presets_are_physical_and_set_a_coupling_is_why_coupling_is_not_required_to_dissipate():
    assert physical_problems(SET_B_COMPLETED) == [] and physical_problems(SET_A) == []
    # Set A at nu = (0, 0.1 m/s, -0.2 rad/s), by hand: d22 = 0.88965 + 36.47287 * 0.1 + 0.805
    # * 0.2, d23 = 7.25 + 0.845 * 0.1 + 3.45 * 0.2, d32 = -0.0313 - 3.95645 * 0.1 - 0.13 * 0.2,
    # d33 = 1.9 - 0.08 * 0.1 + 0.75 * 0.2; nu' D nu = v (d22 v + d23 r) + r (d32 v + d33 r)
    v, r = 0.1, -0.2
    d22, d23 = 0.88965 + 3.647287 + 0.161, 7.25 + 0.0845 + 0.69
    d32, d33 = -0.0313 - 0.395645 - 0.026, 1.9 - 0.008 + 0.15
    by_hand = v * (d22 * v + d23 * r) + r * (d32 * v + d33 * r)
    nu = np.array([0.0, v, r])
    power = nu @ CyberShip2(SET_A).damping(nu) @ nu
    assert power == pytest.approx(by_hand, rel=1e-9) and power < -0.02  # it injects energy


@pytest.mark.parametrize("change, reason", [
    ({"xg": 0.46}, "mass matrix M = M_RB + M_A not positive definite"),
    ({"Y_rdot": -1.0}, "mass matrix not symmetric: m23 = 1.09 != m32 = 1.09"),
    ({"m": -1.0}, "mass m = -1 kg is not positive"),
    ({"N_r": 0.5}, "negative yaw damping at 0 rad/s (N_r, N_rr"),
    ({"X_u": 0.0, "X_uu": 0.0, "X_uuu": 1.0}, "negative surge damping at 5 m/s"),
    ({"Y_vv": 2.0}, "negative sway damping at 2 m/s"),
    ({"Iz": float("nan")}, "non-finite coefficient(s): Iz"),
])
def test_unphysical_models_are_refused_with_the_reason(change, reason):
    params = dataclasses.replace(SET_B_COMPLETED, **change)
    if "Y_rdot" in change:  # 23.8 * 0.046 - (-1.0) = 2.0948 against 1.0948
        reason = "mass matrix not symmetric: m23 = 2.0948 != m32 = 1.0948"
    assert any(reason in p for p in physical_problems(params)), physical_problems(params)


def test_a_quadratic_surge_drag_that_only_dips_is_still_physical():
    # d11(u) = 0.72 - 3 u + 5.87 u^2 > 0 everywhere (discriminant 9 - 4 * 0.72 * 5.87 < 0)
    params = dataclasses.replace(SET_B_COMPLETED, X_uu=3.0)
    assert physical_problems(params) == []


def test_file_round_trip_is_exact_and_defaults_are_zero(tmp_path: Path):
    path = write_vessel_file(SET_A, tmp_path / "a.yaml", "Set A\nsecond line")
    assert path.read_text().startswith("# Set A\n# second line\nvessel:\n")
    assert load_vessel_file(path) == SET_A
    minimal = tmp_path / "minimal.yaml"
    minimal.write_text("vessel:\n  m: 10.0\n  Iz: 1.0\n  X_u: -1.0\n  Y_v: -2.0\n  N_r: -0.5\n")
    p = load_vessel_file(minimal)
    assert p.name == "minimal" and p.m == 10.0 and p.X_udot == 0.0 and p.N_rr == 0.0


@pytest.mark.parametrize("text, reason", [
    ("vessel: [1, 2]\n", "needs a top-level 'vessel:' mapping"),
    ("vessel:\n  m: 1.0\n  Iz: 1.0\n  X_dot: 3\n", "vessel.X_dot: unknown coefficient"),
    ("vessel:\n  Iz: 1.0\n", "vessel.m is required"),
    ("vessel:\n  m: heavy\n  Iz: 1.0\n", "vessel.m: 'heavy' is not a number"),
    ("vessel:\n  m: 1.0\n  Iz: 1.0\n   N_r: [\n", "malformed YAML (line 4)"),
    ("vessel:\n  m: 10.0\n  Iz: 1.0\n  N_r: 0.5\n", "not a physical vessel model: negative yaw"),
])
def test_bad_files_are_refused_with_the_reason(tmp_path: Path, text, reason):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(VesselModelError, match=reason.replace("(", r"\(").replace(")", r"\)")):
        load_vessel_file(path)


def test_lookup_by_name_or_path(tmp_path: Path):
    assert parameter_set("A") is SET_A
    with pytest.raises(ValueError, match="unknown vessel model 'C'; valid: 'B_completed', 'A' "
                                         "or a vessel file"):
        parameter_set("C")
    with pytest.raises(VesselModelError, match="vessel file not found: nowhere.yaml"):
        parameter_set("nowhere.yaml")
    path = write_vessel_file(dataclasses.replace(SET_A, name="copy"), tmp_path / "c.yaml")
    assert parameter_set(str(path)).name == "copy"
    path.write_text(path.read_text().replace("name: copy", "name: edited"))
    import os
    os.utime(path, ns=(1, 2))  # a new modification time: the file is read again
    assert parameter_set(str(path)).name == "edited"


def test_the_nodes_take_a_preset_or_a_vessel_file():
    from usv_control.config.nodes import simulator_param_specs
    from usv_control.control.controllers import controller_param_specs
    from usv_control.params import ParamError

    for spec in (simulator_param_specs()[0],
                 next(s for s in controller_param_specs() if s.name == "nominal_model")):
        assert spec.validate("A") == "A"
        assert spec.validate("config/vessels/shoebox_24kg.yaml").endswith(".yaml")
        with pytest.raises(ParamError, match="expected one of B_completed, A or a file "
                                             r"\(\*.yaml, \*.yml\)"):
            spec.validate("shoebox")
