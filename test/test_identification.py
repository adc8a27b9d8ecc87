"""Identification: the manoeuvre, the velocity fit, the model fit, the prediction, the tools.

Expectations are known models (CyberShip II's presets, the shoebox hull) that generated the
data, analytic motions for the velocity fit, and by-hand bookkeeping for the mass split.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from usv_control.control.excitation import (
    SIDE_LEVELS,
    SURGE_LEVELS,
    ExcitationConfig,
    ExcitationSequence,
)
from usv_control.studies.identification.fit import (
    COEFFICIENTS,
    Record,
    fit_model,
    params_from_theta,
    true_theta,
    velocity_from_pose,
)
from usv_control.studies.identification.validate import free_run, predict
from usv_sim.parameters import SET_A, load_vessel_file, parameter_set
from usv_sim.simulation import VesselSimulation

REPO = Path(__file__).resolve().parents[1]


def simulate(params, config: ExcitationConfig, rate_hz: float = 50.0) -> Record:
    """The exact state at ``rate_hz`` under the manoeuvre (commands at the same instants)."""
    sequence = ExcitationSequence(config)
    sim = VesselSimulation(params, 1e-3, 0.0)
    n = int(config.duration_s * rate_hz)
    period = 1.0 / rate_hz
    t, eta, nu, tau = [], [], [], []
    for k in range(n):
        command = sequence(k * period)
        t.append(sim.t)
        eta.append(sim.eta.copy())
        nu.append(sim.nu.copy())
        tau.append(command)
        sim.set_command(command)
        sim.advance(period)
    return Record(np.array(t), np.array(eta), np.array(nu), np.array(tau))


def test_the_manoeuvre_is_seeded_bounded_and_ends():
    config = ExcitationConfig(limits=(2.0, 1.0, 0.5), hold_s=3.0, seed=4, duration_s=240.0)
    seq = ExcitationSequence(config)
    values = np.array([seq(t) for t in np.arange(0.0, 240.0, 1.5)])
    assert np.all(np.abs(values) <= [2.0, 1.0, 0.5])
    assert set(np.round(values[:, 0] / 2.0, 9)) <= set(SURGE_LEVELS)
    assert set(np.round(values[:, 1], 9)) <= set(SIDE_LEVELS)
    assert all(len(set(values[:, k])) >= 4 for k in range(3))  # each axis varies
    assert seq(1.0).tolist() == seq(2.9).tolist()  # held for hold_s
    assert seq(240.0).tolist() == [0.0, 0.0, 0.0] and seq(-0.1).tolist() == [0.0, 0.0, 0.0]
    again = ExcitationSequence(config)
    assert all(again(t).tolist() == seq(t).tolist() for t in (0.5, 100.0, 239.0))
    other = ExcitationSequence(dataclasses.replace(config, seed=5))
    assert any(other(t).tolist() != seq(t).tolist() for t in np.arange(0.0, 240.0, 3.0))


def test_velocity_from_pose_is_exact_on_a_cubic_motion():
    t = np.arange(0.0, 10.0, 0.02)
    x, y, psi = 0.1 * t ** 3 - t, 0.5 * t ** 2, 0.02 * t ** 3 - 0.3 * t  # order 3: exact
    xd, yd, psid = 0.3 * t ** 2 - 1.0, t, 0.06 * t ** 2 - 0.3
    eta, nu = velocity_from_pose(t, np.column_stack([x, y, psi]), 1.0, 3)
    u = np.cos(psi) * xd + np.sin(psi) * yd
    v = -np.sin(psi) * xd + np.cos(psi) * yd
    np.testing.assert_allclose(nu, np.column_stack([u, v, psid]), atol=1e-9)
    with pytest.raises(ValueError, match="uniformly spaced"):
        velocity_from_pose(np.r_[t[:10], t[11:]], np.column_stack([x, y, psi])[np.r_[0:10, 11:500]])


def test_the_fit_recovers_set_a_from_exact_data():
    """Set A (coupled damping that is not dissipative on its own) from 240 s at 50 Hz."""
    record = simulate(SET_A, ExcitationConfig(limits=(2.0, 2.0, 1.5), duration_s=240.0))
    fit = fit_model(record, "a", window_s=3.0)
    truth = true_theta(SET_A)
    rel = np.abs(fit.theta - truth) / np.abs(truth)
    by_name = dict(zip(COEFFICIENTS, rel))
    for name in ("m11", "m22", "m23", "m33", "X_u", "Y_v", "Y_r", "N_r", "Y_vv", "N_vv"):
        assert by_name[name] < 0.01, (name, by_name[name])
    assert fit.at_bound == ()
    # and its free run over 20 s of the record (not fitted on the model's own integrator
    # steps: the fit saw 50 Hz samples) stays within a centimetre
    tail = record.between(200.0, 220.0)
    assert predict(fit.params, tail).position_max_m < 0.01


def test_the_true_model_reproduces_its_own_record():
    record = simulate(parameter_set("B_completed"),
                      ExcitationConfig(limits=(2.0, 2.0, 1.5), duration_s=20.0))
    eta, nu = free_run(parameter_set("B_completed"), record)
    assert np.abs(eta - record.eta).max() < 1e-9 and np.abs(nu - record.nu).max() < 1e-9


def test_a_manoeuvre_without_yaw_gives_no_model():
    config = ExcitationConfig(limits=(2.0, 1e-9, 1e-9), duration_s=60.0)
    record = simulate(parameter_set("B_completed"), config)
    record = Record(record.t, record.eta, record.nu * [1.0, 0.0, 0.0], record.tau * [1, 0, 0])
    with pytest.raises(ValueError, match="not physical .*excite the vessel more"):
        fit_model(record)


def test_the_mass_split_keeps_the_mass_matrix():
    theta = true_theta(SET_A)
    as_rigid = params_from_theta(theta, "x")
    split = params_from_theta(theta, "y", rigid_body=(23.8, 1.76, 0.046))
    for p in (as_rigid, split):
        np.testing.assert_allclose(p.mass_matrix(), SET_A.mass_matrix(), rtol=1e-12)
    assert as_rigid.m == theta[0] and as_rigid.X_udot == 0.0 and as_rigid.xg == 0.0
    assert split.X_udot == pytest.approx(SET_A.X_udot) and split.Y_vdot == pytest.approx(-10.0)
    assert split.N_rdot == pytest.approx(-1.0) and split.Y_rdot == pytest.approx(0.0, abs=1e-12)


def test_excite_and_identify_over_dds(tmp_path: Path):
    """``usv excite`` (lockstep, the lab's pose-only motion capture) then ``usv identify``:
    60 s of manoeuvre, the last 10 s held out."""
    pytest.importorskip("rclpy")
    from rostest import ros_env

    env = ros_env(95, tmp_path)
    usv = [sys.executable, "-m", "usv_control.apps.cli"]
    scenario = REPO / "config" / "scenarios" / "identify_cybership2.yaml"
    out = tmp_path / "excite"
    run = subprocess.run([*usv, "excite", str(scenario), "--out", str(out), "--duration", "60",
                          "--domain", "95"], env=env, cwd=REPO, capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    vessel = tmp_path / "cs2.yaml"
    fit = subprocess.run([*usv, "identify", str(out / "bag"), "--out", str(vessel),
                          "--holdout-s", "10", "--truth", "B_completed"], env=env, cwd=REPO,
                         capture_output=True, text=True, timeout=300)
    assert fit.returncode == 0, fit.stderr[-3000:]
    assert "/pose" in fit.stderr and "/excite/command (stamped)" in fit.stderr
    model = load_vessel_file(vessel)
    np.testing.assert_allclose(model.mass_matrix(), parameter_set("B_completed").mass_matrix(),
                               rtol=0.05)
    report = (tmp_path / "cs2_report.md").read_text()
    assert "| `N_r` | kg m^2/s |" in report and (tmp_path / "cs2_prediction.png").stat().st_size
    # the bad inputs: one line each
    for args, reason in ((["--out", str(tmp_path / "x.txt")], "a vessel file ends in .yaml"),
                         (["--out", str(vessel), "--holdout-s", "59"], "too short"),
                         (["--out", str(vessel), "--mass", "20"], "--mass and --inertia")):
        bad = subprocess.run([*usv, "identify", str(out / "bag"), *args], env=env, cwd=REPO,
                             capture_output=True, text=True, timeout=300)
        assert bad.returncode == 2 and reason in bad.stderr, bad.stderr
    assert math.isfinite(model.N_r)
