"""``usv_observer`` between a pose-only sensor and the controller, as real processes over DDS.

Each test has its own ROS domain (82-84), localhost-only discovery and private logs; a probe
node in this process publishes and listens. Waits poll conditions against deadlines; every claim
is judged on message stamps (simulated or node-clock time), never on wall-clock durations.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from rostest import diagnostics_values, node_command, probe, processes, ros_env

pytest.importorskip("rclpy")

CONTROLLER = "usv_control.nodes.controller"
OBSERVER = "usv_control.nodes.observer"
SIMULATOR = "usv_control.nodes.simulator"
TRAJECTORY = "usv_control.nodes.trajectory"
TIMEOUT_S = 0.5  # the observer's measurement_timeout_s (its default)


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _now(p) -> float:
    return p.node.get_clock().now().nanoseconds * 1e-9


def _lab_sensor() -> dict:
    """The ``lab_mocap`` preset (50 Hz pose, 1 mm, 0.1 deg, 10 ms + 2 ms) as node parameters."""
    from usv_sim.sensors import sensor_preset

    params = sensor_preset("lab_mocap", seed=11)
    out = {"enabled": True}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        out[f.name] = value.value if isinstance(value, enum.Enum) else value
    return out


DURATION = 14.0  # [s] simulated, of the closed loop through the observer


def _params_file(tmp_path: Path) -> Path:
    """config/realtime.yaml's laws and disturbance, the lab sensor in pose mode, the observer:
    a lockstep loop simulator -> pose -> observer -> odom -> controller -> cmd_wrench.

    The simulator steps on each command and publishes /clock; the observer fuses what came and
    publishes its estimate at each /clock time; the controller steps on it. Nothing waits on
    the wall clock (watchdogs 30 s), so the result is the same on any machine and any load.
    """
    doc = {
        "usv_simulator": {"ros__parameters": {
            "mode": "lockstep", "odom_rate_hz": 100.0, "step_s": 0.001, "watchdog_s": 30.0,
            "disturbance_scale": 0.45, "initial_pose_ned": [0.0, 0.0, 0.75 * math.pi],
            "stop_after_s": DURATION, "progress_period_s": 0.0,
            # the probe on ground_truth/odom, the observer and the probe on pose before the
            # first state (a measurement the observer misses is not sent again); until the
            # first measurement (10-12 ms) nothing can answer: run up to it
            "min_odom_subscribers": 1, "min_measurement_subscribers": 2,
            "run_up_to_measurement": True, "sensor": _lab_sensor()}},
        "usv_observer": {"ros__parameters": {"publish_on": "clock",
                                             "wrench_input": "controller_command",
                                             "diagnostics_period_s": 0.2}},
        "usv_controller": {"ros__parameters": {
            "autostart": True, "controller": "rbf_ftfosmc", "rate_hz": 100.0,
            "trigger": "odometry", "input_timeout_s": 0.3,
            "min_command_subscribers": 2}},  # the simulator and this probe
        "usv_trajectory": {"ros__parameters": {
            "shape": "figure_eight", "origin_ned": [0.1, 0.1], "horizon_s": 120.0,
            "start_at_now": False, "start_time_s": 0.0}},
    }
    path = tmp_path / "observer_stack.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _unique(msgs: list) -> list:
    """The first message of each stamp."""
    seen: set[float] = set()
    return [m for m in msgs if not (_stamp(m) in seen or seen.add(_stamp(m)))]


def _planar(odoms) -> tuple[np.ndarray, np.ndarray]:
    """Stamps [s] and ENU ``(x, y)`` of a list of Odometry."""
    t = np.array([_stamp(m) for m in odoms])
    xy = np.array([(m.pose.pose.position.x, m.pose.pose.position.y) for m in odoms])
    return t, xy


# ------------------------------------------------------------------ the whole pipeline


def test_pose_only_simulator_observer_controller_track(tmp_path: Path) -> None:
    """simulator (lab sensor, pose mode) -> pose -> observer -> odom -> controller tracks.

    A lockstep loop on simulated time (see ``_params_file``). Judged by the simulator's exact
    state (``ground_truth/odom``) against the reference path at the same stamps from 6 s on:
    the planar error stays below 1 cm (measured 2.4 mm; the exact-state configuration reaches
    1 cm within 5 s, test_nodes_dds.test_realtime_configuration_tracks; the earlier realtime
    run of this chain under the boat settings measured 26 cm). The observer's own position
    error at its output stamps (each the estimate predicted to a step of the simulation)
    stays below 5 mm there: five times the 1 mm noise (about 1-2 mm: the noise and the
    prediction over the 10-12 ms latency). Every state is answered by one estimate and one
    command, and every measurement is fused.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseWithCovarianceStamped, Wrench
    from nav_msgs.msg import Odometry
    from nav_msgs.msg import Path as PathMsg

    from usv_msgs_py.path import reference_from_path
    from usv_msgs_py.qos import (
        ANALYSIS_QOS,
        COMMAND_QOS,
        DIAGNOSTICS_QOS,
        PATH_QOS,
        publisher_profile,
    )

    env = ros_env(82, tmp_path)
    cfg = _params_file(tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        truth = p.record(Odometry, "ground_truth/odom", ANALYSIS_QOS)
        estimates = p.record(Odometry, "odom", ANALYSIS_QOS)  # deep and reliable: all of them
        poses = p.record(PoseWithCovarianceStamped, "pose", ANALYSIS_QOS)
        commands = p.record(Wrench, "cmd_wrench", publisher_profile(COMMAND_QOS))
        paths = p.record(PathMsg, "reference_path", PATH_QOS)
        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        nodes = [start(n, node_command(m, params_file=cfg))
                 for n, m in (("trajectory", TRAJECTORY), ("observer", OBSERVER),
                              ("controller", CONTROLLER))]
        p.spin_until(lambda: paths and p.node.count_subscribers("odom") >= 2, 60,
                     "the path and the controller on odom", nodes)
        sim = start("simulator", node_command(SIMULATOR, params_file=cfg))
        p.spin_until(lambda: len(poses) >= 10, 60, "the first measurements", [*nodes, sim])
        # the simulator in pose mode publishes no odom: the observer is its only source
        assert p.node.count_publishers("odom") == 1
        assert p.node.count_publishers("pose") == 1
        p.spin_until(lambda: sim.proc.poll() is not None, 300,
                     f"{DURATION:g} s of simulated tracking through the observer",
                     nodes)
        assert sim.proc.returncode == 0, sim.text()[-2000:]

        def last(msgs) -> float:
            return _stamp(msgs[-1]) if msgs else -1.0
        p.spin_until(lambda: min(last(truth), last(estimates)) >= DURATION - 1e-6
                     and len(commands) >= len(_unique(estimates)), 30,
                     "the last state, estimate and command", nodes)
        def reported() -> int:  # estimates (re-published ones too) in the newest report
            d = diagnostics_values(diags, "usv_observer")
            return int(d.get("published", 0)) + int(d.get("republished", 0))
        p.spin_until(lambda: reported() >= len(estimates), 30, "the observer's final report",
                     nodes)
        obs_diag = diagnostics_values(diags, "usv_observer")
    assert "Traceback" not in "".join(n.text() for n in [*nodes, sim])
    # lockstep: one state per 10 ms step, each answered by one estimate and one command (a
    # state the simulator re-published while it waited for the first command, the observer
    # re-published too)
    assert len(estimates) - len(_unique(estimates)) == int(obs_diag["republished"])
    t_true, xy_true = _planar(_unique(truth))
    np.testing.assert_allclose(np.diff(t_true), 0.01, atol=1e-9)
    t_est, xy_est = _planar(_unique(estimates))
    np.testing.assert_allclose(np.diff(t_est), 0.01, atol=1e-9)
    assert t_est[-1] == pytest.approx(DURATION) and t_est[0] <= 0.02 + 1e-9
    assert len(commands) == t_est.size
    stamps, ref = reference_from_path(paths[0])
    late = t_true >= 6.0
    assert late.sum() == round((DURATION - 6.0) / 0.01) + 1
    # reference (NED) at the true states' stamps, in ENU
    ref_e = np.interp(t_true[late], stamps, ref[:, 1])
    ref_n = np.interp(t_true[late], stamps, ref[:, 0])
    err = np.hypot(xy_true[late, 0] - ref_e, xy_true[late, 1] - ref_n)
    assert err.max() < 0.01, f"tracking error up to {err.max():.4f} m"
    # the observer's estimate against the truth at its own stamps (the same grid)
    inside = t_est >= 6.0
    truth_at = {round(t * 100): xy for t, xy in zip(t_true, xy_true)}
    obs_err = np.array([np.hypot(*(xy - truth_at[round(t * 100)]))
                        for t, xy in zip(t_est[inside], xy_est[inside])])
    assert obs_err.size == late.sum()
    assert obs_err.max() < 0.005, f"observer error up to {obs_err.max():.4f} m"
    # measurements: stamped with their sample times, 50 Hz on the simulator's time grid, and
    # each one fused (none late, none refused)
    dt = np.diff([_stamp(m) for m in poses])
    assert np.allclose(dt, 0.02, atol=2e-6)
    assert poses[0].pose.covariance[0] == pytest.approx(1e-6)  # (1 mm)^2 on the wire
    assert obs_diag["health"] == "ok" and int(obs_diag["accepted"]) == len(poses)
    assert sum(int(v) for k, v in obs_diag.items() if k.startswith("rejected_")) == 0
    print(f"tracking error after 6 s: max {err.max() * 1e3:.2f} mm, RMS "
          f"{math.sqrt(np.mean(err ** 2)) * 1e3:.2f} mm; observer position error: max "
          f"{obs_err.max() * 1e3:.2f} mm, RMS {math.sqrt(np.mean(obs_err ** 2)) * 1e3:.2f} mm")


def test_noisy_odometry_mode_feeds_the_observer_on_a_remapped_topic(tmp_path: Path) -> None:
    """Odometry mode: noisy odom at the sensor rate with its covariance, fused as odometry.

    The simulator's noisy ``odom`` is remapped to ``odom_measured``, the observer's input with
    ``input: odometry``, so the observer's ``odom`` is the only one. Lockstep on simulated
    time: the probe answers each exact state with a zero command (the hull coasts, turning),
    the observer publishes at each ``/clock`` time; 4 s of simulated time.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Wrench
    from nav_msgs.msg import Odometry

    from usv_msgs_py.qos import ANALYSIS_QOS, COMMAND_QOS, DIAGNOSTICS_QOS, publisher_profile

    env = ros_env(83, tmp_path)
    sim_args = ["-r", "odom:=odom_measured", "-p", "initial_velocity:=[0.3, 0.0, 0.1]",
                "-p", "mode:=lockstep", "-p", "stop_after_s:=4.0", "-p", "watchdog_s:=30.0",
                "-p", "progress_period_s:=0.0",
                # this probe on the exact state, the observer and this probe on odom_measured
                "-p", "min_odom_subscribers:=1", "-p", "min_measurement_subscribers:=2",
                "-p", "sensor.enabled:=true", "-p", "sensor.mode:=odometry",
                "-p", "sensor.rate_hz:=20.0", "-p", "sensor.position_sigma_m:=0.01",
                "-p", "sensor.heading_sigma_rad:=0.01", "-p", "sensor.velocity_sigma_mps:=0.02",
                "-p", "sensor.yaw_rate_sigma_radps:=0.03", "-p", "sensor.latency_s:=0.02"]
    with processes(env, tmp_path) as start, probe(env) as p:
        measured = p.record(Odometry, "odom_measured", ANALYSIS_QOS)
        estimates = p.record(Odometry, "odom", ANALYSIS_QOS)
        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        command = p.node.create_publisher(Wrench, "cmd_wrench", publisher_profile(COMMAND_QOS))
        truth: list = []

        def answer(msg) -> None:  # the commander of the lockstep loop: zero thrust, to
            command.publish(Wrench())  # every state (a re-published one too: all alike)
            truth.append(msg)
        p.node.create_subscription(Odometry, "ground_truth/odom", answer, ANALYSIS_QOS)
        observer = start("observer", node_command(
            OBSERVER, "-p", "input:=odometry", "-p", "publish_on:=clock", "-p",
            "diagnostics_period_s:=0.1", params_file=None))
        p.spin_until(lambda: p.node.count_subscribers("odom_measured") >= 2
                     and command.get_subscription_count() >= 1, 60, "the observer", [observer])
        sim = start("simulator", node_command(SIMULATOR, *sim_args, params_file=None))
        nodes = [observer, sim]
        p.spin_until(lambda: len(measured) >= 5, 60, "the first measurements", nodes)
        assert p.node.count_publishers("odom") == 1
        p.spin_until(lambda: sim.proc.poll() is not None, 120, "4 s of simulated time",
                     [observer])
        assert sim.proc.returncode == 0, sim.text()[-2000:]
        p.spin_until(lambda: truth and _stamp(truth[-1]) >= 4.0 - 1e-9 and estimates
                     and _stamp(estimates[-1]) >= 4.0 - 1e-9, 30, "the last state", nodes[:1])
        n_est = len(estimates)
        p.spin_until(lambda: int(diagnostics_values(diags, "usv_observer").get(
            "published", 0)) >= n_est, 30, "the observer's last report", nodes[:1])
        assert int(diagnostics_values(diags, "usv_observer")["republished"]) == 0
        values = diagnostics_values(diags, "usv_observer")
    assert sum(int(v) for k, v in values.items() if k.startswith("rejected_")) == 0
    assert int(values["accepted"]) == len(measured)  # every measurement fused
    dt = np.diff([_stamp(m) for m in measured])
    assert np.allclose(dt, 0.05, atol=2e-6)  # 20 Hz on the simulated time grid
    m = measured[-1]
    assert m.pose.covariance[0] == pytest.approx(1e-4) and m.pose.covariance[35] == \
        pytest.approx(1e-4)
    assert m.twist.covariance[0] == pytest.approx(4e-4) and m.twist.covariance[35] == \
        pytest.approx(9e-4)
    truth, estimates = _unique(truth), _unique(estimates)
    t_true, xy_true = _planar(truth)
    t_est, xy_est = _planar(estimates)
    np.testing.assert_allclose(np.diff(t_est), 0.01, atol=1e-9)  # one estimate per step
    inside = (t_est >= t_est[0] + 1.0) & (t_est >= t_true[0]) & (t_est <= t_true[-1])
    assert inside.sum() >= 250
    err = np.hypot(xy_est[inside, 0] - np.interp(t_est[inside], t_true, xy_true[:, 0]),
                   xy_est[inside, 1] - np.interp(t_est[inside], t_true, xy_true[:, 1]))
    assert err.max() < 0.02  # 2 sigma of one measurement (the filter averages: about 0.5)
    twist_err = {}
    for name, get in (("surge", lambda o: o.twist.twist.linear.x),
                      ("yaw rate", lambda o: o.twist.twist.angular.z)):  # FLU: -r
        true = np.interp(t_est[inside], t_true, [get(o) for o in truth])
        twist_err[name] = np.abs(np.array([get(o) for o in estimates])[inside] - true).max()
    assert twist_err["surge"] < 0.04 and twist_err["yaw rate"] < 0.06  # 2 sigma of one
    assert abs(truth[-1].twist.twist.angular.z) > 0.05  # turning: a sign error would show
    print(f"noisy odometry: position error max {err.max() * 1e3:.1f} mm, surge "
          f"{twist_err['surge'] * 1e3:.1f} mm/s, yaw rate {twist_err['yaw rate']:.4f} rad/s")


# ------------------------------------------------------------------ probe as the sensor

_LAB_COV = np.diag([1e-6, 1e-6, 3e-6])  # (1 mm)^2, (1 mm)^2, (0.1 deg)^2 NED


def _pose_msg(eta, stamp: float, cov=_LAB_COV, frame: str = "odom"):
    from usv_msgs_py.pose_covariance import pose_with_covariance_from_pose

    return pose_with_covariance_from_pose(np.asarray(eta, dtype=float), cov, stamp, frame)


def _stream(p, publish, cond, what: str, procs, period: float = 0.02,
            timeout: float = 30.0) -> None:
    """Call ``publish()`` every ``period`` s (pacing only) until ``cond()`` holds."""
    deadline = time.monotonic() + timeout
    while not cond():
        for proc in procs:
            assert proc.proc.poll() is None, f"{proc.log.stem} exited:\n{proc.text()[-2000:]}"
        assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}"
        publish()
        p.spin_for(period)


def test_observer_stops_after_the_measurement_timeout_and_the_controller_zeroes(
        tmp_path: Path) -> None:
    """No valid pose for ``measurement_timeout_s``: odom stops, the controller sends zero thrust.

    The probe is the pose sensor (stamped on its clock, the same system clock as the nodes') and
    the planner. Judged on stamps: no estimate is stamped later than the last pose plus the
    timeout; once the observer reports ``timed_out`` the controller (timer trigger, input
    timeout 0.3 s) commands zero, and no command stamped later than the last pose plus both
    timeouts is non-zero; with poses again the estimates resume.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseWithCovarianceStamped, Wrench, WrenchStamped
    from nav_msgs.msg import Odometry
    from nav_msgs.msg import Path as PathMsg

    from usv_control.control.trajectories import Circle, sample_poses
    from usv_msgs_py.path import path_from_reference
    from usv_msgs_py.qos import (
        ANALYSIS_QOS,
        COMMAND_PUBLISHER_QOS,
        DIAGNOSTICS_QOS,
        ODOMETRY_PUBLISHER_QOS,
        PATH_QOS,
    )

    env = ros_env(83, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        obs = start("observer", node_command(OBSERVER, "-p", "diagnostics_period_s:=0.1",
                                             params_file=None))
        ctl = start("controller", node_command(
            CONTROLLER, "-p", "autostart:=true", "-p", "rate_hz:=50.0", "-p", "trigger:=timer",
            "-p", "input_timeout_s:=0.3", "-p", "diagnostics_period_s:=0.1"))
        odom = p.record(Odometry, "odom", ANALYSIS_QOS)
        cmds = p.record(Wrench, "cmd_wrench", COMMAND_PUBLISHER_QOS)
        stamped = p.record(WrenchStamped, "controller/command", ANALYSIS_QOS)
        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        pose_pub = p.node.create_publisher(PoseWithCovarianceStamped, "pose",
                                           ODOMETRY_PUBLISHER_QOS)
        path_pub = p.node.create_publisher(PathMsg, "reference_path", PATH_QOS)
        p.spin_until(lambda: pose_pub.get_subscription_count() > 0
                     and path_pub.get_subscription_count() > 0, 30, "the nodes", [obs, ctl])
        t_start = _now(p)
        s, poses = sample_poses(Circle(), 0.0, 60.0, 0.05)
        path_pub.publish(path_from_reference(s + t_start, poses, "odom"))

        def stream_until(cond, what: str) -> None:
            """Publish the pose at rest at the origin, stamped now, until ``cond()``."""
            _stream(p, lambda: pose_pub.publish(_pose_msg((0.0, 0.0, 0.0), _now(p))), cond,
                    what, [obs, ctl])

        def nonzero(w) -> bool:
            return w.force.x != 0.0 or w.force.y != 0.0 or w.torque.z != 0.0

        n0 = len(odom)
        stream_until(lambda: len(odom) > n0 + 20 and sum(map(nonzero, cmds[-10:])) >= 10,
                     "tracking commands on the observer's odom")
        t_last = _now(p)  # no pose after this instant (the last one was stamped earlier)
        n_cmds = len(cmds)
        p.spin_until(lambda: diagnostics_values(diags, "usv_observer").get("health")
                     == "timed_out" and len(cmds) > n_cmds + 5
                     and not any(map(nonzero, cmds[-5:]))
                     and "odometry is" in diagnostics_values(diags, "usv_controller")["_message"],
                     30, "the observer's timeout and zero thrust", [obs, ctl])
        silent = len(odom)
        commanded = [(_stamp(m), nonzero(m.wrench)) for m in stamped]
        ctl_diag = diagnostics_values(diags, "usv_controller")
        obs_diag = diagnostics_values(diags, "usv_observer")
        stamps_before = [_stamp(m) for m in odom]
        t_resume = _now(p)
        stream_until(lambda: len(odom) > silent and _stamp(odom[-1]) >= t_resume
                     and diagnostics_values(diags, "usv_observer").get("health") == "ok",
                     "odom again with poses")
    assert max(stamps_before) <= t_last + TIMEOUT_S + 1e-6  # silent after the timeout
    assert int(obs_diag["timeouts"]) == 1
    assert "no valid measurement" in obs_diag["_message"]
    assert int(ctl_diag["stale_odometry"]) > 0  # the controller's reason: no fresh odom
    # a command needs odometry fresher than input_timeout_s (0.3 s), odom ends at the timeout
    assert not any(push for t, push in commanded if t > t_last + TIMEOUT_S + 0.3 + 1e-6)
    assert any(push for t, push in commanded)  # (controller/command carries tracking steps)
    print(f"last estimate {max(stamps_before) - t_last:.3f} s and last tracking command "
          f"{max(t for t, push in commanded if push) - t_last:.3f} s after the last pose")
    assert all(np.isfinite(m.pose.covariance).all() for m in odom)


# ------------------------------------------------------------------------- bad input


def test_bad_measurements_are_counted_and_never_reach_the_estimate(tmp_path: Path) -> None:
    """NaN, non-PSD covariances, future, too old, wrong frame, outliers: counted, not fused.

    The good poses are exact and at rest at ``(1, 2, 0.5)``; every bad one that carries numbers
    is 100 m away, so a leak into the filter would show in the published estimate, which must
    stay finite and within 1 mm of the true pose. A late but valid pose (stamped before the
    newest fused one) is fused by stamp (a replay), not rejected. Each input is sent once the
    observer reported the one before handled: no pacing on the wall clock.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseWithCovarianceStamped, Wrench
    from nav_msgs.msg import Odometry

    from usv_msgs_py.qos import ANALYSIS_QOS, COMMAND_QOS, DIAGNOSTICS_QOS

    truth = np.array([1.0, 2.0, 0.5])
    far = truth + [100.0, -100.0, 1.0]
    asymmetric = _LAB_COV.copy()
    asymmetric[0, 1] = 1e-7
    bad = {  # kind -> (diagnostics key, message maker)
        "nan_position": ("invalid_measurements", lambda t: _pose_msg(truth, t)),
        "wrong_frame": ("invalid_measurements", lambda t: _pose_msg(far, t, frame="map")),
        "nan_covariance": ("rejected_non_finite",
                           lambda t: _pose_msg(far, t, np.diag([1e-6, math.nan, 3e-6]))),
        "indefinite": ("rejected_bad_covariance",
                       lambda t: _pose_msg(far, t, np.diag([1e-6, -1e-6, 3e-6]))),
        "asymmetric": ("rejected_bad_covariance", lambda t: _pose_msg(far, t, asymmetric)),
        "future": ("rejected_future", lambda t: _pose_msg(far, t + 5.0)),
        "too_old": ("rejected_too_old", lambda t: _pose_msg(far, t - 5.0)),
        # a 50 m jump reported with the sensor's own 1 mm covariance (multipath, marker swap)
        "outlier": ("rejected_outlier", lambda t: _pose_msg(truth + [50.0, -30.0, 0.0], t)),
    }
    cycles = 2
    expected: dict[str, int] = {}
    for key, _ in bad.values():
        expected[key] = expected.get(key, 0) + cycles
    env = ros_env(84, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        obs = start("observer", node_command(OBSERVER, "-p", "diagnostics_period_s:=0.1",
                                             params_file=None))
        odom = p.record(Odometry, "odom", ANALYSIS_QOS)
        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        pose_pub = p.node.create_publisher(PoseWithCovarianceStamped, "pose", ANALYSIS_QOS)
        wrench_pub = p.node.create_publisher(Wrench, "cmd_wrench", COMMAND_QOS)
        p.spin_until(lambda: pose_pub.get_subscription_count() > 0
                     and wrench_pub.get_subscription_count() > 0, 30, "the observer", [obs])

        def handled() -> int:
            """Inputs the observer has reported handling: fused, refused or rejected."""
            values = diagnostics_values(diags, "usv_observer")
            return sum(int(v) for k, v in values.items() if k == "accepted" or k.startswith(
                ("rejected_", "invalid_")) and k != "rejected_wrench_non_finite")

        def send(publisher, msg) -> None:
            """Publish one input and wait until the observer reports it handled: its
            best-effort queue of 10 never overflows, however slow this machine is."""
            n = handled()
            publisher.publish(msg)
            p.spin_until(lambda: handled() > n, 30, "the input handled", [obs])

        last_good = [0.0]

        def good(k: int = 1) -> None:
            for _ in range(k):
                last_good[0] = _now(p)
                send(pose_pub, _pose_msg(truth, last_good[0]))

        def publish_good() -> None:
            pose_pub.publish(_pose_msg(truth, _now(p)))

        _stream(p, publish_good, lambda: len(odom) > 5, "the first estimates", [obs], 0.05)
        p.spin_until(lambda: handled() > 0, 30, "the first report", [obs])
        nan_wrench = Wrench()
        nan_wrench.force.x = math.nan
        for _ in range(cycles):
            for kind, (_, make) in bad.items():
                msg = make(_now(p))
                if kind == "nan_position":
                    msg.pose.pose.position.x = math.nan
                send(pose_pub, msg)
                good(2)
            # late but valid: before the newest fused pose, within the retained history
            send(pose_pub, _pose_msg(truth, last_good[0] - 0.05))
            send(wrench_pub, nan_wrench)
            good(2)

        def counted() -> bool:
            values = diagnostics_values(diags, "usv_observer")
            return all(int(values.get(k, -1)) == n for k, n in expected.items()) \
                and int(values.get("invalid_wrenches", -1)) == cycles
        _stream(p, publish_good, counted, "every bad input counted", [obs], 0.05)
        values = diagnostics_values(diags, "usv_observer")
    for key in ("rejected_malformed", "rejected_numerical", "rejected_wrench_non_finite",
                "lost_restarts", "implausible_position_jump", "implausible_speed"):
        assert values[key] == "0", key  # nothing counted under a wrong reason
    assert int(values["replays"]) >= cycles and values["health"] == "ok"
    assert int(values["non_finite_estimates"]) == 0
    pose = np.array([[m.pose.pose.position.y, m.pose.pose.position.x] for m in odom])  # NED
    assert all(np.isfinite(m.pose.covariance).all() and np.isfinite(m.twist.covariance).all()
               and math.isfinite(m.twist.twist.linear.x) for m in odom)
    assert np.abs(pose - truth[:2]).max() < 1e-3
    print({k: v for k, v in values.items() if k.startswith(("rejected", "invalid", "replays",
                                                               "accepted"))})


def test_without_the_gate_an_outlier_is_caught_by_the_plausibility_check(tmp_path: Path
                                                                         ) -> None:
    """The gate off (``ekf.outlier_probability: 0``): three 50 m jumps with a 1 mm covariance
    are fused and pull the filter metres away, the failure this guards against. The node's
    last line (the plausibility check) must keep every such estimate off ``odom``: no published
    pose more than 0.5 m from the truth, each caught counted as implausible, the filter
    restarted, and valid output going on afterwards."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry

    from usv_msgs_py.qos import ANALYSIS_QOS, DIAGNOSTICS_QOS

    truth = np.array([1.0, 2.0, 0.5])
    env = ros_env(87, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        obs = start("observer", node_command(OBSERVER, "-p", "diagnostics_period_s:=0.1",
                                             "-p", "ekf.outlier_probability:=0.0",
                                             params_file=None))
        odom = p.record(Odometry, "odom", ANALYSIS_QOS)
        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        pose_pub = p.node.create_publisher(PoseWithCovarianceStamped, "pose", ANALYSIS_QOS)
        p.spin_until(lambda: pose_pub.get_subscription_count() > 0, 30, "the observer", [obs])

        def publish_good() -> None:
            pose_pub.publish(_pose_msg(truth, _now(p)))

        def caught() -> int:
            values = diagnostics_values(diags, "usv_observer")
            return sum(int(v) for k, v in values.items()
                       if k.startswith("implausible_") or k == "non_finite_estimates")

        _stream(p, publish_good, lambda: len(odom) > 5, "the first estimates", [obs], 0.05)
        for n in range(3):
            pose_pub.publish(_pose_msg(truth + [50.0, -30.0, 0.0], _now(p)))
            _stream(p, publish_good, lambda n=n: caught() > n, f"outlier {n + 1} caught",
                    [obs], 0.05)
        count = len(odom)
        _stream(p, publish_good, lambda: len(odom) > count + 5, "estimates again", [obs], 0.05)
        values = diagnostics_values(diags, "usv_observer")
    pose = np.array([[m.pose.pose.position.y, m.pose.pose.position.x] for m in odom])  # NED
    assert np.hypot(*(pose - truth[:2]).T).max() < 0.5
    assert caught() == 3 and values["rejected_outlier"] == "0"
    assert np.abs(pose[-5:] - truth[:2]).max() < 1e-3


# ------------------------------------------------------------------ bad parameters


@pytest.mark.parametrize(("module", "args", "needle"), [
    (SIMULATOR, ["-p", "sensor.rate_hz:=0.5"], "sensor.rate_hz"),
    (SIMULATOR, ["-p", "sensor.enabled:=true", "-p", "sensor.mode:=gps"], "sensor.mode"),
    (OBSERVER, ["-p", "publish_rate_hz:=0.0"], "publish_rate_hz"),
    (OBSERVER, ["-p", "ekf.max_step_s:=1.0"], "ekf.max_step_s"),
    (OBSERVER, ["-p", "input:=imu"], "input"),
])
def test_bad_sensor_or_observer_parameter_stops_with_one_line(tmp_path: Path, module, args,
                                                              needle) -> None:
    import subprocess

    from rostest import REPO

    env = ros_env(84, tmp_path)
    proc = subprocess.run(node_command(module, *args, params_file=None), cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and needle in errors[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_publish_on_measurement_answers_each_fused_pose_once(tmp_path: Path) -> None:
    """``publish_on: measurement``: one estimate after each fused measurement, stamped with its
    arrival on the node clock (never before the measurement's own stamp), none for a refused
    one and none between measurements. Each pose is sent once the one before was answered."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry

    from usv_msgs_py.qos import ANALYSIS_QOS, DIAGNOSTICS_QOS

    truth = np.array([1.0, 2.0, 0.5])
    env = ros_env(44, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        obs = start("observer", node_command(OBSERVER, "-p", "publish_on:=measurement", "-p",
                                             "diagnostics_period_s:=0.1", params_file=None))
        odom = p.record(Odometry, "odom", ANALYSIS_QOS)
        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        pose_pub = p.node.create_publisher(PoseWithCovarianceStamped, "pose", ANALYSIS_QOS)
        p.spin_until(lambda: pose_pub.get_subscription_count() > 0, 30, "the observer", [obs])
        # warm-up: an estimate sent before the observer's writer matched this probe is lost,
        # so poses go until one estimate came back, then the counts start from a report
        while not odom:
            pose_pub.publish(_pose_msg(truth, _now(p)))
            p.spin_for(0.2)  # pacing only: the next pose if no estimate came
            assert obs.proc.poll() is None, obs.text()[-2000:]
        p.spin_until(lambda: int(diagnostics_values(diags, "usv_observer").get("accepted", 0))
                     > 0, 30, "the warm-up reported", [obs])
        p.spin_for(0.3)  # (a warm-up pose still in flight is reported meanwhile)
        base = diagnostics_values(diags, "usv_observer")
        n0 = len(odom)
        sent = []
        for k in range(12):
            n = len(odom)
            sent.append(_now(p))
            pose_pub.publish(_pose_msg(truth, sent[-1]))
            p.spin_until(lambda n=n: len(odom) > n, 30, f"the estimate after pose {k}", [obs])
        refused = _pose_msg(truth, _now(p))
        refused.pose.pose.position.x = math.nan
        pose_pub.publish(refused)
        p.spin_until(lambda: diagnostics_values(diags, "usv_observer").get(
            "invalid_measurements") == "1", 30, "the refusal counted", [obs])
        p.spin_for(0.3)  # nothing is due: no timer, no measurement
        values = diagnostics_values(diags, "usv_observer")
    accepted, published = (int(values[k]) - int(base[k]) for k in ("accepted", "published"))
    odom = odom[n0:]
    assert len(odom) == len(sent) == accepted == published
    stamps = [_stamp(m) for m in odom]
    assert all(s >= t for s, t in zip(stamps, sent))  # wall-clock order
    assert stamps == sorted(stamps)
    pose = np.array([[m.pose.pose.position.y, m.pose.pose.position.x] for m in odom])  # NED
    assert np.abs(pose - truth[:2]).max() < 1e-3
