"""Anti-windup of the controllers' memory (docs/actuators.md#anti-windup)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from paper_config import paper_common, paper_config

from usv_control.control.controllers import ControllerConfig, make_controller
from usv_control.control.controllers.base import AntiWindup, CommonOptions
from usv_control.control.trajectories import Circle
from usv_sim.parameters import parameter_set
from usv_sim.simulation import VesselSimulation

DT = 1e-2
LIMITS = (2.0, 2.0, 1.5)  # the paper scenario's saturation ablation: yaw saturates throughout


def _config(kind: str, mode: str, saturation=LIMITS, weight_max: float = 5.0) -> ControllerConfig:
    """The paper's law (Table 3, RBF gain 20) with a saturation and an anti-windup mode."""
    return paper_config(kind, {"saturation": list(saturation), "anti_windup": mode,
                               "rbf.weight_max": weight_max})


def _run(config: ControllerConfig, seconds: float, achieved=None, batch: int | None = None):
    """Closed loop on the paper's plant and circle; returns (law, largest weight norm, taus)."""
    law = make_controller(config, DT, batch=batch)
    shape = (3,) if batch is None else (batch, 3)
    sim = VesselSimulation(parameter_set("B_completed"), 1e-3, 1.0, np.zeros(shape),
                           np.zeros(shape))
    ref = Circle()
    w_max, taus = 0.0, []
    for k in range(int(round(seconds / DT))):
        r = ref.sample(k * DT)
        tau = law.step(k * DT, sim.eta.copy(), sim.nu.copy(), r.x_r, r.x_r_dot, r.x_r_ddot)
        taus.append(tau.copy())
        if achieved is not None:
            tau = achieved(tau)
            law.feed_achieved(tau)
        sim.set_command(tau)
        sim.advance(DT)
        if law.estimator is not None:
            w_max = max(w_max, float(np.linalg.norm(law.estimator.weights, axis=-1).max()))
    return law, w_max, np.array(taus)


def test_rbf_weights_wind_up_without_and_stay_bounded_with_freeze():
    # without a projection bound in reach, the saturated yaw axis winds its weights up
    _, none, _ = _run(_config("rbf_ftfosmc", "none", weight_max=1e3), 10.0)
    _, freeze, _ = _run(_config("rbf_ftfosmc", "freeze", weight_max=1e3), 10.0)
    _, back, _ = _run(_config("rbf_ftfosmc", "back_calculation", weight_max=1e3), 10.0)
    assert none > 20.0
    assert freeze < 1.0
    assert back < 0.5 * none
    # with the default bound the weights of `none` sit on the projection (||W|| = W_max)
    _, bounded, _ = _run(_config("rbf_ftfosmc", "none"), 10.0)
    assert bounded == pytest.approx(5.0, rel=1e-9)


def test_afntsmc_gain_frozen_while_saturated():
    law_none, _, _ = _run(_config("afntsmc", "none"), 10.0)
    law_freeze, _, _ = _run(_config("afntsmc", "freeze"), 10.0)
    assert law_none.k_hat[2] > 1.0
    assert law_freeze.k_hat[2] < 0.5 * law_none.k_hat[2]


@pytest.mark.parametrize("kind", ["rbf_ftfosmc", "afntsmc", "ftfosmc"])
@pytest.mark.parametrize("mode", ["freeze", "back_calculation"])
def test_bit_identical_when_nothing_saturates(kind, mode):
    wide = (1e3, 1e3, 1e3)  # limits never reached, achieved == commanded
    _, _, ref = _run(_config(kind, "none", saturation=(0.0, 0.0, 0.0)), 3.0)
    _, _, own = _run(_config(kind, mode, saturation=wide), 3.0)
    _, _, fed = _run(_config(kind, mode, saturation=(0.0, 0.0, 0.0)), 3.0,
                     achieved=lambda tau: tau)
    assert np.array_equal(ref, own)
    assert np.array_equal(ref, fed)


