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

from usv_control.control.elementwise import elementwise, fast_power
from usv_control.control.elementwise import power as c_power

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
        # cached coefficients of the kernel (frozen dataclass)
        object.__setattr__(self, "_coef", (self.outside, self.inside, self.eps, self.kappa,
                                           self.g, 2.0 * self.g))

    @property
    def kappa(self) -> float:
        """Linear patch coefficient ``(2 - xi) eps^(xi - 1)``."""
        return (2.0 - self.inside) * self.eps ** (self.inside - 1.0)

    @property
    def g(self) -> float:
        """Quadratic patch coefficient ``(xi - 1) eps^(xi - 2)``."""
        return (self.inside - 1.0) * self.eps ** (self.inside - 2.0)

    def kernel(self, e, a, array_power=c_power):
        """``(lambda(e), d lambda / d e)`` for ``e`` and ``a = |e|``, floats or arrays alike.

        The one implementation of eq. 18-19: :meth:`scalar` and :meth:`value_and_slope` (and
        the controllers' surface functions) evaluate it. The two pieces are written once
        (:func:`_patch`, :func:`_power`) and so are the conditions choosing them; a float
        evaluates only its piece, an array the patch everywhere and the power where it
        applies (see :mod:`usv_control.control.elementwise`). ``array_power`` computes
        ``|e|^xi`` for arrays (default: the C library's pow, bit for bit as for floats).
        """
        outside, inside, eps, kappa, g, g2 = self._coef
        patch = a <= eps
        big = a >= 1.0
        if patch.__class__ is bool:  # a float
            if patch:
                return _patch(e, a, kappa, g, g2)
            xi = outside if big else inside
            return _power(e, a, xi, a**xi)
        xi = np.where(big, outside, inside)
        value, slope = _patch(e, a, kappa, g, g2)
        outside = ~patch
        if outside.any():  # the power only where it is used (C pow is ~0.1 us each)
            p_value, p_slope = _power(e[outside], a[outside], xi[outside],
                                      array_power(a[outside], xi[outside]))
            value[outside] = p_value
            slope[outside] = p_slope
        return value, slope

    def scalar(self, e: float) -> tuple[float, float]:
        """Return ``lambda(e)`` and ``d lambda / d e`` for one float."""
        return self.kernel(e, abs(e))

    def _pair(self, e):
        return self.kernel(e, abs(e))

    def _pair_fast(self, e):
        return self.kernel(e, abs(e), fast_power)

    def value_and_slope(self, e: np.ndarray, exact: bool = True
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Return ``lambda(e)`` and ``d lambda / d e`` (bounded everywhere), element-wise.

        ``exact=False`` uses numpy's power on large arrays (see
        :func:`usv_control.control.elementwise.fast_power`).
        """
        return elementwise(self._pair if exact else self._pair_fast,
                           np.asarray(e, dtype=float))


def _patch(e, a, kappa: float, g: float, g2: float) -> tuple:
    """Inside ``|e| <= eps``: ``kappa e + g e |e|`` and its slope ``kappa + 2 g |e|``."""
    return kappa * e + g * e * a, kappa + g2 * a


def _power(e, a, xi, power) -> tuple:
    """Outside the patch: ``sig^xi(e)`` and its slope ``xi |e|^xi / |e|`` (``power = |e|^xi``).

    ``a + (a == 0)`` is ``a`` here (``e != 0``); for an array it keeps the discarded entries
    at ``e = 0`` from dividing by zero.
    """
    return ((e > 0.0) * 1.0 - (e < 0.0)) * power, xi * power / (a + (a == 0.0))
