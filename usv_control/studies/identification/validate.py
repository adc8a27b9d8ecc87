"""Judge a fitted model on data it was not fitted on: one-step and free-run prediction.

* **one step**: from each measured state, the model under the recorded wrench for one sample
  interval; its body velocity against the next measured one (RMS per axis);
* **free run**: from the first state of the held-out part, the model alone under the recorded
  wrenches for all of it (RK4, at most ``step_s`` per sub-step); its position and heading
  against the measured ones: the error a controller's model would make over that horizon.

Frames: world NED, body FRD; SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usv_control.studies.identification.fit import Record
from usv_sim.cybership2 import CyberShip2
from usv_sim.kinematics import wrap_angle
from usv_sim.parameters import CyberShip2Params

__all__ = ["Prediction", "free_run", "predict"]


def _advance(plant: CyberShip2, eta: np.ndarray, nu: np.ndarray, tau: np.ndarray,
             duration: float, step_s: float) -> tuple[np.ndarray, np.ndarray]:
    n = max(1, math.ceil(duration / step_s - 1e-9))
    h = duration / n
    for _ in range(n):
        eta, nu = plant.rk4_step(eta, nu, tau, h, 0.0, None)
    return eta, nu


def free_run(params: CyberShip2Params, record: Record, step_s: float = 1e-3
             ) -> tuple[np.ndarray, np.ndarray]:
    """The model's own trajectory from ``record``'s first state under its wrenches.

    Returns:
        ``(eta, nu)``, each (N, 3), at the record's stamps.
    """
    plant = CyberShip2(params)
    eta, nu = record.eta[0].copy(), record.nu[0].copy()
    out_eta, out_nu = [eta], [nu]
    for k in range(len(record.t) - 1):
        eta, nu = _advance(plant, eta, nu, record.tau[k], record.t[k + 1] - record.t[k],
                           step_s)
        out_eta.append(eta)
        out_nu.append(nu)
    return np.array(out_eta), np.array(out_nu)


@dataclass(frozen=True)
class Prediction:
    """How well a model predicts a record.

    Attributes:
        one_step_rms: RMS of the one-interval body-velocity error [m/s, m/s, rad/s].
        position_rms_m: RMS of the free-run position error [m].
        position_max_m: Largest free-run position error [m].
        heading_rms_rad: RMS of the free-run heading error [rad].
        duration_s: Length of the record [s].
        eta: The free-run poses (N, 3), for figures.
    """

    one_step_rms: np.ndarray
    position_rms_m: float
    position_max_m: float
    heading_rms_rad: float
    duration_s: float
    eta: np.ndarray


def predict(params: CyberShip2Params, record: Record, step_s: float = 1e-3) -> Prediction:
    """One-step and free-run prediction errors of ``params`` on ``record``."""
    plant = CyberShip2(params)
    errors = []
    for k in range(len(record.t) - 1):
        _, nu = _advance(plant, record.eta[k], record.nu[k], record.tau[k],
                         record.t[k + 1] - record.t[k], step_s)
        errors.append(nu - record.nu[k + 1])
    one_step = np.sqrt(np.mean(np.square(errors), axis=0))
    eta, _ = free_run(params, record, step_s)
    position = np.hypot(*(eta[:, :2] - record.eta[:, :2]).T)
    heading = wrap_angle(eta[:, 2] - record.eta[:, 2])
    return Prediction(one_step, math.sqrt(float(np.mean(position ** 2))),
                      float(position.max()), math.sqrt(float(np.mean(heading ** 2))),
                      float(record.t[-1] - record.t[0]), eta)
