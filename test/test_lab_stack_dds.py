"""``config/cybership_suite.yaml`` inside a lab stack in marine frames, over DDS.

The stack is ``test/foreign_ned_vessel.py``: a 24 kg shoebox hull (not CyberShip II) that
publishes NED/FRD odometry on ``measurement/odom`` (``world`` / ``base_link_ned``) and takes an
FRD wrench on ``control/force/command``, written without the package's converters, stepping in
lockstep (simulated time: the run's result does not depend on the machine's speed). The
tracking error is computed here from its true NED states and the analytic circle; the stack's
own PID with feed-forward, run on the same hull, is the baseline.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SUITE = REPO / "config" / "cybership_suite.yaml"
FOREIGN = REPO / "test" / "foreign_ned_vessel.py"
START = ("0.5", "-0.5", "0.5")  # 0.71 m and 0.5 rad off the circle's start, at rest
DURATION_S = 60.0
#: The window judged: after the approach (the hull needs ~10 s at its force limits).
FROM_S = 20.0


def circle_errors(run: dict) -> tuple[np.ndarray, np.ndarray]:
    """Position [m] and heading [rad] errors to the 2 m, 0.1 rad/s circle started at rest.

    The circle of ``usv_trajectory`` (docs/paper.md#ramped-circle), written here again:
    ``theta(t) = w (t - t_c (1 - exp(-t / t_c)))``, ``p = R [sin theta, 1 - cos theta]``,
    ``psi = theta``.
    """
    t, x = run["t"], run["x"]
    radius, rate, t_c = 2.0, 0.1, 2.0
    theta = rate * (t - t_c * (1.0 - np.exp(-t / t_c)))
    north, east = radius * np.sin(theta), radius * (1.0 - np.cos(theta))
    position = np.hypot(x[:, 0] - north, x[:, 1] - east)
    heading = np.abs(np.remainder(x[:, 2] - theta + math.pi, 2.0 * math.pi) - math.pi)
    return position, heading


def run_foreign(start, tmp_path: Path, tag: str, *extra: str) -> tuple:
    """Start the foreign stack; return its process handle and the npz it will write."""
    out = tmp_path / f"{tag}.npz"
    cmd = [sys.executable, str(FOREIGN), "--duration", str(DURATION_S), "--out", str(out),
           "--start", *START, *extra]
    return start(tag, cmd), out


def wait_done(proc, timeout_s: float) -> None:
    """Did the run happen at all (a generous wall deadline, not a speed)."""
    code = proc.proc.wait(timeout=timeout_s)
    assert code == 0, proc.text()[-3000:]


def test_the_suite_file_tracks_a_circle_on_a_marine_stack(tmp_path: Path) -> None:
    pytest.importorskip("rclpy")
    from rostest import assert_within_limits, node_command, processes, ros_env

    env = ros_env(96, tmp_path)
    with processes(env, tmp_path) as start:
        sim, out = run_foreign(start, tmp_path, "voyager")
        start("trajectory", node_command(
            "usv_control.nodes.trajectory", "-p", "start_at_now:=false",
            "-p", "start_time_s:=0.0", "-p", "republish_period_s:=0.0", params_file=SUITE))
        ctl = start("controller", node_command(
            "usv_control.nodes.controller", "-p", "trigger:=odometry", "-p", "autostart:=true",
            params_file=SUITE))
        wait_done(sim, 900)
        ours = dict(np.load(out))
        for tag, model in (("pid_exact", "exact"), ("pid_cybership2", "cybership2")):
            pid, pid_out = run_foreign(start, tmp_path, tag, "--mode", "pid",
                                       "--pid-model", model)
            wait_done(pid, 900)
            ours[tag] = dict(np.load(pid_out))
    assert "ignoring odometry" not in ctl.text()

    position, heading = circle_errors(ours)
    window = ours["t"] >= FROM_S
    assert position[0] == pytest.approx(math.hypot(0.5, 0.5))  # it did start off the path
    # the target (README "Your own vessel"): within 0.25 m and 0.1 rad of the reference,
    # commands in the limits
    assert position[window].max() < 0.25 and heading[window].max() < 0.1
    assert_within_limits(ours["tau"], [2.0, 1.5, 0.5])
    assert np.abs(ours["tau"][:, 1]).max() == pytest.approx(1.5)  # the limit was reached
    rms = math.sqrt(float(np.mean(position[window] ** 2)))
    for tag in ("pid_exact", "pid_cybership2"):
        pid_position, _ = circle_errors(ours[tag])
        pid_rms = math.sqrt(float(np.mean(pid_position[window] ** 2)))
        assert rms <= pid_rms, f"{tag}: {pid_rms:.4f} m RMS against ours {rms:.4f} m"


def test_marine_odometry_is_refused_by_a_rep103_controller_and_the_reason_said(
        tmp_path: Path) -> None:
    """The default (REP-103) controller told only the topics: it refuses every state, with the
    reason, and commands nothing, so the lab stack never steps."""
    pytest.importorskip("rclpy")
    from rostest import node_command, probe, processes, ros_env

    reason = "ignoring odometry: header.frame_id is 'world', expected 'odom'"
    env = ros_env(97, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        sim, _ = run_foreign(start, tmp_path, "voyager")
        ctl = start("controller", node_command(
            "usv_control.nodes.controller", "-p", "trigger:=odometry", "-p", "autostart:=true",
            "-p", "odom_topic:=measurement/odom", "-p", "command_topic:=control/force/command",
            params_file=None))
        p.spin_until(lambda: reason in ctl.text(), 120, "the refusal", [sim, ctl])
        p.spin_for(1.0)  # the stack re-sends its state every 0.2 s meanwhile
        text = sim.text()
    assert "t = 0.0 s" not in text  # no step: no command ever came
