"""Cost of taking in a reference path; prints one JSON document on stdout.

For paths of 100, 2 400 and 24 000 poses (a figure eight over 120 s, the form our trajectory
node publishes, stamped at Unix times), each the median and the maximum [ms] of a few runs of:

* ``message``: what the controller once did on its control thread: rclpy's
  conversion of the CDR sample into message objects (``deserialize_message``, what a
  non-raw subscription does) and :func:`usv_msgs_py.path.reference_from_path`;
* ``cdr``: what it does now, on its intake thread:
  :func:`usv_msgs_py.cdr.reference_from_path_cdr` of the raw sample (frame ids of one
  length: the fixed-stride view);
* ``cdr_mixed_frames``: the same with every third pose's frame id empty (the pose-by-pose
  walk, then gathers);
* ``spline``: building the :class:`~usv_control.control.trajectories.SampledReference`;
* ``sample_us``: one ``sample(t)`` of that reference [us] (the per-step cost it adds).

No DDS. Run: ``.venv/bin/python bench/bench_path.py [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nav_msgs.msg import Path as PathMsg  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from usv_control.control.trajectories import FigureEight, SampledReference, sample_poses  # noqa: E402,E501
from usv_msgs_py.cdr import reference_from_path_cdr  # noqa: E402
from usv_msgs_py.path import path_from_reference, reference_from_path  # noqa: E402

SIZES = (100, 2400, 24000)
HORIZON_S = 120.0
UNIX_T0 = 1.7e9


def _serialized(n: int, mixed: bool = False) -> bytes:
    stamps, poses = sample_poses(FigureEight(), 0.0, HORIZON_S, HORIZON_S / (n - 1))
    msg = path_from_reference(stamps[:n] + UNIX_T0, poses[:n])
    if mixed:
        for ps in msg.poses[::3]:
            ps.header.frame_id = ""
    return serialize_message(msg)


def _time_ms(fn, repeat: int) -> dict[str, float]:
    fn()  # warm-up
    runs = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        runs.append(1e3 * (time.perf_counter() - start))
    return {"median": round(float(np.median(runs)), 3), "max": round(max(runs), 3)}


def bench_size(n: int, repeat: int) -> dict:
    data, mixed = _serialized(n), _serialized(n, mixed=True)
    stamps, poses = reference_from_path_cdr(data)
    assert len(stamps) == n
    ref = SampledReference(stamps, poses)
    times = np.linspace(stamps[0], stamps[-1], 1000)
    start = time.perf_counter()
    for t in times:
        ref.sample(float(t))
    sample_us = 1e6 * (time.perf_counter() - start) / len(times)
    return {
        "bytes": len(data),
        "message_ms": _time_ms(lambda: reference_from_path(deserialize_message(data, PathMsg)),
                               repeat),
        "cdr_ms": _time_ms(lambda: reference_from_path_cdr(data), repeat),
        "cdr_mixed_frames_ms": _time_ms(lambda: reference_from_path_cdr(mixed), repeat),
        "spline_ms": _time_ms(lambda: SampledReference(stamps, poses), repeat),
        "sample_us": round(sample_us, 2),
    }


def main() -> None:
    """Run the benchmark and print its JSON report."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (smoke test)")
    args = parser.parse_args()
    repeat = 3 if args.quick else 15
    report = {"python": platform.python_version(), "machine": platform.machine(),
              "repeat": repeat,
              "path_intake": {str(n): bench_size(n, repeat) for n in SIZES}}
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
