"""Seeded sensor model: pose (and body velocity) measurements of the true state, late and noisy.

:class:`Sensor` is fed the true state at every integration step (``sample(t, eta, nu)``) and
returns the measurements that have become available at or before ``t``. It models what a motion
capture system, an RTK-GNSS/INS or a wheel-less odometry source gives a controller:

* **rate** ``rate_hz`` (1-1000 Hz) on its own clock, independent of the integration step: sample
  ``k`` is taken at ``t_k = k / rate_hz`` exactly; the true state at ``t_k`` is interpolated
  linearly between the two integration steps around it (heading along the shorter arc);
* **noise**: independent zero-mean Gaussian noise on x, y (``position_sigma_m``), heading
  (``heading_sigma_rad``), surge and sway (``velocity_sigma_mps``) and yaw rate
  (``yaw_rate_sigma_radps``); the measured heading is wrapped to ``(-pi, pi]`` as a real sensor
  reports it;
* **latency**: sample ``k`` is stamped with ``t_k`` (the true sample time) and becomes available
  at ``a_k = t_k + latency_s + jitter_s * U_k`` with ``U_k`` uniform on ``[0, 1)``. Unless
  ``allow_reorder`` is set, ``a_k = max(a_k, a_{k-1})``: a sample never overtakes an earlier one
  (a FIFO link: a late sample holds the next ones back), so measurements are delivered in stamp
  order. With ``allow_reorder`` they are delivered in order of availability;
* **dropouts**: lost samples come in bursts of ``L = max(1, round(dropout_burst_s * rate_hz))``
  consecutive samples; a burst starts at a sample outside a burst with probability
  ``p = f / (L (1 - f) + f)``, which makes the long-run fraction of lost samples
  ``f = dropout_probability`` whatever ``L`` is. Bursts may follow each other directly, so an
  outage lasts a multiple of ``L`` samples;
* **mode**: ``odometry`` (pose and body velocity, like ``nav_msgs/Odometry``) or ``pose`` (pose
  only, like ``geometry_msgs/PoseWithCovarianceStamped`` from a motion-capture or GNSS/INS
  driver).

Random numbers: ``seed`` feeds three independent streams (noise, jitter, dropouts), and every
sample draws its noise, jitter and dropout numbers whether it is lost or not. So the noise on
sample ``k`` is the same with and without dropouts or jitter, in both modes: a one-factor-at-a-time
study compares runs with common random numbers.

Frames and units: ``eta = [x north m, y east m, psi rad]`` (world NED, psi clockwise from north),
``nu = [u m/s, v m/s, r rad/s]`` (body FRD), as in :mod:`usv_sim.cybership2`. The covariance the
model applies is exposed (:attr:`Sensor.pose_covariance`, :attr:`Sensor.twist_covariance`) and
carried by every measurement, so a driver or node fills message covariances honestly. Pure
numpy.
"""

from __future__ import annotations

import dataclasses
import enum
import heapq
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from usv_sim.kinematics import wrap_angle

__all__ = [
    "SENSOR_PRESETS",
    "Measurement",
    "Sensor",
    "SensorMode",
    "SensorParams",
    "sensor_preset",
]

#: Two times closer than this are the same instant [s] (float sums of steps and periods).
TIME_EPS = 1e-9


class SensorMode(enum.Enum):
    """What the sensor reports."""

    ODOMETRY = "odometry"  # pose and body velocity (nav_msgs/Odometry)
    POSE = "pose"          # pose only (geometry_msgs/PoseWithCovarianceStamped)


def _param(default: Any, description: str, low: float | None = None,
           high: float | None = None) -> Any:
    """Declare a field with description and inclusive range.

    The metadata has the layout of ``usv_control.params.param`` (``description``, ``low``,
    ``high``, ``open_low``), so ``usv_control.params.specs_of``/``build`` declare and validate
    these fields for the nodes and scenario files; ``usv_sim`` itself imports nothing from
    ``usv_control``.
    """
    meta = {"description": description, "low": low, "high": high, "open_low": False}
    return dataclasses.field(default=default, metadata=meta)


