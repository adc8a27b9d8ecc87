"""Sliding-mode building blocks shared by all controllers (element-wise on per-axis arrays).

Notation (docs/paper.md#sliding-mode-primitives): ``sig^p(x) = |x|^p sign(x)``,
``sat(x) = clip(x, -1, 1)``. The ``PatchedPower`` functions are the paper's lambda_i
(eq. 18-19) with ``|e|`` restored: a switching-exponent power away from zero and a C^1
quadratic patch inside ``|e| <= eps`` that keeps the derivative bounded (non-singular
surfaces).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PatchedPower", "sat", "sig", "switching_exponent"]


def sig(x: np.ndarray, p: float | np.ndarray) -> np.ndarray:
    """``|x|^p sign(x)`` element-wise."""
    return np.sign(x) * np.abs(x) ** p


def sat(x: np.ndarray) -> np.ndarray:
    """Unit saturation ``clip(x, -1, 1)``: the boundary-layer replacement of ``sign`` (Remark 2)."""
    return np.clip(x, -1.0, 1.0)


def switching_exponent(x: np.ndarray, outside: float, inside: float) -> np.ndarray:
    """Exponent ``outside`` where ``|x| >= 1`` and ``inside`` where ``|x| < 1``.

    This is the paper's ``m^{sign(|x|-1)}`` notation (eq. 18, 22) written out.
    """
    return np.where(np.abs(x) >= 1.0, outside, inside)


@dataclass(frozen=True)
class PatchedPower:
    """``lambda(e)`` of eq. 18-19: ``sig^xi(e)`` for ``|e| > eps``, ``kappa e + g e|e|`` inside.

    Attributes:
        outside: Exponent used where ``|e| >= 1``.
        inside: Exponent used where ``|e| < 1``; it also sets the patch (``eps < 1``).
        eps: Patch half-width ``eps`` in the units of ``e`` (0 < eps < 1).
    """

    outside: float
    inside: float
    eps: float

    def __post_init__(self) -> None:
        if not 0.0 < self.eps < 1.0:
            raise ValueError(f"eps must lie in (0, 1), got {self.eps}")
        if self.outside <= 0.0 or self.inside <= 0.0:
            raise ValueError("exponents must be positive")
        # cached patch coefficients for the scalar fast path (frozen dataclass)
        object.__setattr__(self, "_kappa", self.kappa)
        object.__setattr__(self, "_g", self.g)

    @property
    def kappa(self) -> float:
        """Linear patch coefficient ``(2 - xi) eps^(xi - 1)``."""
        return (2.0 - self.inside) * self.eps ** (self.inside - 1.0)

    @property
    def g(self) -> float:
        """Quadratic patch coefficient ``(xi - 1) eps^(xi - 2)``."""
        return (self.inside - 1.0) * self.eps ** (self.inside - 2.0)

    def scalar(self, e: float) -> tuple[float, float]:
        """Return ``lambda(e)`` and ``d lambda / d e`` for one float (the fast path)."""
        a = abs(e)
        if a <= self.eps:
            return self._kappa * e + self._g * e * a, self._kappa + 2.0 * self._g * a
        xi = self.outside if a >= 1.0 else self.inside
        power = a**xi
        return (power if e > 0.0 else -power), xi * power / a

    def value_and_slope(self, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``lambda(e)`` and ``d lambda / d e`` (bounded everywhere), element-wise."""
        e = np.asarray(e, dtype=float)
        pairs = [self.scalar(x) for x in e.ravel().tolist()]
        value = np.array([p[0] for p in pairs]).reshape(e.shape)
        slope = np.array([p[1] for p in pairs]).reshape(e.shape)
        return value, slope
