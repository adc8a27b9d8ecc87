"""Extended Kalman filter on the CyberShip II model: stamped pose (or odometry) and wrench in.

:class:`EkfObserver` estimates the 9-state ``[eta, nu, b]`` of :mod:`usv_control.estimation.model`
(pose world NED, body velocity FRD, body force bias) from

* **measurements**: pose ``[x, y, psi]`` with its 3x3 covariance (motion capture, GNSS/INS), or
  pose and body twist with their covariances (noisy odometry), each stamped with its sample
  time;
* **inputs**: the applied or commanded body wrench ``tau`` [N, N, N m], stamped, held from its
  stamp until the next one (zero-order hold).

Time. Everything is ordered by stamp, never by arrival. The filter keeps the posterior after
each fused measurement for ``history_s`` seconds (by stamp) together with the wrench history. A
measurement or wrench stamped before the newest fused measurement is inserted at its stamp and
the filter is re-run from the posterior just before it, so a late measurement gives the same
estimate as the same measurement delivered on time. Older than the retained history: rejected
(``too_old``). The prediction between two stamps is split into equal sub-steps of at most
``max_step_s``; over each sub-step the wrench is its exact time average (the integral of the
zero-order hold), so a 1 kHz wrench stream costs no extra sub-steps. After an outage longer than
``reinit_after_s`` the filter restarts from the next measurement (pose measured, velocity zero,
default covariance) instead of predicting across it.

Bad input is counted per reason in :attr:`EkfObserver.rejected` (measurements) and
:attr:`EkfObserver.rejected_wrench`, and never reaches the estimate: ``non_finite`` (stamp,
values or covariance), ``malformed`` (shapes), ``bad_covariance`` (not symmetric positive
semi-definite), ``future`` (stamp later than ``now + future_tolerance_s``), ``too_old`` (before
the retained history), ``numerical`` (the update would make the state non-finite), ``outlier``
(the innovation gate below).

Outliers. A measurement whose normalised innovation squared ``y^T S^-1 y`` (``S = H P H^T + R``:
the predicted and the measured covariance) exceeds the chi-square quantile of its dimension at
``outlier_probability`` is refused (a GNSS multipath fix, a swapped motion-capture marker: a
50 m jump with a 1 mm covariance). ``lost_after_outliers`` such refusals in a row mean the filter
has lost the vessel (or the vessel really was moved): the next measurement restarts it
(:attr:`EkfObserver.lost_restarts`). A measurement fused late is gated against the prior at its
stamp; measurements already fused are not gated again when a late one re-runs them.

Heading: the innovation is wrapped to ``(-pi, pi]``; the state heading is continuous (not
wrapped), like the plant's. Units SI; frames world NED and body FRD throughout.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import chdtri

from usv_control.estimation.model import NX, ProcessModel
from usv_control.params import param
from usv_sim.kinematics import wrap_angle
from usv_sim.parameters import CyberShip2Params

__all__ = ["MEASUREMENT_REASONS", "WRENCH_REASONS", "EkfObserver", "Estimate", "ObserverParams"]

#: Reasons a measurement is rejected (keys of :attr:`EkfObserver.rejected`).
MEASUREMENT_REASONS = ("non_finite", "malformed", "bad_covariance", "future", "too_old",
                       "numerical", "outlier")
#: Reasons a wrench is rejected (keys of :attr:`EkfObserver.rejected_wrench`).
WRENCH_REASONS = ("non_finite", "malformed", "future", "too_old")

_EYE = np.eye(NX)
#: Relative tolerance of the symmetry and positive semi-definiteness checks.
_COV_RTOL = 1e-9
#: A wrench this much [s] before a fused measurement changes nothing worth a re-run.
_TIME_EPS = 1e-9
#: Wrenches superseded before the history are dropped once more than this many are held.
_WRENCH_SLACK = 256


@dataclass(frozen=True)
class ObserverParams:
    """Tuning and time handling of :class:`EkfObserver` (docs/observer.md)."""

    history_s: float = param(0.5, "late measurements and wrenches are fused by stamp this far "
                             "back [s]", 0.0, 10.0)
    max_step_s: float = param(0.02, "longest prediction sub-step [s]", 1e-4, 0.2)
    reinit_after_s: float = param(5.0, "after an outage this long the filter restarts from the "
                                  "next measurement instead of predicting across it [s]", 0.1,
                                  3600.0)
    future_tolerance_s: float = param(0.01, "stamps later than now plus this are rejected [s]",
                                      0.0, 1.0)
    linear_accel_noise: float = param(0.02, "white acceleration noise on surge and sway "
                                      "[m/s^2/sqrt(Hz)]", 0.0, 100.0, open_low=True)
    yaw_accel_noise: float = param(0.02, "white acceleration noise on the yaw rate "
                                   "[rad/s^2/sqrt(Hz)]", 0.0, 100.0, open_low=True)
    bias_force_noise: float = param(0.2, "random walk of the surge and sway force bias "
                                    "[N/sqrt(s)]", 0.0, 100.0)
    bias_moment_noise: float = param(0.2, "random walk of the yaw moment bias [N m/sqrt(s)]",
                                     0.0, 100.0)
    position_noise: float = param(1e-3, "random walk on x and y [m/sqrt(s)]", 0.0, 10.0)
    heading_noise: float = param(1e-3, "random walk on the heading [rad/sqrt(s)]", 0.0, 10.0)
    initial_position_sigma_m: float = param(0.5, "initial position sigma if not given [m]",
                                            0.0, 1e3, open_low=True)
    initial_heading_sigma_rad: float = param(0.5, "initial heading sigma if not given [rad]",
                                             0.0, 10.0, open_low=True)
    initial_velocity_sigma: float = param(0.5, "initial sigma of u, v [m/s] and r [rad/s]",
                                          0.0, 100.0, open_low=True)
    initial_bias_force_sigma: float = param(2.0, "initial sigma of the force bias [N]", 0.0,
                                            1e3)
    initial_bias_moment_sigma: float = param(2.0, "initial sigma of the moment bias [N m]",
                                             0.0, 1e3)
    min_position_sigma_m: float = param(1e-4, "floor of the measured position sigma [m]", 0.0,
                                        1.0, open_low=True)
    min_heading_sigma_rad: float = param(1e-4, "floor of the measured heading sigma [rad]", 0.0,
                                         1.0, open_low=True)
    min_velocity_sigma: float = param(1e-4, "floor of the measured twist sigma [m/s, rad/s]",
                                      0.0, 1.0, open_low=True)
    outlier_probability: float = param(1e-9, "chance that a measurement consistent with the "
                                       "filter is refused as an outlier (chi-square gate on "
                                       "the normalised innovation); 0: no gate", 0.0, 0.1)
    lost_after_outliers: int = param(10, "outliers in a row after which the filter restarts "
                                     "from the next measurement (lost)", 1, 1_000_000)

    def gate(self, dimension: int) -> float:
        """Largest normalised innovation squared accepted for a ``dimension``-vector (inf: none)."""
        if self.outlier_probability == 0.0:
            return math.inf
        return float(chdtri(dimension, self.outlier_probability))

    def process_noise_density(self) -> np.ndarray:
        """Diagonal of the continuous white-noise density ``Qc`` (9,) in state units^2 / s."""
        return np.array([self.position_noise, self.position_noise, self.heading_noise,
                         self.linear_accel_noise, self.linear_accel_noise,
                         self.yaw_accel_noise, self.bias_force_noise, self.bias_force_noise,
                         self.bias_moment_noise]) ** 2

    def initial_covariance(self) -> np.ndarray:
        """Default initial covariance (9, 9), diagonal."""
        return np.diag(np.array([
            self.initial_position_sigma_m, self.initial_position_sigma_m,
            self.initial_heading_sigma_rad, self.initial_velocity_sigma,
            self.initial_velocity_sigma, self.initial_velocity_sigma,
            self.initial_bias_force_sigma, self.initial_bias_force_sigma,
            self.initial_bias_moment_sigma]) ** 2)


@dataclass(frozen=True)
class Estimate:
    """Observer output at one time.

    Attributes:
        t: Time of the estimate [s].
        eta: Pose ``[x m, y m, psi rad]`` (world NED; psi continuous, not wrapped).
        nu: Body velocity ``[u m/s, v m/s, r rad/s]`` (FRD).
        bias: Body force bias ``[N, N, N m]`` (disturbance plus model error).
        covariance: (9, 9) covariance of ``[eta, nu, bias]``.
        age_s: ``t`` minus the stamp of the newest fused measurement [s].
    """

    t: float
    eta: np.ndarray
    nu: np.ndarray
    bias: np.ndarray
    covariance: np.ndarray
    age_s: float

    @property
    def pose_covariance(self) -> np.ndarray:
        """Covariance (3, 3) of ``[x, y, psi]``."""
        return self.covariance[0:3, 0:3]

    @property
    def twist_covariance(self) -> np.ndarray:
        """Covariance (3, 3) of ``[u, v, r]``."""
        return self.covariance[3:6, 3:6]


def _covariance_problem(c: list[list[float]]) -> str | None:
    """``None`` if the 3x3 ``c`` is symmetric positive semi-definite, else the reason."""
    (a, b, d), (b2, e, f), (d2, f2, g) = c
    if not math.isfinite(a + b + d + b2 + e + f + d2 + f2 + g):
        return "non_finite"  # (a sum overflowing to inf is as unusable)
    scale = max(abs(a), abs(e), abs(g), abs(b), abs(d), abs(f), 1e-300)
    tol = _COV_RTOL * scale
    if abs(b - b2) > tol or abs(d - d2) > tol or abs(f - f2) > tol:
        return "bad_covariance"
    # positive semi-definite <=> every principal minor >= 0
    tol2, tol3 = tol * scale, tol * scale * scale
    if a < -tol or e < -tol or g < -tol:
        return "bad_covariance"
    if a * e - b * b < -tol2 or a * g - d * d < -tol2 or e * g - f * f < -tol2:
        return "bad_covariance"
    if a * (e * g - f * f) - b * (b * g - f * d) + d * (b * f - e * d) < -tol3:
        return "bad_covariance"
    return None


def _vector3(v: Any) -> list[float] | None:
    """``v`` as three floats, or ``None`` if it is not a length-3 sequence of real numbers."""
    if type(v) is tuple and len(v) == 3 and type(v[0]) is float and type(v[1]) is float \
            and type(v[2]) is float:
        return list(v)
    if type(v) is np.ndarray:
        if v.shape != (3,) or v.dtype.kind not in "fi":
            return None
        return [float(a) for a in v.tolist()] if v.dtype.kind == "i" else v.tolist()
    try:
        items = list(v)
    except TypeError:
        return None
    if len(items) != 3 or any(isinstance(a, bool) or not isinstance(a, (int, float))
                              for a in items):
        return None
    return [float(a) for a in items]


def _matrix3(c: Any) -> list[list[float]] | None:
    """``c`` as a 3x3 nested list of floats, or ``None`` if it is not one."""
    if type(c) is np.ndarray:
        if c.shape != (3, 3) or c.dtype.kind not in "fi":
            return None
        return c.astype(float).tolist() if c.dtype.kind == "i" else c.tolist()
    try:
        rows = list(c)
    except TypeError:
        return None
    if len(rows) != 3:
        return None
    out = [_vector3(row) for row in rows]
    return None if None in out else out


def _floored(c: list[list[float]], f0: float, f1: float, f2: float) -> list[list[float]]:
    """Symmetric part of the 3x3 ``c`` with its diagonal raised to at least ``f0, f1, f2``."""
    (a, b, d), (b2, e, f), (d2, f2_, g) = c
    b, d, f = 0.5 * (b + b2), 0.5 * (d + d2), 0.5 * (f + f2_)
    return [[a if a > f0 else f0, b, d], [b, e if e > f1 else f1, f], [d, f, g if g > f2 else f2]]


def _inverse3(S: Any) -> list[list[float]] | None:
    """Inverse of a symmetric 3x3 matrix (upper triangle read; cofactors); ``None`` if singular."""
    (a, b, d), (_, e, f), (_, _, g) = S
    c00, c01, c02 = e * g - f * f, d * f - b * g, b * f - d * e
    det = a * c00 + b * c01 + d * c02
    if not det or not math.isfinite(det):
        return None
    k = 1.0 / det
    c11, c12, c22 = a * g - d * d, b * d - a * f, a * e - b * b
    return [[k * c00, k * c01, k * c02], [k * c01, k * c11, k * c12],
            [k * c02, k * c12, k * c22]]


class EkfObserver:
    """EKF of pose, body velocity and force bias of CyberShip II (see the module text).

    Args:
        params: Tuning and time handling.
        model: Nominal vessel parameters (the controller's ``nominal_model``).

    Attributes:
        params: The tuning in use.
        model: The process model.
        rejected: Rejected measurements per reason (:data:`MEASUREMENT_REASONS`).
        rejected_wrench: Rejected wrenches per reason (:data:`WRENCH_REASONS`).
        accepted: Measurements fused (the initialising one included).
        replays: Times the filter was re-run from an earlier posterior (late input).
        replayed_updates: Measurement updates done again by those re-runs.
        reinitialisations: Restarts from a measurement after an outage of ``reinit_after_s``.
        consecutive_outliers: Measurements refused as outliers since the last fused one.
        lost_restarts: Restarts after ``lost_after_outliers`` outliers in a row.
    """

    def __init__(self, params: ObserverParams | None = None,
                 model: CyberShip2Params | None = None) -> None:
        self.params = params if params is not None else ObserverParams()
        self.model = ProcessModel(model)
        self._qc = self.params.process_noise_density()
        p = self.params
        self._floor = np.array([p.min_position_sigma_m, p.min_position_sigma_m,
                                p.min_heading_sigma_rad, p.min_velocity_sigma,
                                p.min_velocity_sigma, p.min_velocity_sigma]) ** 2
        self._gates = {3: p.gate(3), 6: p.gate(6)}
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget everything: uninitialised, no history, counters at zero."""
        # fused history, by stamp: record 0 is the base (its measurement cannot be re-run)
        self._t: list[float] = []
        self._x: list[np.ndarray] = []
        self._P: list[np.ndarray] = []
        self._z: list[tuple[np.ndarray, np.ndarray] | None] = []
        # wrench history: stamps, held values, impulse integral at each stamp
        self._ws: list[float] = []
        self._wv: list[tuple[float, float, float]] = []
        self._wj: list[tuple[float, float, float]] = []
        self.rejected = dict.fromkeys(MEASUREMENT_REASONS, 0)
        self.rejected_wrench = dict.fromkeys(WRENCH_REASONS, 0)
        self.accepted = 0
        self.replays = 0
        self.replayed_updates = 0
        self.reinitialisations = 0
        self.consecutive_outliers = 0
        self.lost_restarts = 0
        self._last_valid = -math.inf
        self._cursor: tuple[float, np.ndarray, np.ndarray] | None = None

    @property
    def initialized(self) -> bool:
        """Whether the filter has a state (from :meth:`initialize` or a first measurement)."""
        return bool(self._t)

    @property
    def last_measurement_stamp(self) -> float:
        """Stamp of the newest fused measurement [s] (``-inf`` before any)."""
        return self._last_valid

    @property
    def history_start(self) -> float:
        """Oldest stamp that can still be fused [s] (``-inf`` when uninitialised)."""
        return self._t[0] if self._t else -math.inf

    def time_since_valid(self, now: float) -> float:
        """Health: ``now`` minus the stamp of the newest fused measurement [s] (inf if none)."""
        return now - self._last_valid

    def initialize(self, t: float, eta: Any, nu: Any = (0.0, 0.0, 0.0),
                   bias: Any = (0.0, 0.0, 0.0), covariance: np.ndarray | None = None) -> None:
        """Start the filter at time ``t`` [s] from a given state (history cleared).

        Args:
            t: Time of the state [s].
            eta: Pose ``[x m, y m, psi rad]`` (NED).
            nu: Body velocity ``[u m/s, v m/s, r rad/s]``.
            bias: Body force bias ``[N, N, N m]``.
            covariance: (9, 9) initial covariance; default :meth:`ObserverParams.
                initial_covariance`.

        Raises:
            ValueError: Non-finite values or a covariance of the wrong shape.
        """
        x = np.concatenate([np.asarray(a, dtype=float).reshape(3) for a in (eta, nu, bias)])
        P = self.params.initial_covariance() if covariance is None else \
            np.array(covariance, dtype=float)
        if P.shape != (NX, NX) or not (np.isfinite(x).all() and np.isfinite(P).all()
                                       and math.isfinite(t)):
            raise ValueError("initial state must be finite with a (9, 9) covariance")
        self._t, self._x, self._P, self._z = [float(t)], [x], [0.5 * (P + P.T)], [None]
        self._cursor = None

    # ------------------------------------------------------------------ inputs
    def add_wrench(self, stamp: float, tau: Any, now: float) -> bool:
        """Hold the body wrench ``tau`` [N, N, N m] from ``stamp`` [s] on.

        A wrench stamped before the newest fused measurement re-runs the filter from there.

        Args:
            stamp: Time from which ``tau`` is applied [s].
            tau: ``[X N, Y N, N N m]`` (body FRD).
            now: Current time [s] (for the future-stamp check).

        Returns:
            Whether it was accepted (else counted in :attr:`rejected_wrench`).
        """
        reason = None
        v = _vector3(tau)
        if v is None:
            reason = "malformed"
        elif isinstance(stamp, bool) or not isinstance(stamp, (int, float)):
            reason = "malformed"
        elif not (math.isfinite(stamp) and math.isfinite(v[0] + v[1] + v[2])):
            reason = "non_finite"
        elif stamp > now + self.params.future_tolerance_s:
            reason = "future"
        elif self._t and stamp < self._t[0]:
            reason = "too_old"
        if reason is not None:
            self.rejected_wrench[reason] += 1
            return False
        stamp = float(stamp)
        ws, wv, wj = self._ws, self._wv, self._wj
        value = (v[0], v[1], v[2])
        if not ws or stamp >= ws[-1]:
            if ws:
                h = stamp - ws[-1]
                j, u = wj[-1], wv[-1]
                wj.append((j[0] + u[0] * h, j[1] + u[1] * h, j[2] + u[2] * h))
            else:
                wj.append((0.0, 0.0, 0.0))
            ws.append(stamp)
            wv.append(value)
        else:
            i = bisect_right(ws, stamp)
            ws.insert(i, stamp)
            wv.insert(i, value)
            wj.insert(i, (0.0, 0.0, 0.0))
            for k in range(max(i, 1), len(ws)):  # integrals from the inserted one on
                h = ws[k] - ws[k - 1]
                j, u = wj[k - 1], wv[k - 1]
                wj[k] = (j[0] + u[0] * h, j[1] + u[1] * h, j[2] + u[2] * h)
        if self._cursor is not None and stamp < self._cursor[0]:
            self._cursor = None
        if self._t and stamp < self._t[-1] - _TIME_EPS:
            self._rerun(bisect_right(self._t, stamp))
        if not self._t:
            self._prune_wrenches(stamp - self.params.history_s - 1.0)
        return True

    def _impulse(self, t: float) -> tuple[float, float, float]:
        """Integral of the held wrench from the first retained stamp to ``t`` [N s, N s, N m s]."""
        k = bisect_right(self._ws, t) - 1
        if k < 0:
            return (0.0, 0.0, 0.0)  # zero wrench before the first one
        j, u, h = self._wj[k], self._wv[k], t - self._ws[k]
        return (j[0] + u[0] * h, j[1] + u[1] * h, j[2] + u[2] * h)

    def _prune_wrenches(self, before: float) -> None:
        """Drop wrenches superseded before ``before`` (keep the one held at ``before``)."""
        k = bisect_right(self._ws, before) - 1
        if k > 0:
            del self._ws[:k], self._wv[:k], self._wj[:k]

    # ------------------------------------------------------------------ measurements
    def add_pose(self, stamp: float, pose: Any, covariance: Any, now: float) -> bool:
        """Fuse a pose measurement ``[x m, y m, psi rad]`` (NED) stamped with its sample time.

        Args:
            stamp: Sample time [s].
            pose: Measured pose; the heading may be wrapped.
            covariance: (3, 3) covariance of ``pose`` (symmetric PSD; zeros are floored).
            now: Current time [s] (for the future-stamp check).

        Returns:
            Whether it was fused (else counted in :attr:`rejected`).
        """
        return self._add(stamp, pose, covariance, None, None, now)

    def add_odometry(self, stamp: float, pose: Any, pose_covariance: Any, twist: Any,
                     twist_covariance: Any, now: float) -> bool:
        """Fuse pose and body twist ``[u m/s, v m/s, r rad/s]`` (FRD), each with its covariance.

        Returns:
            Whether it was fused (else counted in :attr:`rejected`).
        """
        return self._add(stamp, pose, pose_covariance, twist, twist_covariance, now)

    def add_measurement(self, m: Any, now: float) -> bool:
        """Fuse a :class:`usv_sim.sensors.Measurement` (pose only if its ``twist`` is None)."""
        if m.twist is None:
            return self._add(m.stamp, m.pose, m.pose_covariance, None, None, now)
        return self._add(m.stamp, m.pose, m.pose_covariance, m.twist, m.twist_covariance, now)

    def _validate(self, stamp: Any, pose: Any, cov: Any, twist: Any, tcov: Any,
                  now: float) -> tuple[str | None, Any]:
        """Check a measurement; return ``(reason, (z, R))`` with ``reason`` None if valid."""
        z, c = _vector3(pose), _matrix3(cov)
        if z is None or c is None or isinstance(stamp, bool) \
                or not isinstance(stamp, (int, float)):
            return "malformed", None
        if twist is not None:
            zt, ct = _vector3(twist), _matrix3(tcov)
            if zt is None or ct is None:
                return "malformed", None
            z = z + zt
        if not math.isfinite(stamp) or not math.isfinite(sum(z)):
            return "non_finite", None
        reason = _covariance_problem(c)
        if reason is None and twist is not None:
            reason = _covariance_problem(ct)
        if reason is not None:
            return reason, None
        if stamp > now + self.params.future_tolerance_s:
            return "future", None
        if self._t and stamp < self._t[0]:
            return "too_old", None
        f = self._floor
        R = _floored(c, f[0], f[1], f[2])
        if twist is None:
            return None, (np.array(z), R)
        Rt = _floored(ct, f[3], f[4], f[5])
        R6 = np.zeros((6, 6))
        R6[:3, :3] = R
        R6[3:, 3:] = Rt
        return None, (np.array(z), R6)

    def _add(self, stamp: Any, pose: Any, cov: Any, twist: Any, tcov: Any,
             now: float) -> bool:
        reason, zr = self._validate(stamp, pose, cov, twist, tcov, now)
        if reason is not None:
            self.rejected[reason] += 1
            return False
        stamp = float(stamp)
        z, R = zr
        ts = self._t
        lost = self.consecutive_outliers >= self.params.lost_after_outliers
        if not ts or stamp - ts[-1] > self.params.reinit_after_s or lost:
            if lost:
                self.lost_restarts += 1
            elif ts:
                self.reinitialisations += 1
            self.consecutive_outliers = 0
            self._initialize_from(stamp, z, R)
            self._prune()
            return True
        gate = self._gates[len(z)]
        if stamp >= ts[-1]:
            x, P = self._predict(self._x[-1], self._P[-1], ts[-1], stamp)
            post = self._update(x, P, z, R, gate)
            if isinstance(post, str):
                return self._refused(post)
            ts.append(stamp)
            self._x.append(post[0])
            self._P.append(post[1])
            self._z.append((z, R))
        else:
            i = bisect_right(ts, stamp)
            ts.insert(i, stamp)
            self._x.insert(i, self._x[i - 1])
            self._P.insert(i, self._P[i - 1])
            self._z.insert(i, (z, R))
            refused = self._rerun(i, new=i, gate=gate)
            if refused is not None:
                return self._refused(refused)
        self.consecutive_outliers = 0
        self.accepted += 1
        self._last_valid = max(self._last_valid, stamp)
        self._cursor = None
        self._prune()
        return True

    def _refused(self, reason: str) -> bool:
        """Count a measurement the update refused (``numerical`` or ``outlier``)."""
        self.rejected[reason] += 1
        if reason == "outlier":
            self.consecutive_outliers += 1
        return False

    def _initialize_from(self, stamp: float, z: np.ndarray, R: np.ndarray) -> None:
        """Start from the first valid measurement (pose, and twist if measured)."""
        P = self.params.initial_covariance()
        k = len(z)
        P[:k, :k] = R
        x = np.zeros(NX)
        x[:k] = z
        self._t, self._x, self._P, self._z = [stamp], [x], [P], [None]
        self._cursor = None
        self.accepted += 1
        self._last_valid = max(self._last_valid, stamp)

    def _rerun(self, start: int, new: int | None = None, gate: float = math.inf
               ) -> str | None:
        """Recompute the posteriors of records ``start..`` from record ``start - 1``.

        Args:
            start: First record to recompute (>= 1).
            new: Index of a just-inserted measurement (its update is not a replay), if any.
            gate: Innovation gate of the record ``new`` (the others were accepted already).

        Returns:
            Why the record ``new`` was dropped (``numerical``, ``outlier``; not counted yet),
            else None. Another record dropped as numerical is counted here.
        """
        if start >= len(self._t):
            return None
        self.replays += 1
        self._cursor = None
        refused = None
        ts, xs, Ps, zs = self._t, self._x, self._P, self._z
        i = max(start, 1)
        while i < len(ts):
            x, P = self._predict(xs[i - 1], Ps[i - 1], ts[i - 1], ts[i])
            post = self._update(x, P, *zs[i], gate if new == i else math.inf)
            if isinstance(post, str):
                if new == i:
                    refused, new = post, None
                else:
                    self.rejected[post] += 1
                del ts[i], xs[i], Ps[i], zs[i]
                continue
            xs[i], Ps[i] = post
            if new != i:
                self.replayed_updates += 1
            i += 1
        return refused

    def _prune(self) -> None:
        """Keep the records of the last ``history_s`` (plus the base just before them)."""
        ts = self._t
        cut = ts[-1] - self.params.history_s
        if len(ts) > 1 and ts[1] <= cut:
            k = bisect_right(ts, cut) - 1  # newest record at or before the cut: the new base
            del ts[:k], self._x[:k], self._P[:k], self._z[:k]
            self._z[0] = None
        if len(self._ws) > _WRENCH_SLACK and self._ws[_WRENCH_SLACK // 2] < ts[0]:
            self._prune_wrenches(ts[0])

    # ------------------------------------------------------------------ filter
    def _predict(self, x: np.ndarray, P: np.ndarray, t0: float,
                 t1: float) -> tuple[np.ndarray, np.ndarray]:
        """Propagate ``(x, P)`` from ``t0`` to ``t1`` under the held wrench."""
        span = t1 - t0
        if span <= 0.0:
            return x, P
        n = max(1, math.ceil(span / self.params.max_step_s - 1e-9))
        h = span / n
        model, qc = self.model, self._qc
        ta, ja = t0, self._impulse(t0)
        for k in range(1, n + 1):
            tb = t1 if k == n else t0 + k * h
            jb = self._impulse(tb)
            dt = tb - ta
            tau = ((jb[0] - ja[0]) / dt, (jb[1] - ja[1]) / dt, (jb[2] - ja[2]) / dt)
            x, P = model.propagate(x, P, tau, dt, qc)
            ta, ja = tb, jb
        return x, P

    @staticmethod
    def _update(x: np.ndarray, P: np.ndarray, z: np.ndarray,
                R: list[list[float]] | np.ndarray, gate: float = math.inf
                ) -> tuple[np.ndarray, np.ndarray] | str:
        """Measurement update with ``H = [I_k 0]``, or why it is refused.

        ``R`` is the 3x3 pose covariance (nested lists) or the 6x6 pose-and-twist one (array).
        The covariance update is ``P - K H P``, symmetrised. Refused: ``outlier`` when the
        normalised innovation squared ``y^T S^-1 y`` exceeds ``gate``; ``numerical`` when the
        update leaves a variance not positive or anything non-finite.
        """
        k = len(z)
        y = z - x[:k]
        y[2] = wrap_angle(float(y[2]))
        PHt = P[:, :k]
        if k == 3:
            (p00, p01, p02), (_, p11, p12), (_, _, p22) = P[:3, :3].tolist()
            (r00, r01, r02), (_, r11, r12), (_, _, r22) = R
            Si = _inverse3(((p00 + r00, p01 + r01, p02 + r02), (0.0, p11 + r11, p12 + r12),
                            (0.0, 0.0, p22 + r22)))
            if Si is None:
                return "numerical"
            Si = np.array(Si)
        else:
            S = P[:k, :k] + R
            try:
                Si = np.linalg.inv(S)
            except np.linalg.LinAlgError:
                return "numerical"
        Siy = Si @ y
        nis = float(y @ Siy)
        if not math.isfinite(nis):
            return "numerical"
        if nis > gate:
            return "outlier"
        K = PHt @ Si
        x_new = x + K @ y
        P_new = P - K @ PHt.T
        P_new += P_new.T
        P_new *= 0.5
        if not (math.isfinite(float(x_new.sum()) + float(P_new.sum()))
                and min(P_new.diagonal().tolist()) >= 0.0):
            return "numerical"
        return x_new, P_new

    # ------------------------------------------------------------------ output
    def estimate(self, t: float) -> Estimate | None:
        """Estimate at time ``t`` [s]: predicted from the newest posterior at or before ``t``.

        Successive calls with increasing ``t`` after the newest posterior continue from the
        previous output (a cursor, reset by every fused measurement or earlier wrench), so the
        cost per call is one prediction sub-step of the elapsed time, even during an outage.

        Returns:
            The estimate, or ``None`` if the filter is not initialised.

        Raises:
            ValueError: ``t`` is earlier than the retained history.
        """
        ts = self._t
        if not ts:
            return None
        i = bisect_right(ts, t) - 1
        if i < 0:
            raise ValueError(f"estimate at {t} s requested before the history "
                             f"(starts at {ts[0]} s)")
        cursor = self._cursor
        if i == len(ts) - 1 and cursor is not None and cursor[0] <= t:
            x, P = self._predict(cursor[1], cursor[2], cursor[0], t)
        else:
            x, P = self._predict(self._x[i], self._P[i], ts[i], t)
        if i == len(ts) - 1:
            self._cursor = (float(t), x, P)
        return Estimate(t=float(t), eta=x[0:3].copy(), nu=x[3:6].copy(), bias=x[6:9].copy(),
                        covariance=P.copy(),
                        age_s=float(t) - self._last_valid)