@dataclass(frozen=True)
class SensorParams:
    """Sensor model parameters (all checked on construction, one-line ``ValueError``).

    Attributes:
        rate_hz: Output rate [Hz], independent of the integration step.
        mode: ``odometry`` (pose and body velocity) or ``pose`` (pose only).
        position_sigma_m: Standard deviation of the noise on x and on y [m].
        heading_sigma_rad: Standard deviation of the heading noise [rad].
        velocity_sigma_mps: Standard deviation of the noise on surge and on sway [m/s].
        yaw_rate_sigma_radps: Standard deviation of the yaw-rate noise [rad/s].
        latency_s: Constant delay from sample time to availability [s].
        jitter_s: Extra delay, uniform on ``[0, jitter_s)`` per sample [s].
        allow_reorder: Let a sample with less jitter overtake an earlier one.
        dropout_probability: Long-run fraction of samples lost.
        dropout_burst_s: Duration of one outage [s] (at least one sample).
        seed: Seed of the noise, jitter and dropout streams.
    """

    rate_hz: float = _param(50.0, "output rate [Hz], independent of the integration step",
                            1.0, 1000.0)
    mode: SensorMode = _param(SensorMode.ODOMETRY,
                              "odometry (pose and body velocity) or pose (pose only)")
    position_sigma_m: float = _param(0.0, "noise standard deviation on x and on y [m]",
                                     0.0, 10.0)
    heading_sigma_rad: float = _param(0.0, "heading noise standard deviation [rad]", 0.0,
                                      math.pi)
    velocity_sigma_mps: float = _param(0.0, "noise standard deviation on surge and sway [m/s]",
                                       0.0, 10.0)
    yaw_rate_sigma_radps: float = _param(0.0, "yaw-rate noise standard deviation [rad/s]",
                                         0.0, 10.0)
    latency_s: float = _param(0.0, "constant delay from sample time to availability [s]",
                              0.0, 5.0)
    jitter_s: float = _param(0.0, "extra delay, uniform on [0, jitter_s) per sample [s]",
                             0.0, 5.0)
    allow_reorder: bool = _param(False, "let a sample with less jitter overtake an earlier one")
    dropout_probability: float = _param(0.0, "long-run fraction of samples lost", 0.0, 0.99)
    dropout_burst_s: float = _param(0.0, "duration of one outage [s] (at least one sample)",
                                    0.0, 60.0)
    seed: int = _param(0, "seed of the noise, jitter and dropout streams", 0, 2**31 - 1)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            kind = type(f.default)
            bad = f"sensor {f.name}: invalid value {value!r}; expected "
            if issubclass(kind, enum.Enum):
                try:
                    object.__setattr__(self, f.name, kind(value))
                except ValueError:
                    raise ValueError(bad + "one of " + ", ".join(
                        str(m.value) for m in kind)) from None
                continue
            if kind is bool:
                if not isinstance(value, bool):
                    raise ValueError(bad + "true or false")
                continue
            lo, hi = f.metadata["low"], f.metadata["high"]
            if kind is int:
                if isinstance(value, bool) or not isinstance(value, int) \
                        or not lo <= value <= hi:
                    raise ValueError(bad + f"an integer in [{lo}, {hi}]")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or not lo <= value <= hi:
                raise ValueError(bad + f"a finite number in [{lo:g}, {hi:g}]")
            object.__setattr__(self, f.name, float(value))

    @property
    def burst_samples(self) -> int:
        """Samples lost per outage, ``max(1, round(dropout_burst_s * rate_hz))``."""
        return max(1, round(self.dropout_burst_s * self.rate_hz))

    @property
    def burst_start_probability(self) -> float:
        """Probability that a sample outside an outage starts one (see the module text)."""
        f, n = self.dropout_probability, self.burst_samples
        return f / (n * (1.0 - f) + f)


#: Presets (docs/sensing.md): ``ideal`` is the exact 1 kHz state the controllers had so far;
#: ``lab_mocap`` a motion-capture system in a basin; ``rtk_gnss`` an RTK-GNSS receiver with a
#: dual-antenna or compass heading outdoors.
SENSOR_PRESETS: dict[str, SensorParams] = {
    "ideal": SensorParams(rate_hz=1000.0, mode=SensorMode.ODOMETRY),
    "lab_mocap": SensorParams(rate_hz=50.0, mode=SensorMode.POSE, position_sigma_m=0.001,
                              heading_sigma_rad=math.radians(0.1), latency_s=0.010,
                              jitter_s=0.002),
    "rtk_gnss": SensorParams(rate_hz=10.0, mode=SensorMode.POSE, position_sigma_m=0.02,
                             heading_sigma_rad=math.radians(0.5), latency_s=0.050,
                             jitter_s=0.010),
}


