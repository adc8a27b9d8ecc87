"""Benchmark of the state observer (usv_control/estimation); prints one JSON document on stdout.

The stream is the one the observer node sees in the lab: CyberShip II under a known wrench and
the paper's disturbance at 1 kHz, a 50 Hz pose-only motion-capture sensor (1 mm, 0.1 deg,
10 ms latency), the wrench stamped at every 1 ms control step. It is generated first and then
replayed into the observer with each call timed alone (``time.perf_counter_ns``, garbage
collector off):

* ``pose_update_us``: ``add_pose`` (validation, prediction from the previous posterior over one
  20 ms period, update, history bookkeeping): the observer update of the issue (target
  <= 50 us median);
* ``odometry_update_us``: the same with pose and twist (6-dimensional update);
* ``late_update_us``: a measurement 0.1 s late, which re-runs the four newer updates;
* ``estimate_us``: ``estimate(t)`` at each 1 ms step (the controller's input);
* ``wrench_us``: ``add_wrench`` at each 1 ms step;
* ``reference_workload_us``: a fixed workload measured in the same run, so results from
  machines or days of different speed compare: ten 9x9 ``F @ P @ F.T + Q`` with numpy and 200
  pure-Python multiply-adds (the two kinds of work an update is made of). ``*_vs_reference`` is
  the median over the reference median.

Run: ``.venv/bin/python bench/bench_observer.py [--quick]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from usv_control.estimation import EkfObserver  # noqa: E402
from usv_sim import CyberShip2, PaperDisturbance  # noqa: E402
from usv_sim.sensors import Sensor, SensorMode, sensor_preset  # noqa: E402

DT = 1e-3


def _stats(ns: list[int]) -> dict[str, float]:
    us = np.asarray(ns, dtype=float) * 1e-3
    return {"median": round(float(np.median(us)), 2),
            "p99": round(float(np.percentile(us, 99)), 2), "n": int(us.size)}


def _stream(duration_s: float, odometry: bool) -> list[tuple]:
    """Events ``(now, kind, payload)`` of one lab run; ``kind`` is ``w`` or ``m``."""
    preset = sensor_preset("lab_mocap", seed=1)
    if odometry:
        preset = dataclasses.replace(preset, mode=SensorMode.ODOMETRY, velocity_sigma_mps=0.01,
                                     yaw_rate_sigma_radps=0.01)
    plant, dist, sensor = CyberShip2(), PaperDisturbance(), Sensor(preset)
    eta, nu = np.array([0.0, 0.0, 3.0]), np.zeros(3)
    events = []
    for k in range(round(duration_s / DT) + 1):
        t = k * DT
        tau = (2.0 + 0.5 * math.sin(0.3 * t), 0.3, 0.5 * math.sin(0.5 * t))
        events.append((t, "w", tau))
        for m in sensor.sample(t, eta, nu):
            events.append((t, "m", m))
        events.append((t, "e", None))
        eta, nu = plant.rk4_step(eta, nu, tau, DT, t, dist)
    return events


def _replay(events: list[tuple], late_every: int = 0) -> dict[str, list[int]]:
    """Feed ``events`` to a fresh observer and time each call.

    Every ``late_every``-th measurement is held back 0.1 s and timed as a late update.
    """
    obs = EkfObserver()
    clock = time.perf_counter_ns
    out: dict[str, list[int]] = {"w": [], "m": [], "e": [], "late": []}
    held: list[tuple[float, object]] = []
    count = 0
    for now, kind, payload in events:
        while held and held[0][0] <= now:
            _, m = held.pop(0)
            start = clock()
            ok = obs.add_measurement(m, now)
            out["late"].append(clock() - start)
            assert ok
        if kind == "w":
            start = clock()
            obs.add_wrench(now, payload, now)
            out["w"].append(clock() - start)
        elif kind == "m":
            count += 1
            if late_every and count % late_every == 0 and count > 10:
                held.append((now + 0.1, payload))
                continue
            start = clock()
            ok = obs.add_measurement(payload, now)
            out["m"].append(clock() - start)
            assert ok
        elif obs.initialized:
            start = clock()
            obs.estimate(now)
            out["e"].append(clock() - start)
    return out


def reference_workload() -> None:
    """The fixed reference: ten 9x9 ``F P F^T + Q`` and 200 Python multiply-adds."""
    F, P, Q = _REF
    for _ in range(10):
        P = F @ P @ F.T + Q
    acc = 0.0
    for k in range(200):
        acc = acc * 0.999 + k * 1e-3


_rng = np.random.default_rng(0)
_REF = (np.eye(9) + 0.01 * _rng.standard_normal((9, 9)), np.eye(9), 1e-4 * np.eye(9))


def bench_reference(n: int) -> dict[str, float]:
    """Median and p99 of :func:`reference_workload` over ``n`` calls."""
    clock = time.perf_counter_ns
    samples = []
    for _ in range(n):
        start = clock()
        reference_workload()
        samples.append(clock() - start)
    return _stats(samples)


def main() -> None:
    """Run the benchmark and print JSON."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="5 s of stream instead of 60 s")
    args = parser.parse_args()
    duration = 5.0 if args.quick else 60.0
    pose_events = _stream(duration, odometry=False)
    odo_events = _stream(duration, odometry=True)
    enabled = gc.isenabled()
    gc.disable()
    try:
        reference = bench_reference(2000 if args.quick else 10000)
        pose = _replay(pose_events)
        odo = _replay(odo_events)
        late = _replay(pose_events, late_every=10)
        reference_after = bench_reference(2000 if args.quick else 10000)
    finally:
        if enabled:
            gc.enable()
    ref = 0.5 * (reference["median"] + reference_after["median"])
    report = {
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "processor": platform.processor() or platform.machine()},
        "stream": {"duration_s": duration, "sensor": "lab_mocap 50 Hz pose, 10 ms latency",
                   "wrench_rate_hz": 1.0 / DT},
        "pose_update_us": _stats(pose["m"]),
        "odometry_update_us": _stats(odo["m"]),
        "late_update_us": _stats(late["late"]),
        "estimate_us": _stats(pose["e"]),
        "wrench_us": _stats(pose["w"]),
        "reference_workload_us": {"before": reference, "after": reference_after},
        "target_pose_update_median_us": 50.0,
    }
    for key in ("pose_update_us", "odometry_update_us", "late_update_us", "estimate_us"):
        report[key]["median_vs_reference"] = round(report[key]["median"] / ref, 3)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
