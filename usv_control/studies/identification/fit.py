"""Fit the 3-DOF vessel model to a recorded manoeuvre: bounded linear least squares.

The model of :class:`usv_sim.cybership2.CyberShip2`, ``M nu_dot + C(nu) nu + D(nu) nu = tau``
with a symmetric ``M`` and ``C`` from ``M``, is linear in
``theta = (m11, m22, m23, m33, X_u, X_uu, X_uuu, Y_v, Y_vv, Y_rv, Y_r, Y_vr, Y_rr, N_v, N_vv,
N_rv, N_r, N_vr, N_rr)``. It is fitted in integral form, so no acceleration is differentiated
from noisy data: over each window ``[a, b]`` of the record,
``M (nu_b - nu_a) + int (C nu + D nu) dt = int tau dt``, the force integral exact for a
zero-order-held command and the others by the trapezoidal rule. Each degree of freedom's rows
are scaled by the RMS of its force integral, so yaw (N m) weighs as much as surge (N).
Physical constraints are bounds (scipy's ``lsq_linear``): the diagonal inertias positive, the
single-axis damping derivatives ``X_u, X_uu, X_uuu, Y_v, Y_vv, N_r, N_rr <= 0``
(:func:`usv_sim.parameters.physical_problems` holds by construction but for a positive definite
``M``, which is checked after). Confidence: the standard error of each free coefficient from
the residual variance and ``(A^T A)^-1``; overlapping windows share samples, so the residuals are
correlated and these errors are optimistic (the held-out prediction is the honest check).

Velocities: the recorded body velocity if there is one, else from the pose by a
Savitzky-Golay fit (``velocity_from_pose``). ``M`` alone is identifiable, not how it splits into
rigid-body and added mass: the split is taken from a given mass, inertia and centre of gravity
(``rigid_body``), or all of ``M`` is written as rigid body. Frames: world NED, body FRD; SI.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear
from scipy.signal import savgol_filter

from usv_sim.kinematics import wrap_angle
from usv_sim.parameters import CyberShip2Params, physical_problems

__all__ = ["COEFFICIENTS", "ModelFit", "Record", "fit_model", "params_from_theta",
           "true_theta", "velocity_from_pose"]

#: The fitted coefficients, in the order of ``theta``.
COEFFICIENTS = ("m11", "m22", "m23", "m33", "X_u", "X_uu", "X_uuu", "Y_v", "Y_vv", "Y_rv",
                "Y_r", "Y_vr", "Y_rr", "N_v", "N_vv", "N_rv", "N_r", "N_vr", "N_rr")
_NONPOSITIVE = {"X_u", "X_uu", "X_uuu", "Y_v", "Y_vv", "N_r", "N_rr"}
_POSITIVE = {"m11", "m22", "m33"}


@dataclass(frozen=True)
class Record:
    """A manoeuvre on one time grid.

    Stamps ``t`` (N,) [s], NED pose ``eta`` (N, 3), FRD velocity ``nu`` (N, 3) and the body
    wrench ``tau`` (N, 3) held from each stamp to the next.
    """

    t: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    tau: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.t)
        if n < 10:
            raise ValueError(f"a manoeuvre needs at least 10 samples, got {n}")
        for name in ("eta", "nu", "tau"):
            if np.shape(getattr(self, name)) != (n, 3):
                raise ValueError(f"{name} must have shape ({n}, 3)")
        if not np.all(np.diff(self.t) > 0.0):
            raise ValueError("stamps must be strictly increasing")
        for name in ("t", "eta", "nu", "tau"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"{name} has non-finite values")

    def between(self, t0: float, t1: float) -> Record:
        """The samples with ``t0 <= t < t1``."""
        keep = (self.t >= t0) & (self.t < t1)
        return Record(self.t[keep], self.eta[keep], self.nu[keep], self.tau[keep])


def velocity_from_pose(t: np.ndarray, eta: np.ndarray, window_s: float = 0.5,
                       order: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Smoothed pose and body velocity of pose samples on a uniform grid (Savitzky-Golay).

    Args:
        t: Stamps [s], (N,), uniformly spaced (within 1 %).
        eta: NED poses [m, m, rad], (N, 3); the heading is unwrapped first.
        window_s: Length of the local polynomial fit [s].
        order: Its degree.

    Returns:
        ``(eta_smooth, nu)``: the fitted pose (heading wrapped) and ``R(psi)^T eta_dot`` [m/s,
        m/s, rad/s].

    Raises:
        ValueError: Non-uniform stamps or a window shorter than ``order + 2`` samples.
    """
    dt = np.diff(t)
    step = float(np.median(dt))
    if np.max(np.abs(dt - step)) > 0.01 * step:
        raise ValueError("velocity_from_pose needs uniformly spaced stamps (resample first)")
    n = int(round(window_s / step)) | 1  # odd
    if n < order + 2:
        raise ValueError(f"window of {n} samples is too short for order {order}")
    pose = np.column_stack([eta[:, 0], eta[:, 1], np.unwrap(eta[:, 2])])
    smooth = savgol_filter(pose, n, order, axis=0)
    rate = savgol_filter(pose, n, order, deriv=1, delta=step, axis=0)
    c, s = np.cos(smooth[:, 2]), np.sin(smooth[:, 2])
    nu = np.column_stack([c * rate[:, 0] + s * rate[:, 1], -s * rate[:, 0] + c * rate[:, 1],
                          rate[:, 2]])
    smooth[:, 2] = wrap_angle(smooth[:, 2])
    return smooth, nu


