"""A fifth law for the registry test: PD on the tracking error, in one module.

``a = -kp e - kd e_dot`` per world axis (the base class adds the reference acceleration and
maps to the body wrench), ``s = e_dot + kp/kd e``; no memory. Registered by one line:
``LAWS["toy_pd"] = Law(ToyPd, {"toy_pd": ToyPdGains})``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from usv_control.control.controllers.base import TrackingController
from usv_control.params import param


@dataclass(frozen=True)
class ToyPdGains:
    """Gains of the toy PD law."""

    kp: float = param(1.0, "proportional gain [1/s^2]", 0.0, 100.0, open_low=True)
    kd: float = param(2.0, "derivative gain [1/s]", 0.0, 100.0, open_low=True)


class ToyPd(TrackingController):
    """PD tracking on the world-frame error (a test law)."""

    name = "toy_pd"

    @classmethod
    def from_config(cls, config: Any, dt: float, model: Any, batch: int | None,
                    exact: bool) -> ToyPd:
        return cls(dt, config.toy_pd, config.common, model, config.rbf, batch=batch,
                   exact=exact)

    def __init__(self, dt: float, gains: ToyPdGains, common: Any, model: Any, rbf: Any,
                 batch: int | None = None, exact: bool = True) -> None:
        self.gains = gains
        super().__init__(dt, common, model, rbf, batch=batch, exact=exact)

    def _reset(self) -> None:
        pass

    def _virtual_control(self, e: np.ndarray, e_dot: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        g = self.gains
        s = e_dot + (g.kp / g.kd) * e
        return -g.kp * e - g.kd * e_dot, s, s
