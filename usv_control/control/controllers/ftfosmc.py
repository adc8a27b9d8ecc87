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
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from usv_control.control.controllers.base import CommonOptions, Compensation, TrackingController
from usv_control.control.elementwise import clip_unit, elementwise, elementwise1
from usv_control.control.fractional import Initialisation, MemoryKind, make_operator
from usv_control.control.rbf import RbfConfig
from usv_control.control.smc import PatchedPower
from usv_control.params import param
from usv_sim.parameters import CyberShip2Params

__all__ = ["TABLE_3", "Ftfosmc", "FtfosmcGains", "FtfosmcOptions", "ReachingExponents",
           "Reading"]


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
    """Gains of FTFOSMC.

    The defaults are the working settings of a CyberShip II-class vessel with force limits
    ``[2 N, 2 N, 1.5 N m]`` on a 50 Hz motion-capture pose (found by ``usv tune
    config/scenarios/vessel_mocap.yaml``, docs/practical.md); the paper's Table 3 values are
    :data:`TABLE_3` (``config/scenarios/paper.yaml``).
    """

    alpha_s: float = param(0.199, "surface gain on lambda_1 [1/s]", 0.0, 100.0, open_low=True)
    beta_s: float = param(0.0843, "surface gain on lambda_2 [1/s]", 0.0, 100.0, open_low=True)
    m1: float = param(5.0 / 3.0, "lambda_1 exponent for |e|>=1 (> 1)", 1.0, 10.0, open_low=True)
    m2: float = param(5.0 / 9.0, "lambda_2 exponent for |e|<1 (in (0, 1))", 0.0, 1.0,
                      open_low=True)
    eps: float = param(0.1, "half-width of the C1 patch of lambda_i [m or rad]", 0.0, 0.99,
                       open_low=True)
    vartheta: float = param(0.3, "fractional order parameter vartheta (Table 3)", 0.0, 0.99,
                            open_low=True)
    alpha_r: float = param(0.105, "reaching gain on sig^zeta_3", 0.0, 1000.0, open_low=True)
    beta_r: float = param(0.345, "reaching gain on sig^zeta_4", 0.0, 1000.0, open_low=True)
    m3: float = param(5.0 / 3.0, "reaching exponent for |s|>=1 (> 1)", 1.0, 10.0, open_low=True)
    m4: float = param(7.0 / 9.0, "reaching exponent for |s|<1 (in (0, 1))", 0.0, 1.0,
                      open_low=True)

    def __post_init__(self) -> None:
        if self.m2 >= 1.0 or self.m4 >= 1.0:
            raise ValueError("m2 and m4 must be < 1")


#: The paper's Table 3 gains of FTFOSMC (Electronics 2022, 11(5), 726).
TABLE_3 = FtfosmcGains(alpha_s=0.2, beta_s=0.2, alpha_r=2.3, beta_r=2.3)


@dataclass(frozen=True)
class FtfosmcOptions:
    """Readings and numerical options of FTFOSMC.

    Defaults: R1, Caputo-type, bounded memory, and the reaching term low-passed at 0.664 Hz
    for measured states (the paper: no filter).
    """

    reading: Reading = param(Reading.R1, "fractional order d: R1 = 1+vartheta, R2 = vartheta")
    initialisation: Initialisation = param(
        Initialisation.CAPUTO, "fractional operators: caputo (subtract initial values) or rl")
    reaching_exponents: ReachingExponents = param(ReachingExponents.SWITCHING,
                                                  "reaching-law exponents")
    boundary_layer: float = param(0.0, "phi of |s|^p sat(s/phi) in the reaching law; 0 = off",
                                  0.0, 10.0)
    memory: MemoryKind = param(MemoryKind.BOUNDED, "fractional operator memory")
    adapt_signal: AdaptSignal = param(AdaptSignal.SIGMA, "RBF adaptation signal")
    reaching_filter_hz: float = param(0.664, "cut-off of a first-order low-pass on the "
                                      "fractional reaching term D^(2-d) rho(s) [Hz]; 0 = off "
                                      "(the paper); for noisy measurements", 0.0, 1e4)


