"""The saturation-aware auxiliary system (docs/practical.md#auxiliary-system)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from paper_config import paper_common, paper_config

from usv_control.control.auxiliary import AuxiliarySystem
from usv_control.control.controllers import make_controller
from usv_control.control.controllers.base import CommonOptions, Compensation
from usv_control.control.trajectories import Circle
from usv_sim.parameters import parameter_set
from usv_sim.simulation import VesselSimulation

DT = 0.01


@pytest.mark.parametrize("damping", [1.0, 0.5])
def test_filter_steps_the_second_order_system_exactly(damping):
    w, a, steps = 1.7, 0.3, 250
    aux = AuxiliarySystem(DT, w, damping, (3,))
    for _ in range(steps):
        aux.advance(np.array([a, -a, 0.0]))
    t = steps * DT
    # step response of zeta'' + 2 d w zeta' + w^2 zeta = a from rest, by hand
    if damping == 1.0:
        z = a / w**2 * (1.0 - math.exp(-w * t) * (1.0 + w * t))
        zd = a * t * math.exp(-w * t)
    else:
        wd = w * math.sqrt(1.0 - damping**2)
        s = damping * w
        z = a / w**2 * (1.0 - math.exp(-s * t) * (math.cos(wd * t) + s / wd * math.sin(wd * t)))
        zd = a / wd * math.exp(-s * t) * math.sin(wd * t)
    assert aux.zeta == pytest.approx([z, -z, 0.0], abs=1e-13)
    assert aux.zeta_dot == pytest.approx([zd, -zd, 0.0], abs=1e-13)
    assert aux.zeta[2] == 0.0 and aux.zeta_dot[2] == 0.0  # no deficit: exactly zero
    assert aux.feedback() == pytest.approx(-(w**2 * aux.zeta + 2 * damping * w * aux.zeta_dot))


def _run(common: CommonOptions, kind: str = "ftfosmc", seconds: float = 20.0):
    """Closed loop on the calm paper plant from an offset start; errors, zeta, commands."""
    law = make_controller(dataclasses.replace(paper_config(kind), common=common), DT)
    sim = VesselSimulation(parameter_set("B_completed"), 1e-3, 0.0,
                           np.array([-0.5, 0.4, 0.3]), np.zeros(3))
    ref = Circle()
    errors, zetas, taus = [], [], []
    for k in range(int(round(seconds / DT))):
        r = ref.sample(k * DT)
        tau = law.step(k * DT, sim.eta.copy(), sim.nu.copy(), r.x_r, r.x_r_dot, r.x_r_ddot)
        errors.append(law.state.error.copy())
        zetas.append(np.zeros(3) if law.auxiliary is None else law.auxiliary.zeta.copy())
        taus.append(tau.copy())
        sim.set_command(tau)
        sim.advance(DT)
    return np.array(errors), np.array(zetas), np.array(taus)


def test_the_law_sees_its_unsaturated_loop():
    """With the exact model (no disturbance), e - zeta of a saturated run is the error of the
    unsaturated run: what the actuators could not deliver went into zeta alone."""
    free, _, tau_free = _run(paper_common(compensation=Compensation.MODEL))
    limits = (3.0, 3.0, 0.5)
    sat, zeta, tau = _run(paper_common(compensation=Compensation.MODEL, saturation=limits,
                                       auxiliary_system=True, auxiliary_frequency=1.0,
                                       auxiliary_damping=1.0))
    plain, _, _ = _run(paper_common(compensation=Compensation.MODEL, saturation=limits))
    at_limit = (np.abs(tau) >= np.array(limits) - 1e-12).mean(axis=0)
    assert np.all(at_limit > 0.04)                 # every axis saturated for a while
    assert np.abs(tau_free).max(axis=0).min() > 5.0  # the free run needs far more
    moved = np.abs(sat - free).max(axis=0)
    assert np.all(moved > 0.05)                     # the vessel itself went another way
    # the law's error e - zeta: the free run's, to the discretisation (the hold of a period)
    assert np.all(np.abs(sat - zeta - free).max(axis=0) < 0.01 * moved)
    # and zeta decayed: the saturated run ends where the free one does, unlike without it
    assert np.abs(sat[-1] - free[-1]).max() < 1e-6
    assert np.abs(plain[-1] - free[-1]).max() > 1e-4


@pytest.mark.parametrize("kind", ["rbf_ftfosmc", "afntsmc", "nftsmc"])
def test_bit_identical_when_nothing_saturates(kind):
    _, _, ref = _run(paper_common(), kind, 3.0)
    _, _, aux = _run(paper_common(saturation=(1e3, 1e3, 1e3), auxiliary_system=True), kind,
                     3.0)
    assert np.array_equal(ref, aux)


def test_a_batch_row_is_its_single_run():
    common = paper_common(saturation=(3.0, 3.0, 0.5), auxiliary_system=True)
    starts = np.array([[-0.5, 0.4, 0.3], [1.0, -0.8, -0.4]])
    ref = Circle()

    def loop(batch):
        law = make_controller(dataclasses.replace(paper_config(), common=common), DT,
                              batch=batch)
        eta0 = starts if batch else starts[1]
        sim = VesselSimulation(parameter_set("B_completed"), 1e-3, 1.0, eta0.copy(),
                               np.zeros_like(eta0))
        out = []
        for k in range(300):
            r = ref.sample(k * DT)
            tau = law.step(k * DT, sim.eta.copy(), sim.nu.copy(), r.x_r, r.x_r_dot,
                           r.x_r_ddot)
            out.append(tau.copy())
            sim.set_command(tau)
            sim.advance(DT)
        return np.array(out), law

    batch, law = loop(2)
    single, _ = loop(None)
    assert law.auxiliary.zeta.shape == (2, 3) and law.auxiliary.active
    assert np.array_equal(batch[:, 1], single)
