"""Thrust allocation for CyberShip II: body wrench -> propeller speeds and rudder angles.

Pure numpy + DAQP (dual active-set QP solver); no ROS. Frames and units as in
:mod:`usv_sim.actuators`: the wrench ``[X N, Y N, N N·m]`` is body FRD, commands are
``(n1, n2, n3 [rad/s], delta1, delta2 [rad])``, surge speed ``u`` [m/s].

Method (docs/actuators.md#allocation): the decision variables are the actuator forces
``f = (T1, T2, T3, L1, L2)``, so the wrench ``tau = B f`` is linear. Propeller speeds map to
thrusts monotonically, so speed and rate limits become exact thrust bounds, and rudder angles
(limited to the rising part of the lift curve) map to lift-shape bounds ``l_lo <= l <= l_hi``.
What stays nonlinear is the slipstream: ``l_lo g(T) <= L <= l_hi g(T)`` with
``g = |u_rud| u_rud``. Its attainable set is not convex (lift needs forward thrust), so, as in
Johansen et al. (2008), it is split into convex pieces per propeller (slipstream / no
slipstream); in each piece a sequential QP (:mod:`usv_control.control.allocation_qp`) meets the
exact constraint. An actuator out of service (:meth:`ThrustAllocator.set_unavailable`) is
pinned at the value it is known to hold (zero when switched off, its position when stuck), so
the others are allocated around what it gives. First the request is tried as an equality
(minimum effort that meets it exactly); if no piece meets it, the weighted wrench error plus
``effort_weight`` times the effort is minimised. The commands follow by inverting the model,
and the achieved wrench is the model applied to them.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from usv_control.control.allocation_qp import S_WEIGHT, solve_piece
from usv_control.params import param
from usv_sim.actuators import CyberShip2Actuators

__all__ = ["AllocationResult", "AllocatorConfig", "ThrustAllocator"]

@dataclass(frozen=True)
class AllocatorConfig:
    """Weights, tolerances and request limits of :class:`ThrustAllocator`."""

    error_weights: tuple[float, float, float] = param(
        (1.0, 1.0, 1.0), "weights of the X, Y, N wrench errors [1/N^2, 1/N^2, 1/(N m)^2]",
        0.0, 1e6, open_low=True)
    effort_weights: tuple[float, float, float] = param(
        (1.0, 1.0, 1.0), "weights of the normalised squared main thrust, bow thrust and "
        "rudder lift (each divided by its largest value at rest)", 0.0, 1e6, open_low=True)
    smoothing_weight: float = param(
        1.0, "weight of the change from the last forces, relative to the effort", 0.0, 1e6)
    effort_weight: float = param(
        1e-6, "effort weight against the wrench error when a request cannot be met [N^2]",
        0.0, 1.0, open_low=True)
    tolerance: float = param(
        1e-9, "relative weighted wrench error below which a request counts as met", 0.0, 1e-3,
        open_low=True)
    max_iterations: int = param(20, "linearisation iterations per convex piece", 1, 200)
    request_limit: float = param(
        100.0, "requests with a component beyond this are refused [N, N m]", 0.0, 1e6,
        open_low=True)
    speed_limit: float = param(
        10.0, "surge speeds beyond this are refused [m/s]", 0.0, 100.0, open_low=True)


@dataclass(frozen=True)
class AllocationResult:
    """Outcome of one allocation.

    Attributes:
        commands: ``(n1, n2, n3, delta1, delta2)`` [rad/s, rad], within limits and rates.
        forces: ``(T1, T2, T3, L1, L2)`` [N] the model gives for ``commands``.
        achieved: Model wrench of ``commands`` ``[X N, Y N, N N·m]`` (body FRD).
        requested: The request (as given; may be non-finite when refused).
        feasible: The request is met within the tolerance.
        refused: The request (or ``u``, or the actuator state) was non-finite or absurd; the
            commands are then the last safe ones (zero at first), rate-limited.
        iterations: QP solves used.
        reason: Empty, or why the request was refused.
    """

    commands: np.ndarray
    forces: np.ndarray
    achieved: np.ndarray
    requested: np.ndarray
    feasible: bool
    refused: bool
    iterations: int
    reason: str = ""


class ThrustAllocator:
    """Constrained allocation of a body wrench to the CyberShip II actuators.

    Args:
        model: Actuator force model (default: :data:`usv_sim.actuators.CS2_ACTUATORS`).
        config: Weights and tolerances.

    Attributes:
        last: The last result that was not refused (its commands are the "last safe" ones).
    """

    def __init__(self, model: CyberShip2Actuators | None = None,
                 config: AllocatorConfig | None = None) -> None:
        self.model = CyberShip2Actuators() if model is None else model
        self.config = AllocatorConfig() if config is None else config
        m, p, c = self.model, self.model.params, self.config
        self._B = np.array(m.B)
        self._B_rows = self._B.tolist()
        self._w = [float(x) for x in c.error_weights]
        W = np.diag(self._w)
        self._lo, self._hi, self._rates = p.lower, p.upper, p.rates
        t_max = max(m.thrust(p.n_main_max, 0.0), -m.thrust(p.n_main_min, 0.0))
        t3_max = max(m.bow_thrust(p.n_bow_max), -m.bow_thrust(p.n_bow_min))
        l_max = m.lift_shape(m.peak_angle(True), True) * p.k_u ** 2 * m.slip_gain * t_max
        wm, wb, wr = c.effort_weights
        self._q = np.array([wm / t_max ** 2, wm / t_max ** 2, wb / t3_max ** 2,
                            wr / l_max ** 2, wr / l_max ** 2])
        # Hessians over (T1, T2, T3, L1, L2, s1, s2): effort f'Qf plus the smoothing term
        # lam (f - f_prev)' Q (f - f_prev), and a small proximal weight on each slip speed
        lam = c.smoothing_weight
        q7 = np.concatenate([(1.0 + lam) * self._q, [S_WEIGHT, S_WEIGHT]])
        self._H2 = np.diag(q7)  # stage 2: effort subject to B f = tau
        self._H1 = np.diag(c.effort_weight * q7)  # stage 1: error + effort_weight * effort
        self._H1[:5, :5] += self._B.T @ W @ self._B
        self._H1[5, 5] = self._H1[6, 6] = S_WEIGHT
        self._BtW = self._B.T @ W
        self.last: AllocationResult | None = None
        self.unavailable: dict[int, float] = {}

    def reset(self) -> None:
        """Forget the last result (the next refusal then commands zero)."""
        self.last = None

    def set_unavailable(self, pinned: Mapping[int, float]) -> None:
        """Take actuators out of service, each pinned at the value it holds.

        ``pinned``: index in ``(n1, n2, n3, delta1, delta2)`` -> its value [rad/s or rad] (0
        for a unit switched off), clipped to its limits; ``{}`` puts every actuator back.

        Raises:
            ValueError: An index outside 0..4 or a value that is not finite.
        """
        out = {}
        for i, v in pinned.items():
            if int(i) not in range(5) or not math.isfinite(float(v)):
                raise ValueError(f"actuator {i}: index 0..4 and a finite value needed")
            out[int(i)] = min(max(float(v), float(self._lo[int(i)])), float(self._hi[int(i)]))
        self.unavailable = out

    # ------------------------------------------------------------------ public
    def allocate(self, tau: Sequence[float] | np.ndarray, u: float, dt: float | None = None,
                 previous: Sequence[float] | np.ndarray | None = None) -> AllocationResult:
        """Allocate ``tau`` [N, N, N·m] (body FRD) at surge speed ``u`` [m/s].

        Args:
            tau: Requested wrench.
            u: Current surge speed.
            dt: Time since the previous command [s]; ``None`` drops the rate limits (a static
                allocation within the position limits only).
            previous: Actuator values ``(n1, n2, n3, delta1, delta2)`` the rate limits start
                from, ``previous +- rate * dt``; default the last command (zero at first).
                Pass measured values only to resynchronise: the servos lag their commands, so
                bounding each command by the lagging state would slow them down.
        """
        req = np.asarray(tau, dtype=float).reshape(-1)
        lo, hi, reason = self._boxes(previous, dt)
        if not reason:
            reason = self._check_request(req, u)
        if reason:
            return self._refuse(req, u, lo, hi, reason)
        u = float(u)
        m, cfg = self.model, self.config
        forward = u >= 0.0
        peak = m.peak_angle(forward)
        lo_l, hi_l = lo.tolist(), hi.tolist()
        dlo, dhi = lo_l[3:], hi_l[3:]
        for i in (0, 1):  # rudders on the rising part of the lift curve only
            a, b = max(dlo[i], -peak), min(dhi[i], peak)
            dlo[i], dhi[i] = (a, b) if a <= b else ((dlo[i],) * 2 if dlo[i] > peak
                                                       else (dhi[i],) * 2)
        shape = [(m.lift_shape(dlo[i], forward), m.lift_shape(dhi[i], forward)) for i in (0, 1)]
        box3 = (m.bow_thrust(lo_l[2]), m.bow_thrust(hi_l[2]))
        pieces = [self._pieces(m.thrust(lo_l[i], u), m.thrust(hi_l[i], u), u) for i in (0, 1)]
        warm = None if self.last is None else self.last.forces
        pull = [0.0] * 5 if warm is None else (-cfg.smoothing_weight * self._q * warm).tolist()
        req_l = req.tolist()
        lin1 = (cfg.effort_weight * np.array(pull) - self._BtW @ req).tolist()
        best, iters = None, 0
        # a rudder rate-limited away from zero makes its slipstream piece locally non-convex:
        # stage 1 then also starts from the top of the thrust range and keeps the better end
        nonconvex = [shape[i][0] > 0.0 or shape[i][1] < 0.0 for i in (0, 1)]
        for stage in (2, 1):
            for combo in itertools.product(*pieces):
                starts = [[warm[i] if warm is not None else combo[i][1] for i in (0, 1)]]
                if stage == 1 and any(nonconvex[i] and combo[i][2] == "slip" for i in (0, 1)):
                    starts.append([combo[0][1], combo[1][1]])
                for start in starts:
                    f, ok, k = solve_piece(self._H2 if stage == 2 else self._H1,
                                           pull if stage == 2 else lin1,
                                           req_l if stage == 2 else None, self._B_rows, u,
                                           m.params.k_u, m.slip_gain, combo, shape, box3,
                                           start, cfg.tolerance, cfg.max_iterations)
                    iters += k
                    if f is None or (stage == 2 and not ok):
                        continue
                    key = (0.0 if stage == 2 else self._error(req - self._B @ f),
                           self._effort(f, warm))
                    if best is None or key < best[0]:
                        best = (key, f)
            if best is not None:
                break
        if best is None:  # no QP solvable (not seen in the tests): hold, rate-limited
            held = np.zeros(5) if self.last is None else self.last.commands
            return self._result(req, u, np.clip(held, lo, hi), False, iters,
                                "allocation QP failed; holding the last command")
        cmd = self._commands(best[1], u, lo_l, hi_l, dlo, dhi, forward)
        return self._result(req, u, cmd, False, iters, "")

    # ------------------------------------------------------------------ helpers
    def _pieces(self, t_lo: float, t_hi: float, u: float) -> list[tuple]:
        """Convex pieces ``(T_min, T_max, kind)`` of one propeller-rudder pair's thrust range.

        ``"slip"``: ``T >= T_k = -u^2 / c``, the slipstream reaches the rudder and the lift
        grows with thrust; ``"const"``: fixed inflow (``T <= T_k``, or going astern).
        """
        if u < 0.0:
            return [(t_lo, t_hi, "const")]
        t_k = -u * u / self.model.slip_gain
        out = []
        if t_hi >= t_k:
            out.append((max(t_lo, t_k), t_hi, "slip"))
        if t_lo < t_k:
            out.append((t_lo, min(t_hi, t_k), "const"))
        return out

    def _commands(self, f: np.ndarray, u: float, lo: list, hi: list, dlo: list, dhi: list,
                  forward: bool) -> np.ndarray:
        """Invert the model: forces ``f`` -> commands within the boxes."""
        m = self.model
        cmd = [0.0] * 5
        for i in (0, 1):  # solver noise around zero thrust must not land on a dead-zone edge
            t = f[i] if abs(f[i]) > 1e-12 else 0.0
            cmd[i] = min(max(m.speed_for_thrust(t, u), lo[i]), hi[i])
            w = m.rudder_inflow(m.thrust(cmd[i], u), u)
            g = abs(w) * w
            d = m.angle_for_shape(f[3 + i] / g, forward) if g != 0.0 else 0.0
            cmd[3 + i] = min(max(d, dlo[i]), dhi[i])
        t3 = f[2] if abs(f[2]) > 1e-12 else 0.0
        cmd[2] = min(max(m.bow_speed_for_thrust(t3), lo[2]), hi[2])
        return np.array(cmd)

    def _boxes(self, previous, dt) -> tuple[np.ndarray, np.ndarray, str]:
        """Position limits, narrowed to ``previous +- rate dt`` when ``dt`` is given."""
        lo, hi = self._lo, self._hi
        if dt is not None:
            if previous is None:
                previous = np.zeros(5) if self.last is None else self.last.commands
            a = np.asarray(previous, dtype=float).reshape(-1)
            if a.size != 5 or not np.all(np.isfinite(a)) or not (
                    isinstance(dt, (int, float, np.floating)) and math.isfinite(dt)
                    and dt > 0.0):
                return lo, hi, "non-finite previous actuator values or time step"
            a = np.clip(a, lo, hi)
            lo, hi = np.maximum(lo, a - self._rates * dt), np.minimum(hi, a + self._rates * dt)
        if self.unavailable:  # out of service: at its value, whatever the rates allow
            lo, hi = lo.copy(), hi.copy()
            for i, v in self.unavailable.items():
                lo[i] = hi[i] = v
        return lo, hi, ""

    def _check_request(self, req: np.ndarray, u: float) -> str:
        """Why the request (or ``u``) is refused, or ``""``."""
        c = self.config
        if req.size != 3 or not all(math.isfinite(x) for x in req.tolist()):
            return "request is not 3 finite numbers"
        if not (isinstance(u, (int, float, np.floating)) and math.isfinite(u)):
            return "surge speed is not finite"
        if max(abs(x) for x in req.tolist()) > c.request_limit:
            return f"request beyond {c.request_limit:g}"
        if abs(u) > c.speed_limit:
            return f"surge speed beyond {c.speed_limit:g} m/s"
        return ""

    def _refuse(self, req, u, lo, hi, reason) -> AllocationResult:
        safe = np.zeros(5) if self.last is None else self.last.commands
        u_ok = float(u) if isinstance(u, (int, float, np.floating)) and math.isfinite(u) \
            else 0.0
        return self._result(req, u_ok, np.clip(safe, lo, hi), True, 0, reason)

    def _result(self, req, u, cmd, refused, iters, reason) -> AllocationResult:
        forces = self.model.forces(cmd, u)
        achieved = self._B @ forces
        feasible = False
        if not refused:
            err = self._error(req - achieved)
            feasible = err <= self.config.tolerance * max(self._error(req), 1e-3)
        res = AllocationResult(cmd, forces, achieved, req.copy(), feasible, refused, iters,
                               reason)
        if not refused:
            self.last = res
        return res

    def _effort(self, f: np.ndarray, warm: np.ndarray | None) -> float:
        """Effort ``f'Qf`` plus the smoothing term (against the last forces ``warm``)."""
        d = f if warm is None else f - warm
        return float(self._q @ (f * f) + self.config.smoothing_weight * (self._q @ (d * d)))

    def _error(self, e: np.ndarray) -> float:
        """Weighted norm ``sqrt(e' W e)``."""
        e0, e1, e2 = e.tolist()
        w = self._w
        return math.sqrt(w[0] * e0 * e0 + w[1] * e1 * e1 + w[2] * e2 * e2)
