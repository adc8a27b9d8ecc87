"""Fixed-time convergence bounds of the paper (eq. 24, 27, 36 and 47).

Derivation: docs/paper.md#fixed-time-bound.

With Table 3 they give 2.86 s (reaching, eq. 27) + 13.00 s (sliding, eq. 34-36) = 15.86 s
(eq. 24), not the 0.55 s the paper quotes; eq. 47 gives ``5.217 / phi`` s with an unspecified
``0 < phi < 1``, i.e. more than 5.2 s.
"""

from __future__ import annotations

import math

from usv_control.control.controllers.ftfosmc import FtfosmcGains

__all__ = ["reaching_time_bound", "rbf_time_bound", "sliding_time_bound", "total_time_bound"]


def reaching_time_bound(gains: FtfosmcGains, axes: int = 3) -> float:
    """Eq. 27: bound on the time [s] for the vector ``s`` in R^axes to reach zero.

    ``1 / (alpha_r n^((1-m3)/2) 2^((1+m3)/2) ((1+m3)/2 - 1))
    + 1 / (beta_r 2^((1+m4)/2) (1 - (1+m4)/2))``.
    """
    g = gains
    p, q = (1.0 + g.m3) / 2.0, (1.0 + g.m4) / 2.0
    gamma = g.alpha_r * axes ** ((1.0 - g.m3) / 2.0) * 2.0**p
    chi = g.beta_r * 2.0**q
    return 1.0 / (gamma * (p - 1.0)) + 1.0 / (chi * (1.0 - q))


def sliding_time_bound(gains: FtfosmcGains) -> tuple[float, float]:
    """Eq. 34-36: the two sliding-phase bounds ``(T1, T2)`` [s] per axis.

    ``T1 = ln(1 + beta_s/alpha_s) / (beta_s (m1 - 1))`` (from large errors to ``|e| = 1``)
    and ``T2 = ln(1 + alpha_s/beta_s) / (alpha_s (1 - m2))`` (from 1 to 0), with
    ``alpha_s, beta_s`` where eq. 33 misprints ``alpha_r, beta_r``.
    """
    g = gains
    t1 = math.log(1.0 + g.beta_s / g.alpha_s) / (g.beta_s * (g.m1 - 1.0))
    t2 = math.log(1.0 + g.alpha_s / g.beta_s) / (g.alpha_s * (1.0 - g.m2))
    return t1, t2


def total_time_bound(gains: FtfosmcGains, axes: int = 3) -> dict[str, float]:
    """Eq. 24: reaching + sliding bound, as a dict of seconds (JSON-ready)."""
    t1, t2 = sliding_time_bound(gains)
    tr = reaching_time_bound(gains, axes)
    return {"reaching": tr, "sliding_T1": t1, "sliding_T2": t2, "sliding": t1 + t2,
            "total": tr + t1 + t2, "rbf_eq47_times_phi": rbf_time_bound(gains, 1.0)}


def rbf_time_bound(gains: FtfosmcGains, phi: float) -> float:
    """Eq. 47: ``1/(alpha_r phi ((m3+1)/2 - 1)) + 1/(beta_r phi (1 - (m4+1)/2))`` [s].

    The paper leaves ``phi`` unspecified (Lemma 4 needs ``0 < phi < 1``); ``phi = 1`` gives
    the smallest value the lemma admits.
    """
    if not 0.0 < phi <= 1.0:
        raise ValueError(f"phi must lie in (0, 1], got {phi}")
    g = gains
    return (1.0 / (g.alpha_r * phi * ((g.m3 + 1.0) / 2.0 - 1.0))
            + 1.0 / (g.beta_r * phi * (1.0 - (g.m4 + 1.0) / 2.0)))
