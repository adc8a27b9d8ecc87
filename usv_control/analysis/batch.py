"""The closed-loop runner: one vessel or a batch of ``N`` vessels stepped together.

Every control period the reference is sampled, the controller maps the measurements to the
body commands and the plant is integrated under a zero-order hold of them and the eq. 48
disturbance; the same computation the ROS nodes perform, without DDS. The offline experiment
(``usv experiment``) is this runner with one vessel (vectors of shape ``(3,)``); a batch uses
``(N, 3)`` arrays through the same controller and plant code (docs/batch.md).

Robustness: a vessel whose command is non-finite, or whose state becomes non-finite or faster
than :data:`usv_sim.simulation.MAX_SPEED`, is marked diverged at the time of that control step
and frozen: its command is zero, its state is held at its last healthy value and nothing it
computes reaches another vessel (no operation of the controller or the plant mixes rows). The
others go on; the run stops early only when every vessel has diverged.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from usv_control.analysis.runlog import SERIES, RunLog
from usv_control.control.controllers import ControllerConfig, ControllerState, make_controller
from usv_control.control.controllers.base import TrackingController
from usv_control.control.trajectories import Reference
from usv_sim.cybership2 import CyberShip2
from usv_sim.parameters import CyberShip2Params
from usv_sim.simulation import VesselSimulation, healthy_rows

__all__ = ["BatchResult", "BatchStep", "LogRecorder", "Recorder", "RunComplete", "StepProgress",
           "run_batch",
           "simulate_batch"]

Progress = Callable[[str], None]


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


class RunComplete(Exception):
    """Raised by a recorder to end a run after the current step (its records kept)."""


@dataclass(slots=True)
class BatchStep:
    """What a recorder sees at control step ``k`` (before the plant advances).

    Vectors are ``(3,)`` for one vessel and ``(N, 3)`` for a batch (the reference is ``(3,)``,
    shared); world NED / body FRD as everywhere.

    Attributes:
        k: Control step index.
        t: Time [s].
        eta: Measured pose [m, m, rad].
        nu: Measured body velocity [m/s, m/s, rad/s].
        x_r: Reference pose; ``x_r_dot``, ``x_r_ddot`` its rate and acceleration.
        tau: The controller's command [N, N, N m] (NaN where it failed).
        state: The controller's diagnostics of this step.
        delta: Body disturbance now [N, N, N m], ``(3,)``.
        active: Vessels not yet diverged, bool of the batch shape (0-d for one vessel);
            valid during the call (the runner updates it in place).
        plant: The simulated plant (for :meth:`f_u`).
        truth: The true ``(eta, nu)`` where ``eta``, ``nu`` are what the controller was
            given (as a message carried them), else None.
    """

    k: int
    t: float
    eta: np.ndarray
    nu: np.ndarray
    x_r: np.ndarray
    x_r_dot: np.ndarray
    x_r_ddot: np.ndarray
    tau: np.ndarray
    state: ControllerState
    delta: np.ndarray
    active: np.ndarray
    plant: CyberShip2
    truth: tuple[np.ndarray, np.ndarray] | None = None

    def f_u(self) -> np.ndarray:
        """True lumped uncertainty [m/s^2, m/s^2, rad/s^2] (world), computed on demand.

        Of the true state: :attr:`truth` where given, else ``eta`` and ``nu``.
        """
        eta, nu = self.truth if self.truth is not None else (self.eta, self.nu)
        return self.plant.lumped_uncertainty(eta, nu, self.delta)


Recorder = Callable[[BatchStep], None]


@dataclass
class BatchResult:
    """Outcome of :func:`run_batch`.

    Attributes:
        steps: Control steps taken (the last one is logged but not integrated).
        t_end: Time of the last control step [s].
        diverged_at_s: Per vessel, the time of the control step at which it diverged [s]
            (NaN: never), shape ``(N,)``; for one vessel a float or ``None``.
        eta: Final poses (diverged vessels: their last healthy pose).
        nu: Final body velocities.
        wall_time_s: Wall time of the loop [s].
        vessel_seconds_per_s: Simulated seconds times vessels, per wall second.
    """

    steps: int
    t_end: float
    diverged_at_s: np.ndarray | float | None
    eta: np.ndarray
    nu: np.ndarray
    wall_time_s: float
    vessel_seconds_per_s: float | None = None
    meta: dict = field(default_factory=dict)


class StepProgress:
    """A one-line status every 10 % of a run's control steps, and the run's wall clock.

    Args:
        progress: Where the lines go (None: silent; the wall clock still runs).
        steps: Control steps of the run.
        label: Name in the lines.
    """

    def __init__(self, progress: Progress | None, steps: int, label: str) -> None:
        self.progress, self.steps, self.label = progress, steps, label
        self.start = time.perf_counter()
        self._next = 0.1

    def elapsed(self) -> float:
        """Wall time since the start [s]."""
        return time.perf_counter() - self.start

    def __call__(self, k: int, t: float, extra: Callable[[], str] | None = None) -> None:
        """Report step ``k`` at simulated time ``t`` if it crosses the next 10 % mark."""
        if self.progress is None or k < self._next * self.steps:
            return
        rate = t / max(self.elapsed(), 1e-9)
        self.progress(f"  [{self.label}] {100 * k / self.steps:3.0f} %  t = {t:6.1f} s  "
                      f"({rate:5.1f}x real time{'' if extra is None else ', ' + extra()})")
        self._next += 0.1


def run_batch(controller: TrackingController, vessels: VesselSimulation, reference: Reference,
              duration_s: float, control_period_s: float,
              recorders: Sequence[Recorder] = (), progress: Progress | None = None,
              label: str = "") -> BatchResult:
    """Run the closed loop of ``controller`` and ``vessels`` for ``duration_s``.

    Args:
        controller: Built with ``batch=None`` for one vessel or ``batch=N``.
        vessels: The plant(s); ``eta`` of shape ``(3,)`` or ``(N, 3)`` matching
            ``controller.vector_shape``.
        reference: Reference shared by every vessel (world NED).
        duration_s: Simulated time [s].
        control_period_s: Control period [s]; an integer multiple of the simulator step.
        recorders: Called with a :class:`BatchStep` at every control step; one that raises
            :class:`RunComplete` ends the run after that step (its records kept).
        progress: Called with a one-line status every 10 % (None: silent).
        label: Name used in the progress lines.

    Returns:
        A :class:`BatchResult`; the recorders hold whatever they logged.
    """
    if vessels.eta.shape != controller.vector_shape:
        raise ValueError(f"vessels have shape {vessels.eta.shape}, the controller expects "
                         f"{controller.vector_shape}")
    single = controller.batch is None
    count = 1 if single else controller.batch
    steps = int(round(duration_s / control_period_s))
    times = np.arange(steps + 1) * control_period_s
    refs = reference.sample_many(times)  # the whole reference at once (vectorised)
    active = np.ones(vessels.eta.shape[:-1], dtype=bool)
    diverged_at = np.full(vessels.eta.shape[:-1], np.nan)
    frozen_eta = frozen_nu = None
    zero = np.zeros(vessels.eta.shape)
    meter = StepProgress(progress, steps, label)
    k = 0
    with np.errstate(**({} if single else {"all": "ignore"})):
        for k in range(steps + 1):
            t = k * control_period_s
            x_r, x_r_dot, x_r_ddot = refs[0][k], refs[1][k], refs[2][k]
            eta, nu = vessels.eta, vessels.nu
            try:
                tau = controller.step(t, eta, nu, x_r, x_r_dot, x_r_ddot)
                state = controller.state
            except ArithmeticError:  # e.g. a power of a huge (finite) error overflowed
                tau = np.full(eta.shape, np.nan)
                state = _nan_state(eta.shape)
            if frozen_eta is not None:  # vessels diverged earlier: zero command
                tau = np.where(active[..., None], tau, zero)
            if recorders:
                step = BatchStep(k, t, eta, nu, x_r, x_r_dot, x_r_ddot, tau, state,
                                 vessels.current_disturbance(), active, vessels.plant)
                try:
                    for record in recorders:
                        record(step)
                except RunComplete:
                    break
            if k == steps:
                break
            if single:  # one vessel: the same tests on floats, and the run ends with it
                if not _finite(tau):
                    diverged_at[()] = t
                    break
                vessels.set_command(tau)
                vessels.advance(control_period_s)
                if not (vessels.healthy and _finite(vessels.eta)):
                    diverged_at[()] = t
                    break
                meter(k, t)
                continue
            finite = np.isfinite(tau).all(axis=-1)
            if not finite.all():  # a non-finite command: diverged now, command zero
                active &= finite
                diverged_at[~finite & np.isnan(diverged_at)] = t
                tau = np.where(active[..., None], tau, zero)
                if frozen_eta is None:
                    frozen_eta, frozen_nu = eta.copy(), nu.copy()
            vessels.set_command(tau)
            vessels.advance(control_period_s)
            healthy = healthy_rows(vessels.nu) & np.isfinite(vessels.eta).all(axis=-1)
            if not healthy.all():
                failed = active & ~healthy
                if failed.any():
                    diverged_at[failed] = t
                    active &= ~failed
                    if frozen_eta is None:
                        frozen_eta, frozen_nu = eta.copy(), nu.copy()
                    else:
                        frozen_eta[failed] = eta[failed]
                        frozen_nu[failed] = nu[failed]
            if frozen_eta is not None:  # diverged vessels stay at their last state
                if not active.any():
                    break
                held = ~active[..., None]
                np.copyto(vessels.eta, frozen_eta, where=held)
                np.copyto(vessels.nu, frozen_nu, where=held)
            meter(k, t, lambda a=active: f"{count} vessels, "
                  f"{int(np.count_nonzero(~a))} diverged")
    wall = meter.elapsed()
    t_end = k * control_period_s
    if single:
        at = None if np.isnan(diverged_at) else float(diverged_at)
    else:
        at = diverged_at
    throughput = count * t_end / wall if wall > 0 and t_end > 0 else None
    return BatchResult(steps=k, t_end=t_end, diverged_at_s=at, eta=vessels.eta.copy(),
                       nu=vessels.nu.copy(), wall_time_s=wall, vessel_seconds_per_s=throughput,
                       meta={"controller": controller.name, "vessels": count})


def _finite(x: np.ndarray) -> bool:
    """All components of a (3,) vector finite (one vessel's fast test)."""
    return all(map(math.isfinite, x.tolist()))


def _nan_state(shape: tuple[int, ...]) -> ControllerState:
    nan = np.full(shape, np.nan)
    return ControllerState(error=nan, error_dot=nan, surface=nan, f_hat=nan, acceleration=nan,
                           tau_unsaturated=nan, saturated=np.zeros(shape, dtype=bool))


def simulate_batch(config: ControllerConfig, params: CyberShip2Params, step_s: float,
                   disturbance_scale: float, eta0: np.ndarray, nu0: np.ndarray,
                   reference: Reference, duration_s: float, control_period_s: float,
                   recorders: Sequence[Recorder] = (), progress: Progress | None = None,
                   label: str = "", exact: bool = True) -> BatchResult:
    """Build the controller and the plant(s) and :func:`run_batch` them.

    ``eta0`` of shape ``(3,)`` simulates one vessel (the offline experiment's path); ``(N, 3)``
    simulates ``N`` vessels from those starts (``nu0`` ``(3,)`` or ``(N, 3)``). ``exact``:
    see :func:`usv_control.control.controllers.make_controller`.
    """
    eta0 = np.asarray(eta0, dtype=float)
    batch = None if eta0.ndim == 1 else int(eta0.shape[0])
    vessels = VesselSimulation(params, step_s, disturbance_scale, eta0, nu0)
    controller = make_controller(config, control_period_s, batch=batch, exact=exact)
    return run_batch(controller, vessels, reference, duration_s, control_period_s, recorders,
                     progress, label)


class LogRecorder:
    """Records every series of :class:`usv_control.analysis.runlog.RunLog` at each step.

    Args:
        capacity: Number of control steps to hold (``steps + 1``).
        vector_shape: ``(3,)`` for one vessel or ``(N, 3)``; memory is
            ``capacity * 11 * N * 24`` bytes.
    """

    def __init__(self, capacity: int, vector_shape: tuple[int, ...] = (3,)) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self._t = np.empty(capacity)
        self._series = {key: np.full((capacity, *vector_shape), np.nan) for key in SERIES}
        self._n = 0

    def __call__(self, step: BatchStep) -> None:
        """Store control step ``step.k``."""
        k = self._n
        if k >= self._t.shape[0]:
            raise IndexError("LogRecorder is full")
        s = self._series
        st = step.state
        self._t[k] = step.t
        s["eta"][k] = step.eta
        s["nu"][k] = step.nu
        s["x_r"][k] = step.x_r
        s["x_r_dot"][k] = step.x_r_dot
        s["x_r_ddot"][k] = step.x_r_ddot
        s["tau"][k] = step.tau
        s["error"][k] = st.error
        s["surface"][k] = st.surface
        s["f_hat"][k] = st.f_hat
        s["f_u"][k] = step.f_u()
        s["delta"][k] = step.delta
        self._n = k + 1

    def log(self, name: str, meta: dict | None = None, vessel: int | None = None,
            diverged_at_s: float | None = None) -> RunLog:
        """The rows recorded so far as a :class:`RunLog`, of one vessel of a batch.

        Args:
            name: Run name.
            meta: Metadata.
            vessel: Row of the batch (``None`` for a single-vessel recording).
            diverged_at_s: Cut the log after the step at this time (a diverged vessel's log
                ends there, as a single run's does); ``None`` or NaN keeps every row.
        """
        n = self._n
        if diverged_at_s is not None and not np.isnan(diverged_at_s):
            n = min(n, int(np.searchsorted(self._t[:n], diverged_at_s, side="right")))

        def rows(a: np.ndarray) -> np.ndarray:
            return (a[:n] if vessel is None else a[:n, vessel]).copy()

        return RunLog(name=name, t=self._t[:n].copy(), meta=dict(meta or {}),
                      **{key: rows(value) for key, value in self._series.items()})