class Ftfosmc(TrackingController):
    """FTFOSMC; with ``compensation=RBF`` it is RBF-FTFOSMC.

    Args:
        dt: Control period [s].
        gains: Table 3 gains.
        options: Readings and numerical options.
        common: Compensation and saturation.
        model: Nominal vessel parameters.
        rbf: RBF settings.
        batch: ``None`` (one vessel) or the number of vessels stepped together.
        exact: For a batch, bit for bit as single runs (default) or faster (see
            :class:`~usv_control.control.controllers.base.TrackingController`).
    """

    name = "ftfosmc"

    @classmethod
    def from_config(cls, config: Any, dt: float, model: CyberShip2Params,
                    batch: int | None, exact: bool) -> Ftfosmc:
        """Sections ``ftfosmc`` and ``ftfosmc_options`` (see the registry)."""
        return cls(dt, config.ftfosmc, config.ftfosmc_options, config.common, model,
                   config.rbf, batch, exact)

    def __init__(self, dt: float, gains: FtfosmcGains | None = None,
                 options: FtfosmcOptions | None = None, common: CommonOptions | None = None,
                 model: CyberShip2Params | None = None, rbf: RbfConfig | None = None,
                 batch: int | None = None, exact: bool = True) -> None:
        self.gains = g = gains or FtfosmcGains()
        self.fo = options or FtfosmcOptions()
        self.order = 1.0 + g.vartheta if self.fo.reading is Reading.R1 else g.vartheta
        super().__init__(dt, common, model, rbf, rbf_order=self.order - 2.0, batch=batch,
                         exact=exact)
        if self.options.compensation is Compensation.RBF:
            self.name = "rbf_ftfosmc"
        self.orders = (self.order - 1.0, self.order - 2.0, 2.0 - self.order)
        self._lambda1 = PatchedPower(g.m1, 1.0 / g.m1, g.eps)
        self._lambda2 = PatchedPower(1.0 / g.m2, g.m2, g.eps)
        self._surface_coef = (self._lambda1.kernel, self._lambda2.kernel, g.alpha_s, g.beta_s,
                              self._array_power)
        if self.fo.reaching_exponents is ReachingExponents.SWITCHING:
            self._zeta3 = (g.m3, 1.0 / g.m3)
            self._zeta4 = (1.0 / g.m4, g.m4)
        else:
            self._zeta3 = (g.m3, g.m3)
            self._zeta4 = (g.m4, g.m4)
        self._reach_coef = (g.alpha_r, g.beta_r, *self._zeta3, *self._zeta4,
                            self.fo.boundary_layer)
        self._adapt_sigma = self.fo.adapt_signal is AdaptSignal.SIGMA
        fc = self.fo.reaching_filter_hz
        # exact discretisation of 1 / (1 + s / (2 pi fc)) for an input held over one period
        self._q_gain = -math.expm1(-2.0 * math.pi * fc * dt) if fc > 0.0 else None
        self._reset()

    def _reset(self) -> None:
        a1, a2, a3 = self.orders
        init, memory = self.fo.initialisation, self.fo.memory
        batched = self._batch_axis
        self._op_e = make_operator(a1, self.dt, memory, init, batch_axis=batched)
        self._op_g = make_operator(a2, self.dt, memory, init, batch_axis=batched)
        self._op_rho = make_operator(a3, self.dt, memory, init, batch_axis=batched)
        self._q_filtered = None  # low-passed reaching term (reaching_filter_hz)

    def surface_function(self, e: np.ndarray, e_dot: np.ndarray) -> tuple[np.ndarray,
                                                                          np.ndarray]:
        """Return ``g(e)`` and ``g_dot = g'(e) e_dot`` per axis (docs/paper.md, C1 patch).

        ``e`` and ``e_dot`` have shape ``(3,)`` or ``(N, 3)`` (a batch).
        """
        return elementwise(self._surface_kernel, e, e_dot)

    def _surface_kernel(self, e, e_dot):
        a = abs(e)
        lambda1, lambda2, a_s, b_s, array_power = self._surface_coef
        l1, d1 = lambda1(e, a, array_power)
        l2, d2 = lambda2(e, a, array_power)
        return a_s * l1 + b_s * l2, (a_s * d1 + b_s * d2) * e_dot

    def reaching_law(self, s: np.ndarray) -> np.ndarray:
        """``rho(s) = -alpha_r sig^zeta_3(s) - beta_r sig^zeta_4(s)`` (optional boundary layer).

        ``s`` has shape ``(3,)`` or ``(N, 3)``.
        """
        return elementwise1(self._reaching_kernel, s)

    def _reaching_kernel(self, s):
        a = abs(s)
        a_r, b_r, z3_big, z3_small, z4_big, z4_small, phi = self._reach_coef
        big = a >= 1.0
        if big.__class__ is bool:  # a float: the C library's pow through **
            z3, z4 = (z3_big, z4_big) if big else (z3_small, z4_small)
            p3, p4 = a**z3, a**z4
        else:
            p3 = self._array_power(a, np.where(big, z3_big, z3_small))
            p4 = self._array_power(a, np.where(big, z4_big, z4_small))
        mag = a_r * p3 + b_r * p4
        direction = clip_unit(s / phi) if phi > 0.0 else (s > 0.0) * 1.0 - (s < 0.0)
        return -mag * direction

    def _virtual_control(self, e, e_dot):
        g, g_dot = elementwise(self._surface_kernel, e, e_dot)
        if not self._aw_surface:  # the surface integral adapts regardless (the default)
            s = self._op_e.update(e) + self._op_g.update(g)
        elif self._aw_frozen is not None:  # anti-windup: the integrals take nothing new
            frozen = self._aw_frozen
            s = (self._op_e.update(np.where(frozen, 0.0, e) if self.orders[0] < 0.0 else e)
                 + self._op_g.update(np.where(frozen, 0.0, g) if self.orders[1] < 0.0 else g))
        elif self._aw_correction is not None and self.orders[1] < 0.0:
            # back-calculation on the integrand g (R1: s = I^0.7 (e_dot + g - k_b delta_a))
            s = self._op_e.update(e) + self._op_g.update(self._back_calculated(g))
        else:
            s = self._op_e.update(e) + self._op_g.update(g)
        q = self._op_rho.update(elementwise1(self._reaching_kernel, s))
        if self._q_gain is not None:  # the filter starts at its first input
            qf = self._q_filtered
            q = q if qf is None else qf + self._q_gain * (q - qf)
            self._q_filtered = q
        signal = e_dot + g if self._adapt_sigma else s
        return q - g_dot, s, signal
