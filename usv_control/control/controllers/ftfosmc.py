"""Fixed-time fractional-order sliding mode control (FTFOSMC), with or without the RBF term.

Consistent form of the paper's eq. 17, 22, 23 and 41 (docs/paper.md#control-law):

* surface ``s = D^{a1} e + D^{a2} g(e)`` with ``g = alpha_s lambda_1(e) + beta_s lambda_2(e)``;
* reaching law ``rho(s) = -alpha_r sig^{zeta_3}(s) - beta_r sig^{zeta_4}(s)``;
* ``a_cmd = D^{a3} rho(s) - g_dot(e, e_dot) + x_r_ddot - f_hat``,

with ``(a1, a2, a3) = (d - 1, d - 2, 2 - d)`` and the order ``d = 1 + vartheta`` (reading R1,
default: ``s = I^{0.7} (e_dot + g)``) or ``d = vartheta`` (reading R2, the literal one). The
RBF network adapts on the integer surface ``sigma = e_dot + g`` (docs/paper.md#weight-laws).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from usv_control.control.controllers.base import CommonOptions, Compensation, TrackingController
from usv_control.control.fractional import Initialisation, MemoryKind, make_operator
from usv_control.control.rbf import RbfConfig
from usv_control.control.smc import PatchedPower
from usv_control.params import param
from usv_sim.parameters import CyberShip2Params

__all__ = ["Ftfosmc", "FtfosmcGains", "FtfosmcOptions", "ReachingExponents", "Reading"]


class Reading(enum.Enum):
    """Which fractional order the paper's undefined symbol ``d`` (eq. 17) takes."""

    R1 = "R1"  # d = 1 + vartheta
    R2 = "R2"  # d = vartheta


class ReachingExponents(enum.Enum):
    """Exponents of the reaching law."""

    SWITCHING = "switching"  # zeta = m^{sign(|s|-1)} as eq. 22 writes
    CONSTANT = "constant"    # zeta_3 = m3, zeta_4 = m4 as the proof (eq. 26) uses


class AdaptSignal(enum.Enum):
    """Signal that drives the RBF weights."""

    SIGMA = "sigma"  # integer surface e_dot + g(e)
    S = "s"          # the fractional surface itself


@dataclass(frozen=True)
class FtfosmcGains:
    """Table 3 gains of FTFOSMC (the defaults)."""

    alpha_s: float = param(0.2, "surface gain on lambda_1 [1/s]", 0.0, 100.0, open_low=True)
    beta_s: float = param(0.2, "surface gain on lambda_2 [1/s]", 0.0, 100.0, open_low=True)
    m1: float = param(5.0 / 3.0, "lambda_1 exponent for |e|>=1 (> 1)", 1.0, 10.0, open_low=True)
    m2: float = param(5.0 / 9.0, "lambda_2 exponent for |e|<1 (in (0, 1))", 0.0, 1.0,
                      open_low=True)
    eps: float = param(0.1, "half-width of the C1 patch of lambda_i [m or rad]", 0.0, 0.99,
                       open_low=True)
    vartheta: float = param(0.3, "fractional order parameter vartheta (Table 3)", 0.0, 0.99,
                            open_low=True)
    alpha_r: float = param(2.3, "reaching gain on sig^zeta_3", 0.0, 1000.0, open_low=True)
    beta_r: float = param(2.3, "reaching gain on sig^zeta_4", 0.0, 1000.0, open_low=True)
    m3: float = param(5.0 / 3.0, "reaching exponent for |s|>=1 (> 1)", 1.0, 10.0, open_low=True)
    m4: float = param(7.0 / 9.0, "reaching exponent for |s|<1 (in (0, 1))", 0.0, 1.0,
                      open_low=True)

    def __post_init__(self) -> None:
        if self.m2 >= 1.0 or self.m4 >= 1.0:
            raise ValueError("m2 and m4 must be < 1")


@dataclass(frozen=True)
class FtfosmcOptions:
    """Readings and numerical options of FTFOSMC (defaults: R1, Caputo-type, bounded memory)."""

    reading: Reading = param(Reading.R1, "fractional order d: R1 = 1+vartheta, R2 = vartheta")
    initialisation: Initialisation = param(
        Initialisation.CAPUTO, "fractional operators: caputo (subtract initial values) or rl")
    reaching_exponents: ReachingExponents = param(ReachingExponents.SWITCHING,
                                                  "reaching-law exponents")
    boundary_layer: float = param(0.0, "phi of |s|^p sat(s/phi) in the reaching law; 0 = off",
                                  0.0, 10.0)
    memory: MemoryKind = param(MemoryKind.BOUNDED, "fractional operator memory")
    adapt_signal: AdaptSignal = param(AdaptSignal.SIGMA, "RBF adaptation signal")


