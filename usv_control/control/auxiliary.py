"""Saturation-aware auxiliary system: the part of the error the actuators could not close.

Per world axis, a second-order linear filter driven by the acceleration deficit
``delta_a = a_achieved - a_cmd`` of the last command (docs/practical.md#auxiliary-system)::

    zeta'' = -w^2 zeta - 2 d w zeta' + delta_a

The law then works on ``e - zeta`` (and ``e_dot - zeta'``) instead of the error, and adds
``-(w^2 zeta + 2 d w zeta')`` to its acceleration, so that on the nominal plant the error it
sees obeys its own closed loop exactly as without saturation: what the actuators did not
deliver goes into ``zeta``, not into the law's memories (sliding surface, fractional integrals,
adaptive gains). ``zeta`` is the bounded response of a stable filter to a bounded deficit and
decays to zero at the filter's rate once the commands are met. With no deficit ``zeta`` stays
exactly zero and the law is bit for bit the one without the system. The scheme is the
"auxiliary design system" of constrained-input adaptive control (Chen, Ge and Ren, Automatica
47(3), 2011), written here in the acceleration domain of these laws.

Discretisation: the deficit is held over the control period (it is that of the last command)
and the filter is stepped exactly (zero-order hold, matrix exponential computed once). Every
operation is element-wise, so a batch row gets the numbers of its single run.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

__all__ = ["AuxiliarySystem"]


class AuxiliarySystem:
    """``(zeta, zeta')`` per world axis, stepped once per control period.

    Args:
        dt: Control period [s].
        frequency: Natural frequency ``w`` [rad/s] (> 0).
        damping: Damping ratio ``d`` (> 0).
        shape: ``(3,)`` for one vessel, ``(N, 3)`` for a batch.
    """

    def __init__(self, dt: float, frequency: float, damping: float,
                 shape: tuple[int, ...]) -> None:
        if not (dt > 0.0 and frequency > 0.0 and damping > 0.0):
            raise ValueError("auxiliary system: dt, frequency and damping must be > 0, got "
                             f"{dt}, {frequency}, {damping}")
        w = float(frequency)
        self.k1, self.k2 = w * w, 2.0 * float(damping) * w
        # exact ZOH of x' = A x + b delta_a, x = (zeta, zeta'): the augmented exponential
        aug = np.zeros((3, 3))
        aug[0, 1] = 1.0
        aug[1, 0], aug[1, 1], aug[1, 2] = -self.k1, -self.k2, 1.0
        phi = expm(aug * dt)
        (self._p00, self._p01, self._g0), (self._p10, self._p11, self._g1) = (
            phi[0].tolist(), phi[1].tolist())
        self.shape = shape
        self.reset()

    def reset(self) -> None:
        """Zero state."""
        self.zeta = np.zeros(self.shape)
        self.zeta_dot = np.zeros(self.shape)

    @property
    def active(self) -> bool:
        """Some axis holds a non-zero state."""
        return bool(np.any(self.zeta != 0.0) or np.any(self.zeta_dot != 0.0))

    def advance(self, deficit: np.ndarray) -> None:
        """Step one period under the held ``deficit`` [m/s^2, m/s^2, rad/s^2] (world)."""
        z, zd = self.zeta, self.zeta_dot
        self.zeta = self._p00 * z + self._p01 * zd + self._g0 * deficit
        self.zeta_dot = self._p10 * z + self._p11 * zd + self._g1 * deficit

    def feedback(self) -> np.ndarray:
        """``-(w^2 zeta + 2 d w zeta')``, the term added to the law's acceleration."""
        return -(self.k1 * self.zeta + self.k2 * self.zeta_dot)