def sensor_preset(name: str, **overrides: Any) -> SensorParams:
    """Return the preset ``name`` of :data:`SENSOR_PRESETS`, with fields replaced.

    Raises:
        ValueError: Unknown preset (the message lists the valid names) or a bad override.
    """
    try:
        base = SENSOR_PRESETS[name]
    except (KeyError, TypeError):
        valid = ", ".join(repr(k) for k in SENSOR_PRESETS)
        raise ValueError(f"unknown sensor preset {name!r}; valid: {valid}") from None
    return dataclasses.replace(base, **overrides)


@dataclass(frozen=True)
class Measurement:
    """One sensor sample.

    Attributes:
        seq: Sample index ``k`` (``stamp = k / rate_hz``); lost samples leave gaps.
        stamp: True sample time [s]; the state it measures is the true state at ``stamp``.
        available_s: Time from which the measurement is available [s] (``>= stamp``).
        pose: ``[x m, y m, psi rad]``, world NED, psi wrapped to ``(-pi, pi]``.
        pose_covariance: (3, 3) covariance of ``pose`` [m^2, m^2 rad, rad^2].
        twist: ``[u m/s, v m/s, r rad/s]`` (body FRD), or ``None`` in pose mode.
        twist_covariance: (3, 3) covariance of ``twist``, or ``None`` in pose mode.
    """

    seq: int
    stamp: float
    available_s: float
    pose: np.ndarray
    pose_covariance: np.ndarray
    twist: np.ndarray | None = None
    twist_covariance: np.ndarray | None = None


def _floats(a: Any, what: str) -> list[float]:
    out = a.tolist() if type(a) is np.ndarray else [float(x) for x in a]
    if len(out) != 3:
        raise ValueError(f"{what} must have 3 components, got {len(out)}")
    return out


