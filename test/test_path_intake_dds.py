"""Taking in reference paths does not hold control up, with real processes over DDS.

The controller runs the realtime configuration (config/realtime.yaml: 100 Hz, a step per
odometry message). The probe plays the vessel in round trips: it sends a state, waits for the
command that answers it (``controller/command`` carries the state's stamp) and sends the next,
on a synthetic timeline 10 ms a state, while a helper process (test/path_publisher.py)
publishes large pre-serialized paths at a few hertz. Judged on counts, never on durations:

* every state is answered exactly once, in order, and each answer is the law's (the
  commands are not the zero of a fallback), paths or not;
* ``steps_during_intake``: commands were sent *while* the intake thread was taking a path in:
  during every intake of the 24 000-pose paths (25-60 ms each), during some of the 2 401-pose
  ones (1-8 ms, about one round trip); an intake on the control thread, or one that blocked
  it, leaves this at 0: nothing steps while the work runs;
* every path was taken in or superseded (at least two taken), none refused.

How much the intake delays control in real time (share answered, longest gaps, paths against
none) is a wall-clock A/B and lives in ``bench/bench_path_dds.py``. Domains 53-54.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
from path_publisher import intake_odometry, set_stamp, stamp_ns, start_intake_stack
from rostest import diagnostics_values, probe, processes, ros_env

PERIOD = 0.01          # odometry and control period [s] (config/realtime.yaml)
T0 = 100.0             # odometry time [s] of the first state
PATHS_FOR_S = 4.0      # [s] of wall time over which the helper publishes paths (pacing only)


@pytest.mark.parametrize(("poses", "rate_hz", "domain"), [(2401, 4.0, 53), (24000, 2.0, 54)])
def test_control_goes_on_while_paths_are_taken_in(tmp_path: Path, poses: int, rate_hz: float,
                                                  domain: int) -> None:

    from usv_msgs_py.wrench import tau_from_wrench_stamped

    env = ros_env(domain, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        ctl, helper, commands, diags, odom_pub, go = start_intake_stack(
            p, start, tmp_path, poses, T0, 0.2)
        p.spin_until(lambda: "reference path" in ctl.text(), 60, "the first path", [ctl])

        msg, sent = intake_odometry(T0), []

        def round_trip() -> None:
            """Send the next state and wait for its answer (did it come at all)."""
            ns = round(T0 * 1e9) + len(sent) * round(PERIOD * 1e9)
            set_stamp(msg, ns)
            n = len(commands)
            odom_pub.publish(msg)
            sent.append(ns)
            p.spin_until(lambda: len(commands) > n, 30, f"the answer to state {len(sent)}",
                         [ctl])

        for _ in range(20):  # before any path update
            round_trip()
        schedule = np.arange(0.0, PATHS_FOR_S, 1.0 / rate_hz).tolist()
        part = go.with_suffix(".part")
        part.write_text(json.dumps({"m0": time.monotonic() + 0.1, "schedule": schedule}))
        part.rename(go)  # atomic: the helper never reads half a file
        n_paths = 1 + len(schedule)
        while f"published {n_paths}" not in helper.text():
            round_trip()
            assert helper.proc.poll() is None or f"published {n_paths}" in helper.text(), \
                helper.text()
        for _ in range(100):  # and after the last one (its intake ends meanwhile)
            round_trip()
        n_diags = len(diags)
        p.spin_until(lambda: len(diags) >= n_diags + 2, 30, "the last diagnostics", [ctl])
        values = diagnostics_values(diags, "usv_controller")
        assert ctl.proc.poll() is None, ctl.text()[-2000:]

    # every state answered once, in order, by the law
    assert [stamp_ns(c.header.stamp) for c in commands] == sent
    assert int(values["fallback_steps"]) == 0 and int(values["steps"]) == len(sent)
    tau = np.array([tau_from_wrench_stamped(c)[0] for c in commands])
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau).max(axis=1) > 0.0)
    # control went on while the paths were taken in
    taken, superseded = int(values["paths"]), int(values["superseded_paths"])
    during = int(values["steps_during_intake"])
    print(f"{poses} poses at {rate_hz:g} Hz: {len(sent)} states, {taken} paths taken, "
          f"{superseded} superseded, {during} steps during an intake (last intake "
          f"{values['path_intake_ms']} ms)")
    # a 2 401-pose path takes 1-8 ms, about one round trip: some steps fall inside its
    # intakes; a 24 000-pose path 25-60 ms: steps fall inside every one (the first path was
    # taken in before any state)
    assert during >= (taken - 1 if poses > 10_000 else 1), values
    assert int(values["invalid_path"]) == 0, values
    assert n_paths / 2 <= taken + superseded <= n_paths and taken >= 2, values
