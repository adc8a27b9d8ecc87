"""Path intake against control timing over DDS: a wall-clock A/B, so a benchmark.

Moved out of the suite (no test judges how fast, docs/testing.md). The controller runs the
realtime configuration (config/realtime.yaml: 100 Hz, a step per odometry message). The probe
streams odometry at 100 Hz in alternating 1 s segments: without path updates (A) and while a
helper process (test/path_publisher.py) publishes large pre-serialized paths at a few hertz (B),
none in the last 0.25 s of a B segment so that what a path causes ends within B. The same run
thus measures both conditions under the same machine load, interleaved finely (8 segments each).
The odometry stamps are a synthetic timeline (the probe's monotonic clock + 100 s) and
``controller/command`` carries the stamp of the state it answers, so every state is matched to
its answer exactly.

Reported per path size, condition B beside condition A of the same run (ratios, not only
absolutes): the share of odometry answered and the two longest gaps between answered states (in
odometry time, less the time the probe itself fell behind its schedule). Targets (judged here,
not in a test): B answers at most 5 percentage points less, its second longest gap at most 30 ms
and its longest at most 100 ms longer than A's. Before the intake left the control thread, on a
quiet machine: 86 % answered against 100 %, longest gaps 80 and 80 ms against 10 and 10 ms (2401
poses at 4 Hz); 10 % against 95 % (24000 poses at 2 Hz).

Run: ``.venv/bin/python bench/bench_path_dds.py [--quick]`` (domains 53-54, localhost only);
prints one JSON document. The suite keeps the functional side (test/test_path_intake_dds.py:
control goes on while paths are taken in, on counts).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "test"))
from path_publisher import (  # noqa: E402
    intake_odometry,
    set_stamp,
    stamp_ns,
    start_intake_stack,
)
from rostest import diagnostics_values, probe, processes, ros_env  # noqa: E402

PERIOD = 0.01          # odometry and control period [s] (config/realtime.yaml)
T0 = 100.0             # odometry time [s] at the probe's time origin
SEGMENT = 1.0          # length [s] of one A or B segment
SEGMENTS = "AB" * 8
QUIET_TAIL = 0.25      # no path is published in the last 0.25 s of a B segment
SHARE_MARGIN = 0.05    # share answered: at most 5 percentage points less with path updates
GAP_MARGIN = 3 * PERIOD  # longest gaps but one: at most 3 control periods longer with paths
LONE_GAP_MARGIN = 10 * PERIOD  # the longest gap: at most 10 periods longer
PAUSE = 0.6            # odometry pause [s] at the end, to see it in max_step_gap_ms


def _phase_stats(sent: list[tuple[int, str]], answered: set[int]) -> dict[str, dict]:
    """Share answered and the two longest gaps [s] between answered states, per phase.

    A gap belongs to the phase in which the state that ends it was sent. The time by which
    the probe itself fell behind its 100 Hz schedule within a gap (a stall of the probe:
    nothing sent, nothing to answer) is not counted in it.
    """
    phase_of = dict(sent)
    stamps = np.array([t for t, _ in sent], dtype=np.int64)  # in sending order: increasing
    late = np.clip(np.diff(stamps) * 1e-9 - PERIOD, 0.0, None)
    behind = np.concatenate([[0.0], np.cumsum(late)])  # probe's lateness up to each state
    index = {t: k for k, t in enumerate(stamps.tolist())}
    times = sorted(t for t in answered if t in phase_of)
    out = {}
    for phase in "AB":
        mine = [t for t, ph in sent if ph == phase]
        gaps = sorted((b - a) * 1e-9 - (behind[index[b]] - behind[index[a]])
                      for a, b in zip(times, times[1:]) if phase_of[b] == phase)
        out[phase] = {"sent": len(mine), "share": sum(t in answered for t in mine) / len(mine),
                      "max_gap_s": gaps[-1], "second_gap_s": gaps[-2]}
    return out


def _check_phase_stats() -> None:
    """The measure itself (no DDS): a probe pause is no gap, unanswered states are."""
    ms = 1_000_000
    times = [10 * k for k in range(100)] + [1300 + 10 * k for k in range(100)]  # paused 300 ms
    sent = [(t * ms, "A" if t < 1000 else "B") for t in times]
    answered = {t for t, _ in sent} - {t * ms for t in range(1500, 1700, 10)}  # B: 20 dropped
    answered -= {500 * ms}  # A: one dropped
    stats = _phase_stats(sent, answered)
    assert stats["A"]["share"] == _approx(99 / 100)
    assert stats["B"]["share"] == _approx(80 / 100)
    assert stats["A"]["max_gap_s"] == _approx(0.020)
    assert stats["A"]["second_gap_s"] == _approx(0.010)
    assert stats["B"]["max_gap_s"] == _approx(0.210)  # 1490 -> 1700 ms
    assert stats["B"]["second_gap_s"] == _approx(0.010)  # 990 -> 1300: the probe's pause


def run(tmp_path: Path, poses: int, rate_hz: float, domain: int) -> dict:
    """One A/B run: the statistics of both conditions and the controller's counts."""
    env = ros_env(domain, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        ctl, helper, commands, diags, odom_pub, go = start_intake_stack(
            p, start, tmp_path, poses, T0, 0.5)

        # warm-up: odometry until the controller answers (it has the first path)
        msg = intake_odometry(T0)
        m_ref = time.monotonic()  # odometry time T0 + (monotonic - m_ref)

        def send() -> int:
            ns = round((T0 + time.monotonic() - m_ref) * 1e9)
            set_stamp(msg, ns)
            odom_pub.publish(msg)
            return ns

        deadline = time.monotonic() + 60
        while len(commands) < 50:
            assert time.monotonic() < deadline, f"no commands:\n{ctl.text()[-2000:]}"
            assert ctl.proc.poll() is None, ctl.text()[-2000:]
            send()
            p.spin_for(PERIOD)

        m0 = time.monotonic() + 0.2
        schedule = []
        for i, phase in enumerate(SEGMENTS):
            if phase == "B":
                begin = i * SEGMENT
                schedule += np.arange(begin, begin + SEGMENT - QUIET_TAIL, 1.0 / rate_hz).tolist()
        part = go.with_suffix(".part")
        part.write_text(json.dumps({"m0": m0, "schedule": schedule}))
        part.rename(go)  # atomic: the helper never reads half a file

        sent: list[tuple[int, str]] = []
        end = m0 + len(SEGMENTS) * SEGMENT
        next_odom = time.monotonic()
        while (now := time.monotonic()) < end:
            if now >= next_odom:
                i = int((now - m0) // SEGMENT) if now >= m0 else -1
                phase = SEGMENTS[i] if 0 <= i < len(SEGMENTS) else "W"
                sent.append((send(), phase))
                next_odom += PERIOD
                if next_odom < now:  # the probe fell behind: no burst, a new schedule
                    next_odom = now + PERIOD
            p.executor.spin_once(timeout_sec=max(0.0, next_odom - time.monotonic()))
            assert ctl.proc.poll() is None, ctl.text()[-2000:]

        # a pause of the odometry stream, then a few states: the gap shows in /diagnostics
        last_before = time.monotonic()
        p.spin_for(PAUSE)
        first_after = time.monotonic()
        n_diags = len(diags)
        for _ in range(30):
            send()
            p.spin_for(PERIOD)
        p.spin_until(lambda: len(diags) >= n_diags + 3, 30, "diagnostics after the pause",
                     [ctl])
        p.spin_for(0.3)  # the last commands in flight
        answered = {stamp_ns(c.header.stamp) for c in commands}
        values = diagnostics_values(diags, "usv_controller")
        assert ctl.proc.poll() is None, ctl.text()[-2000:]
    helper_text = helper.text()

    stats = _phase_stats([s for s in sent if s[1] in "AB"], answered)
    a, b = stats["A"], stats["B"]
    gaps = [float(diagnostics_values(diags[:k], "usv_controller")["max_step_gap_ms"])
            for k in range(n_diags + 1, len(diags) + 1)]
    return {
        "poses": poses, "paths_per_s": rate_hz, "paths_published": 1 + len(schedule),
        "helper": helper_text.strip().splitlines()[-1:],
        "without_paths": a, "with_paths": b,
        "share_drop_pp": 100.0 * (a["share"] - b["share"]),
        "second_gap_longer_ms": 1e3 * (b["second_gap_s"] - a["second_gap_s"]),
        "max_gap_longer_ms": 1e3 * (b["max_gap_s"] - a["max_gap_s"]),
        "met": bool(b["share"] >= a["share"] - SHARE_MARGIN
                    and b["second_gap_s"] <= a["second_gap_s"] + GAP_MARGIN
                    and b["max_gap_s"] <= a["max_gap_s"] + LONE_GAP_MARGIN),
        "paths_taken": int(values["paths"]), "superseded_paths": int(values["superseded_paths"]),
        "steps_during_intake": int(values.get("steps_during_intake", -1)),
        "path_intake_ms_last": float(values["path_intake_ms"]),
        "pause_s": first_after - last_before, "max_step_gap_ms_after_pause": max(gaps),
    }


def _approx(x: float) -> object:
    class _A:
        def __eq__(self, other: object) -> bool:
            return abs(float(other) - x) <= 1e-9 + 1e-6 * abs(x)
    return _A()


def main() -> int:
    import argparse
    import platform
    import tempfile

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the 2 401-pose case only")
    args = parser.parse_args()
    _check_phase_stats()
    cases = [(2401, 4.0, 53)] + ([] if args.quick else [(24000, 2.0, 54)])
    results = []
    for poses, rate, domain in cases:
        with tempfile.TemporaryDirectory() as tmp:
            results.append(run(Path(tmp), poses, rate, domain))
        print(f"{poses} poses: {json.dumps(results[-1]['with_paths'])}", file=sys.stderr)
    print(json.dumps({"benchmark": "path_intake_dds", "machine": platform.processor() or
                      platform.machine(), "cpu_count": os.cpu_count(), "results": results},
                     indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
