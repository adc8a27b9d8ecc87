"""The last bound on a body wrench before it leaves a node: nothing absurd is ever sent.

A law clips its own command to its ``saturation`` limits; with unlimited limits (the paper's
setting) nothing bounds it, and a law fed a state far from its reference (a foreign simulator's
frame, an observer gone wrong) computes forces of 1e121 N that are finite, so a non-finite
check lets them through. :class:`CommandGuard` judges each command against

* ``bound``: the largest ``|X| N, |Y| N, |N| N m`` ever sent (a plausibility bound for the
  vessel; with finite limits the smaller of the two counts). A command beyond it is clipped to
  it (``clipped``);
* ``absurd_factor * bound``: a law whose *unsaturated* command exceeds this on any axis has
  internal values no vessel explains (its memories wound up on nonsense): the caller resets it
  (``reset = "absurd"``) and the clipped command is sent;
* finiteness: a non-finite command or unsaturated command (or one the law could not compute)
  sends zero thrust and resets the law (``reset = "non_finite"``).

Pure numpy; body frame FRD (the signs do not matter to a symmetric bound).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["CommandGuard", "GuardVerdict"]


@dataclass(frozen=True)
class GuardVerdict:
    """What to send, and what happened.

    Attributes:
        tau: The body wrench to send [N, N, N m].
        clipped: ``tau`` is the command clipped to the bound.
        reset: ``"non_finite"`` or ``"absurd"`` when the law must be reset, else None.
    """

    tau: np.ndarray
    clipped: bool
    reset: str | None


class CommandGuard:
    """Bounds commands (see the module text).

    Args:
        limits: The law's limits ``[X N, Y N, N N m]``; 0 or inf = unlimited.
        bound: Plausibility bound ``[X N, Y N, N N m]`` (positive, finite).
        absurd_factor: Unsaturated commands beyond ``absurd_factor * bound`` reset the law.

    Raises:
        ValueError: A bound not positive and finite, or ``absurd_factor < 1``.
    """

    def __init__(self, limits: Any, bound: Any, absurd_factor: float) -> None:
        lim = np.asarray(limits, dtype=float).reshape(3)
        b = np.asarray(bound, dtype=float).reshape(3)
        if not (np.isfinite(b).all() and (b > 0.0).all()):
            raise ValueError("command bound must be positive and finite")
        if not absurd_factor >= 1.0:
            raise ValueError("absurd_factor must be at least 1")
        lim = np.where(lim > 0.0, lim, np.inf)
        self.bound = np.minimum(lim, b)
        self.absurd = b * float(absurd_factor)
        self._bound = self.bound.tolist()
        self._absurd = self.absurd.tolist()

    def check(self, tau: Any, tau_unsaturated: Any | None = None) -> GuardVerdict:
        """Judge the law's command ``tau`` (and its unsaturated command, if it has one)."""
        x, y, n = (float(a) for a in np.asarray(tau, dtype=float).reshape(3))
        raw = (x, y, n) if tau_unsaturated is None else \
            tuple(float(a) for a in np.asarray(tau_unsaturated, dtype=float).reshape(3))
        if not math.isfinite(x + y + n + raw[0] + raw[1] + raw[2]):
            return GuardVerdict(np.zeros(3), False, "non_finite")
        reset = "absurd" if any(abs(r) > a for r, a in zip(raw, self._absurd)) else None
        bx, by, bn = self._bound
        cx, cy, cn = (min(max(x, -bx), bx), min(max(y, -by), by), min(max(n, -bn), bn))
        clipped = (cx, cy, cn) != (x, y, n)
        return GuardVerdict(np.array([cx, cy, cn]) if clipped or reset else
                            np.asarray(tau, dtype=float), clipped, reset)
