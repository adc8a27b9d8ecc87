"""Time series of one closed-loop run: the common input of metrics, plots and reports.

Every array is time-major with one row per control step ``k`` (time ``t[k]``). Frames are
Fossen's: world NED (``x`` north, ``y`` east, ``psi`` clockwise from north) and body FRD.
Offline runs fill it directly; bag analysis fills it from recorded messages.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

__all__ = ["SERIES", "RunLog", "RunLogBuffer"]

SERIES = ("eta", "nu", "x_r", "x_r_dot", "x_r_ddot", "tau", "error", "surface", "f_hat",
           "f_u", "delta")


@dataclass
class RunLog:
    """Logged signals of one run.

    Attributes:
        name: Label of the run (controller name or bag name).
        t: Time since the start of the run [s], shape (N,).
        eta: Measured pose ``[x, y, psi]`` (NED) [m, m, rad], shape (N, 3).
        nu: Measured body velocity ``[u, v, r]`` (FRD) [m/s, m/s, rad/s], shape (N, 3).
        x_r: Reference pose (NED, heading unwrapped) [m, m, rad], shape (N, 3).
        x_r_dot: Reference world rate [m/s, m/s, rad/s], shape (N, 3).
        x_r_ddot: Reference world acceleration [m/s^2, m/s^2, rad/s^2], shape (N, 3).
        tau: Commanded body force/moment held over ``[t_k, t_k+1)`` [N, N, N m], shape (N, 3).
        error: Tracking error ``eta - x_r`` with the heading wrapped [m, m, rad], shape (N, 3).
        surface: Sliding variable ``s`` of the controller, shape (N, 3) (NaN when unknown).
        f_hat: Controller's estimate of the lumped uncertainty (world) [m/s^2, m/s^2, rad/s^2],
            shape (N, 3) (NaN when the controller has no estimator).
        f_u: True lumped uncertainty from the simulator, same units (NaN when unknown, e.g.
            on a real vessel).
        delta: True body-frame disturbance [N, N, N m], shape (N, 3) (NaN when unknown).
        meta: Free-form description (controller, step, scenario, ...), JSON-serialisable.
    """

    name: str
    t: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    x_r: np.ndarray
    x_r_dot: np.ndarray
    x_r_ddot: np.ndarray
    tau: np.ndarray
    error: np.ndarray
    surface: np.ndarray
    f_hat: np.ndarray
    f_u: np.ndarray
    delta: np.ndarray
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float)
        n = self.t.shape[0]
        for key in SERIES:
            value = np.asarray(getattr(self, key), dtype=float)
            if value.shape != (n, 3):
                raise ValueError(f"RunLog.{key} must have shape ({n}, 3), got {value.shape}")
            setattr(self, key, value)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def has_estimate(self) -> bool:
        """True when the controller logged an uncertainty estimate."""
        return bool(np.isfinite(self.f_hat).any())

    @property
    def has_ground_truth(self) -> bool:
        """True when the true lumped uncertainty is known (simulated runs)."""
        return bool(np.isfinite(self.f_u).any())

    def save(self, path: str | Path) -> None:
        """Write the log to a compressed ``.npz`` file."""
        arrays = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in
                  ("name", "meta")}
        np.savez_compressed(path, name=np.array(self.name), meta=np.array(repr(self.meta)),
                            **arrays)


class RunLogBuffer:
    """Preallocated recorder that fills a :class:`RunLog` row by row (no per-step growth)."""

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self._t = np.empty(capacity)
        self._series = {key: np.full((capacity, 3), np.nan) for key in SERIES}
        self._n = 0

    def append(self, t: float, **rows: np.ndarray) -> None:
        """Store row ``k`` at time ``t``; series not given stay NaN."""
        k = self._n
        if k >= self._t.shape[0]:
            raise IndexError("RunLogBuffer is full")
        self._t[k] = t
        for key, value in rows.items():
            self._series[key][k] = value
        self._n = k + 1

    def to_log(self, name: str, meta: dict | None = None) -> RunLog:
        """Return the rows recorded so far as a :class:`RunLog`."""
        n = self._n
        return RunLog(name=name, t=self._t[:n].copy(), meta=dict(meta or {}),
                      **{key: value[:n].copy() for key, value in self._series.items()})
