"""CyberShip II actuators: two propellers with rudders and a bow thruster (pure numpy/math).

Model after Skjetne, Smogeli & Fossen (2004), *Modeling, Identification and Control* 25(1);
every figure and its source is in docs/actuators.md. Frames and units:

* commands and actuator states ``a = (n1, n2, n3, delta1, delta2)``: propeller speeds
  ``n1`` (port main), ``n2`` (starboard main), ``n3`` (bow tunnel thruster) in **rad/s**,
  rudder angles ``delta1`` (behind ``n1``), ``delta2`` (behind ``n2``) in rad. The identified
  coefficients are per rev/s, as published; the conversion ``n / 2 pi`` is internal.
* forces ``f = (T1, T2, T3, L1, L2)`` [N]: main thrusts along body x (positive forward), bow
  thrust and rudder lifts along body y (positive to starboard).
* wrench ``tau = B f = [X N, Y N, N N·m]`` in the body frame FRD about the body origin, the
  frame of :class:`usv_sim.cybership2.CyberShip2`. A positive rudder angle gives starboard lift
  at the stern, hence a negative (port) yaw moment.

The forces depend on the surge speed ``u`` [m/s] only (sway and yaw rate are not in the
published model), and the model has no rudder drag. :class:`ActuatorServos` adds limits,
rate limits and first-order propeller and rudder dynamics.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["ACTUATOR_NAMES", "CS2_ACTUATORS", "ActuatorServos", "CyberShip2ActuatorParams",
           "CyberShip2Actuators"]

#: Names of ``(n1, n2, n3, delta1, delta2)``, in that order (also the joint names on the wire).
ACTUATOR_NAMES = ("port_propeller", "starboard_propeller", "bow_thruster", "port_rudder",
                  "starboard_rudder")

TWO_PI = 2.0 * math.pi
_RPM = TWO_PI / 60.0  # rad/s per rev/min


@dataclass(frozen=True)
class CyberShip2ActuatorParams:
    """Actuator geometry, force coefficients, limits and dynamics (SI units unless stated).

    Attributes:
        name: Label of the set.
        main_x: x of both main propellers, forward of the origin [m].
        main_y: Lateral offset of the main propellers; ``n1`` at ``-main_y`` (port) [m].
        rudder_x: x of both rudders [m].
        bow_x: x of the bow tunnel thruster [m].
        T_nn_fwd, T_nu_fwd: forward thrust ``T_nn |n| n - T_nu |n| u`` [N/(rev/s)^2,
            N s^2/(rev m)].
        T_nn_rev, T_nu_rev: the same for reverse thrust.
        T_nn_bow: bow thrust ``T_nn_bow |n3| n3`` [N/(rev/s)^2].
        L_d_fwd, L_dd_fwd: rudder lift ``(L_d delta - L_dd |delta| delta) |u_rud| u_rud`` for
            ``u_rud >= 0`` [N s^2/(m^2 rad), N s^2/(m^2 rad^2)].
        L_d_rev, L_dd_rev: the same for ``u_rud < 0``.
        prop_diameter: Main propeller diameter [m].
        k_u: Induced-velocity factor of the slipstream at the rudder [-].
        rho: Water density [kg/m^3].
        n_main_min, n_main_max: Main propeller speed limits [rad/s].
        n_bow_min, n_bow_max: Bow thruster speed limits [rad/s].
        delta_min, delta_max: Rudder angle limits [rad].
        n_main_rate, n_bow_rate: Propeller acceleration limits [rad/s^2].
        delta_rate: Rudder rate limit [rad/s].
        tau_main, tau_bow, tau_rudder: First-order time constants [s].
    """

    name: str
    main_x: float
    main_y: float
    rudder_x: float
    bow_x: float
    T_nn_fwd: float
    T_nu_fwd: float
    T_nn_rev: float
    T_nu_rev: float
    T_nn_bow: float
    L_d_fwd: float
    L_dd_fwd: float
    L_d_rev: float
    L_dd_rev: float
    prop_diameter: float
    k_u: float
    rho: float
    n_main_min: float
    n_main_max: float
    n_bow_min: float
    n_bow_max: float
    delta_min: float
    delta_max: float
    n_main_rate: float
    n_bow_rate: float
    delta_rate: float
    tau_main: float
    tau_bow: float
    tau_rudder: float

    def __post_init__(self) -> None:
        """Check finiteness, signs and the order of the limits (one-line ``ValueError``)."""
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name != "name" and not (isinstance(value, (int, float))
                                         and math.isfinite(value)):
                raise ValueError(f"actuator parameter {f.name}: expected a finite number, "
                                 f"got {value!r}")
        positive = ("main_y", "T_nn_fwd", "T_nn_rev", "T_nn_bow", "L_d_fwd", "L_d_rev",
                    "prop_diameter", "rho", "n_main_rate", "n_bow_rate", "delta_rate",
                    "tau_main", "tau_bow", "tau_rudder")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ValueError(f"actuator parameter {name}: must be > 0, "
                                 f"got {getattr(self, name)}")
        for name in ("T_nu_fwd", "T_nu_rev", "L_dd_fwd", "L_dd_rev"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"actuator parameter {name}: must be >= 0, "
                                 f"got {getattr(self, name)}")
        if not 0.0 < self.k_u <= 1.0:
            raise ValueError(f"actuator parameter k_u: must be in (0, 1], got {self.k_u}")
        for lo, hi, top in (("n_main_min", "n_main_max", math.inf),
                            ("n_bow_min", "n_bow_max", math.inf),
                            ("delta_min", "delta_max", 0.5 * math.pi)):
            a, b = getattr(self, lo), getattr(self, hi)
            if not -top < a < 0.0 < b < top:
                raise ValueError(f"actuator limits {lo} < 0 < {hi} (within +-{top:g}) "
                                 f"violated: {lo} = {a}, {hi} = {b}")

    @property
    def lower(self) -> np.ndarray:
        """Lower limits of ``(n1, n2, n3, delta1, delta2)`` [rad/s, rad]."""
        return np.array([self.n_main_min, self.n_main_min, self.n_bow_min, self.delta_min,
                         self.delta_min])

    @property
    def upper(self) -> np.ndarray:
        """Upper limits of ``(n1, n2, n3, delta1, delta2)`` [rad/s, rad]."""
        return np.array([self.n_main_max, self.n_main_max, self.n_bow_max, self.delta_max,
                         self.delta_max])

    @property
    def rates(self) -> np.ndarray:
        """Rate limits of ``(n1, n2, n3, delta1, delta2)`` [rad/s^2, rad/s]."""
        return np.array([self.n_main_rate, self.n_main_rate, self.n_bow_rate,
                         self.delta_rate, self.delta_rate])

    @property
    def time_constants(self) -> np.ndarray:
        """First-order time constants of ``(n1, n2, n3, delta1, delta2)`` [s]."""
        return np.array([self.tau_main, self.tau_main, self.tau_bow, self.tau_rudder,
                         self.tau_rudder])


# docs/actuators.md#figures: geometry and coefficients from Skjetne, Smogeli & Fossen (2004);
# diameter from Lindegaard (2003); limits and dynamics chosen (docs/actuators.md#chosen-parameters).
CS2_ACTUATORS = CyberShip2ActuatorParams(
    name="CS2_2004",
    main_x=-0.499, main_y=0.078, rudder_x=-0.549, bow_x=0.466,
    T_nn_fwd=3.65034e-3, T_nu_fwd=1.52468e-4, T_nn_rev=5.10256e-3, T_nu_rev=4.55822e-2,
    T_nn_bow=1.56822e-4,
    L_d_fwd=6.43306, L_dd_fwd=5.83594, L_d_rev=3.19573, L_dd_rev=2.34356,
    prop_diameter=0.060, k_u=0.5, rho=1014.0,
    n_main_min=-2000.0 * _RPM, n_main_max=2000.0 * _RPM,
    n_bow_min=-2000.0 * _RPM, n_bow_max=2000.0 * _RPM,
    delta_min=-math.radians(35.0), delta_max=math.radians(35.0),
    n_main_rate=4000.0 * _RPM, n_bow_rate=4000.0 * _RPM, delta_rate=math.radians(300.0),
    tau_main=0.2, tau_bow=0.2, tau_rudder=0.05,
)


class CyberShip2Actuators:
    """Force model ``a, u -> f -> tau``; scalar ``math`` code (rad/s and rad at the interface).

    Attributes:
        params: The parameter set.
        B: (3, 5) configuration matrix, ``tau = B f`` with ``f = (T1, T2, T3, L1, L2)``.
        slip_gain: ``8 / (pi rho D^2)`` [m^2/(s^2 N)], the slipstream term of momentum theory.
    """

    def __init__(self, params: CyberShip2ActuatorParams | None = None) -> None:
        p = CS2_ACTUATORS if params is None else params
        self.params = p
        self.B = np.array([[1.0, 1.0, 0.0, 0.0, 0.0],
                           [0.0, 0.0, 1.0, 1.0, 1.0],
                           [p.main_y, -p.main_y, p.bow_x, p.rudder_x, p.rudder_x]])
        self.B.setflags(write=False)
        self.slip_gain = 8.0 / (math.pi * p.rho * p.prop_diameter ** 2)

    # ---------------------------------------------------------------- propellers
    def thrust(self, n: float, u: float) -> float:
        """Main propeller thrust [N] at speed ``n`` [rad/s] and surge speed ``u`` [m/s].

        Forward law for ``n >= n_u = max(0, T_nu_fwd/T_nn_fwd u)``, reverse law for
        ``n <= n_l = min(0, T_nu_rev/T_nn_rev u)``, zero in the dead zone between; the force
        is continuous at both edges.
        """
        p = self.params
        r = n / TWO_PI
        if r == 0.0:
            return 0.0
        if r > 0.0 and r * p.T_nn_fwd >= p.T_nu_fwd * u:
            return abs(r) * (p.T_nn_fwd * r - p.T_nu_fwd * u)
        if r < 0.0 and r * p.T_nn_rev <= p.T_nu_rev * u:
            return abs(r) * (p.T_nn_rev * r - p.T_nu_rev * u)
        return 0.0

    def speed_for_thrust(self, thrust: float, u: float) -> float:
        """Propeller speed [rad/s] giving ``thrust`` [N] at ``u`` [m/s].

        Inverse of :meth:`thrust`, which is non-decreasing in ``n``; zero thrust maps to
        ``n = 0``, which always lies in the dead zone.
        """
        p = self.params
        if thrust > 0.0:
            b = p.T_nu_fwd * u
            r = (b + math.sqrt(b * b + 4.0 * p.T_nn_fwd * thrust)) / (2.0 * p.T_nn_fwd)
        elif thrust < 0.0:
            b = p.T_nu_rev * u
            r = (b - math.sqrt(b * b - 4.0 * p.T_nn_rev * thrust)) / (2.0 * p.T_nn_rev)
        else:
            r = 0.0
        return r * TWO_PI

    def bow_thrust(self, n3: float) -> float:
        """Bow tunnel thrust [N] along +y (starboard) at ``n3`` [rad/s]."""
        r = n3 / TWO_PI
        return self.params.T_nn_bow * abs(r) * r

    def bow_speed_for_thrust(self, thrust: float) -> float:
        """Inverse of :meth:`bow_thrust` [rad/s]."""
        r = math.sqrt(abs(thrust) / self.params.T_nn_bow)
        return math.copysign(r, thrust) * TWO_PI

    # ---------------------------------------------------------------- rudders
    def rudder_inflow(self, thrust: float, u: float) -> float:
        """Inflow speed at the rudder ``u_rud`` [m/s] behind a propeller of ``thrust`` [N].

        For ``u >= 0`` the surge speed plus ``k_u`` times the momentum-theory slipstream
        increment ``sqrt(max(0, 8 T / (pi rho D^2) + u^2)) - u``; going astern, ``u`` alone.
        """
        if u < 0.0:
            return u
        far = math.sqrt(max(0.0, self.slip_gain * thrust + u * u))
        return u + self.params.k_u * (far - u)

    def lift_shape(self, delta: float, forward: bool) -> float:
        """Lift shape ``L_d delta - L_dd |delta| delta`` [N s^2/m^2] of angle ``delta`` [rad].

        ``forward`` selects the coefficients of ``u_rud >= 0``, else those of reverse inflow.
        """
        p = self.params
        if forward:
            return (p.L_d_fwd - p.L_dd_fwd * abs(delta)) * delta
        return (p.L_d_rev - p.L_dd_rev * abs(delta)) * delta

    def peak_angle(self, forward: bool) -> float:
        """Rudder angle [rad] of the largest lift, ``L_d / (2 L_dd)`` (inf if ``L_dd = 0``)."""
        p = self.params
        ld, ldd = (p.L_d_fwd, p.L_dd_fwd) if forward else (p.L_d_rev, p.L_dd_rev)
        return math.inf if ldd == 0.0 else ld / (2.0 * ldd)

    def angle_for_shape(self, value: float, forward: bool) -> float:
        """Inverse of :meth:`lift_shape` on ``|delta| <= peak_angle`` [rad]."""
        p = self.params
        ld, ldd = (p.L_d_fwd, p.L_dd_fwd) if forward else (p.L_d_rev, p.L_dd_rev)
        y = abs(value)
        if ldd == 0.0:
            d = y / ld
        else:
            d = 2.0 * y / (ld + math.sqrt(max(0.0, ld * ld - 4.0 * ldd * y)))
        return math.copysign(d, value)

    def rudder_lift(self, delta: float, thrust: float, u: float) -> float:
        """Rudder lift [N] along +y: angle ``delta`` [rad], propeller ``thrust`` [N], ``u`` [m/s].

        ``L = lift_shape(delta) |u_rud| u_rud`` with ``u_rud`` from :meth:`rudder_inflow`.
        """
        w = self.rudder_inflow(thrust, u)
        return self.lift_shape(delta, w >= 0.0) * abs(w) * w

    # ---------------------------------------------------------------- totals
    def forces(self, a: Sequence[float] | np.ndarray, u: float) -> np.ndarray:
        """Actuator forces ``(T1, T2, T3, L1, L2)`` [N] of actuator values ``a`` at ``u``."""
        n1, n2, n3, d1, d2 = (a.tolist() if isinstance(a, np.ndarray) else
                              [float(x) for x in a])
        t1, t2 = self.thrust(n1, u), self.thrust(n2, u)
        return np.array([t1, t2, self.bow_thrust(n3), self.rudder_lift(d1, t1, u),
                         self.rudder_lift(d2, t2, u)])

    def wrench(self, a: Sequence[float] | np.ndarray, u: float) -> np.ndarray:
        """Body wrench ``[X N, Y N, N N·m]`` (FRD) of actuator values ``a`` at ``u`` [m/s]."""
        return self.B @ self.forces(a, u)


class ActuatorServos:
    """Actual actuator values following their commands: first order, rate and position limits.

    Each value ``x`` follows its command ``c`` (clipped to the limits) as
    ``x' = (c - x) / T``, integrated exactly over a step, then the change is clipped to
    ``rate * dt`` and the value to the limits. State: ``(n1, n2, n3, delta1, delta2)``
    [rad/s, rad].
    """

    def __init__(self, params: CyberShip2ActuatorParams | None = None,
                 initial: Sequence[float] | np.ndarray | None = None) -> None:
        self.params = CS2_ACTUATORS if params is None else params
        self._lo = self.params.lower
        self._hi = self.params.upper
        self._rate = self.params.rates
        self._tc = self.params.time_constants
        self._lo_list, self._hi_list = self._lo.tolist(), self._hi.tolist()
        self._dt = math.nan  # step length of the cached factors below
        self._decay: list[float] = []
        self._max_step: list[float] = []
        self._x: list[float] = []
        self.reset(initial)

    def reset(self, initial: Sequence[float] | np.ndarray | None = None) -> None:
        """Set the actuator values (default: all at rest); refuses values outside the limits."""
        x = np.zeros(5) if initial is None else np.array(initial, dtype=float).reshape(5)
        if not np.all(np.isfinite(x)) or np.any(x < self._lo) or np.any(x > self._hi):
            raise ValueError(f"initial actuator values {x.tolist()} outside the limits")
        self._x = x.tolist()

    @property
    def values(self) -> np.ndarray:
        """Current actuator values ``(n1, n2, n3, delta1, delta2)`` (a copy)."""
        return np.array(self._x)

    def step(self, command: Sequence[float] | np.ndarray, dt: float) -> np.ndarray:
        """Advance by ``dt`` [s] towards ``command``; returns the new values (a copy).

        Raises:
            ValueError: If ``dt`` is not positive or the command is not 5 finite numbers.
        """
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"actuator step dt must be > 0, got {dt}")
        c = np.asarray(command, dtype=float).reshape(-1)
        if c.size != 5 or not np.all(np.isfinite(c)):
            raise ValueError(f"actuator command must be 5 finite numbers, got {c.tolist()}")
        return np.array(self.follow(np.minimum(np.maximum(c, self._lo), self._hi).tolist(),
                                    dt))

    def follow(self, command: list[float], dt: float) -> list[float]:
        """:meth:`step` without its checks, in plain floats, for the inner loop of a hold.

        Five scalar updates cost less than the numpy calls on five-element arrays; the
        arithmetic is the same IEEE operations, so the values are those of :meth:`step`.

        Args:
            command: 5 finite values already within the position limits (what
                :meth:`step` makes of a command).
            dt: Step [s], > 0.

        Returns:
            The new values, a new list.
        """
        if dt != self._dt:  # the factors of one step length, computed once
            self._dt = dt
            self._decay = np.exp(-dt / self._tc).tolist()
            self._max_step = (self._rate * dt).tolist()
        out = []
        for x, c, d, m, lo, hi in zip(self._x, command, self._decay, self._max_step,
                                      self._lo_list, self._hi_list):
            step = (c + (x - c) * d) - x
            if step > m:
                step = m
            elif step < -m:
                step = -m
            v = x + step
            out.append(lo if v < lo else hi if v > hi else v)
        self._x = out
        return out

    def override(self, index: int, value: float) -> float:
        """Set actuator ``index`` to ``value`` clipped to its limits (a failed unit); returns it."""
        lo, hi = self._lo_list[index], self._hi_list[index]
        v = lo if value < lo else hi if value > hi else float(value)
        self._x[index] = v
        return v
