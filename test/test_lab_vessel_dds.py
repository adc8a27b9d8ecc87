"""The lab vessel over DDS: controller -> allocator -> actuated simulator in lockstep.

Real processes (``usv demo``'s :func:`lockstep_run`: recorder, trajectory, controller,
allocator, simulator) on domains 2 and 3 with localhost discovery; the bag read back must be
the offline :func:`usv_control.analysis.actuated.simulate_actuated` run of the same settings,
bit for bit. Same controller, anti-windup mode, allocator weights and actuator model; the
lockstep rules make the inputs of every step those of the offline loop: the allocator answers
each request at its state's surge speed and stamp over exactly one control period
(``lockstep``), and the controller steps on state k+1 only once the achieved wrench of command
k is in. The offline loop of the ``path`` pipeline gives its controller what the messages
carry (:mod:`usv_msgs_py.wire`: headings through a quaternion, times to the nanosecond, the
reference through a Path), so nothing differs, not even round-off.

That matters because the loop is saturated: it amplifies 1e-16 of heading round-off until a
discrete decision flips (before the wire twin, RBF-FTFOSMC+back_calculation's states left
1e-9 at 9 s and its lap RMSE differed by 0.7 %). So one run is compared over the whole lap,
with its metrics, and one over its first 3 s. The anti-windup feedback makes the comparison
sharp: with ``back_calculation`` or ``freeze`` the achieved wrench of step k changes step
k+1, and the requests saturate, so a step taken before the achieved wrench arrived, or a
request allocated at another state's surge speed, would differ from the offline loop by far
more (checked against the offline run without anti-windup).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from rostest import REPO, assert_within_limits

from usv_control.analysis.metrics import compute_metrics
from usv_control.apps.demo import DemoSettings, actuator_trace_from_bag, lockstep_run
from usv_control.apps.experiment import plan_runs, reference_for, simulate_run
from usv_control.bags.reader import read_bag
from usv_control.bags.runlog import runlog_from_bag
from usv_control.config.scenario import ReferencePipeline, load_scenario

LAB = REPO / "config" / "scenarios" / "lab_vessel.yaml"
SHORT = 3.0
#: (controller, anti-windup mode, ROS_DOMAIN_ID, duration [s]: None = the scenario's lap)
#: both laws have adaptive memory the anti-windup acts on (RBF weights, AFNTSMC's adaptive gain);
#: FTFOSMC has none (its surface integral is left alone by default), so freeze would change nothing
RUNS = [("rbf_ftfosmc", "back_calculation", 2, None), ("afntsmc", "freeze", 3, SHORT)]


def _scenario(kind: str, mode: str, duration: float | None = SHORT):
    sc = load_scenario(LAB)
    assert sc.experiment.reference_pipeline is ReferencePipeline.PATH
    exp = dataclasses.replace(sc.experiment, duration_s=duration or sc.experiment.duration_s)
    return dataclasses.replace(sc, experiment=exp, ablations=(), controllers=(kind,),
                               anti_windup_variants=(mode,))


def _offline(kind: str, mode: str, duration: float | None = SHORT):
    sc = _scenario(kind, mode, duration)
    (run,) = plan_runs(sc)
    return run, *simulate_run(run, reference_for(sc), sc.experiment.duration_s,
                              1.0 / sc.controller_node.rate_hz, progress=None, wire=True)


@pytest.fixture(scope="module", params=RUNS, ids=[f"{k}+{m}" for k, m, _, _ in RUNS])
def lab_run(request, tmp_path_factory):
    kind, mode, domain, duration = request.param
    tmp = tmp_path_factory.mktemp(f"lab_{kind}")
    settings = DemoSettings(ground_truth_decimation=1, diagnostics_decimation=1)
    sc = _scenario(kind, mode, duration)
    info = lockstep_run(LAB, sc, kind, tmp / "bag", tmp / "logs", domain, settings,
                        progress=None, controller_overrides={"anti_windup": mode})
    return kind, mode, duration, tmp / "bag", info


def _cmd(msg) -> np.ndarray:
    from usv_msgs_py.joint_state import actuators_from_joint_state

    return actuators_from_joint_state(msg)[0]


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def test_lab_vessel_over_dds_is_the_offline_loop_bit_for_bit(lab_run) -> None:
    kind, mode, duration, bag, info = lab_run
    assert info["exit_codes"] == dict.fromkeys(
        ("usv_controller", "usv_trajectory", "usv_allocator", "usv_recorder",
         "usv_simulator"), 0)
    run, offline, trace = _offline(kind, mode, duration)
    dds = runlog_from_bag(bag, run.name)
    steps = round(_scenario(kind, mode, duration).experiment.duration_s * 100) + 1
    assert dds.t.size == offline.t.size == steps  # every step in the bag
    for field in ("t", "eta", "nu", "tau", "x_r", "error"):
        assert _same(getattr(dds, field), getattr(offline, field)), field
    # the actuator side, row by row from the bag's stamps
    bag_trace = actuator_trace_from_bag(bag, dds, run.allocator)
    assert bag_trace is not None
    for field in ("commands", "achieved", "actuators", "feasible"):
        assert _same(getattr(bag_trace, field), getattr(trace, field)), field
    assert not trace.feasible.all()  # it saturated: the anti-windup had work to do
    # nothing beyond the limits was published: the law's clip, the actuators' range
    assert_within_limits(dds.tau, run.controller.common.saturation)
    a = np.array([_cmd(m) for _, m in read_bag(bag, topics={"/actuator_commands"})
                  ["/actuator_commands"]])
    lo, hi = run.actuators.lower, run.actuators.upper
    assert np.all((a >= lo - 1e-12) & (a <= hi + 1e-12))


def test_a_lap_over_dds_has_the_offline_metrics(lab_run) -> None:
    kind, mode, duration, bag, _ = lab_run
    if duration is not None:
        pytest.skip("the short run: its lap is not run")
    sc = _scenario(kind, mode, None)
    run, offline, _ = _offline(kind, mode, None)
    dds = runlog_from_bag(bag, run.name)
    kw = {"position_band": sc.experiment.position_band_m,
          "heading_band": sc.experiment.heading_band_rad,
          "steady_window_s": sc.experiment.steady_window_s}
    got, want = compute_metrics(dds, **kw), compute_metrics(offline, **kw)
    assert json.dumps(got, sort_keys=True) == json.dumps(want, sort_keys=True)
    assert want["rmse_position_m"] > 0.1  # the saturated loop: no round-off could hide here


def test_the_feedback_decides_the_steps(lab_run) -> None:
    """Without the achieved wrench in time the loop would be another one: far off offline."""
    kind, mode, _, _, _ = lab_run
    _, with_aw, _ = _offline(kind, mode)
    _, without, _ = _offline(kind, "none")
    assert _rel(without.tau, with_aw.tau) > 1e-4


def test_every_request_answered_once_and_no_step_waited_in_vain(lab_run) -> None:
    kind, mode, duration, bag, _ = lab_run
    data = read_bag(bag, topics={"/controller/command", "/actuator_commands",
                                 "/allocator/achieved_wrench", "/actuator_states",
                                 "/diagnostics"})
    steps = round(_scenario(kind, mode, duration).experiment.duration_s * 100) + 1

    def stamps(topic: str) -> list[int]:
        return [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                for _, m in data[topic]]

    commanded = stamps("/controller/command")
    assert commanded == [10_000_000 * k for k in range(steps)]
    # the allocator, on the simulator's clock, stamps each answer with its state's time;
    # the controller's shutdown zero is answered once more at the final stamp
    for topic in ("/actuator_commands", "/allocator/achieved_wrench"):
        assert stamps(topic)[:steps] == commanded
        assert len(stamps(topic)) <= steps + 1
    assert sorted(set(stamps("/actuator_states"))) == commanded
    reports = [{kv.key: kv.value for kv in s.values}
               for _, m in data["/diagnostics"] for s in m.status if "usv_controller" in s.name]
    assert reports, "no controller diagnostics recorded"
    last = reports[-1]
    assert last["achieved_timeouts"] == "0"
    assert int(last["achieved_wrenches"]) <= int(last["steps"])
    allocator = [{kv.key: kv.value for kv in s.values} for _, m in data["/diagnostics"]
                 for s in m.status if "usv_allocator" in s.name]
    assert allocator and allocator[-1]["skipped_states"] == "0"
