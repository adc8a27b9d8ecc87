"""Waterline outline of a hull, for the live view's vessel marker.

The outline is drawn in the body frame with its origin midships: x forward, y to port (FLU).
It is symmetric about the centreline, so the same points are right in FRD too.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CYBERSHIP2_BEAM_M", "CYBERSHIP2_LENGTH_M", "hull_outline"]

#: Length overall and beam of CyberShip II, the 1:70 supply-ship model of NTNU [m].
CYBERSHIP2_LENGTH_M = 1.255
CYBERSHIP2_BEAM_M = 0.29


def hull_outline(length_m: float, beam_m: float, bow_fraction: float = 0.3,
                 points_per_side: int = 12) -> np.ndarray:
    """Closed outline of a hull with a flat transom, a parallel midbody and a parabolic bow.

    From the transom at x = -L/2 the half-beam is B/2 up to x_b = L/2 - bow_fraction * L, then
    y = B/2 * (1 - ((x - x_b) / (L/2 - x_b))^2) closes it at the stem (x = L/2, y = 0).

    Args:
        length_m: Length overall L [m], > 0.
        beam_m: Beam B [m], > 0.
        bow_fraction: Share of the length taken by the bow, in (0, 1].
        points_per_side: Points on each side of the bow curve (>= 2).

    Returns:
        ``(n, 2)`` body-frame points [m], counter-clockwise from the stem, first == last.

    Raises:
        ValueError: A non-positive or non-finite size, or an out-of-range shape argument.
    """
    if not (np.isfinite(length_m) and np.isfinite(beam_m) and length_m > 0 and beam_m > 0):
        raise ValueError(f"hull length and beam must be finite and > 0, got {length_m}, {beam_m}")
    if not 0.0 < bow_fraction <= 1.0:
        raise ValueError(f"bow_fraction must be in (0, 1], got {bow_fraction}")
    if points_per_side < 2:
        raise ValueError(f"points_per_side must be >= 2, got {points_per_side}")
    half_l, half_b = 0.5 * length_m, 0.5 * beam_m
    x_b = half_l - bow_fraction * length_m
    x = np.linspace(half_l, x_b, points_per_side)          # stem -> shoulder
    y = half_b * (1.0 - ((x - x_b) / (half_l - x_b)) ** 2)
    port = np.column_stack([x, y])
    transom = np.array([[-half_l, half_b], [-half_l, -half_b]])
    starboard = port[::-1] * np.array([1.0, -1.0])          # shoulder -> stem
    return np.vstack([port, transom, starboard])
