"""Caputo-type initialisation: remove the initial values before the GL sum.

The operators apply the GL sum to ``x - p(k)``, where ``p`` is the discrete Taylor (Newton)
polynomial of degree ``ceil(a) - 1`` through the first samples; this turns the RL operator into
a Caputo-type one (``Initialisation.CAPUTO``).
"""

from __future__ import annotations

import math

import numpy as np

from usv_control.control.fractional.common import FLOAT
from usv_control.control.fractional.options import Initialisation


class CaputoShift:
    """Subtract the discrete Taylor polynomial of degree ``m - 1`` of the first samples.

    ``p(k) = sum_{i<m} binom(k, i) Delta^i x_0`` (Newton forward form): ``x_0`` for ``m = 1``,
    ``x_0 + k (x_1 - x_0)`` for ``m = 2``. For ``k < m`` the shifted sample is exactly zero (the
    polynomial interpolates the samples it is built from). For ``m = 2`` the ramp is advanced by
    one addition per step and recomputed exactly every 4096 steps (no drift).
    """

    __slots__ = ("_d1", "_diffs", "_first", "_ramp", "_x0", "m")

    def __init__(self, m: int) -> None:
        self.m = m
        self.reset()

    def reset(self) -> None:
        """Forget the initial samples."""
        self._first: list[np.ndarray] = []
        self._x0: np.ndarray | None = None
        self._d1: np.ndarray | None = None
        self._ramp: np.ndarray | None = None
        self._diffs: list[np.ndarray] = []

    def nbytes(self) -> int:
        """Bytes held for the initial samples and the ramp."""
        arrays = [*self._first, *self._diffs]
        if self._ramp is not None:
            arrays.append(self._ramp)
        return int(sum(a.nbytes for a in arrays))

    def __call__(self, x: np.ndarray, k: int) -> np.ndarray:
        """Return the shifted sample ``x - p(k)`` as a new array."""
        m = self.m
        if k >= m:
            if m == 1:
                return x - self._x0
            if m == 2:
                ramp = self._ramp
                if k & 4095:
                    ramp += self._d1
                else:
                    np.multiply(self._d1, k, out=ramp)
                    ramp += self._x0
                return x - ramp
            p = np.zeros_like(x)
            c = 1.0
            for i, d in enumerate(self._diffs):
                p = p + c * d
                c = c * (k - i) / (i + 1)
            return x - p
        self._first.append(np.array(x, dtype=FLOAT, copy=True))
        if k == m - 1:
            # forward differences Delta^i x_0, i < m
            row = list(self._first)
            diffs = [row[0]]
            for _ in range(1, m):
                row = [b - a for a, b in zip(row[:-1], row[1:])]
                diffs.append(row[0])
            self._diffs = diffs
            self._x0 = diffs[0]
            if m > 1:
                self._d1 = diffs[1]
            if m == 2:
                self._ramp = np.array(self._x0 + self._d1, dtype=FLOAT)  # p(1), advanced later
            self._first = []
        return np.zeros_like(x, dtype=FLOAT)

    def bulk(self, history: np.ndarray) -> np.ndarray:
        """Shift a whole history ``x_0 .. x_{K-1}`` of a fresh operator (state as after K calls)."""
        m, count = self.m, history.shape[0]
        out = np.zeros_like(history)
        for k in range(min(m, count)):
            self(history[k], k)
        if count > m:
            ks = np.arange(m, count, dtype=FLOAT).reshape((-1,) + (1,) * (history.ndim - 1))
            poly = np.zeros_like(history[m:])
            coef = np.ones_like(ks)
            for i, d in enumerate(self._diffs):
                poly += coef * d
                coef = coef * (ks - i) / (i + 1)
            out[m:] = history[m:] - poly
            if m == 2:
                self._ramp[...] = self._x0 + (count - 1) * self._d1
        return out


def caputo_degree(order: float, initialisation: Initialisation) -> int:
    """Number ``m = ceil(order)`` of initial-value terms removed (0 for RL or order <= 0)."""
    if Initialisation(initialisation) is Initialisation.RL or order <= 0.0:
        return 0
    return int(math.ceil(order))
