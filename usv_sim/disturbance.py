"""External disturbances acting on the vessel, in the body frame.

A disturbance is a callable ``t [s] -> delta`` with ``delta = [dX N, dY N, dN N·m]`` in the body
frame (FRD), added to ``tau`` in ``M nu_dot + C nu + D nu = tau + delta``. The classes here also
offer ``components(t)``, returning three floats, which
:meth:`usv_sim.cybership2.CyberShip2.rk4_step` uses to avoid a numpy array per RK stage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["MEAN_N", "MEAN_X", "MEAN_Y", "Disturbance", "NoDisturbance", "PaperDisturbance"]

#: Eq. 48 means A_i [N, N, N m] of delta_i = A_i (1 + a_i f_i(w_i t)).
MEAN_X, MEAN_Y, MEAN_N = 11.0 / 12.0, 25.0 / 179.0, 950.0 / 636.0


@runtime_checkable
class Disturbance(Protocol):
    """Body-frame disturbance ``t [s] -> [dX N, dY N, dN N·m]``."""

    def __call__(self, t: float) -> np.ndarray:
        """Return the body-frame disturbance (3,) at time ``t`` [s]."""
        ...


@dataclass(frozen=True)
class PaperDisturbance:
    """The paper's disturbance, eq. 48, applied in the body frame (as in eq. 8).

    ``delta(t) = scale * [11/12 (1 + 0.1 sin 0.2t), 25/179 (1 + 0.3 cos 0.4t),
    950/636 (1 + 0.4 sin 0.1t)]`` in ``[N, N, N·m]``. Mean values 0.9167 N, 0.1397 N and
    1.4937 N·m; peaks 1.008 N, 0.182 N and 2.091 N·m (at ``scale = 1``).

    Attributes:
        scale: Factor on the whole vector; ``0`` disables the disturbance.
    """

    scale: float = 1.0

    def components(self, t: float) -> tuple[float, float, float]:
        """Return ``(dX [N], dY [N], dN [N·m])`` at time ``t`` [s] as Python floats."""
        k = self.scale
        return (
            k * MEAN_X * (1.0 + 0.1 * math.sin(0.2 * t)),
            k * MEAN_Y * (1.0 + 0.3 * math.cos(0.4 * t)),
            k * MEAN_N * (1.0 + 0.4 * math.sin(0.1 * t)),
        )

    def __call__(self, t: float) -> np.ndarray:
        """Return the body-frame disturbance (3,) ``[N, N, N·m]`` at time ``t`` [s]."""
        return np.array(self.components(float(t)))


@dataclass(frozen=True)
class NoDisturbance:
    """Zero disturbance (body frame, ``[N, N, N·m]``)."""

    def components(self, t: float) -> tuple[float, float, float]:
        """Return ``(0.0, 0.0, 0.0)`` for any time ``t`` [s]."""
        return (0.0, 0.0, 0.0)

    def __call__(self, t: float) -> np.ndarray:
        """Return zeros (3,) for any time ``t`` [s]."""
        return np.zeros(3)
