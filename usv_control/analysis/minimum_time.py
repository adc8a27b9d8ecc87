"""Time-optimal manoeuvres by direct multiple shooting (CasADi + IPOPT), docs/minimum_time.md.

Two layers:

* A generic free-final-time optimal control solver, :class:`MinimumTimeProblem`:
  ``min T`` over piecewise-constant controls on ``N`` equal intervals of the scaled time
  ``t = T tau``, ``tau in [0, 1]``, by multiple shooting (a state per node, continuity as
  equality constraints), with a one-interval transition ``x_{k+1} = step(x_k, u_k, t_k, h, p)``
  (:func:`rk4_step` builds one from ``x' = f(x, u, t, p)``), state and control bounds, path
  constraints per interval and terminal constraints at ``T``. IPOPT is a local method, so it
  runs from a few initial guesses of ``T`` and the shortest converged solution is kept
  (:class:`MinimumTimeSolution`).
* The CyberShip II case, :func:`minimum_time_actuated`: the 3-DOF hull of
  :mod:`usv_sim.cybership2` (its right-hand side built from the plant's own source,
  ``usv_sim.cybership2.make_rhs``, on CasADi symbols), driven by the propellers, rudders and
  bow thruster of :mod:`usv_sim.actuators` through their servos, from a start to the earliest
  time at which the vessel is inside the settling bands around the moving reference and moves
  with it. The optimal commands are replayed through the project's numpy plant
  (:class:`usv_sim.actuated.ActuatedSimulation`, 1 ms steps), the check of the symbolic model.

Frames and units: world NED ``eta = [x m, y m, psi rad]``, body FRD ``nu = [u m/s, v m/s,
r rad/s]``, actuator values ``(n1, n2, n3 [rad/s], delta1, delta2 [rad])``, times [s].
CasADi is imported inside the functions, so importing this module stays cheap.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from usv_control.control.trajectories import Reference
from usv_sim.actuators import CS2_ACTUATORS, TWO_PI, CyberShip2ActuatorParams
from usv_sim.cybership2 import CyberShip2, make_rhs
from usv_sim.kinematics import wrap_angle
from usv_sim.parameters import CyberShip2Params, parameter_set

__all__ = [
    "CONVERGED", "EXACT", "IPOPT_OPTIONS", "SHIP_PARAMETERS", "ActuatedMinimumTime",
    "MinimumTimeProblem", "MinimumTimeSolution", "Smoothing", "SolveAttempt",
    "TerminalTolerances", "actuator_forces", "ahead_switch", "capability_at_rest",
    "capability_box_time", "minimum_time_actuated", "paper_disturbance", "replay_commands",
    "rk4_step", "servo_response", "ship_problem", "ship_transition", "terminal_errors",
]

#: IPOPT settings of every solve: silent, bounded by iterations (not by CPU time, so that a
#: result does not depend on the machine).
IPOPT_OPTIONS: dict[str, Any] = {
    "print_level": 0, "sb": "yes", "max_iter": 300, "tol": 1e-8, "acceptable_tol": 1e-6,
    "acceptable_iter": 10, "mu_strategy": "adaptive",
}
#: IPOPT return statuses that count as converged.
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


# ---------------------------------------------------------------------------------------------
# the generic solver


@dataclass(frozen=True)
class SolveAttempt:
    """One IPOPT run from one initial guess.

    Attributes:
        guess_s: Initial guess of the final time [s].
        status: IPOPT's return status.
        success: Converged (one of :data:`CONVERGED`).
        time_s: Final time it returned [s] (meaningful only with ``success``).
        iterations: IPOPT iterations.
        wall_time_s: Wall time of the run [s].
    """

    guess_s: float
    status: str
    success: bool
    time_s: float
    iterations: int
    wall_time_s: float


@dataclass(frozen=True)
class MinimumTimeSolution:
    """The shortest converged solution of a :class:`MinimumTimeProblem` (or the last attempt).

    Attributes:
        time_s: Optimal final time ``T*`` [s] (NaN if no attempt converged).
        t: Node times ``T k / N``, ``(N + 1,)`` [s].
        states: States at the nodes, ``(N + 1, n_states)``.
        controls: Controls held over ``[t_k, t_{k+1})``, ``(N, n_controls)``.
        success: Some attempt converged; the fields above are then the shortest such one.
        status: IPOPT's return status of the kept attempt.
        iterations: IPOPT iterations of the kept attempt.
        wall_time_s: Wall time of all attempts together [s].
        attempts: Every attempt, in the order run.
    """

    time_s: float
    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    success: bool
    status: str
    iterations: int
    wall_time_s: float
    attempts: tuple[SolveAttempt, ...] = ()


#: ``(T, N) -> (states (N+1, n_x), controls (N, n_u))``: an initial guess for final time ``T``.
GuessFunction = Callable[[float, int], tuple[np.ndarray, np.ndarray]]


def rk4_step(f: Callable, substeps: int = 1) -> Callable:
    """One-interval transition of ``x' = f(x, u, t, p)`` by classic RK4 in ``substeps`` steps.

    Returns ``step(x, u, t, h, p) -> x(t + h)`` with ``u`` held over ``[t, t + h]``; works on
    CasADi symbols and on floats.
    """
    if substeps < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")

    def step(x, u, t, h, p):
        hs = h / substeps
        for j in range(substeps):
            tj = t + j * hs
            k1 = f(x, u, tj, p)
            k2 = f(x + 0.5 * hs * k1, u, tj + 0.5 * hs, p)
            k3 = f(x + 0.5 * hs * k2, u, tj + 0.5 * hs, p)
            k4 = f(x + hs * k3, u, tj + hs, p)
            x = x + hs / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
        return x

    return step


class MinimumTimeProblem:
    """``min T`` subject to ``x_{k+1} = step(x_k, u_k, t_k, T/N, p)``: direct multiple shooting.

    Decision variables: ``T``, the node states ``x_0 .. x_N`` and the interval controls
    ``u_0 .. u_{N-1}`` (``t_k = k T / N``); ``x_0`` is fixed to the start by its bounds.
    Constraints: continuity at every interval, ``path(x_k, x_{k+1}, u_k, t_k, h, p)`` within its
    bounds for every interval, ``terminal(x_N, T, p)`` within its bounds. The objective is
    ``T + regularization * sum_k ||u_{k+1} - u_k||^2``; the small second term only picks one of
    the controls of equal time where the optimum is not unique (singular arcs). The NLP is built
    once (CasADi, IPOPT with the exact Hessian) and solved for any start, parameters, per-interval
    control bounds and guesses.

    Args:
        step: ``(x, u, t, h, p) -> x_next`` on CasADi SX (see :func:`rk4_step`).
        n_states, n_controls: Dimensions of ``x`` and ``u``.
        intervals: ``N``.
        state_bounds: ``(lower, upper)``, each ``(n_states,)`` (``inf`` allowed).
        control_bounds: ``(lower, upper)``, each ``(n_controls,)``.
        time_bounds: ``(T_min, T_max)`` [s], ``0 < T_min < T_max``.
        n_parameters: Dimension of ``p``.
        path: Optional ``(fn(x_k, x_k+1, u_k, t_k, h, p) -> SX vector, lower, upper)``.
        terminal: Optional ``(fn(x_N, T, p) -> SX vector, lower, upper)``.
        regularization: Weight of the control-difference term [s per unit^2].
        ipopt: IPOPT options over :data:`IPOPT_OPTIONS`.
        symbolic: ``"SX"`` (the whole NLP as one expression graph: slower to build, faster to
            evaluate) or ``"MX"`` (the interval functions mapped over the grid).
    """

    def __init__(self, step: Callable, n_states: int, n_controls: int, intervals: int,
                 state_bounds: tuple[Sequence[float], Sequence[float]],
                 control_bounds: tuple[Sequence[float], Sequence[float]],
                 time_bounds: tuple[float, float], n_parameters: int = 0,
                 path: tuple[Callable, Sequence[float], Sequence[float]] | None = None,
                 terminal: tuple[Callable, Sequence[float], Sequence[float]] | None = None,
                 regularization: float = 0.0, ipopt: dict[str, Any] | None = None,
                 symbolic: str = "SX") -> None:
        import casadi as ca

        if intervals < 1:
            raise ValueError(f"intervals must be >= 1, got {intervals}")
        t_lo, t_hi = (float(x) for x in time_bounds)
        if not 0.0 < t_lo < t_hi:
            raise ValueError(f"time bounds must satisfy 0 < T_min < T_max, got {time_bounds}")
        if symbolic not in ("SX", "MX"):
            raise ValueError(f"symbolic must be 'SX' or 'MX', got {symbolic!r}")
        nx, nu, n, n_p = int(n_states), int(n_controls), int(intervals), int(n_parameters)
        self.n_states, self.n_controls, self.intervals, self.n_parameters = nx, nu, n, n_p
        self.time_bounds = (t_lo, t_hi)
        self._x_lo, self._x_hi = (np.asarray(b, float).reshape(nx) for b in state_bounds)
        self._u_lo, self._u_hi = (np.asarray(b, float).reshape(nu) for b in control_bounds)

        xs, xe, us = ca.SX.sym("x", nx), ca.SX.sym("x_end", nx), ca.SX.sym("u", nu)
        ts, hs, ps = ca.SX.sym("t"), ca.SX.sym("h"), ca.SX.sym("p", n_p)
        transition = ca.Function("transition", [xs, us, ts, hs, ps],
                                 [step(xs, us, ts, hs, ps)])
        self.transition = transition
        sym = getattr(ca, symbolic)
        T, P = sym.sym("T"), sym.sym("P", n_p)
        weights = sym.sym("weights", 2)  # of T and of the terminal residual (first phase)
        X, U = sym.sym("X", nx, n + 1), sym.sym("U", nu, n)
        h = T / n
        times = ca.horzcat(*[k * h for k in range(n)])
        params = ca.repmat(P, 1, n)
        nxt = transition.map(n)(X[:, :n], U, times, ca.repmat(h, 1, n), params)
        g = [ca.vec(nxt - X[:, 1:])]
        lbg, ubg = [np.zeros(nx * n)], [np.zeros(nx * n)]
        if path is not None:
            fn, lo, hi = path
            out = fn(xs, xe, us, ts, hs, ps)
            pf = ca.Function("path", [xs, xe, us, ts, hs, ps], [out])
            m = out.shape[0]
            g.append(ca.vec(pf.map(n)(X[:, :n], X[:, 1:], U, times, ca.repmat(h, 1, n),
                                      params)))
            lbg.append(np.tile(np.asarray(lo, float).reshape(m), n))
            ubg.append(np.tile(np.asarray(hi, float).reshape(m), n))
        residual = 0.0
        self._n_terminal = 0
        if terminal is not None:
            fn, lo, hi = terminal
            out = fn(X[:, n], T, P)
            m = self._n_terminal = out.shape[0]
            g.append(out)
            lo, hi = np.asarray(lo, float).reshape(m), np.asarray(hi, float).reshape(m)
            lbg.append(lo)
            ubg.append(hi)
            # the distance to the middle of the terminal set (the bound where one is open)
            mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi),
                           np.where(np.isfinite(hi), hi, np.where(np.isfinite(lo), lo, 0.0)))
            residual = ca.sumsqr(out - mid)
        J = weights[0] * T + weights[1] * residual
        if regularization > 0.0 and n > 1:
            J = J + regularization * ca.sumsqr(U[:, 1:] - U[:, :-1])
        w = ca.vertcat(T, ca.vec(X), ca.vec(U))
        opts = {"ipopt": {**IPOPT_OPTIONS, **(ipopt or {})}, "print_time": False,
                "error_on_fail": False, "show_eval_warnings": False}
        self._solver = ca.nlpsol("minimum_time", "ipopt",
                                 {"x": w, "f": J, "g": ca.vertcat(*g),
                                  "p": ca.vertcat(P, weights)}, opts)
        self._lbg = np.concatenate(lbg)
        self._ubg = np.concatenate(ubg)

    def default_guess(self, x0: np.ndarray) -> GuessFunction:
        """The start held at every node, controls in the middle of their bounds (0 if open)."""
        mid = np.where(np.isfinite(self._u_lo) & np.isfinite(self._u_hi),
                       0.5 * (self._u_lo + self._u_hi), 0.0)

        def guess(T: float, n: int) -> tuple[np.ndarray, np.ndarray]:
            return np.tile(x0, (n + 1, 1)), np.tile(mid, (n, 1))

        return guess

    def solve(self, x0: Sequence[float], time_guesses: Sequence[float] = (),
              guess: GuessFunction | None = None, parameters: Sequence[float] = (),
              control_bounds: tuple[np.ndarray, np.ndarray] | None = None,
              warm_start: MinimumTimeSolution | None = None,
              time_bounds: tuple[float, float] | None = None,
              first_converged: bool = False,
              feasibility_first: bool = False) -> MinimumTimeSolution:
        """Solve from ``warm_start`` and from every guess of ``T``; keep the shortest converged.

        Args:
            x0: Start state ``(n_states,)``.
            time_guesses: Initial guesses of ``T`` [s] (clipped to the time bounds).
            guess: Initial states and controls for a guess of ``T``
                (default :meth:`default_guess`).
            parameters: ``p``, ``(n_parameters,)``.
            control_bounds: Per-interval control bounds ``(lower, upper)``, each
                ``(N, n_controls)``, within those of the construction (default: those).
            warm_start: A previous solution on the same grid, tried first from its own ``T``.
            time_bounds: ``(T_min, T_max)`` of this solve [s], within those of the
                construction (default: those).
            first_converged: Stop at the first converged attempt (the others only as
                fallbacks) instead of trying every guess.
            feasibility_first: Before each attempt from a guess, hold ``T`` at the guess and
                steer the terminal state to the middle of the terminal set (least squares,
                no terminal constraint): a feasible start for the minimum-time solve when the
                guess is long enough. Its iterations count in the attempt's.
        """
        x0 = np.asarray(x0, float).reshape(self.n_states)
        guess = guess or self.default_guess(x0)
        p = np.asarray(parameters, float).reshape(self.n_parameters)
        n, nu = self.intervals, self.n_controls
        t_lo, t_hi = self.time_bounds
        if time_bounds is not None:
            t_lo, t_hi = max(t_lo, float(time_bounds[0])), min(t_hi, float(time_bounds[1]))
        u_lo, u_hi = np.tile(self._u_lo, (n, 1)), np.tile(self._u_hi, (n, 1))
        if control_bounds is not None:
            u_lo = np.maximum(u_lo, np.asarray(control_bounds[0], float).reshape(n, nu))
            u_hi = np.minimum(u_hi, np.asarray(control_bounds[1], float).reshape(n, nu))
        lbx = np.concatenate([[t_lo], x0, np.tile(self._x_lo, n), u_lo.reshape(-1)])
        ubx = np.concatenate([[t_hi], x0, np.tile(self._x_hi, n), u_hi.reshape(-1)])
        starts: list[tuple[float, np.ndarray, bool]] = []  # (T, w, from a guess)
        if warm_start is not None and warm_start.states.shape[0] == n + 1:
            starts.append((float(warm_start.t[-1]), self._pack(
                warm_start.t[-1], warm_start.states, warm_start.controls), False))
        for tg in time_guesses:
            tg = float(min(max(tg, t_lo), t_hi))
            states, controls = guess(tg, n)
            states = np.array(states, float)
            states[0] = x0
            starts.append((tg, self._pack(tg, states, controls), True))
        if not starts:
            raise ValueError("no initial guess: give time_guesses or a warm_start")
        attempts: list[SolveAttempt] = []
        best: tuple[np.ndarray, SolveAttempt] | None = None
        last: tuple[np.ndarray, SolveAttempt] | None = None
        wall0 = time.perf_counter()
        for tg, w0, from_guess in starts:
            t0 = time.perf_counter()
            w0, iterations = np.clip(w0, lbx, ubx), 0
            if feasibility_first and from_guess and self._n_terminal:
                w0, iterations = self._approach(w0, lbx, ubx, p)
            sol = self._solver(x0=w0, lbx=lbx, ubx=ubx, lbg=self._lbg, ubg=self._ubg,
                               p=np.concatenate([p, [1.0, 0.0]]))
            stats = self._solver.stats()
            w = np.asarray(sol["x"], float).reshape(-1)
            status = str(stats.get("return_status", "unknown"))
            attempt = SolveAttempt(guess_s=tg, status=status, success=status in CONVERGED,
                                   time_s=float(w[0]),
                                   iterations=iterations + int(stats.get("iter_count", -1)),
                                   wall_time_s=time.perf_counter() - t0)
            attempts.append(attempt)
            last = (w, attempt)
            if attempt.success and (best is None or w[0] < best[0][0]):
                best = (w, attempt)
            if best is not None and first_converged:
                break
        w, attempt = best if best is not None else last
        T, states, controls = self._unpack(w)
        return MinimumTimeSolution(
            time_s=T if best is not None else float("nan"), t=T * np.arange(n + 1) / n,
            states=states, controls=controls, success=best is not None, status=attempt.status,
            iterations=attempt.iterations, wall_time_s=time.perf_counter() - wall0,
            attempts=tuple(attempts))

    def simulate(self, x0: Sequence[float], controls: np.ndarray, T: float,
                 parameters: Sequence[float] = ()) -> np.ndarray:
        """Node states ``(N + 1, n_states)`` of ``controls`` ``(N, n_controls)`` over ``[0, T]``."""
        n = self.intervals
        h = float(T) / n
        p = np.asarray(parameters, float).reshape(self.n_parameters)
        states = np.empty((n + 1, self.n_states))
        states[0] = np.asarray(x0, float).reshape(self.n_states)
        for k in range(n):
            states[k + 1] = np.asarray(self.transition(states[k], controls[k], k * h, h, p),
                                       float).reshape(-1)
        return states

    def _approach(self, w0: np.ndarray, lbx: np.ndarray, ubx: np.ndarray, p: np.ndarray
                  ) -> tuple[np.ndarray, int]:
        """The first phase of an attempt: ``T`` fixed, terminal residual minimised."""
        lo, hi = lbx.copy(), ubx.copy()
        lo[0] = hi[0] = w0[0]
        lbg, ubg = self._lbg.copy(), self._ubg.copy()
        lbg[len(lbg) - self._n_terminal:] = -np.inf
        ubg[len(ubg) - self._n_terminal:] = np.inf
        sol = self._solver(x0=w0, lbx=lo, ubx=hi, lbg=lbg, ubg=ubg,
                           p=np.concatenate([p, [0.0, 1.0]]))
        w = np.asarray(sol["x"], float).reshape(-1)
        return np.clip(w, lbx, ubx), int(self._solver.stats().get("iter_count", 0))

    def _pack(self, T: float, states: np.ndarray, controls: np.ndarray) -> np.ndarray:
        n, nx, nu = self.intervals, self.n_states, self.n_controls
        return np.concatenate([[T], np.asarray(states, float).reshape(n + 1, nx).reshape(-1),
                               np.asarray(controls, float).reshape(n, nu).reshape(-1)])

    def _unpack(self, w: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        n, nx = self.intervals, self.n_states
        states = w[1:1 + nx * (n + 1)].reshape(n + 1, nx)
        controls = w[1 + nx * (n + 1):].reshape(n, self.n_controls)
        return float(w[0]), states, controls


# ---------------------------------------------------------------------------------------------
# the CyberShip II model on CasADi symbols


@dataclass(frozen=True)
class Smoothing:
    """Smoothing of the model's kinks and of its one jump for IPOPT (0: the exact function).

    ``pos(x) = max(x, 0)`` becomes ``(x + sqrt(x^2 + e^2)) / 2``, above ``max(x, 0)`` by at most
    ``e / 2`` (at ``x = 0``) and by ``e^2 / (4 |x|)`` away from it; ``|x|`` becomes
    ``sqrt(x^2 + e^2)``, above ``|x|`` by at most ``e``. The rudder lift jumps at ``u = 0``
    (slipstream inflow ahead, none astern); the switch ``[u >= 0]`` becomes
    ``(1 + tanh((u - 4 e) / e)) / 2``, within 3.4e-4 of 0 for ``u <= 0`` and of 1 for
    ``u >= 8 e``: exact astern and ahead but for ``0 <= u < 8 e``, where it gives less lift
    than the plant.

    Attributes:
        speed_rev_s: ``e`` of the ``pos`` factors of the propeller thrust (its dead zone and
            its forward / reverse law) [rev/s]; for the factor ``T_nn r - T_nu u`` [N/(rev/s)]
            it is scaled by ``T_nn``.
        slipstream_m2_s2: ``e`` of ``max(0, c T + u^2)`` under the slipstream's square root
            [m^2/s^2].
        hull_abs: ``e`` of ``|u|, |v|, |r|`` in the hull damping [m/s, rad/s].
        ahead_m_s: ``e`` of the ahead/astern switch of the rudder inflow [m/s].
    """

    speed_rev_s: float = 0.01
    slipstream_m2_s2: float = 1e-4
    hull_abs: float = 1e-4
    ahead_m_s: float = 0.001


#: No smoothing: the exact (nonsmooth) model, for the comparison with the numpy one.
EXACT = Smoothing(0.0, 0.0, 0.0, 0.0)


def _pos(x, eps: float):
    import casadi as ca

    if eps == 0.0:
        return ca.fmax(x, 0.0)
    return 0.5 * (x + ca.sqrt(x * x + eps * eps))


def _abs(eps: float) -> Callable:
    import casadi as ca

    if eps == 0.0:
        return ca.fabs
    return lambda x: ca.sqrt(x * x + eps * eps)


def ahead_switch(u, eps: float):
    """``[u >= 0]`` on symbols: exact for ``eps = 0``, else ``(1 + tanh(u / eps - 4)) / 2``."""
    import casadi as ca

    if eps == 0.0:
        return ca.if_else(u >= 0.0, 1.0, 0.0)
    return 0.5 * (1.0 + ca.tanh(u / eps - 4.0))


def actuator_forces(params: CyberShip2ActuatorParams, a: Sequence, u,
                    smoothing: Smoothing = EXACT) -> list:
    """Forces ``(T1, T2, T3, L1, L2)`` [N] of :class:`usv_sim.actuators.CyberShip2Actuators`.

    The same model as the numpy class, written without branches so that it works on CasADi
    symbols: ``a`` five scalars ``(n1, n2, n3 [rad/s], delta1, delta2 [rad])``, ``u`` [m/s].
    With ``smoothing = EXACT`` it is that model exactly (tested at random points). The
    branches become:

    * thrust at ``r = n / 2 pi`` [rev/s]: ``pos(r) pos(T_nn+ r - T_nu+ u)`` (the forward law,
      zero in the dead zone ``0 < r < T_nu+/T_nn+ u``) minus ``pos(-r) pos(T_nu- u - T_nn- r)``
      (the reverse law below ``min(0, T_nu-/T_nn- u)``);
    * rudder lift ahead (``u >= 0``): ``shape+(delta) |w| w`` with the slipstream inflow
      ``w = u + k_u (sqrt(pos(c T + u^2)) - u)``; astern (``u < 0``): ``shape-(delta) |u| u``,
      joined by :func:`ahead_switch`. ``w >= 0`` exactly when ``u >= 0``, so the numpy model's
      choice of the lift coefficients by the sign of ``w`` is this same switch.
    """
    import casadi as ca

    p = params
    e = smoothing
    c_slip = 8.0 / (math.pi * p.rho * p.prop_diameter ** 2)
    n1, n2, n3, d1, d2 = a
    ahead = ahead_switch(u, e.ahead_m_s)

    def thrust(n):
        r = n / TWO_PI
        er = e.speed_rev_s
        forward = _pos(r, er) * _pos(p.T_nn_fwd * r - p.T_nu_fwd * u, er * p.T_nn_fwd)
        reverse = _pos(-r, er) * _pos(p.T_nu_rev * u - p.T_nn_rev * r, er * p.T_nn_rev)
        return forward - reverse

    def lift(delta, thrust_n):
        ad = ca.fabs(delta)
        shape_fwd = (p.L_d_fwd - p.L_dd_fwd * ad) * delta
        shape_rev = (p.L_d_rev - p.L_dd_rev * ad) * delta
        far = ca.sqrt(_pos(c_slip * thrust_n + u * u, e.slipstream_m2_s2))
        w = u + p.k_u * (far - u)
        return ahead * shape_fwd * ca.fabs(w) * w + (1.0 - ahead) * shape_rev * ca.fabs(u) * u

    t1, t2 = thrust(n1), thrust(n2)
    r3 = n3 / TWO_PI
    return [t1, t2, p.T_nn_bow * ca.fabs(r3) * r3, lift(d1, t1), lift(d2, t2)]


def paper_disturbance(scale, t) -> list:
    """Eq. 48 body disturbance ``[dX N, dY N, dN N m]`` on symbols ``scale``, ``t`` [s].

    The formula of :meth:`usv_sim.disturbance.PaperDisturbance.components` (tested against it).
    """
    import casadi as ca

    from usv_sim.disturbance import MEAN_N, MEAN_X, MEAN_Y

    return [scale * MEAN_X * (1.0 + 0.1 * ca.sin(0.2 * t)),
            scale * MEAN_Y * (1.0 + 0.3 * ca.cos(0.4 * t)),
            scale * MEAN_N * (1.0 + 0.4 * ca.sin(0.1 * t))]


@dataclass(frozen=True)
class _Scaling:
    """Actuator values and commands of the ship problem are divided by their limits."""

    scale: np.ndarray  # (5,) max(|lower|, |upper|) [rad/s, rad]
    lower: np.ndarray  # (5,) lower limits / scale
    upper: np.ndarray  # (5,) upper limits / scale
    rate: np.ndarray  # (5,) rate limits / scale [1/s]
    bound: np.ndarray  # (5,) rate T_c / scale: the |c - a| beyond which the rate limit acts


def _scaling(actuators: CyberShip2ActuatorParams) -> _Scaling:
    lo, hi = np.asarray(actuators.lower, float), np.asarray(actuators.upper, float)
    scale = np.maximum(np.abs(lo), np.abs(hi))
    rate = np.asarray(actuators.rates, float) / scale
    return _Scaling(scale, lo / scale, hi / scale, rate,
                    rate * np.asarray(actuators.time_constants, float))


#: Parameters ``p`` of :func:`ship_problem`, in this order.
SHIP_PARAMETERS = ("disturbance_scale", "heading_offset_rad", "position_m", "heading_rad",
                   "velocity_m_s", "yaw_rate_rad_s")


def servo_response(a0, c, s, time_constant: float, rate: float):
    """Actuator value at ``s`` [s] after ``a0`` under the held command ``c`` (symbols).

    :class:`usv_sim.actuators.ActuatorServos` in continuous time, ``a' = clip((c - a) / T_c,
    -rate, rate)``, solved exactly: a ramp at the rate limit while ``|c - a| > rate T_c``, which
    lasts ``s_r = pos(|c - a0| - rate T_c) / rate``, then the first-order lag
    ``a = c - clip(c - a0, -rate T_c, rate T_c) exp((s_r - s) / T_c)``. The value and its
    slope are continuous where the two meet.
    """
    import casadi as ca

    bound = rate * time_constant
    offset = c - a0
    clipped = ca.fmin(ca.fmax(offset, -bound), bound)
    ramp_end = ca.fmax(ca.fabs(offset) - bound, 0.0) / rate
    return ca.if_else(s < ramp_end, a0 + clipped / time_constant * s,
                      c - clipped * ca.exp((ramp_end - s) / time_constant))


def ship_transition(plant: CyberShip2Params, actuators: CyberShip2ActuatorParams,
                    smoothing: Smoothing, substeps: int) -> Callable:
    """One control interval of the actuated hull on CasADi symbols: ``(x, c, t, h, p) -> x+``.

    ``x = [x, y, psi, u, v, r, a/scale (5)]`` (NED pose, FRD velocity, actuator values over
    their limits), ``c = command/scale (5)`` held over ``[t, t + h]``, ``p`` as
    :data:`SHIP_PARAMETERS`. The servos follow :func:`servo_response` exactly; the hull is
    integrated by RK4 in ``substeps`` steps with :func:`actuator_forces` at the exact servo
    values and each stage's surge speed, the eq. 48 disturbance at ``p[0]`` and the hull's
    right-hand side of ``usv_sim.cybership2.make_rhs`` (the plant's own source) on symbols.
    """
    import casadi as ca

    act = actuators
    sc = _scaling(act)
    M = CyberShip2(plant).M
    m11, m22, m23, m32, m33 = M[0, 0], M[1, 1], M[1, 2], M[2, 1], M[2, 2]
    det = m22 * m33 - m23 * m32
    rhs = make_rhs(float(m11), float(m22), float(0.5 * (m23 + m32)), float(1.0 / m11),
                    float(m33 / det), float(-m23 / det), float(-m32 / det), float(m22 / det),
                    plant, ca.cos, ca.sin, _abs(smoothing.hull_abs))
    B = np.array([[1.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0, 1.0],
                  [act.main_y, -act.main_y, act.bow_x, act.rudder_x, act.rudder_x]])
    tc = np.asarray(act.time_constants, float)

    def hull_rates(state, a_scaled, t, p):
        psi, u, v, r = state[2], state[3], state[4], state[5]
        f = actuator_forces(act, [a_scaled[i] * sc.scale[i] for i in range(5)], u, smoothing)
        d = paper_disturbance(p[0], t)
        tau = [sum(B[i, j] * f[j] for j in range(5) if B[i, j] != 0.0) + d[i]
               for i in range(3)]
        return ca.vertcat(*rhs(psi, u, v, r, tau[0], tau[1], tau[2]))

    def step(x, c, t, h, p):
        def servo(s):
            return [servo_response(x[6 + i], c[i], s, tc[i], sc.rate[i]) for i in range(5)]

        hs = h / substeps
        y = x[:6]
        start = [x[6 + i] for i in range(5)]
        for j in range(substeps):
            s = j * hs
            mid, end = servo(s + 0.5 * hs), servo(s + hs)
            k1 = hull_rates(y, start, t + s, p)
            k2 = hull_rates(y + 0.5 * hs * k1, mid, t + s + 0.5 * hs, p)
            k3 = hull_rates(y + 0.5 * hs * k2, mid, t + s + 0.5 * hs, p)
            k4 = hull_rates(y + hs * k3, end, t + s + hs, p)
            y = y + hs / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
            start = end
        return ca.vertcat(y, *start)

    return step


def _reference_spline(reference: Reference, t_max: float, dt: float = 0.01):
    """CasADi B-spline ``t -> [x_r (3), x_r_dot (3)]`` of ``reference`` over ``[0, t_max]``."""
    import casadi as ca

    n = max(4, int(math.ceil(t_max / dt)) + 1)
    grid = np.linspace(0.0, t_max, n)
    x_r, x_r_dot, _ = reference.sample_many(grid)
    values = np.column_stack([x_r, x_r_dot])
    return ca.interpolant("reference", "bspline", [grid], values.ravel(order="C"))


def ship_problem(reference: Reference, plant: CyberShip2Params | str = "B_completed",
                 actuators: CyberShip2ActuatorParams | None = None, intervals: int = 30,
                 substeps: int = 1, t_max: float = 60.0, smoothing: Smoothing | None = None,
                 regularization: float = 1e-6, ipopt: dict[str, Any] | None = None,
                 symbolic: str = "SX") -> MinimumTimeProblem:
    """The CyberShip II minimum-time problem (docs/minimum_time.md) onto ``reference``.

    States, controls and parameters of :func:`ship_transition` (the commands within the
    position limits by their bounds). Path constraints per interval: a command no further
    from the actuator value than the servo can ramp in the interval plus its lag,
    ``|c - a_k| <= rate (T_c + h)`` (a command beyond acts as that one over the interval, so
    the bound only removes equivalent controls). Terminal constraints at ``T``, each scaled to
    ``[-1, 1]`` by its tolerance in ``p``: the planar error norm, the heading error against
    ``psi_r + p[heading_offset_rad]``, the world velocity components and the yaw rate against
    the reference's, read from a B-spline of the sampled reference over ``[0, t_max]``.
    """
    import casadi as ca

    params = parameter_set(plant) if isinstance(plant, str) else plant
    act = CS2_ACTUATORS if actuators is None else actuators
    smooth = Smoothing() if smoothing is None else smoothing
    sc = _scaling(act)
    step = ship_transition(params, act, smooth, substeps)

    def path(x, x_end, c, t, h, p):
        ramp = sc.rate * h  # how far the servo ramps at its rate limit within the interval
        return ca.vertcat(c - x[6:] - ramp, c - x[6:] + ramp)

    ref = _reference_spline(reference, t_max)

    def terminal(x, T, p):
        rv = ref(T)
        psi, u, v, r = x[2], x[3], x[4], x[5]
        cos, sin = ca.cos(psi), ca.sin(psi)
        dx, dy = x[0] - rv[0], x[1] - rv[1]
        return ca.vertcat((dx * dx + dy * dy) / p[2] ** 2,
                          (psi - rv[2] - p[1]) / p[3],
                          (cos * u - sin * v - rv[3]) / p[4],
                          (sin * u + cos * v - rv[4]) / p[4],
                          (r - rv[5]) / p[5])

    speed = 5.0  # a generous box on the body velocity [m/s, m/s, rad/s]
    x_lo = np.concatenate([[-np.inf] * 3, [-speed] * 3, 1.5 * sc.lower])
    x_hi = np.concatenate([[np.inf] * 3, [speed] * 3, 1.5 * sc.upper])
    return MinimumTimeProblem(
        step, 11, 5, intervals, (x_lo, x_hi), (sc.lower, sc.upper), (1e-3, t_max),
        n_parameters=len(SHIP_PARAMETERS),
        path=(path, np.concatenate([[-np.inf] * 5, -sc.bound]),
              np.concatenate([sc.bound, [np.inf] * 5])),
        terminal=(terminal, [-np.inf, -1.0, -1.0, -1.0, -1.0], [1.0] * 5),
        regularization=regularization, ipopt=ipopt, symbolic=symbolic)


# ---------------------------------------------------------------------------------------------
# the CyberShip II minimum time


@dataclass(frozen=True)
class TerminalTolerances:
    """The terminal set: inside the settling bands and moving with the reference.

    Attributes:
        position_m: Band of the planar error norm ``||p - p_r||`` [m].
        heading_rad: Band of ``|psi - psi_r|`` [rad] (the turn of ``psi_r`` nearest the start).
        velocity_m_s: Tolerance of each world-frame (NED) velocity component against the
            reference's ``x_r_dot[:2]`` [m/s].
        yaw_rate_rad_s: Tolerance of ``r`` against ``psi_r_dot`` [rad/s].
    """

    position_m: float = 0.01
    heading_rad: float = 0.01
    velocity_m_s: float = 5e-3
    yaw_rate_rad_s: float = 5e-3

    @property
    def limits(self) -> np.ndarray:
        """``[position_m, heading_rad, velocity_m_s, yaw_rate_rad_s]``."""
        return np.array([self.position_m, self.heading_rad, self.velocity_m_s,
                         self.yaw_rate_rad_s])


@dataclass(frozen=True)
class ActuatedMinimumTime:
    """The time-optimal manoeuvre of the actuated CyberShip II onto a reference.

    Attributes:
        time_s: Minimum time ``T*`` [s]: NaN if IPOPT did not converge, 0 if the start already
            lies in the terminal set.
        success: IPOPT converged (from some initial guess).
        status: IPOPT's return status of the kept attempt (or why there was no solve).
        solution: The solver's result (grids; states with the actuator values and controls
            over their limits), None without a solve.
        commands: Actuator commands ``(N, 5)`` [rad/s, rad] held over ``solution.t``.
        box_time_s: The capability-box lower bound of the same start [s]
            (:func:`capability_box_time`).
        replay_error: At the end of the replay of ``commands`` through the numpy plant:
            ``[planar error m, |heading error| rad, largest world-velocity component error m/s,
            |yaw-rate error| rad/s]`` (NaN without a replay).
        replay_in_band: Every replay error within ``replay_factor`` times its tolerance.
        tolerances: The terminal set.
        iterations: IPOPT iterations over every attempt.
        wall_time_s: Wall time of the build (when not cached), the solves and the replay [s].
        heading_offset_rad: The turn ``2 pi k`` added to ``psi_r``: the target heading.
    """

    time_s: float
    success: bool
    status: str
    solution: MinimumTimeSolution | None
    commands: np.ndarray
    box_time_s: float
    replay_error: np.ndarray
    replay_in_band: bool
    tolerances: TerminalTolerances
    iterations: int
    wall_time_s: float
    heading_offset_rad: float = 0.0


def terminal_errors(eta: np.ndarray, nu: np.ndarray, x_r: np.ndarray, x_r_dot: np.ndarray,
                    heading_offset: float | None = None) -> np.ndarray:
    """``[planar m, heading rad, velocity m/s, yaw rate rad/s]`` errors against the reference.

    Heading against ``psi_r + heading_offset`` (None: the wrapped error); velocity the larger
    world (NED) component of ``R(psi) [u, v] - x_r_dot[:2]``.
    """
    c, s = math.cos(eta[2]), math.sin(eta[2])
    vel = np.array([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1]])
    dpsi = eta[2] - x_r[2]
    dpsi = wrap_angle(float(dpsi)) if heading_offset is None else dpsi - heading_offset
    return np.array([math.hypot(eta[0] - x_r[0], eta[1] - x_r[1]), abs(dpsi),
                     float(np.max(np.abs(vel - x_r_dot[:2]))), abs(nu[2] - x_r_dot[2])])


def replay_commands(commands: np.ndarray, t: np.ndarray, eta0: Sequence[float],
                    nu0: Sequence[float], plant: str = "B_completed",
                    actuators: CyberShip2ActuatorParams | None = None,
                    initial_actuators: Sequence[float] | None = None,
                    disturbance_scale: float = 0.0, step_s: float = 1e-3
                    ) -> tuple[np.ndarray, np.ndarray, float]:
    """Drive the project's numpy plant with ``commands`` (zero-order hold on the grid ``t``).

    :class:`usv_sim.actuated.ActuatedSimulation` around
    :class:`usv_sim.simulation.VesselSimulation` at ``step_s``: command ``k`` acts on the plant
    steps that start in ``[t_k, t_{k+1})``; the run ends at the step nearest to ``t[-1]``.

    Returns:
        ``(eta, nu, t_end)`` at the end: NED pose, FRD velocity, time [s].
    """
    from usv_sim.actuated import ActuatedSimulation
    from usv_sim.simulation import VesselSimulation

    sim = ActuatedSimulation(VesselSimulation(parameter_set(plant), step_s, disturbance_scale,
                                              np.asarray(eta0, float), np.asarray(nu0, float)),
                             actuators, initial_actuators)
    steps = int(round(t[-1] / step_s))
    starts = np.arange(steps) * step_s
    interval = np.minimum(np.searchsorted(t, starts + 1e-9 * step_s, side="right") - 1,
                          len(commands) - 1)
    change = np.flatnonzero(np.diff(interval, prepend=-1))
    for first, last in zip(change, np.append(change[1:], steps)):
        sim.set_command(commands[interval[first]])
        sim.advance((last - first) * step_s)
    return sim.eta, sim.nu, sim.t


_PROBLEMS: dict[tuple, tuple[MinimumTimeProblem, Reference]] = {}


def _cached_problem(reference: Reference, plant: str, actuators: CyberShip2ActuatorParams,
                    intervals: int, substeps: int, t_max: float, smoothing: Smoothing,
                    regularization: float, ipopt: dict[str, Any] | None = None
                    ) -> MinimumTimeProblem:
    """:func:`ship_problem`, built once per process for the same settings and reference."""
    key = (id(reference), plant, actuators, intervals, substeps, round(t_max, 9), smoothing,
           regularization, tuple(sorted((ipopt or {}).items())))
    if key not in _PROBLEMS:
        if len(_PROBLEMS) >= 8:
            _PROBLEMS.pop(next(iter(_PROBLEMS)))
        problem = ship_problem(reference, plant, actuators, intervals, substeps, t_max,
                               smoothing, regularization, ipopt)
        _PROBLEMS[key] = (problem, reference)  # the reference is kept alive: its id is in key
    return _PROBLEMS[key][0]


def _axis_time(distance: float, speed: float, accel: float) -> float:
    """Double integrator: least time [s] to rest at ``distance`` from ``speed`` (both signed)."""
    x, v, a = distance, speed, accel
    if x - v * abs(v) / (2.0 * a) >= 0.0:
        return (-v + 2.0 * math.sqrt(0.5 * v * v + a * x)) / a
    return (v + 2.0 * math.sqrt(0.5 * v * v - a * x)) / a


def _top_speed(plant: CyberShip2Params, actuators: CyberShip2ActuatorParams) -> float:
    """Steady surge speed [m/s] under both main propellers at full speed ahead."""
    from scipy.optimize import brentq

    from usv_sim.actuators import CyberShip2Actuators

    model = CyberShip2Actuators(actuators)
    p = plant

    def excess(u: float) -> float:
        return 2.0 * model.thrust(actuators.n_main_max, u) + (p.X_u + p.X_uu * u
                                                               + p.X_uuu * u * u) * u

    return float(brentq(excess, 0.0, 20.0))


@dataclass(frozen=True)
class _Plan:
    """A rough manoeuvre for the initial guess: per-axis or turn, go and turn.

    Attributes:
        time_s: Its duration [s] (an estimate, not a bound).
        heading_offset: The turn ``2 pi k`` of the reference heading it ends on.
        bearing: Heading of the transit [rad] (NaN: no transit, each axis in place).
    """

    time_s: float
    heading_offset: float
    bearing: float


def _plan(eta0: np.ndarray, nu0: np.ndarray, x_r0: np.ndarray, plant: CyberShip2Params,
          actuators: CyberShip2ActuatorParams, limits: np.ndarray) -> _Plan:
    """The quicker of two rough plans from double integrators with the capability ``limits``.

    In place: surge, sway and yaw each from their start velocity to the reference's start
    pose (body axes of the start), the longest of the three. Turn and go: turn to the bearing
    of the reference, go there from rest (no faster than the top speed), turn to its heading.
    Both end on the turn of the reference heading nearest to the start heading.
    """
    M = CyberShip2(plant).M
    a_u, a_v, a_r = limits[0] / M[0, 0], limits[1] / M[1, 1], limits[2] / M[2, 2]
    dx, dy = x_r0[0] - eta0[0], x_r0[1] - eta0[1]
    c, s = math.cos(eta0[2]), math.sin(eta0[2])
    turn = wrap_angle(float(x_r0[2] - eta0[2]))
    in_place = max(_axis_time(c * dx + s * dy, nu0[0], a_u),
                   _axis_time(-s * dx + c * dy, nu0[1], a_v), _axis_time(turn, nu0[2], a_r))
    offset = (eta0[2] + turn) - x_r0[2]
    distance = math.hypot(dx, dy)
    if distance == 0.0:
        return _Plan(in_place, offset, float("nan"))
    bearing = eta0[2] + wrap_angle(float(math.atan2(dy, dx) - eta0[2]))
    top = _top_speed(plant, actuators)
    go = max(_axis_time(distance, 0.0, a_u), distance / top + top / a_u)
    turn_and_go = (_axis_time(bearing - eta0[2], nu0[2], a_r) + go
                   + _axis_time(x_r0[2] + offset - bearing, 0.0, a_r))
    if turn_and_go < in_place:
        return _Plan(turn_and_go, offset, bearing)
    return _Plan(in_place, offset, float("nan"))


def _reach_time(eta0: np.ndarray, reference: Reference, t_max: float,
                plant: CyberShip2Params, actuators: CyberShip2ActuatorParams,
                tol: TerminalTolerances) -> float:
    """A quick lower estimate of the time to reach the band [s], for skipping hopeless starts.

    The planar distance from the start to the reference, less the band and less how far the
    reference itself wanders over ``[0, t_max]``, covered at 1.25 times the top speed.
    """
    grid = np.linspace(0.0, t_max, max(2, int(t_max * 10) + 1))
    path = reference.sample_many(grid)[0][:, :2]
    wander = float(np.max(np.hypot(*(path - path[0]).T)))
    distance = math.hypot(*(path[0] - eta0[:2]))
    return max(distance - tol.position_m - wander, 0.0) / (1.25 * _top_speed(plant, actuators))


def _ship_guess(reference: Reference, eta0: np.ndarray, nu0: np.ndarray, a0: np.ndarray,
                plan: _Plan) -> GuessFunction:
    """States along the plan: smoothsteps from the start to the reference pose at ``T``.

    In place, position and heading blend together over ``[0, T]``; turn and go, the heading
    turns to the bearing in the first 30 %, the position moves over 20-80 % and the heading
    turns to the reference's in the last 30 %. Body velocities follow from the path.
    """

    def smoothstep(x: np.ndarray) -> np.ndarray:
        x = np.clip(x, 0.0, 1.0)
        return x * x * (3.0 - 2.0 * x)

    def guess(T: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        tau = np.linspace(0.0, 1.0, n + 1)
        x_r = reference.sample_many(np.array([T]))[0][0]
        target = x_r + np.array([0.0, 0.0, plan.heading_offset])
        if math.isnan(plan.bearing):
            pose = eta0 + np.outer(smoothstep(tau), target - eta0)
        else:
            pose = np.empty((n + 1, 3))
            pose[:, :2] = eta0[:2] + np.outer(smoothstep((tau - 0.2) / 0.6),
                                              target[:2] - eta0[:2])
            pose[:, 2] = (eta0[2] + (plan.bearing - eta0[2]) * smoothstep(tau / 0.3)
                          + (target[2] - plan.bearing) * smoothstep((tau - 0.7) / 0.3))
        world = np.gradient(pose, T * tau, axis=0)
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        body = np.column_stack([c * world[:, 0] + s * world[:, 1],
                                -s * world[:, 0] + c * world[:, 1], world[:, 2]])
        body[0] = nu0
        return np.column_stack([pose, body, np.tile(a0, (n + 1, 1))]), np.zeros((n, 5))

    return guess


def minimum_time_actuated(
        reference: Reference, eta0: Sequence[float], nu0: Sequence[float] = (0.0, 0.0, 0.0),
        initial_actuators: Sequence[float] | None = None, plant: str = "B_completed",
        actuators: CyberShip2ActuatorParams | None = None, disturbance_scale: float = 0.0,
        tolerances: TerminalTolerances | None = None, box_time_s: float | None = None,
        t_max: float = 60.0, intervals: int = 30, substep_s: float = 0.12,
        smoothing: Smoothing | None = None, time_guesses: Sequence[float] | None = None,
        replay: bool = True, replay_factor: float = 2.0, regularization: float = 1e-6,
        coarse_intervals: int = 10, coarse_substep_s: float = 0.3, all_guesses: bool = True,
        ipopt: dict[str, Any] | None = None,
) -> ActuatedMinimumTime:
    """Minimum time of the actuated CyberShip II from a start into the reference's bands.

    The earliest ``T`` at which the vessel can be inside the settling bands (planar error norm,
    heading error) while moving with the reference (world velocity and yaw rate within
    :class:`TerminalTolerances`), from ``(eta0, nu0, initial_actuators)`` at ``t = 0``, under the
    hull, the actuator force model, the servos' lag, rate and position limits and the eq. 48
    disturbance at ``disturbance_scale`` (docs/minimum_time.md). The optimal commands are
    replayed through the numpy plant, which checks the symbolic model and the smoothing.

    The solve: a coarse grid (``coarse_intervals``) from the guesses of ``T``, each attempt
    first steered to a feasible start with ``T`` held (``feasibility_first``), with ``T``
    bounded and the bound doubled while the solution lies on it; then the fine grid
    (``intervals``) from the coarse commands. A start already in the terminal set needs no
    time (``T* = 0``); one that cannot reach the band within ``t_max`` at 1.25 times the top
    speed is not solved.

    Args:
        reference: The reference (world NED; the heading unwrapped), from ``t = 0``.
        eta0: Start pose [m, m, rad] (NED).
        nu0: Start body velocity [m/s, m/s, rad/s] (FRD).
        initial_actuators: Start actuator values [rad/s, rad] (default: at rest).
        plant: Hull parameter set.
        actuators: Actuator set (default :data:`usv_sim.actuators.CS2_ACTUATORS`).
        disturbance_scale: Factor on eq. 48 (0: calm water).
        tolerances: The terminal set (default: the 0.01 m / 0.01 rad bands).
        box_time_s: The capability-box lower bound (for the guesses of ``T`` and the result);
            None computes it.
        t_max: Largest ``T`` considered [s] (the reference is splined over ``[0, t_max]``).
        intervals: Control intervals ``N``.
        substep_s: Largest hull RK4 step [s] at the solve's bound on ``T`` (sets the number
            of RK4 steps per interval).
        smoothing: Smoothing of the model (default :class:`Smoothing`).
        time_guesses: Initial guesses of ``T`` [s] (default: a rough plan's time, at least
            the box bound and 1 s, and 1.6 times that). The first solve bounds ``T`` by 1.3
            times the largest guess and doubles the bound while the solution lies on it, up
            to ``t_max``.
        replay: Replay the optimal commands through the numpy plant.
        replay_factor: The replay is in band within this multiple of the tolerances.
        regularization: Weight of the control-difference term (:class:`MinimumTimeProblem`).
        coarse_intervals: Intervals of a first, coarse solve from the guesses, whose solution
            (its commands held over ``intervals / coarse_intervals`` fine intervals each)
            starts the solve on the fine grid (0: solve on the fine grid from the guesses).
        coarse_substep_s: ``substep_s`` of the coarse solve [s].
        all_guesses: Solve from every guess and keep the shortest converged time (False: stop
            at the first guess that converges; quicker, for a study).
        ipopt: IPOPT options over :data:`IPOPT_OPTIONS` (e.g. a smaller ``max_iter``; an
            iteration limit keeps the result independent of the machine, a CPU-time limit
            does not).
    """
    wall0 = time.perf_counter()
    tol = TerminalTolerances() if tolerances is None else tolerances
    act = CS2_ACTUATORS if actuators is None else actuators
    smooth = Smoothing() if smoothing is None else smoothing
    sc = _scaling(act)
    eta0 = np.asarray(eta0, float).reshape(3)
    nu0 = np.asarray(nu0, float).reshape(3)
    a0 = (np.zeros(5) if initial_actuators is None
          else np.asarray(initial_actuators, float).reshape(5))
    t_max = float(min(t_max, reference.duration))
    x_r0, x_r_dot0, _ = (v[0] for v in reference.sample_many(np.array([0.0])))
    limits = capability_at_rest(act)
    if box_time_s is None:
        box_time_s = capability_box_time(eta0, x_r0, plant, act, tol, limits)
    params = parameter_set(plant)
    plan = _plan(eta0, nu0, x_r0, params, act, limits)
    offset = plan.heading_offset
    start = terminal_errors(eta0, nu0, x_r0, x_r_dot0)

    def result(time_s: float, success: bool, status: str,
               solution: MinimumTimeSolution | None = None,
               commands: np.ndarray | None = None, replay_error: np.ndarray | None = None,
               in_band: bool = False, iterations: int = 0) -> ActuatedMinimumTime:
        return ActuatedMinimumTime(
            float(time_s), success, status, solution,
            np.zeros((0, 5)) if commands is None else commands, float(box_time_s),
            np.full(4, np.nan) if replay_error is None else replay_error, in_band, tol,
            iterations, time.perf_counter() - wall0, offset)

    if np.all(start <= tol.limits):
        return result(0.0, True, "in terminal set at t = 0", replay_error=start, in_band=True)
    reach = _reach_time(eta0, reference, t_max, params, act, tol)
    if reach > t_max:
        return result(float("nan"), False, f"not solved: the distance alone takes more than "
                      f"{reach:.3g} s > t_max = {t_max:g} s at the top speed")
    if time_guesses is None:
        first_guess = max(plan.time_s, box_time_s, 1.0)
        time_guesses = (first_guess, 1.6 * first_guess)
    guesses = [min(float(g), 0.9 * t_max) for g in time_guesses]
    x0 = np.concatenate([eta0, nu0, a0 / sc.scale])
    p = [disturbance_scale, offset, tol.position_m, tol.heading_rad, tol.velocity_m_s,
         tol.yaw_rate_rad_s]
    guess = _ship_guess(reference, eta0, nu0, a0 / sc.scale, plan)

    attempts: list[SolveAttempt] = []

    def solve(n: int, t_hi: float, substep: float, guesses: Sequence[float] = (),
              warm: MinimumTimeSolution | None = None) -> MinimumTimeSolution:
        """One solve on ``n`` intervals for ``T <= t_hi``, RK4 steps of at most ``substep``.

        The number of RK4 steps per interval is rounded up to 2^k or 3 2^k (fewer problems
        to build).
        """
        substeps = _substeps(t_hi / n / substep)
        problem = _cached_problem(reference, plant, act, n, substeps, t_max, smooth,
                                  regularization, ipopt)
        if warm is not None and warm.states.shape[0] != n + 1:
            warm = _refined(problem, warm, n // (warm.states.shape[0] - 1), x0, p, sc)
        out = problem.solve(x0, guesses, guess, p, warm_start=warm, time_bounds=(0.0, t_hi),
                            first_converged=not all_guesses, feasibility_first=True)
        attempts.extend(out.attempts)
        return out

    def bounded(sol: MinimumTimeSolution, t_hi: float) -> bool:
        return sol.success and sol.time_s < 0.98 * t_hi

    # the coarse grid from the guesses, with T bounded so that its RK4 steps stay short; a
    # solution at the bound (or none) doubles the bound, up to t_max
    t_hi = min(t_max, 1.3 * max(guesses))
    n0 = coarse_intervals if (coarse_intervals and coarse_intervals < intervals
                              and intervals % coarse_intervals == 0) else intervals
    step0 = coarse_substep_s if n0 < intervals else substep_s
    solution = solve(n0, t_hi, step0, guesses)
    while not bounded(solution, t_hi) and t_hi < t_max:
        t_hi = min(t_max, 2.0 * t_hi)
        solution = solve(n0, t_hi, step0, (0.5 * t_hi, 0.8 * t_hi),
                         solution if solution.success else None)
    if n0 < intervals and solution.success:
        coarse = solution
        t_hi = min(t_max, 1.5 * coarse.time_s)
        solution = solve(intervals, t_hi, substep_s, (), coarse)
        if not solution.success:
            solution = solve(intervals, t_hi, substep_s, (coarse.time_s,))
        if not solution.success:  # keep the coarse grid's (converged) manoeuvre
            solution = dataclasses.replace(
                coarse, status=f"{coarse.status} (coarse grid: the fine grid did not converge)")
    iterations = sum(a.iterations for a in attempts)
    solution = dataclasses.replace(solution, attempts=tuple(attempts),
                                   wall_time_s=sum(a.wall_time_s for a in attempts))
    commands = np.clip(solution.controls, sc.lower, sc.upper) * sc.scale
    if not solution.success:
        return result(float("nan"), False, solution.status, solution, commands,
                      iterations=iterations)
    replay_error, in_band = np.full(4, np.nan), False
    if replay:
        eta, nu, t_end = replay_commands(commands, solution.t, eta0, nu0, plant, act, a0,
                                         disturbance_scale)
        x_r, x_r_dot, _ = (v[0] for v in reference.sample_many(np.array([t_end])))
        replay_error = terminal_errors(eta, nu, x_r, x_r_dot, offset)
        in_band = bool(np.all(replay_error <= replay_factor * tol.limits))
    return result(solution.time_s, True, solution.status, solution, commands, replay_error,
                  in_band, iterations)


#: RK4 steps per interval that problems are built for: 2^k and 3 2^k.
_SUBSTEPS = sorted({1 << k for k in range(12)} | {3 << k for k in range(11)})


def _substeps(needed: float) -> int:
    """The smallest entry of :data:`_SUBSTEPS` that is at least ``needed``."""
    return next((k for k in _SUBSTEPS if k >= needed - 1e-9), _SUBSTEPS[-1])


def _refined(fine: MinimumTimeProblem, coarse: MinimumTimeSolution, factor: int,
             x0: np.ndarray, p: Sequence[float], sc: _Scaling) -> MinimumTimeSolution:
    """A warm start on the fine grid: the coarse commands, each held ``factor`` intervals.

    The states are rolled out through the fine transition; a command further from the
    actuator value than the ramp constraint allows is moved to that bound, which changes
    nothing in the interval (the servo ramps at its rate over the whole of it either way).
    """
    T = coarse.time_s
    n = fine.intervals
    h = T / n
    commands = np.repeat(coarse.controls, factor, axis=0)
    states = np.empty((n + 1, fine.n_states))
    states[0] = x0
    reach = sc.bound + sc.rate * h
    for k in range(n):
        a = states[k, 6:]
        commands[k] = np.clip(np.clip(commands[k], a - reach, a + reach), sc.lower, sc.upper)
        states[k + 1] = np.asarray(fine.transition(states[k], commands[k], k * h, h, p),
                                   float).reshape(-1)
    return MinimumTimeSolution(T, T * np.arange(n + 1) / n, states, commands, True,
                               coarse.status, 0, 0.0)


_CAPABILITY: dict[CyberShip2ActuatorParams, np.ndarray] = {}


def capability_at_rest(actuators: CyberShip2ActuatorParams) -> np.ndarray:
    """:func:`usv_control.analysis.actuated.capability` at rest, once per actuator set."""
    from usv_control.control.vessel_bounds import capability

    if actuators not in _CAPABILITY:
        _CAPABILITY[actuators] = capability(actuators)
    return _CAPABILITY[actuators].copy()


def capability_box_time(eta0: np.ndarray, x_r0: np.ndarray, plant: str,
                        actuators: CyberShip2ActuatorParams,
                        tolerances: TerminalTolerances,
                        limits: Sequence[float] | None = None) -> float:
    """The capability-box rest-to-rest time of the start error less the bands [s].

    :func:`usv_control.analysis.fixed_time.minimum_time_s` with the accelerations of the
    per-axis capability ``limits`` [N, N, N m] (default: at rest,
    :func:`usv_control.analysis.actuated.capability`).
    """
    from usv_control.control.vessel_bounds import max_accelerations, minimum_time_s

    lim = capability_at_rest(actuators) if limits is None else limits
    a_xy, a_psi = max_accelerations(CyberShip2(parameter_set(plant)).M, lim)
    d = max(math.hypot(eta0[0] - x_r0[0], eta0[1] - x_r0[1]) - tolerances.position_m, 0.0)
    h = max(abs(wrap_angle(float(eta0[2] - x_r0[2]))) - tolerances.heading_rad, 0.0)
    return float(minimum_time_s(d, h, a_xy, a_psi))