def _cumulative(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Trapezoidal running integral of ``f`` (N, k) over ``t``, starting at 0."""
    out = np.zeros_like(f)
    out[1:] = np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t)[:, None], axis=0)
    return out


def _design(record: Record, window_s: float, stride_s: float
            ) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``A theta = b`` of every window, three per window (surge, sway, yaw)."""
    t, nu, tau = record.t, record.nu, record.tau
    u, v, r = nu.T
    au, av, ar = np.abs(u), np.abs(v), np.abs(r)
    terms = np.column_stack([
        v * r, r * r, u * r, u * v,                            # Coriolis
        u, au * u, u ** 3,                                     # surge damping
        v, av * v, ar * v, r, av * r, ar * r,                  # sway / yaw damping
    ])
    integral = _cumulative(t, terms)
    force = np.zeros_like(tau)
    force[1:] = np.cumsum(tau[:-1] * np.diff(t)[:, None], axis=0)  # zero-order hold: exact
    step = float(np.median(np.diff(t)))
    width = max(2, int(round(window_s / step)))
    stride = max(1, int(round(stride_s / step)))
    a = np.arange(0, len(t) - width, stride)
    b = a + width
    if a.size < 2:
        raise ValueError(f"the record ({t[-1] - t[0]:.1f} s) is shorter than two windows")
    d_nu = nu[b] - nu[a]
    i_ = integral[b] - integral[a]
    (i_vr, i_rr, i_ur, i_uv, i_u, i_uu, i_uuu, i_v, i_vv, i_rv, i_r, i_vr2, i_rr2) = i_.T
    n_coef = len(COEFFICIENTS)
    rows = np.zeros((3, a.size, n_coef))
    col = {name: k for k, name in enumerate(COEFFICIENTS)}
    # surge: m11 du - m22 int(vr) - m23 int(r^2) - X_u int(u) - X_uu int(|u|u) - X_uuu int(u^3)
    rows[0, :, col["m11"]] = d_nu[:, 0]
    rows[0, :, col["m22"]] = -i_vr
    rows[0, :, col["m23"]] = -i_rr
    rows[0, :, col["X_u"]] = -i_u
    rows[0, :, col["X_uu"]] = -i_uu
    rows[0, :, col["X_uuu"]] = -i_uuu
    # sway: m22 dv + m23 dr + m11 int(ur) - Y_* terms
    rows[1, :, col["m22"]] = d_nu[:, 1]
    rows[1, :, col["m23"]] = d_nu[:, 2]
    rows[1, :, col["m11"]] = i_ur
    for name, integ in (("Y_v", i_v), ("Y_vv", i_vv), ("Y_rv", i_rv), ("Y_r", i_r),
                        ("Y_vr", i_vr2), ("Y_rr", i_rr2)):
        rows[1, :, col[name]] = -integ
    # yaw: m23 dv + m33 dr + (m22 - m11) int(uv) + m23 int(ur) - N_* terms
    rows[2, :, col["m23"]] = d_nu[:, 1] + i_ur
    rows[2, :, col["m33"]] = d_nu[:, 2]
    rows[2, :, col["m22"]] = i_uv
    rows[2, :, col["m11"]] = -i_uv
    for name, integ in (("N_v", i_v), ("N_vv", i_vv), ("N_rv", i_rv), ("N_r", i_r),
                        ("N_vr", i_vr2), ("N_rr", i_rr2)):
        rows[2, :, col[name]] = -integ
    rhs = (force[b] - force[a]).T
    return rows, rhs


@dataclass(frozen=True)
class ModelFit:
    """A fitted model: the coefficients, their standard errors and the fit's residuals.

    Attributes:
        params: The model (rigid-body split as asked).
        theta: The coefficients in :data:`COEFFICIENTS` order.
        std: Their standard errors (NaN where a bound holds the value).
        at_bound: Names of the coefficients held at a bound.
        residual_rms: RMS of the window residuals per DOF [N s, N s, N m s].
        windows: Number of windows used.
    """

    params: CyberShip2Params
    theta: np.ndarray
    std: np.ndarray
    at_bound: tuple[str, ...]
    residual_rms: np.ndarray
    windows: int

    def coefficient(self, name: str) -> tuple[float, float]:
        """``(value, standard error)`` of one coefficient."""
        k = COEFFICIENTS.index(name)
        return float(self.theta[k]), float(self.std[k])


def params_from_theta(theta: Sequence[float], name: str,
                      rigid_body: tuple[float, float, float] | None = None
                      ) -> CyberShip2Params:
    """The :class:`CyberShip2Params` of fitted coefficients.

    Args:
        theta: Coefficients in :data:`COEFFICIENTS` order.
        name: Name of the model.
        rigid_body: ``(m kg, Iz kg m^2, xg m)`` to split ``M`` into rigid-body and added mass;
            None: ``m = m11``, ``Iz = m33``, ``xg = 0`` and the added masses carry the rest.
    """
    c = dict(zip(COEFFICIENTS, (float(x) for x in theta)))
    m, iz, xg = rigid_body if rigid_body is not None else (c["m11"], c["m33"], 0.0)
    added = m * xg - c["m23"]
    return CyberShip2Params(
        name=name, m=m, Iz=iz, xg=xg, X_udot=m - c["m11"], Y_vdot=m - c["m22"],
        Y_rdot=added, N_vdot=added, N_rdot=iz - c["m33"],
        **{k: c[k] for k in COEFFICIENTS[4:]})


def fit_model(record: Record, name: str = "identified", window_s: float = 3.0,
              stride_s: float = 0.2, rigid_body: tuple[float, float, float] | None = None
              ) -> ModelFit:
    """Fit the model to ``record`` (see the module text).

    Raises:
        ValueError: A record too short for two windows, or a fitted mass matrix that is not
            positive definite (the manoeuvre did not excite the vessel enough: the reason
            lists the problems).
    """
    rows, rhs = _design(record, window_s, stride_s)
    scale = np.sqrt(np.mean(rhs ** 2, axis=1))
    scale = np.where(scale > 0.0, scale, 1.0)
    a = np.concatenate([rows[k] / scale[k] for k in range(3)])
    b = np.concatenate([rhs[k] / scale[k] for k in range(3)])
    lower = np.array([1e-6 if n in _POSITIVE else -np.inf for n in COEFFICIENTS])
    upper = np.array([0.0 if n in _NONPOSITIVE else np.inf for n in COEFFICIENTS])
    used = np.any(a != 0.0, axis=0)  # a term that never occurs (e.g. no yaw motion) stays 0
    sol = lsq_linear(a[:, used], b, bounds=(lower[used], upper[used]), method="bvls",
                     lsmr_tol="auto")
    theta = np.zeros(len(COEFFICIENTS))
    theta[used] = sol.x
    residual = a @ theta - b
    held = [n for n, x, lo, hi in zip(np.array(COEFFICIENTS)[used], sol.x, lower[used],
                                      upper[used]) if x <= lo + 1e-12 or x >= hi - 1e-12]
    free = np.array([u and n not in held for u, n in zip(used, COEFFICIENTS)])
    std = np.full(len(COEFFICIENTS), math.nan)
    dof = max(1, len(b) - int(free.sum()))
    sigma2 = float(residual @ residual) / dof
    if free.any():
        cov = np.linalg.pinv(a[:, free].T @ a[:, free]) * sigma2
        std[free] = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    n_rows = rows.shape[1]
    rms = np.array([math.sqrt(float(np.mean((residual[k * n_rows:(k + 1) * n_rows]
                                              * scale[k]) ** 2))) for k in range(3)])
    params = params_from_theta(theta, name, rigid_body)
    problems = physical_problems(params)
    if problems:
        raise ValueError("the fitted model is not physical (excite the vessel more: longer, "
                         "all three axes): " + "; ".join(problems))
    return ModelFit(params, theta, std, tuple(held), rms, n_rows)


def true_theta(params: CyberShip2Params) -> np.ndarray:
    """The coefficients of a known model in :data:`COEFFICIENTS` order (for comparisons)."""
    m = params.mass_matrix()
    values = {"m11": m[0, 0], "m22": m[1, 1], "m23": 0.5 * (m[1, 2] + m[2, 1]),
              "m33": m[2, 2]}
    values.update({k: getattr(params, k) for k in COEFFICIENTS[4:]})
    return np.array([values[k] for k in COEFFICIENTS])

