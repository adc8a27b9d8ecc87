"""Grünwald–Letnikov weights: the coefficients ``w_j = (-1)^j binom(a, j)`` of ``(1 - z)^a``.

The GL sum of every operator in this package is ``dt^(-a) * sum_j w_j x_{k-j}`` with these
weights (derivatives for ``a > 0``, integrals for ``a < 0``).
"""

from __future__ import annotations

import numpy as np

from usv_control.control.fractional.common import FLOAT, check_order

__all__ = ["gl_weights"]


def gl_weights(order: float, n: int) -> np.ndarray:
    """Grünwald–Letnikov weights ``w_0 .. w_{n-1}`` of the given order.

    ``w_0 = 1`` and ``w_j = w_{j-1} (1 - (order + 1) / j)``, i.e. ``w_j = (-1)^j binom(order, j)``,
    the coefficients of ``(1 - z)^order``. The same recursion serves derivatives (order > 0) and
    integrals (order < 0).

    Args:
        order: Order ``a`` of the operator (any finite real number, dimensionless).
        n: Number of weights (>= 0).

    Returns:
        Array of shape ``(n,)``, dtype float64.

    Raises:
        ValueError: If ``order`` is not finite or ``n`` is negative.
    """
    a = check_order(order)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    w = np.empty(int(n), dtype=FLOAT)
    if n == 0:
        return w
    w[0] = 1.0
    if n > 1:
        j = np.arange(1, n, dtype=FLOAT)
        w[1:] = np.cumprod(1.0 - (a + 1.0) / j)
    return w
