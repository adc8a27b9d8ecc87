"""The identification manoeuvre: body-force steps within limits, seeded, zero-order held.

A vessel is identified best from motion that visits the speeds and turn rates it will use,
driven by forces that change independently on each axis. :func:`excitation_wrench` gives a
sequence of steps of ``hold_s`` seconds: surge mostly forward at five levels up to the limit (so
the surge speed sweeps its range) with an occasional brake, sway and yaw moment at five
symmetric levels each, drawn from one seeded stream, so a run can be repeated. Body FRD,
``[X N, Y N, N N m]``; every value is within ``limits``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usv_control.params import param

__all__ = ["ExcitationConfig", "excitation_wrench"]

#: Surge levels as fractions of the limit (one brake among forward pushes).
SURGE_LEVELS = (0.2, 0.4, 0.6, 0.8, 1.0, -0.5)
#: Sway and yaw levels as fractions of their limits.
SIDE_LEVELS = (-1.0, -0.5, 0.0, 0.5, 1.0)


@dataclass(frozen=True)
class ExcitationConfig:
    """Settings of the manoeuvre (section ``usv_excite`` of a scenario or parameter file)."""

    limits: tuple[float, float, float] = param(
        (1.5, 1.5, 0.8), "largest |X| N, |Y| N, |N| N m of the steps (within the vessel's "
        "force limits)", 0.0, 1e6, open_low=True)
    hold_s: float = param(3.0, "duration of one step [s]", 0.05, 600.0)
    seed: int = param(1, "seed of the step levels", 0, 2**31 - 1)
    duration_s: float = param(120.0, "length of the manoeuvre [s]; zero thrust after it",
                              1.0, 1e5)


def _levels(config: ExcitationConfig) -> np.ndarray:
    """The step levels, ``(steps, 3)``, as fractions of the limits."""
    steps = max(1, math.ceil(config.duration_s / config.hold_s))
    rng = np.random.default_rng(config.seed)
    surge = rng.choice(SURGE_LEVELS, steps)
    side = rng.choice(SIDE_LEVELS, (steps, 2))
    return np.column_stack([surge, side])


class ExcitationSequence:
    """:func:`excitation_wrench` with its levels drawn once."""

    def __init__(self, config: ExcitationConfig) -> None:
        self.config = config
        self._wrench = _levels(config) * np.asarray(config.limits, dtype=float)

    def __call__(self, t: float) -> np.ndarray:
        """The wrench [N, N, N m] at ``t`` [s] since the start (zero before 0 and after)."""
        if not (0.0 <= t < self.config.duration_s):
            return np.zeros(3)
        k = min(int(t / self.config.hold_s), len(self._wrench) - 1)
        return self._wrench[k].copy()


def excitation_wrench(config: ExcitationConfig, t: float) -> np.ndarray:
    """The manoeuvre's body wrench at ``t`` [s] (see the module text)."""
    return ExcitationSequence(config)(t)
