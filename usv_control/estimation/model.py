"""Process model of the observer: CyberShip II with a body-frame force bias, and its Jacobian.

State ``x = [x, y, psi, u, v, r, b_X, b_Y, b_N]`` (9,): world pose (NED, psi clockwise from
north, not wrapped), body velocity (FRD) and a body-frame generalised force bias ``b`` [N, N,
N m] that lumps the disturbance and the slowly varying model error::

    eta_dot = R(psi) nu
    M nu_dot = tau + b - C(nu) nu - D(nu) nu
    b_dot = w_b                     (random walk)

The mean is integrated with :meth:`usv_sim.cybership2.CyberShip2.rk4_step` (the plant's own
code, with ``tau + b`` held over the step), so the nominal model has one implementation. The
Jacobian ``A = df/dx`` is derived here by hand and tested against finite differences of
:meth:`usv_sim.cybership2.CyberShip2.state_derivative` (test/test_observer.py). Pure numpy.
"""

from __future__ import annotations

import math

import numpy as np

from usv_sim.cybership2 import CyberShip2
from usv_sim.parameters import CyberShip2Params

__all__ = ["NX", "ProcessModel"]

#: State dimension.
NX = 9
#: Flat indices of the state-dependent entries of the Jacobian: rows 0-1 x columns 2-4 (psi,
#: u, v) and the velocity block rows 3-5 x columns 3-5.
_VARYING = np.array([2, 3, 4, 11, 12, 13, 30, 31, 32, 39, 40, 41, 48, 49, 50])
#: Flat indices of the constant off-diagonal entries: d psi / d r and the M^-1 bias block.
_CONSTANT = np.array([23, 33, 34, 35, 42, 43, 44, 51, 52, 53])
_ENTRIES = np.concatenate((_VARYING, _CONSTANT))


