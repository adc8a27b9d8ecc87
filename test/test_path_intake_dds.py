"""Taking in reference paths does not delay control (issue 8), with real processes over DDS.

The controller runs the realtime configuration (config/realtime.yaml: 100 Hz, a step per
odometry message). The probe streams odometry at 100 Hz in alternating 1 s segments: without
path updates (A) and while a helper process (test/path_publisher.py) publishes large
pre-serialized paths at a few hertz (B), none in the last 0.25 s of a B segment so that what a
path causes ends within B. The same run thus measures both conditions under the same machine
load, interleaved finely (8 segments each) so that a change of load during the run hits
both. The odometry stamps are a synthetic timeline (probe's monotonic clock + 100 s, exact
in float) and ``controller/command`` carries the stamp of the state it answers, so every
state is matched to its answer exactly.

Asserted, condition B against condition A of the same run (no absolute durations):

* the share of odometry answered: at most 5 percentage points lower;
* the longest gaps between answered states (in odometry time: a stall of the controller drops
  the states sent meanwhile; time in which the probe itself fell behind its schedule, and so
  sent nothing, is not counted): the second longest at most 3 control periods (30 ms)
  longer, the longest at most 10 periods (100 ms) longer.

Why these margins: a loaded machine stalls any process now and then for 50-100 ms (seen in
both conditions alike, at random, while every other gap stays within 1-3 periods); a single
such stall may land in B, hence the wider margin for the one longest gap, while a stall that
comes with path intake comes with every path (16-24 per run) and shows in the second longest
gap. The share margin leaves room for the intake's own CPU time (1-2 % of a core) and for the
load of other processes changing between segments: with a load average of 7 from other test
runs on the 2 cores, B answered up to 12 pp less than A with 2.5 s segments, 4 pp with 1 s
segments (with three busy loops instead: at most 2 pp). Before the fix, this test measured on
a quiet machine, with paths against without: 86 % answered against 100 %, longest gaps 80
and 80 ms against 10 and 10 ms (2 401 poses at 4 Hz; a path took about 47 ms to take in);
10 % against 95 % (24 000 poses at 2 Hz, whose stalls of 0.6 s reach into A): outside
every margin. Domains 53-54.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rostest import REPO, diagnostics_values, node_command, probe, processes, ros_env

CONTROLLER = "usv_control.nodes.controller"
REALTIME = REPO / "config" / "realtime.yaml"
PERIOD = 0.01          # odometry and control period [s] (config/realtime.yaml)
T0 = 100.0             # odometry time [s] at the probe's time origin
SEGMENT = 1.0          # length [s] of one A or B segment
SEGMENTS = "AB" * 8
QUIET_TAIL = 0.25      # no path is published in the last 0.25 s of a B segment
SHARE_MARGIN = 0.05    # share answered: at most 5 percentage points less with path updates
GAP_MARGIN = 3 * PERIOD  # longest gaps but one: at most 3 control periods longer with paths
LONE_GAP_MARGIN = 10 * PERIOD  # the longest gap: at most 10 periods longer
PAUSE = 0.6            # odometry pause [s] at the end, to see it in max_step_gap_ms


def _odometry():
    from usv_msgs_py.odometry import odometry_from_state

    return odometry_from_state(np.array([0.1, 0.1, 0.0]), np.zeros(3), T0)


def _set_stamp(msg, ns: int) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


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


def test_phase_stats_counts_controller_stalls_not_probe_stalls() -> None:
    """The measure itself (no DDS): a probe pause is no gap, unanswered states are."""
    ms = 1_000_000
    times = [10 * k for k in range(100)] + [1300 + 10 * k for k in range(100)]  # paused 300 ms
    sent = [(t * ms, "A" if t < 1000 else "B") for t in times]
    answered = {t for t, _ in sent} - {t * ms for t in range(1500, 1700, 10)}  # B: 20 dropped
    answered -= {500 * ms}  # A: one dropped
    stats = _phase_stats(sent, answered)
    assert stats["A"]["share"] == pytest.approx(99 / 100)
    assert stats["B"]["share"] == pytest.approx(80 / 100)
    assert stats["A"]["max_gap_s"] == pytest.approx(0.020)
    assert stats["A"]["second_gap_s"] == pytest.approx(0.010)
    assert stats["B"]["max_gap_s"] == pytest.approx(0.210)  # 1490 -> 1700 ms
    assert stats["B"]["second_gap_s"] == pytest.approx(0.010)  # 990 -> 1300: the probe's pause


@pytest.mark.parametrize(("poses", "rate_hz", "domain"), [(2401, 4.0, 53), (24000, 2.0, 54)])
def test_path_intake_does_not_delay_control(tmp_path: Path, poses: int, rate_hz: float,
                                            domain: int) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    from usv_msgs_py.qos import ANALYSIS_QOS, DIAGNOSTICS_QOS, ODOMETRY_PUBLISHER_QOS

    env = ros_env(domain, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        ctl = start("controller", node_command(CONTROLLER, "-p", "diagnostics_period_s:=0.5",
                                               params_file=REALTIME))
        commands = p.record(WrenchStamped, "controller/command", ANALYSIS_QOS)
        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        odom_pub = p.node.create_publisher(Odometry, "odom", ODOMETRY_PUBLISHER_QOS)
        p.spin_until(lambda: odom_pub.get_subscription_count() > 0
                     and len(p.node.get_publishers_info_by_topic("/controller/command")) > 0,
                     30, "the controller", [ctl])

        go = tmp_path / "go.json"
        helper = start("path_publisher", [
            sys.executable, str(REPO / "test" / "path_publisher.py"), str(poses), str(T0),
            str(go)])
        p.spin_until(lambda: "ready" in helper.text(), 120, "the path publisher", [helper])
        assert f"ready {poses} poses" in helper.text(), helper.text()

        # warm-up: odometry until the controller answers (it has the first path)
        msg = _odometry()
        m_ref = time.monotonic()  # odometry time T0 + (monotonic - m_ref)

        def send() -> int:
            ns = round((T0 + time.monotonic() - m_ref) * 1e9)
            _set_stamp(msg, ns)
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
        answered = {_ns(c.header.stamp) for c in commands}
        values = diagnostics_values(diags, "usv_controller")
        assert ctl.proc.poll() is None, ctl.text()[-2000:]
    helper_text = helper.text()

    stats = _phase_stats([s for s in sent if s[1] in "AB"], answered)
    a, b = stats["A"], stats["B"]
    summary = (f"{poses} poses at {rate_hz:g} Hz: without paths {a['share']:.1%} answered "
               f"of {a['sent']}, longest gaps {1e3 * a['max_gap_s']:.0f} and "
               f"{1e3 * a['second_gap_s']:.0f} ms; with paths {b['share']:.1%} of {b['sent']}, "
               f"{1e3 * b['max_gap_s']:.0f} and {1e3 * b['second_gap_s']:.0f} ms")
    print(summary)
    assert a["share"] > 0.5, summary  # the comparison is meaningful: A answers most states
    assert b["share"] >= a["share"] - SHARE_MARGIN, summary
    assert b["second_gap_s"] <= a["second_gap_s"] + GAP_MARGIN, summary
    assert b["max_gap_s"] <= a["max_gap_s"] + LONE_GAP_MARGIN, summary

    # every path was published, taken in and counted; none refused
    n_paths = 1 + len(schedule)
    assert f"published {n_paths}" in helper_text, helper_text
    taken, superseded = int(values["paths"]), int(values["superseded_paths"])
    assert int(values["invalid_path"]) == 0, values
    assert n_paths / 2 <= taken + superseded <= n_paths, values
    assert float(values["path_intake_ms"]) > 0.0, values
    # the pause is visible: the windows after it report a gap of at least half of it
    gaps = [float(diagnostics_values(diags[:k], "usv_controller")["max_step_gap_ms"])
            for k in range(n_diags + 1, len(diags) + 1)]
    print(f"paths taken {taken}, superseded {superseded}, last intake "
          f"{values['path_intake_ms']} ms; max_step_gap_ms after a {PAUSE:g} s pause: {gaps}")
    assert max(gaps) >= 0.5e3 * (first_after - last_before), (gaps, summary)
