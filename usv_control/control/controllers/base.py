"""Interface and shared plant inversion of all tracking controllers.

Every controller is a plain object with explicit state: :meth:`TrackingController.reset` and
:meth:`TrackingController.step`, which maps time, the measured pose ``eta`` (world NED) and
body velocity ``nu`` (FRD) and the reference ``x_r, x_r_dot, x_r_ddot`` (world) to the body
command ``tau = [X N, Y N, N N m]``. ``step`` must be called once per control period ``dt``
(the fractional operators and adaptive laws assume a fixed rate).

All controllers design a virtual world-frame acceleration ``a_cmd`` per axis and map it to the
body with the nominal inertia, ``tau = M R(psi)^T (a_cmd - S(r) R(psi) nu)``, so that on the
nominal plant ``x1_ddot = a_cmd + f_u`` (docs/paper.md#control-law).

Batch axis (docs/batch.md): a controller built with ``batch=N`` runs ``N`` independent vessels
at once; every vector then has shape ``(N, 3)`` instead of ``(3,)`` (the reference may stay
``(3,)``, shared). The code is the same for both: arrays with an optional leading batch axis,
and element-wise kernels (:mod:`usv_control.control.elementwise`). No operation mixes rows,
so a non-finite vessel never changes another one's numbers.
"""

from __future__ import annotations

import abc
import enum
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from usv_control.control.auxiliary import AuxiliarySystem
from usv_control.control.elementwise import fast_power, matvec3, power, remainder_2pi
from usv_control.control.rbf import RbfConfig, RbfEstimator
from usv_control.params import param
from usv_sim.cybership2 import CyberShip2
from usv_sim.parameters import CyberShip2Params

__all__ = ["AntiWindup", "Compensation", "CommonOptions", "ControllerState", "TrackingController"]


_TWO_PI = 2.0 * math.pi


def _constant(shape: tuple[int, ...], value: float | bool, dtype: type) -> np.ndarray:
    out = np.full(shape, value, dtype=dtype)
    out.flags.writeable = False
    return out


def check_batch(batch: int | None) -> int | None:
    """``batch`` as ``None`` (one vessel, ``(3,)`` vectors) or an int >= 1 (ValueError else)."""
    if batch is None:
        return None
    if isinstance(batch, bool) or not isinstance(batch, (int, np.integer)) or batch < 1:
        raise ValueError(f"batch must be None or an integer >= 1, got {batch!r}")
    return int(batch)


class Compensation(enum.Enum):
    """What the controller subtracts as its estimate ``f_hat`` of the lumped uncertainty."""

    NONE = "none"    # f_hat = 0
    MODEL = "model"  # f_hat = -R M^-1 (C + D) nu from the nominal model (delta unknown)
    RBF = "rbf"      # RBF network estimate (docs/paper.md#rbf-estimator)


class AntiWindup(enum.Enum):
    """What the controller's memory does when its command was not achieved (docs/actuators.md).

    The deficit is ``delta_a = R(psi) M^-1 (tau_achieved - tau_commanded)`` per world axis
    [m/s^2, m/s^2, rad/s^2], of the previous command (see :meth:`TrackingController.feed_achieved`).
    """

    NONE = "none"                        # adapt and integrate regardless (the paper)
    FREEZE = "freeze"                    # no adaptation/integration on axes not achieved
    BACK_CALCULATION = "back_calculation"  # adaptation signal minus gain * delta_a