class Ftfosmc(TrackingController):
    """FTFOSMC; with ``compensation=RBF`` it is RBF-FTFOSMC.

    Args:
        dt: Control period [s].
        gains: Table 3 gains.
        options: Readings and numerical options.
        common: Compensation and saturation.
        model: Nominal vessel parameters.
        rbf: RBF settings.
    """

    name = "ftfosmc"

    def __init__(self, dt: float, gains: FtfosmcGains | None = None,
                 options: FtfosmcOptions | None = None, common: CommonOptions | None = None,
                 model: CyberShip2Params | None = None, rbf: RbfConfig | None = None) -> None:
        self.gains = g = gains or FtfosmcGains()
        self.fo = options or FtfosmcOptions()
        self.order = 1.0 + g.vartheta if self.fo.reading is Reading.R1 else g.vartheta
        super().__init__(dt, common, model, rbf, rbf_order=self.order - 2.0)
        if self.options.compensation is Compensation.RBF:
            self.name = "rbf_ftfosmc"
        self.orders = (self.order - 1.0, self.order - 2.0, 2.0 - self.order)
        self._lambda1 = PatchedPower(g.m1, 1.0 / g.m1, g.eps)
        self._lambda2 = PatchedPower(1.0 / g.m2, g.m2, g.eps)
        if self.fo.reaching_exponents is ReachingExponents.SWITCHING:
            self._zeta3 = (g.m3, 1.0 / g.m3)
            self._zeta4 = (1.0 / g.m4, g.m4)
        else:
            self._zeta3 = (g.m3, g.m3)
            self._zeta4 = (g.m4, g.m4)
        self._reset()

    def _reset(self) -> None:
        a1, a2, a3 = self.orders
        init, memory = self.fo.initialisation, self.fo.memory
        self._op_e = make_operator(a1, self.dt, memory, init)
        self._op_g = make_operator(a2, self.dt, memory, init)
        self._op_rho = make_operator(a3, self.dt, memory, init)

    def surface_function(self, e: np.ndarray, e_dot: np.ndarray) -> tuple[np.ndarray,
                                                                          np.ndarray]:
        """Return ``g(e)`` and ``g_dot = g'(e) e_dot`` per axis (docs/paper.md, C1 patch)."""
        a_s, b_s = self.gains.alpha_s, self.gains.beta_s
        lam1, lam2 = self._lambda1.scalar, self._lambda2.scalar
        g, g_dot = [], []
        for ei, edi in zip(e.tolist(), e_dot.tolist()):
            l1, d1 = lam1(ei)
            l2, d2 = lam2(ei)
            g.append(a_s * l1 + b_s * l2)
            g_dot.append((a_s * d1 + b_s * d2) * edi)
        return np.array(g), np.array(g_dot)

    def reaching_law(self, s: np.ndarray) -> np.ndarray:
        """``rho(s) = -alpha_r sig^zeta_3(s) - beta_r sig^zeta_4(s)`` (optional boundary layer)."""
        a_r, b_r = self.gains.alpha_r, self.gains.beta_r
        (z3_big, z3_small), (z4_big, z4_small) = self._zeta3, self._zeta4
        phi = self.fo.boundary_layer
        out = []
        for si in s.tolist():
            a = abs(si)
            if a >= 1.0:
                mag = a_r * a**z3_big + b_r * a**z4_big
            else:
                mag = a_r * a**z3_small + b_r * a**z4_small
            if phi > 0.0:
                direction = max(-1.0, min(1.0, si / phi))
            else:
                direction = (si > 0.0) - (si < 0.0)
            out.append(-mag * direction)
        return np.array(out)

    def _virtual_control(self, e, e_dot):
        g, g_dot = self.surface_function(e, e_dot)
        s = self._op_e.update(e) + self._op_g.update(g)
        q = self._op_rho.update(self.reaching_law(s))
        signal = e_dot + g if self.fo.adapt_signal is AdaptSignal.SIGMA else s
        return q - g_dot, s, signal
