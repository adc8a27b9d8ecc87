"""Interface and shared plant inversion of all tracking controllers.

Every controller is a plain object with explicit state: :meth:`TrackingController.reset` and
:meth:`TrackingController.step`, which maps time, the measured pose ``eta`` (world NED) and
body velocity ``nu`` (FRD) and the reference ``x_r, x_r_dot, x_r_ddot`` (world) to the body
command ``tau = [X N, Y N, N N m]``. ``step`` must be called once per control period ``dt``
(the fractional operators and adaptive laws assume a fixed rate).

All controllers design a virtual world-frame acceleration ``a_cmd`` per axis and map it to the
body with the nominal inertia, ``tau = M R(psi)^T (a_cmd - S(r) R(psi) nu)``, so that on the
nominal plant ``x1_ddot = a_cmd + f_u`` (docs/paper.md#control-law).
"""

from __future__ import annotations

import abc
import enum
import math
from dataclasses import dataclass

import numpy as np

from usv_control.control.rbf import RbfConfig, RbfEstimator
from usv_control.params import param
from usv_sim.cybership2 import CyberShip2
from usv_sim.parameters import CyberShip2Params

__all__ = ["Compensation", "CommonOptions", "ControllerState", "TrackingController"]


_NO_ESTIMATE = np.full(3, np.nan)
_NO_ESTIMATE.flags.writeable = False
_NONE_SATURATED = np.zeros(3, dtype=bool)
_NONE_SATURATED.flags.writeable = False


class Compensation(enum.Enum):
    """What the controller subtracts as its estimate ``f_hat`` of the lumped uncertainty."""

    NONE = "none"    # f_hat = 0
    MODEL = "model"  # f_hat = -R M^-1 (C + D) nu from the nominal model (delta unknown)
    RBF = "rbf"      # RBF network estimate (docs/paper.md#rbf-estimator)


@dataclass(frozen=True)
class CommonOptions:
    """Options every controller shares.

    Attributes:
        compensation: Uncertainty compensation.
        saturation: Actuator limits ``|tau_i| <= limit_i`` [N, N, N m]; 0 disables an axis.
    """

    compensation: Compensation = param(Compensation.NONE, "lumped-uncertainty compensation")
    saturation: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), "actuator limits |X| [N], |Y| [N], |N| [N m]; 0 = unlimited", 0.0)


@dataclass
class ControllerState:
    """Diagnostics of the last step (world frame unless said otherwise).

    Attributes:
        error: ``eta - x_r`` with the heading wrapped [m, m, rad].
        error_dot: ``R nu - x_r_dot`` [m/s, m/s, rad/s].
        surface: Sliding variable ``s`` per axis.
        f_hat: Uncertainty estimate [m/s^2, m/s^2, rad/s^2] (NaN without an estimator).
        acceleration: Commanded world acceleration ``a_cmd`` [m/s^2, m/s^2, rad/s^2]; on the
            nominal plant ``x1_ddot = a_cmd + f_u``.
        tau_unsaturated: Command before saturation, body [N, N, N m].
        saturated: Which axes hit their limit.
    """

    error: np.ndarray
    error_dot: np.ndarray
    surface: np.ndarray
    f_hat: np.ndarray
    acceleration: np.ndarray
    tau_unsaturated: np.ndarray
    saturated: np.ndarray