@dataclass(frozen=True)
class CommonOptions:
    """Options every controller shares.

    The defaults are a real vessel's (CyberShip II class): finite force limits and the
    auxiliary system (docs/practical.md); the paper has neither (``config/scenarios/paper.yaml``).

    Attributes:
        compensation: Uncertainty compensation.
        saturation: Actuator limits ``|tau_i| <= limit_i`` [N, N, N m]; 0 disables an axis.
        anti_windup: Anti-windup of the RBF weights, the adaptive gain and the fractional
            integrals (docs/actuators.md#anti-windup).
        anti_windup_gain: Back-calculation gain ``k_b`` [s].
        anti_windup_tolerance: Deficit ``|delta_a_i|`` above which axis ``i`` counts as not
            achieved (freeze) [m/s^2 or rad/s^2].
        anti_windup_rbf: Anti-windup acts on the RBF weights.
        anti_windup_adaptive_gain: Anti-windup acts on AFNTSMC's adaptive switching gain.
        anti_windup_surface: Anti-windup acts on the fractional integral of FTFOSMC's surface
            (``I^0.7 g``). Off by default: holding that integral while the actuators saturate
            moves the sliding surface itself, and the saturated loop then settles later or not
            at all (docs/practical.md#anti-windup-per-state).
        auxiliary_system: The law works on the error less what the actuators could not
            deliver, held by a second-order filter of the acceleration deficit
            (:mod:`usv_control.control.auxiliary`, docs/practical.md#auxiliary-system).
        auxiliary_frequency: Natural frequency of that filter [rad/s].
        auxiliary_damping: Its damping ratio.
    """

    compensation: Compensation = param(Compensation.NONE, "lumped-uncertainty compensation")
    saturation: tuple[float, float, float] = param(
        (2.0, 2.0, 1.5), "actuator limits |X| [N], |Y| [N], |N| [N m]; 0 = unlimited (the "
        "paper)", 0.0)
    anti_windup: AntiWindup = param(
        AntiWindup.NONE, "anti-windup: none, freeze or back_calculation")
    anti_windup_gain: float = param(
        1.0, "back-calculation gain k_b on the acceleration deficit [s]", 0.0, 1e3)
    anti_windup_tolerance: float = param(
        1e-6, "acceleration deficit above which an axis counts as not achieved "
        "[m/s^2, rad/s^2]", 0.0, 1e3, open_low=True)
    anti_windup_rbf: bool = param(True, "anti-windup acts on the RBF weights")
    anti_windup_adaptive_gain: bool = param(
        True, "anti-windup acts on AFNTSMC's adaptive switching gain K_hat")
    anti_windup_surface: bool = param(
        False, "anti-windup acts on the fractional integral of the FTFOSMC surface "
        "(off: it would move the surface itself)")
    auxiliary_system: bool = param(
        True, "saturation-aware auxiliary system: the law sees the error less the part the "
        "actuators could not deliver (the paper: false)")
    auxiliary_frequency: float = param(1.18, "natural frequency of the auxiliary system "
                                       "[rad/s]", 0.0, 1e3, open_low=True)
    auxiliary_damping: float = param(0.678, "damping ratio of the auxiliary system", 0.0,
                                     100.0, open_low=True)


