"""The paper's baselines: AFNTSMC and NFTSMC (standard forms, docs/paper.md#baselines).

Both use the surface ``s = e_dot + alpha_s sig^p(e) + beta_s phi_q(e)`` (``phi_q`` is the
C^1-patched ``sig^q``, as in eq. 18-19) and the control

``a_cmd = x_r_ddot - (alpha_s p |e|^{p-1} + beta_s phi_q'(e)) e_dot
          - alpha_r sig^{n1}(s) - beta_r sig^{n2}(s) - K sat(s / width) - f_hat``.

They differ in the switching term ``K``: NFTSMC uses Table 3's fixed ``D`` with boundary
layer ``h``; AFNTSMC adapts ``K_hat_dot = gamma_k |s| - sigma_k K_hat`` per axis from 0, with
a boundary layer ``Phi`` and a bound ``K_max`` (the paper gives no adaptive law: these are the
textbook choices). Table 3's integer pairs give the same exponents for both
(``m1/n1 = 5/3``, ``q1/p1 = 5/9``, ``m2/n2 = 5/3``, ``q2/p2 = 7/9``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from usv_control.control.controllers.base import CommonOptions, TrackingController
from usv_control.control.rbf import RbfConfig
from usv_control.control.smc import PatchedPower, sat
from usv_control.params import param
from usv_sim.parameters import CyberShip2Params

__all__ = ["Afntsmc", "AfntsmcGains", "Nftsmc", "NftsmcGains"]


def _ratio(num: float, den: float, label: str) -> float:
    if den <= 0 or num <= 0:
        raise ValueError(f"{label}: exponent integers must be positive")
    return num / den


@dataclass(frozen=True)
class AfntsmcGains:
    """Table 3 gains of AFNTSMC plus the adaptive-gain law (docs/paper.md#afntsmc)."""

    alpha_s: float = param(0.2, "surface gain on sig^(m1/n1) [1/s]", 0.0, 100.0, open_low=True)
    beta_s: float = param(0.2, "surface gain on phi_(q1/p1) [1/s]", 0.0, 100.0, open_low=True)
    m1: float = param(5.0, "surface exponent numerator (m1/n1 > 1)", 0.0, 99.0, open_low=True)
    n1: float = param(3.0, "surface exponent denominator", 0.0, 99.0, open_low=True)
    q1: float = param(5.0, "patched exponent numerator (q1/p1 < 1)", 0.0, 99.0, open_low=True)
    p1: float = param(9.0, "patched exponent denominator", 0.0, 99.0, open_low=True)
    eps: float = param(0.1, "patch half-width [m or rad]", 0.0, 0.99, open_low=True)
    alpha_r: float = param(2.3, "reaching gain on sig^(m2/n2)", 0.0, 1000.0, open_low=True)
    beta_r: float = param(2.3, "reaching gain on sig^(q2/p2)", 0.0, 1000.0, open_low=True)
    m2: float = param(5.0, "reaching exponent numerator (m2/n2 > 1)", 0.0, 99.0, open_low=True)
    n2: float = param(3.0, "reaching exponent denominator", 0.0, 99.0, open_low=True)
    q2: float = param(7.0, "reaching exponent numerator (q2/p2 < 1)", 0.0, 99.0, open_low=True)
    p2: float = param(9.0, "reaching exponent denominator", 0.0, 99.0, open_low=True)
    gamma_k: float = param(1.0, "adaptation rate of the switching gain", 0.0, 1000.0)
    sigma_k: float = param(0.0, "leakage of the switching gain [1/s]", 0.0, 100.0)
    k_max: float = param(10.0, "upper bound of the switching gain [m/s^2]", 0.0, 1000.0,
                         open_low=True)
    boundary_layer: float = param(0.01, "boundary layer Phi of sat(s/Phi)", 0.0, 10.0,
                                  open_low=True)

    def __post_init__(self) -> None:
        if not self.m1 / self.n1 > 1.0 or not self.m2 / self.n2 > 1.0:
            raise ValueError("m1/n1 and m2/n2 must exceed 1")
        if not self.q1 / self.p1 < 1.0 or not self.q2 / self.p2 < 1.0:
            raise ValueError("q1/p1 and q2/p2 must be below 1")


@dataclass(frozen=True)
class NftsmcGains:
    """Table 3 gains of NFTSMC (``h`` read as the boundary layer, ``D`` as switching gain)."""

    alpha_s: float = param(0.2, "surface gain on sig^m1 [1/s]", 0.0, 100.0, open_low=True)
    beta_s: float = param(0.2, "surface gain on phi_m2 [1/s]", 0.0, 100.0, open_low=True)
    m1: float = param(5.0 / 3.0, "surface exponent (> 1)", 1.0, 10.0, open_low=True)
    m2: float = param(5.0 / 9.0, "patched surface exponent (in (0, 1))", 0.0, 1.0,
                      open_low=True)
    eps: float = param(0.1, "patch half-width [m or rad]", 0.0, 0.99, open_low=True)
    h: float = param(0.1, "boundary layer of the switching term sat(s/h)", 0.0, 10.0,
                     open_low=True)
    D: float = param(0.2, "switching gain [m/s^2 or rad/s^2]", 0.0, 1000.0)
    alpha_r: float = param(2.3, "reaching gain on sig^n1", 0.0, 1000.0, open_low=True)
    beta_r: float = param(2.3, "reaching gain on sig^n2", 0.0, 1000.0, open_low=True)
    n1: float = param(5.0 / 3.0, "reaching exponent (> 1)", 1.0, 10.0, open_low=True)
    n2: float = param(7.0 / 9.0, "reaching exponent (in (0, 1))", 0.0, 1.0, open_low=True)

    def __post_init__(self) -> None:
        if self.m2 >= 1.0 or self.n2 >= 1.0:
            raise ValueError("m2 and n2 must be < 1")


class _TerminalSmc(TrackingController):
    """Shared surface and reaching law of the two integer-order baselines."""

    def __init__(self, dt: float, surface: tuple[float, float, float, float],
                 reaching: tuple[float, float, float, float], eps: float,
                 common: CommonOptions | None, model: CyberShip2Params | None,
                 rbf: RbfConfig | None, batch: int | None, exact: bool) -> None:
        super().__init__(dt, common, model, rbf, batch=batch, exact=exact)
        self._alpha_s, self._p, self._beta_s, q = surface
        self._alpha_r, self._n1, self._beta_r, self._n2 = reaching
        self._phi = PatchedPower(q, q, eps)
        self._reset()

    def _switching(self, s: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _virtual_control(self, e, e_dot):
        a = np.abs(e)
        phi, dphi = self._phi.value_and_slope(e, self.exact)
        power = a**self._p
        s = e_dot + self._alpha_s * np.sign(e) * power + self._beta_s * phi
        slope = self._alpha_s * self._p * a ** (self._p - 1.0) + self._beta_s * dphi
        sa = np.abs(s)
        reach = (self._alpha_r * sa**self._n1 + self._beta_r * sa**self._n2) * np.sign(s)
        return -slope * e_dot - reach - self._switching(s), s, s


class Afntsmc(_TerminalSmc):
    """Adaptive fast non-singular terminal SMC (baseline, docs/paper.md#afntsmc)."""

    name = "afntsmc"

    @classmethod
    def from_config(cls, config: Any, dt: float, model: CyberShip2Params,
                    batch: int | None, exact: bool) -> Afntsmc:
        """Section ``afntsmc`` (see the registry)."""
        return cls(dt, config.afntsmc, config.common, model, config.rbf, batch, exact)

    def __init__(self, dt: float, gains: AfntsmcGains | None = None,
                 common: CommonOptions | None = None, model: CyberShip2Params | None = None,
                 rbf: RbfConfig | None = None, batch: int | None = None,
                 exact: bool = True) -> None:
        self.gains = g = gains or AfntsmcGains()
        super().__init__(dt, (g.alpha_s, _ratio(g.m1, g.n1, "m1/n1"), g.beta_s,
                              _ratio(g.q1, g.p1, "q1/p1")),
                         (g.alpha_r, _ratio(g.m2, g.n2, "m2/n2"), g.beta_r,
                          _ratio(g.q2, g.p2, "q2/p2")), g.eps, common, model, rbf, batch,
                         exact)

    def _reset(self) -> None:
        self.k_hat = np.zeros(self.vector_shape)

    def _switching(self, s: np.ndarray) -> np.ndarray:
        g = self.gains
        direction = sat(s / g.boundary_layer)
        term = self.k_hat * direction
        drive = np.abs(s)
        scoped = self._aw_adaptive_gain
        if scoped and self._aw_correction is not None:  # back-calculation: k_hat's share
            drive = np.clip(drive - self._aw_correction * direction, 0.0, drive)
        k_dot = g.gamma_k * drive - g.sigma_k * self.k_hat
        k_new = np.clip(self.k_hat + self.dt * k_dot, 0.0, g.k_max)
        if scoped and self._aw_frozen is not None:  # freeze: no adaptation on axes not met
            k_new = np.where(self._aw_frozen, self.k_hat, k_new)
        self.k_hat = k_new
        return term


class Nftsmc(_TerminalSmc):
    """Non-singular fixed-time terminal SMC (baseline, docs/paper.md#nftsmc)."""

    name = "nftsmc"

    @classmethod
    def from_config(cls, config: Any, dt: float, model: CyberShip2Params,
                    batch: int | None, exact: bool) -> Nftsmc:
        """Section ``nftsmc`` (see the registry)."""
        return cls(dt, config.nftsmc, config.common, model, config.rbf, batch, exact)

    def __init__(self, dt: float, gains: NftsmcGains | None = None,
                 common: CommonOptions | None = None, model: CyberShip2Params | None = None,
                 rbf: RbfConfig | None = None, batch: int | None = None,
                 exact: bool = True) -> None:
        self.gains = g = gains or NftsmcGains()
        super().__init__(dt, (g.alpha_s, g.m1, g.beta_s, g.m2),
                         (g.alpha_r, g.n1, g.beta_r, g.n2), g.eps, common, model, rbf, batch,
                         exact)

    def _reset(self) -> None:
        pass

    def _switching(self, s: np.ndarray) -> np.ndarray:
        return self.gains.D * sat(s / self.gains.h)
