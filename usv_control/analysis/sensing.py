"""Offline closed loop through a sensor model and (optionally) the state observer.

:func:`simulate_sensed` is the ``usv_simulator`` (sensor on) -> ``usv_observer`` ->
``usv_controller`` chain without DDS, in simulated time:

* the hull is integrated one RK4 step at a time and the :class:`usv_sim.sensors.Sensor` is fed
  the true state after every step, so its rate, latency, jitter and dropouts act on their own
  clock, independent of the control period;
* at every control step ``t_k = k T`` the measurements that have become available by ``t_k``
  are handed over. With the observer they are fused by their stamps (late samples are
  compensated) and the controller gets the estimate predicted to ``t_k``; without it the
  controller gets the newest raw measurement (pose and the sensor's own body velocity: the
  sensor must then be in ``odometry`` mode), held until the next one;
* the controller is stepped only when it has a fresh state (the observer's newest fused
  measurement, or the held raw measurement, is at most ``timeout_s`` old: the observer node's
  ``measurement_timeout_s`` and the controller node's input timeout); otherwise it commands
  zero thrust, as the nodes do. The commanded wrench goes to the observer (its model input,
  ``wrench_input: cmd_wrench``) and to the hull (zero-order hold over the period).

Without a sensor the controller sees the exact state at ``t_k``: the paper's loop, bit for bit
the same numbers as :func:`usv_control.analysis.batch.simulate_batch` with one vessel.

The returned :class:`usv_control.analysis.runlog.RunLog` holds the **true** pose and velocity
(its ``error`` is the true tracking error), so settling time and RMSE score the vessel, not
the estimate; what the controller saw is in :attr:`SensedRun.seen_eta` / ``seen_nu``. Frames
world NED and body FRD; SI units.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from usv_control.analysis.batch import StepProgress
from usv_control.analysis.runlog import RunLog, RunLogBuffer
from usv_control.control.controllers import ControllerConfig, make_controller
from usv_control.control.trajectories import Reference
from usv_control.estimation import EkfObserver, ObserverParams
from usv_sim.kinematics import wrap_angle
from usv_sim.parameters import CyberShip2Params, parameter_set
from usv_sim.sensors import Sensor, SensorMode, SensorParams
from usv_sim.simulation import VesselSimulation

__all__ = ["SensedRun", "seen_state_error", "simulate_sensed"]


@dataclass
class SensedRun:
    """One sensed closed-loop run.

    Attributes:
        log: True state, reference, command, controller surface and estimate, per control step.
        seen_eta: Pose the controller was given at each step (NaN while it had none) (K, 3).
        seen_nu: Body velocity the controller was given (K, 3).
        stepped: The controller was stepped (it had a fresh state) (K,).
        info: ``diverged_at_s``, ``wall_time_s``, ``first_state_s`` (first step with a state),
            sensor counts (``samples``, ``dropped``, ``delivered``), the observer's counts
            (``accepted``, ``rejected``, ``outliers``, ``reinitialisations``,
            ``lost_restarts``) and ``stale_steps``.
    """

    log: RunLog
    seen_eta: np.ndarray
    seen_nu: np.ndarray
    stepped: np.ndarray
    info: dict = field(default_factory=dict)


def simulate_sensed(controller: ControllerConfig, plant: CyberShip2Params, step_s: float,
                    disturbance_scale: float, eta0, nu0, reference: Reference,
                    duration_s: float, control_period_s: float,
                    sensor: SensorParams | None = None, observer: ObserverParams | None = None,
                    observer_model: CyberShip2Params | None = None, timeout_s: float = 0.5,
                    name: str = "", progress: Callable[[str], None] | None = None,
                    stop_when: Callable[[float, np.ndarray], bool] | None = None
                    ) -> SensedRun:
    """Run one closed loop of ``controller`` on what ``sensor`` (and the observer) deliver.

    Args:
        controller: The law, built for ``control_period_s``.
        plant: Parameters of the simulated hull.
        step_s: RK4 step of the hull [s]; ``control_period_s`` is a multiple of it.
        disturbance_scale: Factor on the eq. 48 disturbance.
        eta0: Initial pose [m, m, rad] (NED).
        nu0: Initial body velocity [m/s, m/s, rad/s] (FRD).
        reference: Reference (world NED).
        duration_s: Simulated time [s].
        control_period_s: Control period [s].
        sensor: The sensor model; ``None``: the exact state at every control step.
        observer: Filter tuning; ``None``: no observer (the raw measurements are used, so the
            sensor must be in ``odometry`` mode).
        observer_model: Nominal vessel of the observer (default: the controller's nominal).
        timeout_s: A state older than this [s] is stale: zero thrust, the law is not stepped.
        name: Run name (log and progress lines).
        progress: Called with a one-line status every 10 % (None: silent).
        stop_when: Called after each control step with its time and the true tracking error
            (heading wrapped); ``True`` ends the run there (None: runs ``duration_s``).

    Raises:
        ValueError: A pose-only sensor without an observer, or a period that is not a
            multiple of the step.
    """
    if sensor is not None and observer is None and sensor.mode is not SensorMode.ODOMETRY:
        raise ValueError("without an observer the sensor must measure odometry (pose and "
                         "body velocity): set its mode to odometry")
    substeps = round(control_period_s / step_s)
    if substeps < 1 or not math.isclose(substeps * step_s, control_period_s, rel_tol=1e-9):
        raise ValueError(f"control period {control_period_s} s is not a multiple of the step "
                         f"{step_s} s")
    hull = VesselSimulation(plant, step_s, disturbance_scale, np.asarray(eta0, float),
                            np.asarray(nu0, float))
    law = make_controller(controller, control_period_s)
    meter = Sensor(sensor) if sensor is not None else None
    ekf = None
    if meter is not None and observer is not None:
        ekf = EkfObserver(observer, observer_model or parameter_set(controller.nominal_model))
    steps = int(round(duration_s / control_period_s))
    times = np.arange(steps + 1) * control_period_s
    refs = reference.sample_many(times)
    buffer = RunLogBuffer(steps + 1)
    seen_eta = np.full((steps + 1, 3), np.nan)
    seen_nu = np.full((steps + 1, 3), np.nan)
    stepped = np.zeros(steps + 1, dtype=bool)
    zero = np.zeros(3)
    nan3 = np.full(3, np.nan)
    pending = meter.sample(0.0, hull.eta, hull.nu) if meter is not None else []
    held = None  # newest raw measurement (no observer)
    first_state = None
    stale = 0
    diverged = None
    status = StepProgress(progress, steps, name)
    k = 0
    for k in range(steps + 1):
        t = float(times[k])
        x_r, x_r_dot, x_r_ddot = refs[0][k], refs[1][k], refs[2][k]
        # what the controller is given now
        if meter is None:
            eta_c, nu_c, age = hull.eta, hull.nu, 0.0
        elif ekf is not None:
            for m in pending:
                ekf.add_measurement(m, now=t)
            est = ekf.estimate(t) if ekf.initialized else None
            if est is None:
                eta_c = nu_c = None
                age = math.inf
            else:
                eta_c, nu_c, age = est.eta, est.nu, ekf.time_since_valid(t)
        else:
            if pending:
                held = pending[-1]
            if held is None:
                eta_c = nu_c = None
                age = math.inf
            else:
                eta_c, nu_c, age = held.pose, held.twist, t - held.stamp
        pending = []
        fresh = eta_c is not None and age <= timeout_s
        if fresh:
            try:
                tau = law.step(t, eta_c, nu_c, x_r, x_r_dot, x_r_ddot)
            except ArithmeticError:
                diverged = t
                break
            state = law.state
            stepped[k] = True
            seen_eta[k], seen_nu[k] = eta_c, nu_c
            if first_state is None:
                first_state = t
            surface, f_hat = state.surface, state.f_hat
        else:
            tau, surface, f_hat = zero, nan3, nan3
            if first_state is not None:
                stale += 1
        eta, nu = hull.eta, hull.nu
        error = eta - x_r
        error[2] = wrap_angle(float(error[2]))
        buffer.append(t, eta=eta, nu=nu, x_r=x_r, x_r_dot=x_r_dot, x_r_ddot=x_r_ddot, tau=tau,
                      error=error, surface=surface, f_hat=f_hat,
                      f_u=hull.lumped_uncertainty(), delta=hull.current_disturbance())
        if not np.isfinite(tau).all():
            diverged = t
            break
        if k == steps or (stop_when is not None and stop_when(t, error)):
            break
        if ekf is not None:
            ekf.add_wrench(t, tau, now=t)
        hull.set_command(tau)
        if meter is None:
            hull.advance(control_period_s)
        else:
            for _ in range(substeps):
                hull.advance(step_s)
                pending += meter.sample(hull.t, hull.eta, hull.nu)
        if not (hull.healthy and np.isfinite(hull.eta).all()):
            diverged = t
            break
        status(k, t)
    wall = status.elapsed()
    info = {"diverged_at_s": diverged, "wall_time_s": wall, "first_state_s": first_state,
            "stale_steps": stale}
    if meter is not None:
        info.update({"samples": meter.samples, "dropped": meter.dropped,
                     "delivered": meter.delivered})
    if ekf is not None:
        info.update({"accepted": ekf.accepted, "rejected": sum(ekf.rejected.values()),
                     "outliers": ekf.rejected["outlier"],
                     "reinitialisations": ekf.reinitialisations,
                     "lost_restarts": ekf.lost_restarts})
    log = buffer.to_log(name, {"controller": law.name, "control_period_s": control_period_s,
                               "wall_time_s": wall, "diverged_at_s": diverged})
    n = len(log)
    return SensedRun(log, seen_eta[:n], seen_nu[:n], stepped[:n], info)


def seen_state_error(run: SensedRun, mask: np.ndarray | None = None) -> dict[str, float | None]:
    """RMS error of the state the controller was given against the truth.

    Args:
        run: The run.
        mask: Control steps to use (default all); steps without a state are skipped.

    Returns:
        ``position_m`` (RMS of the planar error norm), ``heading_rad``, ``velocity_mps`` (RMS of
        the ``(u, v)`` error norm) and ``yaw_rate_radps``; None where no step qualifies.
    """
    use = run.stepped.copy()
    if mask is not None:
        use &= np.asarray(mask, dtype=bool)
    if not use.any():
        return dict.fromkeys(("position_m", "heading_rad", "velocity_mps", "yaw_rate_radps"))
    d_eta = run.seen_eta[use] - run.log.eta[use]
    d_psi = wrap_angle(d_eta[:, 2])
    d_nu = run.seen_nu[use] - run.log.nu[use]

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.square(x))))

    return {"position_m": rms(np.hypot(d_eta[:, 0], d_eta[:, 1])), "heading_rad": rms(d_psi),
            "velocity_mps": rms(np.hypot(d_nu[:, 0], d_nu[:, 1])),
            "yaw_rate_radps": rms(d_nu[:, 2])}
