"""Sequential QP on one convex piece of the CyberShip II allocation, solved with DAQP.

Used by :mod:`usv_control.control.allocation` (method: docs/actuators.md#allocation).
Variables ``x = (T1, T2, T3, L1, L2, s1, s2)``: main thrusts, bow thrust and rudder lifts
[N] and, per main propeller in a slipstream piece, ``s = sqrt(c T + u^2)`` [m/s], the far-wake
speed of momentum theory (``c = 8 / (pi rho D^2)``). With ``a = (1 - k_u) u`` the rudder inflow
is ``u_rud = a + k_u s`` and ``g = u_rud^2 = a^2 + k_u^2 u^2 + k_u^2 c T + 2 a k_u s``, linear
in ``(T, s)``: the lift bounds ``l_lo g <= L <= l_hi g`` are exact linear rows. The one
nonlinear relation left is the parabola ``s^2 = c T + u^2``; tangents of ``s^2`` give outer
cuts ``s^2 <= c T + u^2`` that are valid everywhere and are kept (Kelley's cutting planes). If
a lift bound pushes ``s`` down (``l_lo > 0`` or ``l_hi < 0``: a rudder rate-limited away from
zero), the relation is also linearised as an equality at the last thrust (plain SQP).
"""

from __future__ import annotations

import math

import daqp
import numpy as np

__all__ = ["solve_piece"]

INF = 1e30  # DAQP's infinite bound
_EQ = 5  # DAQP sense: equality
S_WEIGHT = 1e-6  # proximal weight of the slip speeds [s^2/m^2]: keeps the Hessian definite


def _inflow_g(t: float, u: float, k_u: float, c: float, kind: str) -> float:
    """``g = |u_rud| u_rud`` [m^2/s^2] at thrust ``t`` [N] in a ``slip`` or ``const`` piece."""
    if kind == "const":
        w = u if u < 0.0 else (1.0 - k_u) * u
    else:
        w = u + k_u * (math.sqrt(max(0.0, c * t + u * u)) - u)
    return abs(w) * w


