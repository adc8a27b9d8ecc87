"""Stateful vessel simulation: the plant, its disturbance and a zero-order-hold command.

The offline runner and the ``usv_simulator`` node both advance this object, so a DDS run and
an offline run of one scenario integrate the plant identically. Frames: world NED, body FRD.
Given ``(N, 3)`` initial states it simulates ``N`` vessels at once (one row each, the same
plant, disturbance and step; see docs/batch.md).
"""

from __future__ import annotations

import math

import numpy as np

from usv_sim.cybership2 import CyberShip2
from usv_sim.disturbance import PaperDisturbance
from usv_sim.parameters import CyberShip2Params

__all__ = ["MAX_SPEED", "VesselSimulation", "healthy_rows"]

#: A body velocity component at or above this [m/s or rad/s] counts as diverged.
MAX_SPEED = 50.0


def healthy_rows(nu: np.ndarray) -> np.ndarray:
    """Per vessel: finite and slower than :data:`MAX_SPEED` (``nu`` is (3,) or (N, 3)).

    Returns a bool array of shape ``nu.shape[:-1]`` (0-d for one vessel).
    """
    # |x| < MAX_SPEED is False for NaN and inf, so it also checks finiteness
    return (np.abs(nu) < MAX_SPEED).all(axis=-1)


class VesselSimulation:
    """CyberShip II under the eq. 48 disturbance, integrated with fixed-step RK4.

    Args:
        params: Vessel parameters.
        step_s: RK4 step [s].
        disturbance_scale: Multiplier of eq. 48 (0 disables it).
        eta0: Initial pose [x m, y m, psi rad] (NED), ``(3,)``, or ``(N, 3)`` for ``N``
            vessels (then ``eta``, ``nu`` and the command are ``(N, 3)``).
        nu0: Initial body velocity [u m/s, v m/s, r rad/s] (FRD), the shape of ``eta0``
            (or ``(3,)``, the same for every vessel).
    """

    def __init__(self, params: CyberShip2Params | None = None, step_s: float = 1e-3,
                 disturbance_scale: float = 1.0, eta0=(0.0, 0.0, 0.0),
                 nu0=(0.0, 0.0, 0.0)) -> None:
        if not (math.isfinite(step_s) and step_s > 0.0):
            raise ValueError(f"step_s must be > 0, got {step_s}")
        self.plant = CyberShip2(params)
        self.disturbance = PaperDisturbance(scale=disturbance_scale)
        self.step_s = step_s
        self._eta0 = np.array(eta0, dtype=float)
        if self._eta0.shape[-1:] != (3,) or self._eta0.ndim > 2:
            raise ValueError(f"eta0 must have shape (3,) or (N, 3), got {self._eta0.shape}")
        self._nu0 = np.broadcast_to(np.asarray(nu0, dtype=float), self._eta0.shape).copy()
        self.reset()

    def reset(self) -> None:
        """Back to the initial state at ``t = 0`` with zero command."""
        self.t = 0.0
        self._steps = 0
        self.eta = self._eta0.copy()
        self.nu = self._nu0.copy()
        self.tau = np.zeros(self._eta0.shape)

    @property
    def batch(self) -> int | None:
        """Number of vessels of a batch simulation, ``None`` for one vessel."""
        return None if self._eta0.ndim == 1 else int(self._eta0.shape[0])

    def set_command(self, tau: np.ndarray) -> None:
        """Hold ``tau`` [N, N, N m] (body) from now on; non-finite commands are refused."""
        tau = np.asarray(tau, dtype=float)
        if tau.shape != self._eta0.shape or not np.isfinite(tau).all():
            raise ValueError(f"command must be {self._eta0.shape} finite numbers, got {tau!r}")
        self.tau = tau.copy()

    def advance(self, duration_s: float) -> None:
        """Integrate ``duration_s`` (a multiple of the step) under the held command."""
        n = round(duration_s / self.step_s)
        if n < 0 or not math.isclose(n * self.step_s, duration_s, rel_tol=1e-9,
                                     abs_tol=1e-12):
            raise ValueError(f"{duration_s} s is not a multiple of the step {self.step_s} s")
        self._integrate(self.tau, n)

    def step_under(self, tau: np.ndarray) -> None:
        """One integration step under ``tau`` [N, N, N m] (body), which is held from now on.

        The inner loop of a caller that computes the wrench at every step (the actuator
        mode): ``tau`` is taken as it is, the right shape and finite, without the checks of
        :meth:`set_command`, and must not be modified afterwards.
        """
        self.tau = tau
        self._integrate(tau, 1)

    def _integrate(self, tau: np.ndarray, n: int) -> None:
        eta, nu, h, steps = self.eta, self.nu, self.step_s, self._steps
        rk4, disturbance = self.plant.rk4_step, self.disturbance
        for _ in range(n):
            eta, nu = rk4(eta, nu, tau, h, steps * h, disturbance)
            steps += 1
        self.eta, self.nu, self._steps = eta, nu, steps
        self.t = steps * h  # integer step count: no drift of the clock

    def current_disturbance(self) -> np.ndarray:
        """Body disturbance ``delta(t)`` [N, N, N m] now."""
        return self.disturbance(self.t)

    def lumped_uncertainty(self) -> np.ndarray:
        """True ``f_u`` [m/s^2, m/s^2, rad/s^2] (world NED) at the current state."""
        return self.plant.lumped_uncertainty(self.eta, self.nu, self.current_disturbance())

    @property
    def healthy(self) -> bool:
        """False once the state is non-finite or implausibly fast (diverged).

        A batch is healthy only if every vessel is (see :func:`healthy_rows`).
        """
        if self.nu.ndim == 1:  # one vessel: the same test on three floats
            u, v, r = self.nu.tolist()
            return abs(u) < MAX_SPEED and abs(v) < MAX_SPEED and abs(r) < MAX_SPEED
        return bool(healthy_rows(self.nu).all())