class Sensor:
    """Seeded pose/odometry sensor fed the true state at each integration step.

    Args:
        params: Sensor parameters; defaults to ``SensorParams()``.

    Attributes:
        params: The parameters in use.
        samples: Samples taken so far (lost ones included).
        dropped: Samples lost.
        delivered: Measurements returned by :meth:`sample`.
    """

    def __init__(self, params: SensorParams | None = None) -> None:
        self.params = p = params if params is not None else SensorParams()
        self._period = 1.0 / p.rate_hz
        self._odometry = p.mode is SensorMode.ODOMETRY
        self._sig = (p.position_sigma_m, p.position_sigma_m, p.heading_sigma_rad,
                     p.velocity_sigma_mps, p.velocity_sigma_mps, p.yaw_rate_sigma_radps)
        var = [s * s for s in self._sig]
        self._pose_cov = np.diag(var[:3])
        self._twist_cov = np.diag(var[3:])
        self._pose_cov.setflags(write=False)
        self._twist_cov.setflags(write=False)
        self._burst = p.burst_samples
        self._p_start = p.burst_start_probability
        self.reset()

    # ------------------------------------------------------------------ properties
    @property
    def pose_covariance(self) -> np.ndarray:
        """Covariance (3, 3) applied to ``[x, y, psi]`` [m^2, m^2, rad^2], read-only."""
        return self._pose_cov

    @property
    def twist_covariance(self) -> np.ndarray:
        """Covariance (3, 3) applied to ``[u, v, r]`` [(m/s)^2, (m/s)^2, (rad/s)^2], read-only.

        Reported also in pose mode (where no twist is measured) for completeness.
        """
        return self._twist_cov

    @property
    def period_s(self) -> float:
        """Sample period ``1 / rate_hz`` [s]."""
        return self._period

    @property
    def pending(self) -> int:
        """Samples taken and not yet available."""
        return len(self._queue)

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the state and restart the random streams from the seed."""
        noise, jitter, drop = np.random.SeedSequence(self.params.seed).spawn(3)
        self._rng_noise = np.random.default_rng(noise)
        self._rng_jitter = np.random.default_rng(jitter)
        self._rng_drop = np.random.default_rng(drop)
        self._prev: tuple[float, list[float], list[float]] | None = None
        self._next_k: int | None = None
        self._burst_left = 0
        self._last_available = -math.inf
        self._queue: list[tuple[float, int, Measurement]] = []
        self.samples = 0
        self.dropped = 0
        self.delivered = 0

    def sample(self, t: float, eta: Any, nu: Any) -> list[Measurement]:
        """Feed the true state at ``t`` and collect the measurements available by then.

        Call it at every integration step with increasing ``t``. Samples due in
        ``(t_previous, t]`` are taken from the state interpolated between the two calls (the
        first call only takes a sample due exactly at ``t``).

        Args:
            t: Time of the state [s].
            eta: True pose ``[x m, y m, psi rad]`` (NED) at ``t``.
            nu: True body velocity ``[u m/s, v m/s, r rad/s]`` (FRD) at ``t``.

        Returns:
            The measurements with ``available_s <= t``, in order of availability (stamp order
            unless ``allow_reorder``); each is returned once.

        Raises:
            ValueError: Non-finite or decreasing ``t``, or a state of the wrong length.
        """
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"sensor time must be finite, got {t!r}")
        prev = self._prev
        if prev is not None and t < prev[0]:
            raise ValueError(f"sensor time went backwards: {t} s after {prev[0]} s")
        rate = self.params.rate_hz
        if self._next_k is None:
            self._next_k = math.ceil((t - TIME_EPS) * rate)
        cur_eta, cur_nu = _floats(eta, "eta"), _floats(nu, "nu")
        horizon = t + TIME_EPS
        queue = self._queue
        if self._next_k / rate > horizon and (not queue or queue[0][0] > horizon):
            self._prev = (t, cur_eta, cur_nu)  # nothing due
            return []
        while self._next_k / rate <= horizon:
            k = self._next_k
            self._next_k = k + 1
            self._take(k, k / rate, t, cur_eta, cur_nu, prev)
        self._prev = (t, cur_eta, cur_nu)
        out = []
        while queue and queue[0][0] <= horizon:
            out.append(heapq.heappop(queue)[2])
        self.delivered += len(out)
        return out

    def _take(self, k: int, tk: float, t: float, eta: list[float], nu: list[float],
              prev: tuple[float, list[float], list[float]] | None) -> None:
        """Take sample ``k`` at ``tk`` (interpolated between ``prev`` and ``(t, eta, nu)``)."""
        if prev is None or t - prev[0] <= TIME_EPS or tk >= t - TIME_EPS:
            x, y, psi = eta
            u, v, r = nu
        else:
            t0, e0, n0 = prev
            w = (tk - t0) / (t - t0)
            w = 0.0 if w < 0.0 else w
            x = e0[0] + w * (eta[0] - e0[0])
            y = e0[1] + w * (eta[1] - e0[1])
            psi = e0[2] + w * wrap_angle(float(eta[2] - e0[2]))
            u = n0[0] + w * (nu[0] - n0[0])
            v = n0[1] + w * (nu[1] - n0[1])
            r = n0[2] + w * (nu[2] - n0[2])
        p = self.params
        noise = self._rng_noise.standard_normal(6).tolist()
        jitter = self._rng_jitter.random()
        lost_draw = self._rng_drop.random()
        self.samples += 1
        if self._burst_left > 0:
            self._burst_left -= 1
            self.dropped += 1
            return
        if lost_draw < self._p_start:
            self._burst_left = self._burst - 1
            self.dropped += 1
            return
        s = self._sig
        available = tk + p.latency_s + p.jitter_s * jitter
        if not p.allow_reorder and available < self._last_available:
            available = self._last_available
        self._last_available = max(self._last_available, available)
        pose = np.array([x + s[0] * noise[0], y + s[1] * noise[1],
                         wrap_angle(float(psi + s[2] * noise[2]))])
        if self._odometry:
            twist = np.array([u + s[3] * noise[3], v + s[4] * noise[4], r + s[5] * noise[5]])
            m = Measurement(k, tk, available, pose, self._pose_cov, twist, self._twist_cov)
        else:
            m = Measurement(k, tk, available, pose, self._pose_cov)
        heapq.heappush(self._queue, (available, k, m))