class ProcessModel:
    """Nominal CyberShip II model with a body-frame bias: derivative, Jacobian, propagation.

    Args:
        params: Nominal vessel parameters (default: the plant's default set).
    """

    def __init__(self, params: CyberShip2Params | None = None) -> None:
        self.plant = plant = CyberShip2(params)
        p = plant.params
        M = plant.M
        self._m11 = float(M[0, 0])
        self._m22 = float(M[1, 1])
        self._m23s = float(0.5 * (M[1, 2] + M[2, 1]))
        self._minv = np.array(plant.M_inv)
        mi = self._minv
        if mi[0, 1] or mi[0, 2] or mi[1, 0] or mi[2, 0]:
            raise ValueError("the observer model needs surge decoupled from sway and yaw in M")
        self._mi = (float(mi[0, 0]), float(mi[1, 1]), float(mi[1, 2]), float(mi[2, 1]),
                    float(mi[2, 2]))
        self._c = tuple(float(getattr(p, k)) for k in (
            "X_u", "X_uu", "X_uuu", "Y_v", "Y_vv", "Y_rv", "Y_r", "Y_vr", "Y_rr",
            "N_v", "N_vv", "N_rv", "N_r", "N_vr", "N_rr"))
        self._A = np.zeros((NX, NX))
        self._A[3:6, 6:9] = self._minv
        self._A[2, 5] = 1.0
        self._constant = self._A.flat[_CONSTANT].tolist()
        self._eye = np.eye(NX)

    def derivative(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Continuous-time ``x_dot = f(x, tau)`` (9,) for the body wrench ``tau`` [N, N, N m]."""
        eta_dot, nu_dot = self.plant.state_derivative(x[0:3], x[3:6], tau, x[6:9])
        return np.concatenate((eta_dot, nu_dot, np.zeros(3)))

    def damping_jacobian(self, u: float, v: float, r: float) -> np.ndarray:
        """``d(C(nu) nu + D(nu) nu) / d nu`` (3, 3) at ``nu = [u, v, r]``.

        The ``|.|`` terms are differentiated with ``d|a|/da = sign(a)`` (0 at 0).
        """
        return np.array(self._damping_jacobian(u, v, r)).reshape(3, 3)

    def _damping_jacobian(self, u: float, v: float, r: float) -> tuple[float, ...]:
        """The nine entries of :meth:`damping_jacobian`, row by row, as floats."""
        (Xu, Xuu, Xuuu, Yv, Yvv, Yrv, Yr, Yvr, Yrr, Nv, Nvv, Nrv, Nr, Nvr, Nrr) = self._c
        m11, m22, m23s = self._m11, self._m22, self._m23s
        au = u if u >= 0.0 else -u
        av = v if v >= 0.0 else -v
        ar = r if r >= 0.0 else -r
        sv = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
        sr = 1.0 if r > 0.0 else (-1.0 if r < 0.0 else 0.0)
        return (
            -Xu - 2.0 * Xuu * au - 3.0 * Xuuu * u * u,
            -m22 * r,
            -m22 * v - 2.0 * m23s * r,
            m11 * r,
            -Yv - 2.0 * Yvv * av - Yrv * ar - Yvr * sv * r,
            m11 * u - Yrv * sr * v - Yr - Yvr * av - 2.0 * Yrr * ar,
            (m22 - m11) * v + m23s * r,
            (m22 - m11) * u - Nv - 2.0 * Nvv * av - Nrv * ar - Nvr * sv * r,
            m23s * u - Nrv * sr * v - Nr - Nvr * av - 2.0 * Nrr * ar,
        )

    def _varying(self, psi: float, u: float, v: float, r: float) -> list[float]:
        """The state-dependent Jacobian entries at the flat indices ``_VARYING``."""
        c, s = math.cos(psi), math.sin(psi)
        n1u, n1v, n1r, n2u, n2v, n2r, n3u, n3v, n3r = self._damping_jacobian(u, v, r)
        i11, i22, i23, i32, i33 = self._mi
        return [
            -s * u - c * v, c, -s,
            c * u - s * v, s, c,
            -i11 * n1u, -i11 * n1v, -i11 * n1r,
            -i22 * n2u - i23 * n3u, -i22 * n2v - i23 * n3v, -i22 * n2r - i23 * n3r,
            -i32 * n2u - i33 * n3u, -i32 * n2v - i33 * n3v, -i32 * n2r - i33 * n3r,
        ]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """``A = df/dx`` (9, 9) at the state ``x`` (independent of ``tau``); a new array."""
        psi, u, v, r = x[2:6].tolist()
        A = self._A.copy()
        A.flat[_VARYING] = self._varying(psi, u, v, r)
        return A

    def propagate(self, x: np.ndarray, P: np.ndarray, tau: tuple[float, float, float],
                  h: float, qc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One prediction step of length ``h`` [s] with ``tau`` [N, N, N m] held.

        Mean: RK4 of the plant with ``tau + b``. Covariance: ``P <- Phi P Phi^T + Qc h`` with
        ``Phi = I + A h`` (A at the prior mean) and the diagonal white-noise density ``qc``
        (9,) in state units^2 per second.

        Returns:
            ``(x, P)`` at ``t + h`` as new arrays.
        """
        xs = x.tolist()
        vals = [h * a for a in self._varying(xs[2], xs[3], xs[4], xs[5]) + self._constant]
        vals[6] += 1.0   # flat 30 = (3, 3)
        vals[10] += 1.0  # flat 40 = (4, 4)
        vals[14] += 1.0  # flat 50 = (5, 5)
        Phi = self._eye.copy()
        Phi.flat[_ENTRIES] = vals
        bx, by, bn = xs[6], xs[7], xs[8]
        eta, nu = self.plant.rk4_step(
            xs[0:3], xs[3:6], (tau[0] + bx, tau[1] + by, tau[2] + bn), h)
        x_new = np.array([*eta.tolist(), *nu.tolist(), bx, by, bn])
        P_new = Phi @ P @ Phi.T
        P_new.reshape(-1)[:: NX + 1] += h * qc
        return x_new, P_new
