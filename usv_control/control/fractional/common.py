"""Plumbing shared by the operators: the float64 dtype, argument checks, sample intake.

Internal to ``usv_control.control.fractional`` (the package ``__init__`` holds the public API).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

FLOAT = np.float64


def check_order(order: float) -> float:
    """The order ``a`` as a finite float (ValueError otherwise)."""
    try:
        a = float(order)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"order must be a real number, got {order!r}") from exc
    if not math.isfinite(a):
        raise ValueError(f"order must be finite, got {order!r}")
    return a


def check_dt(dt: float) -> float:
    """The step ``dt`` [s] as a finite positive float (ValueError otherwise)."""
    try:
        h = float(dt)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"dt must be a positive real number of seconds, got {dt!r}") from exc
    if not (math.isfinite(h) and h > 0.0):
        raise ValueError(f"dt must be a finite positive number of seconds, got {dt!r}")
    return h


def check_count(value: int, name: str) -> int:
    """``value`` as an int >= 1 (ValueError otherwise)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    if value < 1:
        raise ValueError(f"{name} must be >= 1, got {value!r}")
    return int(value)


class Stateful(Protocol):
    """The state of an operator that :func:`accept_sample` and :func:`begin_prefill` read."""

    _k: int
    _shape: tuple[int, ...] | None

    def _allocate(self, shape: tuple[int, ...]) -> None: ...


def begin_prefill(op: Stateful, history: np.ndarray) -> tuple[np.ndarray, int]:
    """Start a ``_prefill``: check ``history`` and allocate ``op`` for its rows if needed.

    Args:
        op: A fresh (or freshly reset) operator.
        history: Array of shape ``(K, *sample_shape)``, oldest sample first.

    Returns:
        ``(h, K)``: the history as a float64 array and its number of rows.

    Raises:
        ValueError: If the operator has already seen samples or the row shape is wrong.
    """
    if op._k != 0:
        raise ValueError("_prefill needs a fresh (or freshly reset) operator")
    h = np.asarray(history, dtype=FLOAT)
    if h.ndim < 1:
        raise ValueError("history must have shape (K, *sample_shape)")
    if op._shape is None:
        op._allocate(h.shape[1:])
    elif h.shape[1:] != op._shape:
        raise ValueError(f"history rows have shape {h.shape[1:]}, expected {op._shape}")
    return h, h.shape[0]


def accept_sample(op: Stateful, x: float | np.ndarray) -> np.ndarray:
    """Sample ``x`` as a float64 array; allocates ``op`` on its first sample.

    Raises:
        ValueError: If the shape of ``x`` differs from that of the first sample.
    """
    xa = np.asarray(x, dtype=FLOAT)
    if xa.shape != op._shape:
        if op._shape is not None:
            raise ValueError(
                f"sample shape changed from {op._shape} to {xa.shape}; reset() does not"
                " change the shape, build a new operator instead")
        op._allocate(xa.shape)
    return xa