def test_fed_deficit_acts_only_on_its_row():
    """A batch where row 1's command is halved: row 0 stays bit for bit the unsaturated run."""
    half = np.array([[1.0, 1.0, 1.0], [0.5, 0.5, 0.5]])
    cfg = _config("rbf_ftfosmc", "freeze", saturation=(0.0, 0.0, 0.0))
    law, _, taus = _run(cfg, 3.0, achieved=lambda tau: tau * half, batch=2)
    _, _, single = _run(_config("rbf_ftfosmc", "none", saturation=(0.0, 0.0, 0.0)), 3.0)
    assert np.array_equal(taus[:, 0], single)
    assert not np.array_equal(taus[:, 1], single)
    assert np.abs(law.estimator.weights[1]).max() < np.abs(law.estimator.weights[0]).max()


def test_feed_achieved_checks_its_shape():
    law = make_controller(_config("ftfosmc", "freeze"), DT)
    with pytest.raises(ValueError, match="shape"):
        law.feed_achieved(np.zeros(2))
    law.feed_achieved(np.zeros(3))  # before the first step: ignored
    assert dataclasses.is_dataclass(law.options)


def _open_loop(common: CommonOptions, kind: str, steps: int = 300):
    """Feed one fixed state sequence to a law (no plant), every command clipped to 0.2 N.

    The limits bind on every axis from the first step, so every step carries a deficit. The
    same inputs go to every law of a comparison, so what each memory holds differs only by
    what its anti-windup did. Returns ``(surfaces, weights, k_hats)`` per step.
    """
    law = make_controller(dataclasses.replace(paper_config(kind), common=common), DT)
    ref = Circle()
    surfaces, weights, gains = [], [], []
    for k in range(steps):
        t = k * DT
        r = ref.sample(t)
        eta = np.array([0.3 * np.cos(t), -0.2 + 0.1 * t, 0.4 * np.sin(2 * t)])
        nu = np.array([0.1, -0.05 * np.cos(t), 0.02])
        law.step(t, eta, nu, r.x_r, r.x_r_dot, r.x_r_ddot)
        surfaces.append(law.state.surface.copy())
        weights.append(None if law.estimator is None else law.estimator.weights.copy())
        gains.append(getattr(law, "k_hat", np.zeros(3)).copy())
    return np.array(surfaces), weights, np.array(gains)


def _scoped(mode: str, **scope) -> CommonOptions:
    return paper_common(saturation=(0.2, 0.2, 0.2), anti_windup=AntiWindup(mode), **scope)


@pytest.mark.parametrize("mode", ["freeze", "back_calculation"])
def test_default_scope_holds_the_weights_and_leaves_the_surface_integral(mode):
    s_none, w_none, _ = _open_loop(_scoped("none"), "rbf_ftfosmc")
    s_def, w_def, _ = _open_loop(_scoped(mode), "rbf_ftfosmc")
    # the surface integral took every sample as without anti-windup: bit for bit
    assert np.array_equal(s_def, s_none)
    # the weights did not: without anti-windup they adapt, with it they are held back
    grown_none = np.linalg.norm(w_none[-1], axis=-1)
    grown_def = np.linalg.norm(w_def[-1], axis=-1)
    assert grown_none.min() > 1e-3
    assert np.all(grown_def < 0.5 * grown_none)
    if mode == "freeze":  # every axis misses every command: W is held from the second
        # step on (the first step has no deficit yet and adapts as without anti-windup)
        assert np.array_equal(w_def[0], w_none[0])
        assert all(np.array_equal(w, w_def[0]) for w in w_def[1:])


@pytest.mark.parametrize("mode", ["freeze", "back_calculation"])
def test_surface_scope_moves_the_surface_and_not_the_weights(mode):
    s_none, w_none, _ = _open_loop(_scoped("none"), "rbf_ftfosmc")
    s_srf, w_srf, _ = _open_loop(_scoped(mode, anti_windup_rbf=False, anti_windup_surface=True),
                                 "rbf_ftfosmc")
    # the weights see the same adaptation signal sigma = e_dot + g as without anti-windup
    assert all(np.array_equal(a, b) for a, b in zip(w_srf, w_none))
    # the integral I^0.7 g took zero (freeze) or a shrunk g (back-calculation): s moved
    assert np.abs(s_srf - s_none).max() > 1e-3