class TrackingController(abc.ABC):
    """Base class: errors, compensation, plant inversion and saturation.

    Args:
        dt: Control period [s].
        options: Shared options.
        model: Nominal vessel parameters used for the inversion and model compensation.
        rbf: RBF settings (used when ``options.compensation`` is RBF).
        rbf_order: Order ``d - 2`` of the RBF's eq. 44 operator (``rbf.law: fractional_eq44``
            only); FTFOSMC passes its own ``d - 2``, the integer-order baselines keep -0.7.
    """

    name = "controller"

    def __init__(self, dt: float, options: CommonOptions | None = None,
                 model: CyberShip2Params | None = None, rbf: RbfConfig | None = None,
                 rbf_order: float = -0.7) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt}")
        self.dt = dt
        self.options = options or CommonOptions()
        self.model = CyberShip2(model)
        self._M = self.model.M
        limits = np.asarray(self.options.saturation, dtype=float)
        self._limits = np.where(limits > 0.0, limits, np.inf)
        self._limited = bool(np.isfinite(self._limits).any())
        self.estimator: RbfEstimator | None = None
        if self.options.compensation is Compensation.RBF:
            self.estimator = RbfEstimator(rbf or RbfConfig(), dt, fractional_order=rbf_order)
        self.state: ControllerState | None = None
        self.steps = 0

    def reset(self) -> None:
        """Forget all history: operators, adaptive gains, weights and diagnostics."""
        if self.estimator is not None:
            self.estimator.reset()
        self.state = None
        self.steps = 0
        self._reset()

    def step(self, t: float, eta: np.ndarray, nu: np.ndarray, x_r: np.ndarray,
             x_r_dot: np.ndarray, x_r_ddot: np.ndarray) -> np.ndarray:
        """Return the body command ``tau`` [N, N, N m] for the measurement at time ``t`` [s]."""
        psi = eta[2]
        c, s_ = math.cos(psi), math.sin(psi)
        u, v, r = nu
        x2 = np.array([c * u - s_ * v, s_ * u + c * v, r])
        e = eta - x_r
        e[2] = math.remainder(e[2], 2.0 * math.pi)
        e_dot = x2 - x_r_dot
        a_nominal, surface, adapt_signal = self._virtual_control(e, e_dot)
        f_hat = self._compensation(e, e_dot, nu, c, s_, adapt_signal)
        a_cmd = a_nominal + x_r_ddot
        if f_hat is not None:
            a_cmd = a_cmd - f_hat
        # tau = M R^T (a_cmd - S(r) x2); S(r) x2 = [-r x2_y, r x2_x, 0]
        wx = a_cmd[0] + r * x2[1]
        wy = a_cmd[1] - r * x2[0]
        body = np.array([c * wx + s_ * wy, -s_ * wx + c * wy, a_cmd[2]])
        tau_raw = self._M @ body
        if self._limited:
            tau = np.clip(tau_raw, -self._limits, self._limits)
            saturated = np.abs(tau_raw) > self._limits
        else:
            tau, saturated = tau_raw, _NONE_SATURATED
        self.state = ControllerState(
            error=e, error_dot=e_dot, surface=surface,
            f_hat=f_hat if f_hat is not None else _NO_ESTIMATE, acceleration=a_cmd,
            tau_unsaturated=tau_raw, saturated=saturated)
        self.steps += 1
        return tau

    def _compensation(self, e: np.ndarray, e_dot: np.ndarray, nu: np.ndarray, c: float,
                      s_: float, adapt_signal: np.ndarray) -> np.ndarray | None:
        kind = self.options.compensation
        if kind is Compensation.NONE:
            return None
        if kind is Compensation.MODEL:
            model = self.model
            body = -model.M_inv @ ((model.coriolis(nu) + model.damping(nu)) @ nu)
            return np.array([c * body[0] - s_ * body[1], s_ * body[0] + c * body[1], body[2]])
        f_hat, h = self.estimator.estimate(e, e_dot)
        self.estimator.adapt(h, adapt_signal)
        return f_hat

    @abc.abstractmethod
    def _reset(self) -> None:
        """Reset the controller-specific state."""

    @abc.abstractmethod
    def _virtual_control(self, e: np.ndarray, e_dot: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(a, s, signal)`` per world axis.

        ``a`` is ``a_cmd`` without ``x_r_ddot`` and ``f_hat``, ``s`` the surface, ``signal``
        the RBF adaptation signal.
        """
