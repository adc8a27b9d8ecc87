"""RBF neural-network estimate of the lumped uncertainty ``f_u`` (paper §3.3).

Reading and choices: docs/paper.md#rbf-estimator.

One network per world axis ``i in (x, y, psi)`` with input ``[e_i, e_dot_i]``, Gaussian nodes
``h_j = exp(-||x - c_j||^2 / (2 b^2))`` (the ``2b^2`` form; ``b^2`` selectable) and output
``f_hat_i = W_i . h(x_i)`` [m/s^2, m/s^2, rad/s^2].

Weight laws:

* ``integer`` (default, docs/paper.md#weight-laws):
  ``W <- Proj_{||W||<=W_max}(W + dt Gamma (a h - sigma_w W))``
  with the adaptation signal ``a`` the integer surface ``sigma = e_dot + g(e)`` (or ``s``).
  An under-estimate of ``f_u`` drives the signal positive, so ``+Gamma a h`` is the correct
  sign (the paper's eq. 41 ``+f_hat`` is a sign error).
* ``fractional_eq44``: the paper's literal ``W = (1/gamma) D^{d-2}[a h]``, a fractional
  integral of the signal, kept for comparison; it has no leakage and no projection beyond a
  final clip to ``W_max``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from usv_control.control.fractional import Initialisation, MemoryKind, make_operator
from usv_control.params import param

__all__ = ["RbfConfig", "RbfEstimator", "WeightLaw"]


class WeightLaw(enum.Enum):
    """How the output weights adapt."""

    INTEGER = "integer"
    FRACTIONAL_EQ44 = "fractional_eq44"


@dataclass(frozen=True)
class RbfConfig:
    """RBF network settings.

    Defaults: the paper's 8 nodes, centres in [-1.5, 1.5], ``b = 3``; the gain of a real
    vessel's working settings, 0.401, where the paper has 20.

    Attributes:
        nodes: Hidden nodes per axis.
        center_min: Lowest centre (applied to both inputs).
        center_max: Highest centre.
        width: Gaussian width ``b``.
        two_b_squared: Use ``2 b^2`` in the exponent (Liu's convention); else ``b^2`` (eq. 37).
        gain: Adaptation gain ``Gamma = 1/gamma`` [1/s].
        leakage: sigma-modification ``sigma_w`` [1/s].
        weight_max: Norm bound ``W_max`` per axis (projection).
        law: Weight law.
    """

    nodes: int = param(8, "hidden nodes per axis", 1, 64)
    center_min: float = param(-1.5, "lowest centre, both inputs [m or rad, m/s or rad/s]")
    center_max: float = param(1.5, "highest centre, both inputs")
    width: float = param(3.0, "Gaussian width b", 0.0, 100.0, open_low=True)
    two_b_squared: bool = param(True, "exponent -|x-c|^2/(2 b^2) (true) or /b^2 (eq. 37)")
    gain: float = param(0.401, "adaptation gain Gamma = 1/gamma [1/s] (the paper: 20)", 0.0, 1e4,
                        open_low=True)
    leakage: float = param(0.01, "sigma-modification sigma_w [1/s]", 0.0, 100.0)
    weight_max: float = param(5.0, "norm bound W_max per axis", 0.0, 1e3, open_low=True)
    law: WeightLaw = param(WeightLaw.INTEGER, "weight law: integer or fractional_eq44")

    def __post_init__(self) -> None:
        if self.nodes < 1:
            raise ValueError(f"rbf nodes must be >= 1, got {self.nodes}")
        if not self.center_max > self.center_min:
            raise ValueError("rbf center_max must exceed center_min")
        for name in ("width", "gain", "weight_max"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"rbf {name} must be > 0, got {getattr(self, name)}")
        if self.leakage < 0.0:
            raise ValueError(f"rbf leakage must be >= 0, got {self.leakage}")


class RbfEstimator:
    """Three independent RBF networks estimating ``f_u`` per world axis.

    Args:
        config: Network settings.
        dt: Update period [s].
        fractional_order: Order of the eq. 44 operator (``d - 2``), used only by
            ``WeightLaw.FRACTIONAL_EQ44``.
        memory: Memory kind of that fractional operator.
        batch: ``None`` for one vessel (weights ``(3, nodes)``, inputs ``(3,)``) or ``N``
            vessels (weights ``(N, 3, nodes)``, inputs ``(N, 3)``); rows never mix.
        batch_axis: For a batch: the eq. 44 operator keeps one history per vessel (bit for
            bit as single runs; default when ``batch`` is given) or one for all (faster).
    """

    def __init__(self, config: RbfConfig, dt: float, fractional_order: float = -0.7,
                 memory: MemoryKind = MemoryKind.BOUNDED, batch: int | None = None,
                 batch_axis: bool | None = None) -> None:
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        if batch is not None and (isinstance(batch, bool) or int(batch) != batch or batch < 1):
            raise ValueError(f"batch must be None or an integer >= 1, got {batch!r}")
        self.config = config
        self.dt = dt
        self.batch = None if batch is None else int(batch)
        self._batch_axis = self.batch is not None if batch_axis is None else bool(batch_axis)
        self.centers = np.linspace(config.center_min, config.center_max, config.nodes)
        self._inv_width = 1.0 / ((2.0 if config.two_b_squared else 1.0) * config.width**2)
        self._neg_inv_width = -self._inv_width
        self._weight_max_sq = config.weight_max * config.weight_max
        self.fractional_order = fractional_order
        self._memory = memory
        self.reset()

    def reset(self) -> None:
        """Zero the weights (``W(0) = 0``) and forget the operator history."""
        lead = () if self.batch is None else (self.batch,)
        self.weights = np.zeros((*lead, 3, self.config.nodes))
        self._integral = None
        if self.config.law is WeightLaw.FRACTIONAL_EQ44:
            self._integral = make_operator(self.fractional_order, self.dt, self._memory,
                                           Initialisation.RL,
                                           batch_axis=self._batch_axis)

    def basis(self, e: np.ndarray, e_dot: np.ndarray) -> np.ndarray:
        """Hidden-layer outputs ``h``, shape ``(3, nodes)`` (or ``(N, 3, nodes)``)."""
        d2 = (e[..., None] - self.centers) ** 2
        d2 += (e_dot[..., None] - self.centers) ** 2
        d2 *= self._neg_inv_width
        return np.exp(d2, out=d2)

    def estimate(self, e: np.ndarray, e_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(f_hat, h)`` for the current weights; ``f_hat`` shape (3,) or (N, 3)."""
        h = self.basis(e, e_dot)
        return _add_reduce(self.weights * h, -1), h

    def adapt(self, h: np.ndarray, signal: np.ndarray,
              frozen: np.ndarray | None = None) -> None:
        """Advance the weights one period with adaptation signal ``signal`` ((3,) or (N, 3)).

        ``frozen`` (bool, the shape of ``signal``; anti-windup): those axes keep their weights
        (integer law) or integrate nothing this period (eq. 44 law).
        """
        cfg = self.config
        if frozen is not None and self._integral is not None:
            signal = np.where(frozen, 0.0, signal)
        if self._integral is None:
            # W + dt Gamma (a h - sigma_w W), in place on temporaries
            w = cfg.leakage * self.weights
            np.subtract(signal[..., None] * h, w, out=w)
            w *= self.dt * cfg.gain
            w += self.weights
            if frozen is not None:
                w = np.where(frozen[..., None], self.weights, w)
        else:
            w = cfg.gain * self._integral.update(signal[..., None] * h)
        sq = _add_reduce(w * w, -1)
        # projection onto the ball ||W_i|| <= W_max. sqrt(sq) > W_max exactly when
        # sq > fl(W_max^2) (sqrt is monotone and correctly rounded), a row inside the ball is
        # multiplied by exactly 1, and fmax ignores NaN: a diverged vessel's NaN row neither
        # triggers nor blocks the others' projection.
        if _fmax_reduce(sq, axis=None) > self._weight_max_sq:
            norms = np.sqrt(sq)
            w = w * np.minimum(1.0, cfg.weight_max / np.maximum(norms, 1e-300))[..., None]
        self.weights = w


_add_reduce = np.add.reduce
_fmax_reduce = np.fmax.reduce
