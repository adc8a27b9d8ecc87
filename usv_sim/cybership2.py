"""CyberShip II 3-DOF manoeuvring model (Fossen notation), pure numpy/math.

Frames and units used throughout this module:

* ``eta = [x, y, psi]``: world pose in NED, x north [m], y east [m], psi heading [rad],
  measured clockwise from north (positive turning to starboard). ``psi`` is not wrapped by the
  integrator; wrap errors with :func:`usv_sim.kinematics.wrap_angle`.
* ``nu = [u, v, r]``: body-frame (FRD) velocity, surge [m/s], sway [m/s], yaw rate [rad/s].
* ``tau = [X, Y, N]``: body-frame control force/moment, surge [N], sway [N], yaw [N·m].
* ``delta``: body-frame disturbance, same units as ``tau``.

Model (docs/paper.md#inertia-coriolis-and-damping, the paper's eq. 8 with its Table 1 typos fixed)::

    eta_dot = R(psi) nu
    M nu_dot + C(nu) nu + D(nu) nu = tau + delta

``M = M_RB + M_A`` is constant, ``C = C_RB + C_A`` is skew-symmetric and ``D`` is the full
nonlinear damping of Skjetne, Smogeli & Fossen (2004). The hot path (:meth:`CyberShip2.rk4_step`)
uses scalar arithmetic on precomputed floats; the matrix methods
(:meth:`CyberShip2.coriolis`, :meth:`CyberShip2.damping`) are the same formulas in matrix form.
The coefficients come from :mod:`usv_sim.parameters`.

Batch axis: :meth:`CyberShip2.rk4_step`, :meth:`CyberShip2.state_derivative` and
:meth:`CyberShip2.lumped_uncertainty` also take ``(N, 3)`` arrays (``N`` vessels, one row
each). The right-hand side and the RK4 combination are written once, in arithmetic that works
on Python floats (one vessel) and on numpy arrays (a batch, one column per component) alike, so
both give the same numbers bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import fields

import numpy as np

from usv_sim.parameters import SET_B_COMPLETED, CyberShip2Params

__all__ = ["CyberShip2", "make_rhs"]

ArrayLike3 = Sequence[float] | np.ndarray


def _vec3(a: ArrayLike3) -> list[float]:
    """Return ``a`` as a list of three Python floats (fast for ndarrays and sequences)."""
    if type(a) is np.ndarray:
        out = a.tolist()
    else:
        out = [float(a[0]), float(a[1]), float(a[2])]
    if len(out) != 3:
        raise ValueError(f"expected a 3-vector, got length {len(out)}")
    return out


def _disturbance_sampler(
    disturbance: Callable[[float], ArrayLike3] | None,
) -> Callable[[float], Sequence[float]] | None:
    """Return a ``t -> (dX, dY, dN)`` float sampler for ``disturbance`` (``None`` if absent).

    Objects exposing ``components(t)`` (as :class:`usv_sim.disturbance.PaperDisturbance`
    does) are sampled through it, which avoids building a numpy array per RK4 stage.
    """
    if disturbance is None:
        return None
    fast = getattr(disturbance, "components", None)
    if fast is not None:
        return fast
    return lambda t: _vec3(disturbance(t))


class CyberShip2:
    """CyberShip II plant: ``eta_dot = R(psi) nu``, ``M nu_dot + C nu + D nu = tau + delta``.

    Frames: ``eta = [x north m, y east m, psi rad clockwise from north]`` (NED world),
    ``nu = [u m/s, v m/s, r rad/s]`` (body FRD), ``tau = delta-units = [X N, Y N, N N·m]``
    (body frame).

    Attributes:
        params: The parameter set in use.
    """

    def __init__(self, params: CyberShip2Params | None = None) -> None:
        """Build the plant and precompute the scalar coefficients.

        Args:
            params: Parameter set; defaults to :data:`SET_B_COMPLETED`.

        Raises:
            ValueError: If ``M`` is not symmetric positive definite (for instance with the
                paper's misprinted ``xg = 0.460``), which would make the kinetic energy
                indefinite.
        """
        p = SET_B_COMPLETED if params is None else params
        self.params = p
        M = p.mass_matrix()
        if not np.all(np.isfinite(M)):
            raise ValueError(f"mass matrix of parameter set {p.name!r} has non-finite entries")
        if not np.allclose(M, M.T, rtol=1e-12, atol=1e-12):
            raise ValueError(
                f"mass matrix M = M_RB + M_A of parameter set {p.name!r} is not symmetric "
                f"(m23 = {M[1, 2]:.6g} != m32 = {M[2, 1]:.6g}; need Y_rdot == N_vdot), "
                "so it is not symmetric positive definite"
            )
        eig = np.linalg.eigvalsh(M)
        if eig[0] <= 0.0:
            raise ValueError(
                f"mass matrix M = M_RB + M_A of parameter set {p.name!r} is not positive "
                f"definite (eigenvalues {np.array2string(eig, precision=4)}; sway-yaw "
                f"determinant m22*m33 - m23^2 = {M[1, 1] * M[2, 2] - M[1, 2] ** 2:.4g}): the "
                f"kinetic energy would be indefinite. xg = {p.xg} m is implausible for "
                "CyberShip II; the paper's 0.460 is a typo for 0.046 "
                "(docs/paper.md#centre-of-gravity)"
            )
        self._M = M
        self._M.setflags(write=False)
        # Scalar coefficients for the hot path.
        m11, m22, m23, m32, m33 = M[0, 0], M[1, 1], M[1, 2], M[2, 1], M[2, 2]
        det = m22 * m33 - m23 * m32
        i11 = 1.0 / m11
        i22, i23, i32, i33 = m33 / det, -m23 / det, -m32 / det, m22 / det
        M_inv = np.array([[i11, 0.0, 0.0], [0.0, i22, i23], [0.0, i32, i33]])
        M_inv.setflags(write=False)
        self._M_inv = M_inv
        coefficients = (float(m11), float(m22), float(0.5 * (m23 + m32)), float(i11),
                        float(i22), float(i23), float(i32), float(i33), p)
        self._rhs = make_rhs(*coefficients, math.cos, math.sin)  # floats: one vessel
        self._rhs_batch = make_rhs(*coefficients, np.cos, np.sin)  # (N,) columns: a batch

    @property
    def M(self) -> np.ndarray:
        """Constant inertia matrix ``M = M_RB + M_A`` (3, 3), read-only."""
        return self._M

    @property
    def M_inv(self) -> np.ndarray:
        """Inverse inertia matrix ``M^-1`` (3, 3), read-only."""
        return self._M_inv

    # ------------------------------------------------------------------ matrix forms
    def coriolis(self, nu: ArrayLike3) -> np.ndarray:
        """Coriolis-centripetal matrix ``C(nu) = C_RB(nu) + C_A(nu)`` (skew-symmetric).

        Args:
            nu: Body velocity ``[u m/s, v m/s, r rad/s]``, ``(3,)`` or ``(N, 3)``.

        Returns:
            (3, 3) array ``[[0, 0, c13], [0, 0, c23], [-c13, -c23, 0]]`` with
            ``c13 = -m22 v - (m23 + m32)/2 r`` and ``c23 = m11 u``; ``C(nu) nu`` is in
            ``[N, N, N·m]``. ``(N, 3, 3)`` for a batch.
        """
        u, v, r = _columns(nu) if _is_batch(nu) else _vec3(nu)
        M = self._M
        c13 = -M[1, 1] * v - 0.5 * (M[1, 2] + M[2, 1]) * r
        c23 = M[0, 0] * u
        zero = 0.0 if isinstance(c13, float) else np.zeros_like(c13)
        return _matrix(((zero, zero, c13), (zero, zero, c23), (-c13, -c23, zero)))

    def damping(self, nu: ArrayLike3) -> np.ndarray:
        """Nonlinear damping matrix ``D(nu)`` (docs/paper.md#inertia-coriolis-and-damping).

        Args:
            nu: Body velocity ``[u m/s, v m/s, r rad/s]``, ``(3,)`` or ``(N, 3)``.

        Returns:
            (3, 3) array ``[[d11, 0, 0], [0, d22, d23], [0, d32, d33]]``; ``D(nu) nu`` is in
            ``[N, N, N·m]``. ``(N, 3, 3)`` for a batch.
        """
        u, v, r = _columns(nu) if _is_batch(nu) else _vec3(nu)
        p = self.params
        au, av, ar = abs(u), abs(v), abs(r)
        d11 = -p.X_u - p.X_uu * au - p.X_uuu * u * u
        d22 = -p.Y_v - p.Y_vv * av - p.Y_rv * ar
        d23 = -p.Y_r - p.Y_vr * av - p.Y_rr * ar
        d32 = -p.N_v - p.N_vv * av - p.N_rv * ar
        d33 = -p.N_r - p.N_vr * av - p.N_rr * ar
        zero = 0.0 if isinstance(d11, float) else np.zeros_like(d11)
        return _matrix(((d11, zero, zero), (zero, d22, d23), (zero, d32, d33)))

    # ------------------------------------------------------------------ dynamics
    def state_derivative(
        self,
        eta: ArrayLike3,
        nu: ArrayLike3,
        tau: ArrayLike3,
        delta: ArrayLike3 | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Evaluate the model right-hand side.

        Args:
            eta: World pose ``[x m, y m, psi rad]`` (NED, psi clockwise from north); ``(3,)``
                or ``(N, 3)`` for a batch (then ``nu``, ``tau`` and ``delta`` are ``(N, 3)``
                or ``(3,)``, broadcast).
            nu: Body velocity ``[u m/s, v m/s, r rad/s]`` (FRD).
            tau: Body control input ``[X N, Y N, N N·m]``.
            delta: Body-frame disturbance ``[N, N, N·m]``; ``None`` means zero.

        Returns:
            ``(eta_dot, nu_dot)``: ``eta_dot = R(psi) nu`` in ``[m/s, m/s, rad/s]`` and
            ``nu_dot = M^-1 (tau + delta - C(nu) nu - D(nu) nu)`` in
            ``[m/s^2, m/s^2, rad/s^2]``, each of the shape of ``eta``.
        """
        if _is_batch(eta):
            X, Y, N = _columns(tau)
            if delta is not None:
                dX, dY, dN = _columns(delta)
                X, Y, N = X + dX, Y + dY, N + dN
            u, v, r = _columns(nu)
            out = self._rhs_batch(eta[:, 2], u, v, r, X, Y, N)
            return _stack(out[:3], eta), _stack(out[3:], eta)
        psi = _vec3(eta)[2]
        u, v, r = _vec3(nu)
        X, Y, N = _vec3(tau)
        if delta is not None:
            dX, dY, dN = _vec3(delta)
            X, Y, N = X + dX, Y + dY, N + dN
        xd, yd, pd, ud, vd, rd = self._rhs(psi, u, v, r, X, Y, N)
        return np.array([xd, yd, pd]), np.array([ud, vd, rd])

    def lumped_uncertainty(
        self, eta: ArrayLike3, nu: ArrayLike3, delta: ArrayLike3 | None
    ) -> np.ndarray:
        """Lumped uncertainty ``f_u = R(psi) M^-1 [delta - (C(nu) + D(nu)) nu]``.

        See docs/paper.md#lumped-uncertainty.

        With ``x1 = eta`` and ``x2 = R(psi) nu`` the plant reads
        ``x1_ddot = S(r) x2 + R(psi) M^-1 tau + f_u``; ``f_u`` is the ground truth an
        estimator (e.g. the RBF network) is compared with.

        Args:
            eta: World pose ``[x m, y m, psi rad]``, ``(3,)`` or ``(N, 3)``.
            nu: Body velocity ``[u m/s, v m/s, r rad/s]``, same shape.
            delta: Body-frame disturbance ``[N, N, N·m]`` (``(3,)`` or ``(N, 3)``); ``None``
                means zero.

        Returns:
            World-frame ``f_u`` in ``[m/s^2, m/s^2, rad/s^2]``, of the shape of ``eta``.
        """
        if _is_batch(eta):
            psi = eta[:, 2]
            u, v, r = _columns(nu)
            X, Y, N = (0.0, 0.0, 0.0) if delta is None else _columns(delta)
            _, _, _, ud, vd, rd = self._rhs_batch(psi, u, v, r, X, Y, N)
            c, s = np.cos(psi), np.sin(psi)
            return _stack((c * ud - s * vd, s * ud + c * vd, rd), eta)
        psi = _vec3(eta)[2]
        u, v, r = _vec3(nu)
        X, Y, N = (0.0, 0.0, 0.0) if delta is None else _vec3(delta)
        _, _, _, ud, vd, rd = self._rhs(psi, u, v, r, X, Y, N)
        c, s = math.cos(psi), math.sin(psi)
        return np.array([c * ud - s * vd, s * ud + c * vd, rd])

    def kinetic_energy(self, nu: ArrayLike3) -> float:
        """Kinetic energy ``0.5 nu^T M nu`` [J] (rigid body plus added mass).

        Args:
            nu: Body velocity ``[u m/s, v m/s, r rad/s]``.
        """
        u, v, r = _vec3(nu)
        M = self._M
        return 0.5 * float(
            M[0, 0] * u * u + M[1, 1] * v * v + (M[1, 2] + M[2, 1]) * v * r + M[2, 2] * r * r
        )

    def rk4_step(
        self,
        eta: ArrayLike3,
        nu: ArrayLike3,
        tau: ArrayLike3,
        dt: float,
        t: float = 0.0,
        disturbance: Callable[[float], ArrayLike3] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance the state by one classic Runge-Kutta-4 step.

        ``tau`` is held constant over ``[t, t + dt]`` (zero-order hold). The disturbance is
        sampled at the RK stage times ``t``, ``t + dt/2`` (once, used by stages 2 and 3) and
        ``t + dt``. ``psi`` is integrated continuously (not wrapped).

        Args:
            eta: World pose ``[x m, y m, psi rad]`` at ``t`` (NED, psi clockwise from north):
                ``(3,)``, or ``(N, 3)`` for ``N`` vessels integrated together.
            nu: Body velocity ``[u m/s, v m/s, r rad/s]`` at ``t`` (FRD), shape of ``eta``.
            tau: Body control input ``[X N, Y N, N N·m]``, held over the step (``(3,)`` or,
                for a batch, ``(N, 3)``).
            dt: Step length [s].
            t: Time at the start of the step [s]; only used to sample ``disturbance``.
            disturbance: Callable ``t -> [dX N, dY N, dN N·m]`` (body frame, shared by a
                batch), or ``None``. If it has a ``components(t)`` method returning three
                floats, that is used instead (faster).

        Returns:
            ``(eta, nu)`` at ``t + dt`` as new arrays of the shape of ``eta``.
        """
        batch = _is_batch(eta)
        if batch:
            x, y, psi = _columns(eta)
            u, v, r = _columns(nu)
            X, Y, N = _columns(tau)
            f = self._rhs_batch
        else:
            x, y, psi = _vec3(eta)
            u, v, r = _vec3(nu)
            X, Y, N = _vec3(tau)
            f = self._rhs
        h = float(dt)
        sample = _disturbance_sampler(disturbance)
        if sample is None:
            out = _rk4(f, h, x, y, psi, u, v, r, X, Y, N, X, Y, N, X, Y, N)
        else:
            t = float(t)
            a, b, c = sample(t)
            d, e, g = sample(t + 0.5 * h)
            i, j, k = sample(t + h)
            out = _rk4(f, h, x, y, psi, u, v, r, X + a, Y + b, N + c, X + d, Y + e, N + g,
                       X + i, Y + j, N + k)
        if batch:
            return _stack(out[:3], eta), _stack(out[3:], eta)
        return np.array(out[:3]), np.array(out[3:])

    def __repr__(self) -> str:
        return f"CyberShip2(params={self.params.name!r})"


def _is_batch(eta: ArrayLike3) -> bool:
    """True for an ``(N, 3)`` array of ``N`` vessels."""
    return type(eta) is np.ndarray and eta.ndim == 2


def _columns(a: ArrayLike3) -> tuple:
    """The three components of ``(N, 3)`` (or ``(3,)``) array ``a`` as column views."""
    a = np.asarray(a, dtype=float)
    return a[..., 0], a[..., 1], a[..., 2]


def _stack(cols: Sequence, like: np.ndarray) -> np.ndarray:
    """``(N, 3)`` array from three columns (broadcast to the batch of ``like``)."""
    out = np.empty(like.shape)
    out[:, 0] = cols[0]
    out[:, 1] = cols[1]
    out[:, 2] = cols[2]
    return out


def _matrix(rows: tuple) -> np.ndarray:
    """(3, 3) matrix of floats, or (N, 3, 3) from (N,) columns.

    The stack is C-contiguous, so that numpy's matmul hands each matrix to BLAS exactly as it
    does a single one (a strided stack takes numpy's own loop, which rounds differently).
    """
    out = np.array(rows, dtype=float)
    return out if out.ndim == 2 else np.ascontiguousarray(np.moveaxis(out, -1, 0))


def _rk4(f: Callable[..., tuple], h: float, x, y, psi, u, v, r, X0, Y0, N0, X1, Y1, N1,
         X2, Y2, N2) -> tuple:
    """One classic RK4 step of ``f`` with the forces held per stage group.

    ``(X0, Y0, N0)`` act at ``t``, ``(X1, Y1, N1)`` at ``t + h/2`` (stages 2 and 3) and
    ``(X2, Y2, N2)`` at ``t + h``. Every argument is a float (one vessel) or an ``(N,)``
    column (a batch): the same arithmetic either way. Returns ``(x, y, psi, u, v, r)`` at
    ``t + h``.
    """
    h2 = 0.5 * h
    k1x, k1y, k1p, k1u, k1v, k1r = f(psi, u, v, r, X0, Y0, N0)
    k2x, k2y, k2p, k2u, k2v, k2r = f(
        psi + h2 * k1p, u + h2 * k1u, v + h2 * k1v, r + h2 * k1r, X1, Y1, N1
    )
    k3x, k3y, k3p, k3u, k3v, k3r = f(
        psi + h2 * k2p, u + h2 * k2u, v + h2 * k2v, r + h2 * k2r, X1, Y1, N1
    )
    k4x, k4y, k4p, k4u, k4v, k4r = f(
        psi + h * k3p, u + h * k3u, v + h * k3v, r + h * k3r, X2, Y2, N2
    )
    h6 = h / 6.0
    return (
        x + h6 * (k1x + 2.0 * (k2x + k3x) + k4x),
        y + h6 * (k1y + 2.0 * (k2y + k3y) + k4y),
        psi + h6 * (k1p + 2.0 * (k2p + k3p) + k4p),
        u + h6 * (k1u + 2.0 * (k2u + k3u) + k4u),
        v + h6 * (k1v + 2.0 * (k2v + k3v) + k4v),
        r + h6 * (k1r + 2.0 * (k2r + k3r) + k4r),
    )


def make_rhs(
    m11: float,
    m22: float,
    m23s: float,
    i11: float,
    i22: float,
    i23: float,
    i32: float,
    i33: float,
    p: CyberShip2Params,
    cos: Callable,
    sin: Callable,
    fabs: Callable = abs,
) -> Callable[..., tuple[float, float, float, float, float, float]]:
    """Build the right-hand side ``(psi, u, v, r, X, Y, N) -> (eta_dot, nu_dot)``.

    The coefficients live in closure cells (fast to read). ``X, Y, N`` are the total
    body-frame generalized forces ``tau + delta`` [N, N, N·m]; ``m23s = (m23 + m32)/2``.
    The arguments are floats (with ``cos, sin = math.cos, math.sin``) or ``(N,)`` arrays
    (with ``np.cos, np.sin``): one formula for one vessel and for a batch. With CasADi's
    ``cos, sin`` it builds the same formula on symbols (the time-optimal manoeuvre of
    :mod:`usv_control.analysis.minimum_time`), which may pass a smooth ``fabs`` for the
    ``|u|, |v|, |r|`` of the damping; the default is the builtin ``abs``.

    ``C(nu) nu = [c13 r, c23 r, -c13 u - c23 v]`` and
    ``D(nu) nu = [d11 u, d22 v + d23 r, d32 v + d33 r]`` with the entries of
    docs/paper.md#inertia-coriolis-and-damping.
    """
    vals = {fld.name: float(getattr(p, fld.name)) for fld in fields(p) if fld.name != "name"}
    Xu, Xuu, Xuuu = vals["X_u"], vals["X_uu"], vals["X_uuu"]
    Yv, Yvv, Yrv = vals["Y_v"], vals["Y_vv"], vals["Y_rv"]
    Yr, Yvr, Yrr = vals["Y_r"], vals["Y_vr"], vals["Y_rr"]
    Nv, Nvv, Nrv = vals["N_v"], vals["N_vv"], vals["N_rv"]
    Nr, Nvr, Nrr = vals["N_r"], vals["N_vr"], vals["N_rr"]

    def rhs(
        psi: float, u: float, v: float, r: float, X: float, Y: float, N: float
    ) -> tuple[float, float, float, float, float, float]:
        c = cos(psi)
        s = sin(psi)
        au = fabs(u)
        av = fabs(v)
        ar = fabs(r)
        c13 = -m22 * v - m23s * r
        c23 = m11 * u
        d11 = -Xu - Xuu * au - Xuuu * u * u
        d22 = -Yv - Yvv * av - Yrv * ar
        d23 = -Yr - Yvr * av - Yrr * ar
        d32 = -Nv - Nvv * av - Nrv * ar
        d33 = -Nr - Nvr * av - Nrr * ar
        F1 = X - c13 * r - d11 * u
        F2 = Y - c23 * r - d22 * v - d23 * r
        F3 = N + c13 * u + c23 * v - d32 * v - d33 * r
        return (
            c * u - s * v,
            s * u + c * v,
            r,
            i11 * F1,
            i22 * F2 + i23 * F3,
            i32 * F2 + i33 * F3,
        )

    return rhs