def solve_piece(H: np.ndarray, lin5: list[float], req: list[float] | None,
                B: list[list[float]], u: float, k_u: float, c: float, combo: tuple,
                shape: list[tuple[float, float]], box3: tuple[float, float],
                start: list[float], tol: float, max_iterations: int):
    """Minimise ``x' H x / 2 + lin' x`` on one combination of pieces.

    Args:
        H: (7, 7) positive definite Hessian.
        lin5: Linear term of the five forces (the slip speeds' terms are set here).
        req: Wrench that ``B f`` must equal (stage 2), or ``None`` (stage 1: no equality).
        B: Rows of the (3, 5) configuration matrix.
        u: Surge speed [m/s].
        k_u: Induced-velocity factor [-].
        c: Slipstream gain ``8 / (pi rho D^2)`` [m^2/(s^2 N)].
        combo: Per main propeller ``(T_min, T_max, kind)``, kind ``"slip"`` or ``"const"``.
        shape: Per rudder the bounds ``(l_lo, l_hi)`` of the lift shape [N s^2/m^2].
        box3: Bounds of the bow thrust [N].
        start: Thrusts of the first linearisation [N].
        tol: Relative tolerance of the exact lift bounds.
        max_iterations: QP solves at most.

    Returns:
        ``(f, converged, solves)``: the five forces with the lifts clipped to their exact
        bounds at the thrusts found (``None`` if the first QP failed, or any QP of stage 2),
        whether the exact constraints held within ``tol``, and the number of QP solves.
    """
    a = (1.0 - k_u) * u
    bl = [combo[0][0], combo[1][0], box3[0], -INF, -INF, 0.0, 0.0]
    bu = [combo[0][1], combo[1][1], box3[1], INF, INF, 0.0, 0.0]
    fixed, f_lo, f_hi = [], [], []  # exact rows
    smooth = []  # (main, s is pushed down)
    for i in (0, 1):
        t_min, t_max, kind = combo[i]
        s_lo, s_hi = shape[i]
        if kind == "const":  # fixed inflow: a plain bound on the lift
            g0 = _inflow_g(0.0, u, k_u, c, kind)
            bl[3 + i], bu[3 + i] = min(s_lo * g0, s_hi * g0), max(s_lo * g0, s_hi * g0)
            continue
        g_const = a * a + (k_u * u) ** 2
        for sh, lower in ((s_hi, False), (s_lo, True)):
            row = [0.0] * 7
            row[3 + i], row[i], row[5 + i] = 1.0, -sh * k_u * k_u * c, -sh * 2.0 * a * k_u
            fixed.append(row)
            f_lo.append(sh * g_const if lower else -INF)
            f_hi.append(INF if lower else sh * g_const)
        if u > 0.0:
            bl[5 + i] = math.sqrt(max(0.0, c * t_min + u * u))
            bu[5 + i] = math.sqrt(max(0.0, c * t_max + u * u))
            smooth.append((i, s_lo > 0.0 or s_hi < 0.0))
    n_fixed_eq = 0
    if req is not None:
        for j in range(3):
            fixed.append(list(B[j]) + [0.0, 0.0])
            f_lo.append(req[j])
            f_hi.append(req[j])
        n_fixed_eq = 3
    lin = list(lin5) + [0.0, 0.0]
    t0 = [min(max(start[i], bl[i]), bu[i]) for i in (0, 1)]
    s0 = [math.sqrt(max(0.0, c * t + u * u)) for t in t0]  # cut points (then the QP's s)
    cut_at: tuple[list, list] = ([], [])
    f, last_viol = None, math.inf
    for k in range(1, max_iterations + 1):
        eq_rows, eq_b, rows, r_hi = [], [], [], []
        for i, pushed_down in smooth:
            s_t = math.sqrt(max(0.0, c * t0[i] + u * u))
            lin[5 + i] = -S_WEIGHT * s_t
            # the new outer cut replaces older ones close to it (nearly parallel rows would
            # make the QP ill-conditioned)
            cut_at[i][:] = [q for q in cut_at[i] if abs(s0[i] - q) > 1e-3 * (1.0 + q)]
            cut_at[i].append(s0[i])
            for q in cut_at[i]:
                if pushed_down and abs(q - s_t) <= 1e-7 * (1.0 + q):
                    continue  # the equality below already holds it
                row = [0.0] * 7
                row[5 + i], row[i] = 2.0 * q, -c
                rows.append(row)
                r_hi.append(u * u + q * q)
            if pushed_down:
                row = [0.0] * 7
                row[5 + i], row[i] = 2.0 * s_t, -c
                eq_rows.append(row)
                eq_b.append(u * u + s_t * s_t)
        all_rows = eq_rows + rows + fixed
        sense = np.zeros(7 + len(all_rows), dtype=np.int32)
        sense[7:7 + len(eq_rows)] = _EQ
        if n_fixed_eq:
            sense[-n_fixed_eq:] = _EQ
        A = np.array(all_rows) if all_rows else np.zeros((0, 7))
        upper = np.array(bu + eq_b + r_hi + f_hi)
        lower = np.array(bl + eq_b + [-INF] * len(rows) + f_lo)
        x, _, flag, _ = daqp.solve(H, np.array(lin), A, upper, lower, sense,
                                   primal_tol=1e-10, iter_limit=1000)
        if flag <= 0:  # stage 1 keeps its last iterate (clipped: truly attainable)
            return (f if req is None else None), False, k
        f = np.array(x[:5])
        viol = 0.0
        for i in (0, 1):  # clip the lifts to their exact bounds at the thrusts found
            g0 = _inflow_g(f[i], u, k_u, c, combo[i][2])
            lo_i, hi_i = shape[i][0] * g0, shape[i][1] * g0
            if lo_i > hi_i:
                lo_i, hi_i = hi_i, lo_i
            clipped = min(max(f[3 + i], lo_i), hi_i)
            viol = max(viol, abs(clipped - f[3 + i]))
            f[3 + i] = clipped
        if viol <= tol * 1e-2 * (1.0 + float(np.abs(f).max())):
            return f, True, k
        if k >= 3 and viol > 0.4 * last_viol:
            # only linear progress: the cuts crawl towards the vertex s = 0 of the parabola
            # (T = -u^2 / c, covered exactly by the neighbouring fixed-inflow piece), or, in
            # stage 2, the request lies outside this piece
            return f, False, k
        last_viol = viol
        t0, s0 = [f[0], f[1]], [x[5], x[6]]
    return f, False, max_iterations
