"""The vessel driven by actuator commands: servos and the CyberShip II force model in the loop.

:class:`ActuatedSimulation` wraps a :class:`usv_sim.simulation.VesselSimulation` (one vessel)
and takes actuator commands ``(n1, n2, n3 [rad/s], delta1, delta2 [rad])`` instead of a body
wrench (signs and units in :mod:`usv_sim.actuators`). At each integration step of length
``h`` (the plant's ``step_s``):

1. the wrench of the current actuator values at the current surge speed,
   ``tau_k = B f(a_k, u_k)`` (body FRD), is held over ``[t_k, t_k + h]`` (the same zero-order
   hold the plant applies to a body-wrench command), and the hull is integrated with RK4;
2. the servos (:class:`usv_sim.actuators.ActuatorServos`: first order, rate and position
   limits) advance from ``a_k`` to ``a_{k+1}`` towards the held command.

The force is held per step, not re-evaluated at each RK4 stage (docs/actuators.md, "The
simulator's actuator mode"): the servo state itself is advanced once per step, the force
depends on ``u`` only weakly within one step, and so the hull is integrated by the very
same code in both input modes. :attr:`tau` is always the wrench that acts from :attr:`t` on.

Faults (:class:`usv_sim.faults.ActuatorFault`): from a fault's time on, the failed unit's
servo is overridden after each step (``zero``: its command taken as zero; ``stuck``: held at
its value at the fault; ``drift``: moved at the drift rate), whatever it is commanded.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from usv_sim.actuators import ActuatorServos, CyberShip2ActuatorParams, CyberShip2Actuators
from usv_sim.faults import ActuatorFault, FaultKind
from usv_sim.simulation import VesselSimulation

__all__ = ["ActuatedSimulation"]


class ActuatedSimulation:
    """One vessel under actuator commands (the ``actuators`` input mode of the simulator).

    Args:
        sim: The hull simulation (one vessel, not a batch); this object advances it.
        params: Actuator figures, limits and dynamics (default
            :data:`usv_sim.actuators.CS2_ACTUATORS`).
        initial: Initial actuator values (default: all at rest).
        faults: Actuator faults (see the module text).

    Attributes:
        sim: The wrapped hull simulation.
        model: The force model.
        servos: The actuator dynamics.
    """

    def __init__(self, sim: VesselSimulation, params: CyberShip2ActuatorParams | None = None,
                 initial: Sequence[float] | np.ndarray | None = None,
                 faults: Sequence[ActuatorFault] = ()) -> None:
        if sim.batch is not None:
            raise ValueError("ActuatedSimulation drives one vessel, not a batch")
        self.sim = sim
        self.model = CyberShip2Actuators(params)
        self.servos = ActuatorServos(self.model.params, initial)
        self._initial = None if initial is None else np.array(initial, dtype=float)
        self._lo, self._hi = self.model.params.lower, self.model.params.upper
        self.command = np.zeros(5)
        self._tau = self.model.wrench(self.servos.values, float(self.sim.nu[0]))
        self.faults = tuple(faults)
        self._stuck: dict[int, float] = {}  # value of each stuck unit at its fault

    # ------------------------------------------------------------------ the hull's view
    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self.sim.t

    @property
    def eta(self) -> np.ndarray:
        """Pose ``[x m, y m, psi rad]`` (world NED)."""
        return self.sim.eta

    @property
    def nu(self) -> np.ndarray:
        """Body velocity ``[u m/s, v m/s, r rad/s]`` (FRD)."""
        return self.sim.nu

    @property
    def step_s(self) -> float:
        """Integration step [s]."""
        return self.sim.step_s

    @property
    def batch(self) -> None:
        """Always ``None``: one vessel."""
        return None

    @property
    def tau(self) -> np.ndarray:
        """Body wrench ``[X N, Y N, N N m]`` (FRD) the actuators apply from :attr:`t` on."""
        return self._tau.copy()

    @property
    def actuators(self) -> np.ndarray:
        """Current actuator values ``(n1, n2, n3, delta1, delta2)`` [rad/s, rad] (a copy)."""
        return self.servos.values

    @property
    def healthy(self) -> bool:
        """False once the hull state is non-finite or implausibly fast."""
        return self.sim.healthy

    def current_disturbance(self) -> np.ndarray:
        """Body disturbance ``delta(t)`` [N, N, N m] now."""
        return self.sim.current_disturbance()

    def lumped_uncertainty(self) -> np.ndarray:
        """True ``f_u`` [m/s^2, m/s^2, rad/s^2] (world NED) at the current state."""
        return self.sim.lumped_uncertainty()

    # ------------------------------------------------------------------------ commands
    def reset(self) -> None:
        """Hull back to its initial state, actuators to their initial values, command zero."""
        self.sim.reset()
        self.servos.reset(self._initial)
        self._stuck = {}
        self.command = np.zeros(5)
        self._tau = self.model.wrench(self.servos.values, float(self.sim.nu[0]))

    def set_command(self, command: Sequence[float] | np.ndarray) -> None:
        """Hold actuator ``command`` from now on, clipped to the position limits.

        Raises:
            ValueError: If ``command`` is not 5 finite numbers (the held command is kept).
        """
        c = np.asarray(command, dtype=float).reshape(-1)
        if c.size != 5 or not np.isfinite(c).all():
            raise ValueError(f"actuator command must be 5 finite numbers, got {c.tolist()}")
        self.command = np.clip(c, self._lo, self._hi)

    def advance(self, duration_s: float) -> None:
        """Integrate ``duration_s`` (a multiple of the step) under the held command."""
        h = self.sim.step_s
        n = round(duration_s / h)
        if n < 0 or not math.isclose(n * h, duration_s, rel_tol=1e-9, abs_tol=1e-12):
            raise ValueError(f"{duration_s} s is not a multiple of the step {h} s")
        sim, servos, model, command = self.sim, self.servos, self.model, self.command.tolist()
        tau = self._tau
        faults = self.faults
        for _ in range(n):
            t0 = sim.t
            sim.step_under(tau)
            if faults:
                values = self._faulted_step(t0, command, h)
            else:
                values = servos.follow(command, h)
            tau = model.wrench(values, float(sim.nu[0]))
            if not math.isfinite(tau[0] + tau[1] + tau[2]):  # diverged: see ``healthy``
                break
        self._tau = tau

    def active_faults(self, t: float | None = None) -> list[ActuatorFault]:
        """The faults in effect at ``t`` [s] (default: now)."""
        t = self.sim.t if t is None else t
        return [f for f in self.faults if t >= f.at_s - 1e-12]

    def _faulted_step(self, t0: float, command: list[float], h: float) -> list[float]:
        """One servo step from ``t0`` with the faults in effect then."""
        active = self.active_faults(t0)
        command = list(command)
        for f in active:
            if f.kind is FaultKind.ZERO:
                command[f.index] = 0.0
            elif f.kind is FaultKind.STUCK and f.index not in self._stuck:
                self._stuck[f.index] = self.servos.values[f.index]
        before = self.servos.values.tolist()
        values = self.servos.follow(command, h)
        for f in active:
            if f.kind is FaultKind.STUCK:
                values[f.index] = self.servos.override(f.index, self._stuck[f.index])
            elif f.kind is FaultKind.DRIFT:
                values[f.index] = self.servos.override(f.index,
                                                       before[f.index] + f.drift_rate * h)
        return values