@dataclass
class ControllerState:
    """Diagnostics of the last step (world frame unless said otherwise).

    Every field has shape ``(3,)``, or ``(N, 3)`` for a batch controller.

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
        batch: ``None`` for one vessel (``(3,)`` vectors, the node's path) or the number ``N``
            of vessels stepped together (``(N, 3)`` vectors).
        exact: For a batch: every vessel gets bit for bit the numbers of its single run
            (default). ``False`` trades that for speed: numpy's vectorised power and one
            matrix product over all vessels in the fractional operators; the states then
            agree with single runs to ~1e-11 but ``tau``, ill-conditioned near the sliding
            surface, only to ~1e-3 N (docs/batch.md).
    """

    name = "controller"

    def __init__(self, dt: float, options: CommonOptions | None = None,
                 model: CyberShip2Params | None = None, rbf: RbfConfig | None = None,
                 rbf_order: float = -0.7, batch: int | None = None,
                 exact: bool = True) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt}")
        self.dt = dt
        self.batch = check_batch(batch)
        self.exact = bool(exact)
        # per-row operator histories (bit for bit) unless a fast batch was asked for
        self._batch_axis = self.batch is not None and self.exact
        self._array_power = power if self.exact else fast_power
        self.vector_shape: tuple[int, ...] = (3,) if self.batch is None else (self.batch, 3)
        self.options = options or CommonOptions()
        self.model = CyberShip2(model)
        # 3 x 3 products as explicit sums (elementwise.matvec3): the same bits for one vessel
        # and a batch on every CPU, which BLAS does not promise (docs/batch.md)
        self._M = self.model.M.tolist()
        self._M_inv = self.model.M_inv.tolist()
        limits = np.asarray(self.options.saturation, dtype=float)
        self._limits = np.where(limits > 0.0, limits, np.inf)
        self._limited = bool(np.isfinite(self._limits).any())
        self._no_estimate = _constant(self.vector_shape, np.nan, float)
        self._none_saturated = _constant(self.vector_shape, False, bool)
        self.estimator: RbfEstimator | None = None
        if self.options.compensation is Compensation.RBF:
            self.estimator = RbfEstimator(rbf or RbfConfig(), dt, fractional_order=rbf_order,
                                          batch=self.batch, batch_axis=self._batch_axis)
        self.state: ControllerState | None = None
        self.steps = 0
        self._anti_windup = self.options.anti_windup
        self._aw_active = self._anti_windup is not AntiWindup.NONE
        # which memories the anti-windup acts on (each law reads its own flag)
        self._aw_rbf = self._aw_active and self.options.anti_windup_rbf
        self._aw_adaptive_gain = self._aw_active and self.options.anti_windup_adaptive_gain
        self._aw_surface = self._aw_active and self.options.anti_windup_surface
        self.auxiliary: AuxiliarySystem | None = None
        if self.options.auxiliary_system:
            self.auxiliary = AuxiliarySystem(dt, self.options.auxiliary_frequency,
                                             self.options.auxiliary_damping, self.vector_shape)
        # the deficit of each command is kept for the anti-windup and the auxiliary system
        self._needs_deficit = self._aw_active or self.auxiliary is not None
        self._deficit: np.ndarray | None = None    # delta_a of the last command (world)
        self._last_rotation: tuple | None = None   # (cos psi, sin psi, tau_raw) of that step
        self._aw_frozen: np.ndarray | None = None  # this step: axes not to adapt
        self._aw_correction: np.ndarray | None = None  # this step: k_b * delta_a

    def reset(self) -> None:
        """Forget all history: operators, adaptive gains, weights and diagnostics."""
        if self.estimator is not None:
            self.estimator.reset()
        self.state = None
        self.steps = 0
        self._deficit = self._last_rotation = None
        self._aw_frozen = self._aw_correction = None
        if self.auxiliary is not None:
            self.auxiliary.reset()
        self._reset()

    def feed_achieved(self, tau_achieved: np.ndarray) -> None:
        """Report the body wrench [N, N, N m] (FRD) that the last command actually produced.

        Call it after :meth:`step`, before the next one (e.g. with the allocator's achieved
        wrench). The next step's anti-windup then uses the deficit of the achieved against the
        unsaturated command, ``delta_a = R(psi) M^-1 (tau_achieved - tau_unsaturated)``; without
        a call it uses the controller's own ``saturation`` clipping. Non-finite entries count
        as achieved (no deficit). Shape ``(3,)`` or ``(N, 3)``; ignored with
        ``anti_windup: none`` and before the first step.
        """
        tau_achieved = np.asarray(tau_achieved, dtype=float)
        if tau_achieved.shape != self.vector_shape:
            raise ValueError(f"tau_achieved must have shape {self.vector_shape}, "
                             f"got {tau_achieved.shape}")
        if not self._needs_deficit or self._last_rotation is None:
            return
        self._deficit = self._world_deficit(tau_achieved)

    def _world_deficit(self, tau_achieved: np.ndarray) -> np.ndarray:
        c, s_, tau_raw = self._last_rotation
        diff = tau_achieved - tau_raw
        bx, by, bn = matvec3(self._M_inv, diff[..., 0], diff[..., 1], diff[..., 2])
        d = np.stack((c * bx - s_ * by, s_ * bx + c * by, bn), axis=-1)
        return np.where(np.isfinite(d), d, 0.0)

    def _back_calculated(self, signal: np.ndarray) -> np.ndarray:
        """``signal - k_b delta_a``, kept between 0 and ``signal`` (it can only shrink)."""
        return np.clip(signal - self._aw_correction, np.minimum(signal, 0.0),
                       np.maximum(signal, 0.0))

    def _anti_windup_inputs(self) -> None:
        """Set this step's frozen axes or correction from the last command's deficit."""
        d = self._deficit
        if d is None:
            self._aw_frozen = self._aw_correction = None
        elif self._anti_windup is AntiWindup.FREEZE:
            self._aw_frozen = np.abs(d) > self.options.anti_windup_tolerance
            self._aw_correction = None
        else:
            self._aw_frozen = None
            self._aw_correction = self.options.anti_windup_gain * d

    def step(self, t: float, eta: np.ndarray, nu: np.ndarray, x_r: np.ndarray,
             x_r_dot: np.ndarray, x_r_ddot: np.ndarray) -> np.ndarray:
        """Return the body command ``tau`` [N, N, N m] for the measurement at time ``t`` [s].

        Shapes: ``eta``, ``nu`` and the result are ``(3,)`` for a single-vessel controller
        and ``(N, 3)`` for ``batch=N``; the reference ``x_r, x_r_dot, x_r_ddot`` is ``(3,)``
        (shared by the batch) or ``(N, 3)``.
        """
        single = self.batch is None
        if single:
            psi = float(eta[2])
            c, s_ = math.cos(psi), math.sin(psi)
            u, v, r = nu.tolist() if nu.__class__ is np.ndarray else map(float, nu)
        else:
            if eta.shape != self.vector_shape or nu.shape != self.vector_shape:
                raise ValueError(f"batch controller expects eta and nu of shape "
                                 f"{self.vector_shape}, got {eta.shape} and {nu.shape}")
            psi = eta[:, 2]
            c, s_ = np.cos(psi), np.sin(psi)
            u, v, r = nu[:, 0], nu[:, 1], nu[:, 2]
        x2x = c * u - s_ * v
        x2y = s_ * u + c * v
        x2 = np.array([x2x, x2y, r]) if single else _rows_batch(x2x, x2y, r)
        e = eta - x_r
        if single:
            e[2] = math.remainder(e[2], _TWO_PI)
        else:
            e[:, 2] = remainder_2pi(e[:, 2])
        e_dot = x2 - x_r_dot
        if self._aw_active:
            self._anti_windup_inputs()
        aux = self.auxiliary
        e_law, e_dot_law = e, e_dot
        if aux is not None:
            if self.steps:  # the deficit of the last command drove zeta over the last period
                aux.advance(self._deficit if self._deficit is not None else 0.0)
            e_law, e_dot_law = e - aux.zeta, e_dot - aux.zeta_dot
        a_nominal, surface, adapt_signal = self._virtual_control(e_law, e_dot_law)
        f_hat = self._compensation(eta, nu, e_law, e_dot_law, adapt_signal)
        a_cmd = a_nominal + x_r_ddot
        if f_hat is not None:
            a_cmd = a_cmd - f_hat
        if aux is not None:
            a_cmd = a_cmd + aux.feedback()
        # tau = M R^T (a_cmd - S(r) x2); S(r) x2 = [-r x2_y, r x2_x, 0]
        if single:
            ax, ay, apsi = a_cmd.tolist()
            wx = ax + r * x2y
            wy = ay - r * x2x
            tau_raw = np.array(matvec3(self._M, c * wx + s_ * wy, -s_ * wx + c * wy, apsi))
        else:
            ax, ay, apsi = a_cmd[:, 0], a_cmd[:, 1], a_cmd[:, 2]
            wx = ax + r * x2y
            wy = ay - r * x2x
            tau_raw = _rows_batch(*matvec3(self._M, c * wx + s_ * wy, -s_ * wx + c * wy,
                                           apsi))
        if self._limited:
            tau = np.clip(tau_raw, -self._limits, self._limits)
            saturated = np.abs(tau_raw) > self._limits
        else:
            tau, saturated = tau_raw, self._none_saturated
        if self._needs_deficit:
            self._last_rotation = (c, s_, tau_raw)
            self._deficit = self._world_deficit(tau) if self._limited else None
        self.state = ControllerState(
            error=e, error_dot=e_dot, surface=surface,
            f_hat=f_hat if f_hat is not None else self._no_estimate, acceleration=a_cmd,
            tau_unsaturated=tau_raw, saturated=saturated)
        self.steps += 1
        return tau

    def _compensation(self, eta: np.ndarray, nu: np.ndarray, e: np.ndarray,
                      e_dot: np.ndarray, adapt_signal: np.ndarray) -> np.ndarray | None:
        kind = self.options.compensation
        if kind is Compensation.NONE:
            return None
        if kind is Compensation.MODEL:  # f_u of the nominal model without the disturbance
            model = self.model
            cd = model.coriolis(nu) + model.damping(nu)
            if self.batch is None:
                rows = cd.tolist()
                c, s_ = math.cos(eta[2]), math.sin(eta[2])
            else:  # (N, 3, 3): entry (i, j) as an (N,) column
                rows = [[cd[:, i, j] for j in range(3)] for i in range(3)]
                c, s_ = np.cos(eta[:, 2]), np.sin(eta[:, 2])
            bx, by, bn = matvec3(self._M_inv, *matvec3(rows, nu[..., 0], nu[..., 1], nu[..., 2]))
            bx, by, bn = -bx, -by, -bn
            world = (c * bx - s_ * by, s_ * bx + c * by, bn)
            return np.array(world) if self.batch is None else _rows_batch(*world)
        f_hat, h = self.estimator.estimate(e, e_dot)
        if not self._aw_rbf:
            self.estimator.adapt(h, adapt_signal)
            return f_hat
        if self._aw_correction is not None:
            adapt_signal = self._back_calculated(adapt_signal)
        self.estimator.adapt(h, adapt_signal, self._aw_frozen)
        return f_hat

    @classmethod
    def from_config(cls, config: Any, dt: float, model: CyberShip2Params,
                    batch: int | None, exact: bool) -> TrackingController:
        """Build the law from a :class:`~usv_control.control.controllers.ControllerConfig`.

        The one constructor signature of the registry (``registry.LAWS``): each law reads its
        own sections of ``config`` (e.g. ``config.ftfosmc``) and ``config.common`` /
        ``config.rbf``; ``model`` is the nominal model, ``batch`` and ``exact`` as in the
        constructor.
        """
        raise NotImplementedError(f"{cls.__name__} defines no from_config")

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



def _rows_batch(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return np.stack((a, b, c), axis=1)