def test_adaptive_gain_scope():
    _, _, k_none = _open_loop(_scoped("none"), "afntsmc")
    _, _, k_on = _open_loop(_scoped("freeze"), "afntsmc")
    _, _, k_off = _open_loop(_scoped("freeze", anti_windup_adaptive_gain=False), "afntsmc")
    assert k_none[-1].min() > 0.05        # the gain adapts on every axis without anti-windup
    # held from the second step on (the first has no deficit yet and adapts)
    assert np.array_equal(k_on[0], k_none[0])
    assert np.all(k_on[1:] == k_on[0])
    assert np.array_equal(k_off, k_none)  # out of scope: as without anti-windup


def _yaw_deficit(delta: float):
    """``achieved(tau)``: the command plus the wrench ``M [0, 0, delta]``: a deficit of the
    yaw acceleration ``delta`` [rad/s^2] alone, whatever the heading (yaw does not rotate)."""
    column = parameter_set("B_completed").mass_matrix()[:, 2]
    return lambda tau: tau + delta * column


def _fed(mode: str, delta: float, **options) -> np.ndarray:
    """Commands of the unlimited paper law on one fixed state sequence (no plant: the inputs
    are the same whatever the law does), each command fed back with a yaw deficit ``delta``."""
    cfg = _config("rbf_ftfosmc", mode, saturation=(0.0, 0.0, 0.0))
    law = make_controller(dataclasses.replace(
        cfg, common=dataclasses.replace(cfg.common, **options)), DT)
    achieved, ref, taus = _yaw_deficit(delta), Circle(), []
    for k in range(100):
        t = k * DT
        r = ref.sample(t)
        eta = np.array([0.3 * np.cos(t), -0.2 + 0.1 * t, 0.4 * np.sin(2 * t)])
        nu = np.array([0.1, -0.05 * np.cos(t), 0.02])
        taus.append(law.step(t, eta, nu, r.x_r, r.x_r_dot, r.x_r_ddot).copy())
        law.feed_achieved(achieved(taus[-1]))
    return np.array(taus)


def test_freeze_acts_beyond_the_tolerance_only():
    """anti_windup_tolerance: a deficit 0.9 x the tolerance is no deficit (the commands are
    those of the law without anti-windup, bit for bit), 1.1 x it freezes the weights."""
    tol = 1e-3
    none = _fed("none", 0.9 * tol)
    assert np.array_equal(_fed("freeze", 0.9 * tol, anti_windup_tolerance=tol), none)
    assert np.abs(_fed("freeze", 1.1 * tol, anti_windup_tolerance=tol)
                  - _fed("none", 1.1 * tol)).max() > 1e-6


def test_back_calculation_multiplies_the_deficit_by_its_gain():
    """anti_windup_gain k_b: the correction is k_b x deficit, so halving the gain and doubling
    the deficit gives the same commands (to the rounding of ``tau + deficit`` before the law
    takes the difference back: 6e-13 N of 555 N measured; a gain or deficit that entered
    otherwise moves them by ~10 N), a gain of zero is no anti-windup, bit for bit."""
    d = 0.05  # rad/s^2: well beyond the tolerance
    base = _fed("back_calculation", d, anti_windup_gain=1.0)
    np.testing.assert_allclose(_fed("back_calculation", 2 * d, anti_windup_gain=0.5), base,
                               rtol=0.0, atol=1e-9)
    assert np.array_equal(_fed("back_calculation", d, anti_windup_gain=0.0),
                          _fed("none", d))
    assert np.abs(_fed("back_calculation", 2 * d, anti_windup_gain=1.0) - base).max() > 1e-6
    assert np.abs(base - _fed("none", d)).max() > 1e-6
