"""The lab vessel over DDS (issue 9): controller -> allocator -> actuated simulator in lockstep.

Real processes (``usv demo``'s :func:`lockstep_run`: recorder, trajectory, controller,
allocator, simulator) on domains 2 and 3 with localhost discovery; the bag read back must be
the offline :func:`usv_control.analysis.actuated.simulate_actuated` run of the same settings
step for step. Same controller, anti-windup mode, reference pipeline (the sampled path the
trajectory node publishes), allocator weights and actuator model; the lockstep rules make the
inputs of every step those of the offline loop: the allocator answers each request at its
state's surge speed and stamp over exactly one control period (``lockstep``), and the
controller steps on state k+1 only once the achieved wrench of command k is in. What still
differs is the message conversion of the headings (yaw through a quaternion and ENU, ~1e-16
rad per state and per reference pose; positions, velocities and wrenches only change sign).
That round-off stays round-off in the states (bound 1e-9 m, rad, m/s); the controllers'
integrals and adaptation carry it into the commands (measured 3e-9 relative over 3 s, bound
1e-7 relative), and at the lift peak a rudder angle is the inverse of a flat curve, so 1e-16
of lift is ~1e-8 rad of angle (bound 1e-6 on the actuator commands and states, rad/s and rad,
against propeller speeds of ~200 rad/s; 1e-8 N on the achieved wrench).

The anti-windup feedback makes the comparison sharp: with ``back_calculation`` or ``freeze``
the achieved wrench of step k changes step k+1, and in these first seconds the requests
saturate, so a step taken before the achieved wrench arrived, or a request allocated at
another state's surge speed, would differ from the offline loop by far more than the bounds
(checked against the offline run without anti-windup).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from rostest import REPO

from usv_control.apps.demo import DemoSettings, actuator_trace_from_bag, lockstep_run
from usv_control.apps.experiment import plan_runs, reference_for, simulate_run
from usv_control.bags.reader import read_bag
from usv_control.bags.runlog import runlog_from_bag
from usv_control.config.scenario import ReferencePipeline, load_scenario

LAB = REPO / "config" / "scenarios" / "lab_vessel.yaml"
DURATION = 3.0
#: (controller, anti-windup mode, ROS_DOMAIN_ID)
RUNS = [("rbf_ftfosmc", "back_calculation", 2), ("ftfosmc", "freeze", 3)]


def _scenario(kind: str, mode: str):
    sc = load_scenario(LAB)
    exp = dataclasses.replace(sc.experiment, duration_s=DURATION,
                              reference_pipeline=ReferencePipeline.PATH)
    return dataclasses.replace(sc, experiment=exp, ablations=(), controllers=(kind,),
                               anti_windup_variants=(mode,))


def _offline(kind: str, mode: str):
    sc = _scenario(kind, mode)
    (run,) = plan_runs(sc)
    return run, *simulate_run(run, reference_for(sc), DURATION,
                              1.0 / sc.controller_node.rate_hz, progress=None)


@pytest.fixture(scope="module", params=RUNS, ids=[f"{k}+{m}" for k, m, _ in RUNS])
def lab_run(request, tmp_path_factory):
    kind, mode, domain = request.param
    tmp = tmp_path_factory.mktemp(f"lab_{kind}")
    settings = DemoSettings(ground_truth_decimation=1, diagnostics_decimation=1)
    info = lockstep_run(LAB, _scenario(kind, mode), kind, tmp / "bag", tmp / "logs", domain,
                        settings, progress=None, controller_overrides={"anti_windup": mode})
    return kind, mode, tmp / "bag", info


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def test_lab_vessel_over_dds_matches_offline_step_for_step(lab_run) -> None:
    kind, mode, bag, info = lab_run
    assert info["exit_codes"] == dict.fromkeys(
        ("usv_controller", "usv_trajectory", "usv_allocator", "usv_recorder",
         "usv_simulator"), 0)
    run, offline, trace = _offline(kind, mode)
    dds = runlog_from_bag(bag, run.name)
    steps = round(DURATION * 100) + 1
    assert dds.t.size == offline.t.size == steps  # every step in the bag
    np.testing.assert_allclose(dds.t, offline.t, rtol=0, atol=1e-12)
    assert np.max(np.abs(dds.eta - offline.eta)) < 1e-9
    assert np.max(np.abs(dds.nu - offline.nu)) < 1e-9
    assert _rel(dds.tau, offline.tau) < 1e-7
    # the actuator side, row by row from the bag's stamps
    bag_trace = actuator_trace_from_bag(bag, dds, run.allocator)
    assert bag_trace is not None
    assert np.max(np.abs(bag_trace.commands - trace.commands)) < 1e-6
    assert np.max(np.abs(bag_trace.achieved - trace.achieved)) < 1e-8
    assert np.max(np.abs(bag_trace.actuators - trace.actuators)) < 1e-6
    np.testing.assert_array_equal(bag_trace.feasible, trace.feasible)
    assert not trace.feasible.all()  # it saturated: the anti-windup had work to do


def test_the_feedback_decides_the_steps(lab_run) -> None:
    """Without the achieved wrench in time the loop would be another one: far off offline."""
    kind, mode, _, _ = lab_run
    _, with_aw, _ = _offline(kind, mode)
    _, without, _ = _offline(kind, "none")
    assert _rel(without.tau, with_aw.tau) > 1e-4


def test_every_request_answered_once_and_no_step_waited_in_vain(lab_run) -> None:
    _, _, bag, _ = lab_run
    data = read_bag(bag, topics={"/controller/command", "/actuator_commands",
                                 "/allocator/achieved_wrench", "/actuator_states",
                                 "/diagnostics"})
    steps = round(DURATION * 100) + 1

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
