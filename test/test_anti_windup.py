"""Anti-windup of the controllers' memory (docs/actuators.md#anti-windup)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from usv_control.control.controllers import ControllerConfig, make_controller
from usv_control.control.controllers.base import AntiWindup, CommonOptions
from usv_control.control.rbf import RbfConfig
from usv_control.control.trajectories import Circle
from usv_sim.parameters import parameter_set
from usv_sim.simulation import VesselSimulation

DT = 1e-2
LIMITS = (2.0, 2.0, 1.5)  # the paper scenario's saturation ablation: yaw saturates throughout


def _config(kind: str, mode: str, saturation=LIMITS, weight_max: float = 5.0) -> ControllerConfig:
    common = CommonOptions(saturation=saturation, anti_windup=AntiWindup(mode))
    return ControllerConfig(kind=kind, common=common, rbf=RbfConfig(weight_max=weight_max))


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
