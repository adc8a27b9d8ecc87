"""The main job (``usv demo``): the paper scenario in lockstep over DDS, one bag per controller.

For each controller four processes run on their own ``ROS_DOMAIN_ID`` with localhost-only
discovery: ``usv_recorder`` (every topic into ``<out>/bags/<controller>``), ``usv_trajectory``
(latched reference path), ``usv_controller`` (triggered by odometry) and ``usv_simulator`` in
lockstep (one control period per command, ending at the scenario's duration). The simulator
publishes its first state only when the recorder and the controller subscribe, and the
controller sends its first command only when the simulator and the recorder subscribe, so
the bag holds the run from its first step. Metrics, figures and the report are then computed
from the bags alone (:func:`usv_control.bags.runlog.runlog_from_bag`), with the same code as the
offline experiment.

A scenario with ``input_mode: actuators`` and a ``usv_allocator`` section (the lab vessel,
docs/actuators.md) runs the offline experiment's plan instead (each controller with each
anti-windup mode of ``usv_experiment.anti_windup``, named as ``usv experiment`` names them)
and adds ``usv_allocator`` to each run: the chain controller -> allocator -> simulator in
lockstep, the allocator answering each request at the state it was computed for (``lockstep``:
its surge speed and stamp, one control period of rate window, as offline;
:mod:`usv_control.nodes.allocator`) and on the simulator's clock for its input timeout
(``use_sim_time``), the controller fed back the achieved wrench and, as the offline loop,
stepping on a state only once the achieved wrench of its last command is in
(:mod:`usv_control.nodes.controller`). The bags then also hold ``actuator_commands``,
``actuator_states`` and ``allocator/achieved_wrench``, from which the report's actuator
section is computed (:func:`actuator_trace_from_bag`).
"""

from __future__ import annotations

import dataclasses
import json
import queue
import shutil
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from usv_control.analysis.runlog import RunLog
from usv_control.apps.bringup import (
    LOCKSTEP_WATCHDOG_S,
    STACK_TOPICS,
    NodeDied,
    NodeSpec,
    ProcessGroup,
    lockstep_overrides,
    log_tail,
    ros_environment,
    wait_for,
)
from usv_control.apps.experiment import plan_runs, write_outputs
from usv_control.bags.reader import read_bag
from usv_control.bags.runlog import runlog_from_bag
from usv_control.bags.topics import namespaced
from usv_control.config.nodes import InputMode
from usv_control.config.scenario import Scenario, load_scenario
from usv_control.control.allocation import AllocatorConfig
from usv_msgs_py.conventions import InvalidMessage
from usv_msgs_py.joint_state import actuators_from_joint_state
from usv_msgs_py.stamps import time_to_nanoseconds
from usv_msgs_py.wrench import tau_from_wrench_stamped

__all__ = ["ACTUATOR_TOPICS", "PER_STEP_TOPICS", "Cancelled", "DemoSettings", "actuated",
           "actuator_trace_from_bag", "lockstep_run", "run_demo"]

#: What an actuated run records besides :data:`STACK_TOPICS` (relative names), one message
#: per step each.
ACTUATOR_TOPICS = ("actuator_commands", "actuator_states", "allocator/achieved_wrench")
#: The topics of :data:`STACK_TOPICS` with one message per step: the recorder reports how many
#: it wrote of each (``progress_topics``) and the simulator waits when it is too far behind.
PER_STEP_TOPICS = ("odom", "cmd_wrench", "controller/command")

Progress = Callable[[str], None]


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


@dataclasses.dataclass(frozen=True)
class DemoSettings:
    """Knobs of the DDS runs (not of the control problem).

    Attributes:
        domain: First ``ROS_DOMAIN_ID``: the runs use ``domain`` to
            ``domain + parallel - 1``, each domain for one run at a time (a run takes a free
            one and gives it back when its nodes have exited).
        ground_truth_decimation: Simulator publishes ``ground_truth/*`` every n-th state
            (None: at most 100 Hz, i.e. ``round(rate / 100)``, so a 100 Hz run records every
            state and its metrics are the offline run's to the last digit).
        diagnostics_decimation: Controller publishes ``controller/*`` vectors every n-th step
            (None: at most 100 Hz, as above).
        watchdog_s: Simulator command watchdog [s] (wall time).
        timeout_factor: A run is aborted after ``duration * timeout_factor + 60`` s of wall time.
        parallel: Runs at a time (each on its own domain). A lockstep loop waits on DDS
            wake-ups more than it computes, so two runs share two cores well.
        max_recorder_lag: The simulator holds a step while it would be more than this many
            steps ahead of what the recorder has written on every per-step topic (the
            recorder's ``~/progress``; 0: never wait). Below the subscription depth (1000),
            so every bag holds every step whatever the recorder's CPU share.
    """

    domain: int = 60
    ground_truth_decimation: int | None = None
    diagnostics_decimation: int | None = None
    watchdog_s: float = LOCKSTEP_WATCHDOG_S
    timeout_factor: float = 20.0
    parallel: int = 2
    max_recorder_lag: int = 200


class Cancelled(RuntimeError):
    """The demo was interrupted (SIGINT/SIGTERM): every run stops its nodes."""


def actuated(scenario: Scenario) -> bool:
    """The scenario drives the actuators through ``usv_allocator`` (the lab vessel)."""
    return (scenario.simulator_node.input_mode is InputMode.ACTUATORS
            and scenario.allocator is not None)


def lockstep_run(scenario_file: Path, scenario: Scenario, controller: str, bag: Path,
                 log_dir: Path, domain: int, settings: DemoSettings = DemoSettings(),
                 progress: Progress | None = _stderr, namespace: str | None = None,
                 cancel: threading.Event | None = None, label: str | None = None,
                 controller_overrides: Mapping[str, str] | None = None) -> dict:
    """Run one controller in lockstep over DDS and record the bag.

    With an :func:`actuated` scenario ``usv_allocator`` runs too (``lockstep``: each request at
    its state's stamp and surge speed; its input timeout on the simulator's clock),
    the controller with ``achieved_wrench_feedback`` (each step waits for the achieved
    wrench of the last command), the simulator's start gate counts the allocator, and the
    actuator topics (:data:`ACTUATOR_TOPICS`) are recorded.

    Args:
        scenario_file: Parameter file every node reads.
        scenario: The scenario loaded from it (with any duration override).
        controller: The law (``usv_controller.controller``).
        bag: Bag folder to record into.
        log_dir: Node logs.
        domain: ``ROS_DOMAIN_ID`` of this run.
        settings: Decimations, watchdog and timeouts.
        progress: Where progress lines go (None: silent).
        namespace: Namespace of every node, or None.
        cancel: Set to stop the run (Ctrl-C of the demo).
        label: Name in progress lines (default ``controller``).
        controller_overrides: Extra ``usv_controller`` parameters (e.g. ``anti_windup``),
            values in YAML syntax.

    Returns:
        ``{"wall_time_s", "real_time_factor", "exit_codes"}``.

    Raises:
        NodeDied: A node failed (the message ends with its last log lines).
        TimeoutError: The run did not finish in time.
    """
    duration = scenario.experiment.duration_s
    rate = scenario.controller_node.rate_hz
    horizon = max(scenario.trajectory_node.horizon_s, duration + 1.0)
    env = ros_environment(domain, localhost=True, log_dir=log_dir / "ros")
    echo = None
    if progress is not None:
        def echo(line: str) -> None:
            if line.startswith("[usv_simulator]") or "ERROR" in line or "FATAL" in line:
                progress(f"  [{label or controller}] {line.split('] ', 1)[-1]}")
    common = {"use_sim_time": "false"}  # lockstep runs on odometry stamps, no /clock needed
    params = lockstep_overrides(rate, recorded=True)
    at_100hz = max(1, round(rate / 100.0))  # the analysis topics at most at 100 Hz
    params["usv_trajectory"].update(common, horizon_s=repr(float(horizon)))
    params["usv_controller"].update(
        common, controller=controller,
        diagnostics_decimation=str(settings.diagnostics_decimation or at_100hz))
    params["usv_controller"].update(controller_overrides or {})
    params["usv_simulator"].update(
        stop_after_s=repr(float(duration)), watchdog_s=repr(settings.watchdog_s),
        ground_truth_decimation=str(settings.ground_truth_decimation or at_100hz),
        max_recorder_lag=str(settings.max_recorder_lag),
        progress_period_s=repr(max(duration / 10.0, 0.1)))
    recorded = STACK_TOPICS
    per_step = PER_STEP_TOPICS  # what the simulator's backpressure counts
    stop_first = ["usv_controller", "usv_trajectory"]
    if actuated(scenario):
        # the allocator's rate window and input timeout on the simulator's clock: one control
        # period per request, as offline, and a stalled loop is no input timeout
        params["usv_allocator"] = {"use_sim_time": "true", "autostart": "true",
                                   "lockstep": "true"}
        params["usv_controller"].setdefault("achieved_wrench_feedback", "true")
        # the first state only once the allocator listens too (it needs the surge speed)
        params["usv_simulator"]["min_odom_subscribers"] = "3"
        recorded = STACK_TOPICS + ACTUATOR_TOPICS
        per_step = PER_STEP_TOPICS + ACTUATOR_TOPICS
        stop_first.append("usv_allocator")
    nodes = [NodeSpec(node, scenario_file, p, namespace) for node, p in params.items()]
    start = time.perf_counter()
    with ProcessGroup(env, log_dir, echo) as group:
        def yaml_list(names: Sequence[str]) -> str:
            return "[" + ", ".join(f"'{t}'" for t in names) + "]"

        group.start(NodeSpec("usv_recorder", overrides={
            "output": str(bag), "topics": yaml_list(recorded),
            "progress_topics": yaml_list(per_step), **common}, namespace=namespace))
        wait_for(lambda: any(bag.glob("*.mcap")), 30.0, "the recorder to open the bag", group,
                 cancel, Cancelled)
        simulator = [spec for spec in nodes if spec.node == "usv_simulator"]
        for spec in nodes:
            if spec.node != "usv_simulator" or not actuated(scenario):
                group.start(spec)
        if actuated(scenario):
            # the allocator's topics are no start gate of any node: the simulator starts only
            # once the recorder records them, so the bag holds every actuator command
            wanted = [f"recording {namespaced(namespace or '', t)} " for t in ACTUATOR_TOPICS
                      if t != "actuator_states"]
            wait_for(lambda: all(w in group.log_text("usv_recorder") for w in wanted), 60.0,
                     "the recorder to record the allocator's topics", group, cancel, Cancelled)
            group.start(simulator[0])
        timeout = duration * settings.timeout_factor + 60.0
        wait_for(lambda: group.returncode("usv_simulator") is not None, timeout,
                 f"the simulation of {label or controller} to finish", group, cancel, Cancelled)
        sim_code = group.returncode("usv_simulator")
        if sim_code != 0:
            raise NodeDied(f"usv_simulator exited with code {sim_code}:\n"
                           + log_tail(group.log_text("usv_simulator")))
        wall = time.perf_counter() - start
        codes = group.stop(stop_first)
        codes.update(group.stop(["usv_recorder"], timeout_s=30.0))
    codes["usv_simulator"] = sim_code
    bad = {n: c for n, c in codes.items() if c != 0}
    if bad:
        raise NodeDied(f"nodes exited with errors {bad}; logs in {log_dir}")
    return {"wall_time_s": wall, "real_time_factor": duration / wall, "exit_codes": codes}


def _weighted(e: np.ndarray, w: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(w * e * e, axis=-1))


def actuator_trace_from_bag(bag: str | Path, log: RunLog,
                            allocator: AllocatorConfig | None = None, namespace: str = ""):
    """The :class:`~usv_control.analysis.actuated.ActuatorTrace` of one run, from its bag.

    Rows are the rows of ``log`` (its run read back by :func:`runlog_from_bag`); each row's
    actuator command and achieved wrench are the ``actuator_commands`` and
    ``allocator/achieved_wrench`` stamped with its state's stamp (the allocator's
    ``lockstep`` pairing), the servo states the ``actuator_states`` of that state. ``feasible``
    and ``refused`` are judged as :class:`ThrustAllocator` judges them (its weighted error
    against ``tolerance``, its ``request_limit``); ``applied`` is
    ``ground_truth/applied_wrench`` where recorded (decimated), else NaN.

    Returns:
        The trace, or None when some row has no actuator command or achieved wrench of its
        stamp (the metrics would be of another run).
    """
    from usv_control.analysis.actuated import ActuatorTrace

    cfg = allocator or AllocatorConfig()
    names = {k: namespaced(namespace, k) for k in ("controller/command", *ACTUATOR_TOPICS,
                                                    "ground_truth/applied_wrench")}
    data = read_bag(bag, topics=set(names.values()))

    def by_stamp(topic: str, read) -> dict[int, np.ndarray]:
        out: dict[int, np.ndarray] = {}
        for _, msg in data.get(names[topic], []):
            try:
                out.setdefault(time_to_nanoseconds(msg.header.stamp), read(msg))
            except InvalidMessage:
                continue
        return out

    def wrench(msg) -> np.ndarray:
        return tau_from_wrench_stamped(msg, frame_id=None)[0]

    def joints(msg) -> np.ndarray:
        return actuators_from_joint_state(msg)[0]

    commanded = sorted(by_stamp("controller/command", wrench))
    if not commanded:
        return None
    rows = commanded[0] + np.round(np.asarray(log.t) * 1e9).astype(np.int64)
    series = {k: by_stamp(k, joints if k.startswith("actuator") else wrench)
              for k in ("actuator_commands", "actuator_states", "allocator/achieved_wrench",
                        "ground_truth/applied_wrench")}

    def column(topic: str, m: int) -> np.ndarray:
        values = series[topic]
        return np.array([values.get(int(r), np.full(m, np.nan)) for r in rows], dtype=float)

    commands = column("actuator_commands", 5)
    achieved = column("allocator/achieved_wrench", 3)
    if not (np.isfinite(commands).all() and np.isfinite(achieved).all()):
        return None
    requested = np.asarray(log.tau, float)
    w = np.asarray(cfg.error_weights, float)
    refused = ~np.isfinite(requested).all(axis=1) | (
        np.max(np.abs(requested), axis=1) > cfg.request_limit)
    feasible = ~refused & (_weighted(requested - achieved, w)
                           <= cfg.tolerance * np.maximum(_weighted(requested, w), 1e-3))
    return ActuatorTrace(np.asarray(log.t, float).copy(), requested.copy(), commands, achieved,
                         feasible, refused, column("actuator_states", 5),
                         column("ground_truth/applied_wrench", 3))


def run_demo(scenario_file: str | Path, out_dir: str | Path,
             controllers: Sequence[str] | None = None, duration_s: float | None = None,
             settings: DemoSettings = DemoSettings(), progress: Progress | None = _stderr,
             plots: bool = True) -> dict:
    """Run every controller of the scenario over DDS, then analyse the bags.

    Writes ``<out>/bags/<controller>/`` (rosbag2, MCAP), ``<out>/logs/<controller>/`` (node
    output), ``metrics.json``, the figures and ``report.md``. An :func:`actuated` scenario
    runs the offline experiment's plan (:func:`~usv_control.apps.experiment.plan_runs`: each
    controller with each anti-windup mode, e.g. ``rbf_ftfosmc+freeze``), one bag per run, and
    the report gets the actuator section computed from the bags.

    Returns:
        The content of ``metrics.json`` plus ``"demo"`` (per-run wall times).
    """
    scenario_file = Path(scenario_file)
    scenario = load_scenario(scenario_file)
    changes: dict = {"ablations": ()}
    if controllers is not None:
        changes["controllers"] = tuple(controllers)
    if duration_s is not None:
        changes["experiment"] = dataclasses.replace(scenario.experiment, duration_s=duration_s)
    scenario = dataclasses.replace(scenario, **changes)
    out = Path(out_dir)
    for sub in ("bags", "logs"):
        if (out / sub).exists():
            shutil.rmtree(out / sub)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    specs = {run.name: run for run in plan_runs(scenario)} if actuated(scenario) else {}
    names = list(specs) if specs else list(scenario.controllers)

    free: queue.SimpleQueue[int] = queue.SimpleQueue()
    for j in range(max(1, min(settings.parallel, len(names)))):
        free.put(settings.domain + j)

    def one(i: int) -> dict:
        domain = free.get()
        try:
            return run_one(i, domain)
        finally:
            free.put(domain)

    def run_one(i: int, domain: int) -> dict:
        name = names[i]
        bag = out / "bags" / name
        kind, extra = name, None
        if specs:
            kind, extra = specs[name].controller.kind, {"anti_windup": specs[name].anti_windup}
        if progress is not None:
            progress(f"run {i + 1}/{len(names)}: {name} in lockstep over DDS "
                     f"(ROS_DOMAIN_ID {domain}) -> {bag}")
        info = lockstep_run(scenario_file, scenario, kind, bag, out / "logs" / name,
                            domain, settings, progress, cancel=cancel,
                            label=name, controller_overrides=extra)
        if progress is not None:
            progress(f"  [{name}] {scenario.experiment.duration_s:g} s simulated in "
                     f"{info['wall_time_s']:.1f} s ({info['real_time_factor']:.2f}x real time)")
        return info

    cancel = threading.Event()
    pool = ThreadPoolExecutor(max_workers=max(1, settings.parallel))
    try:
        futures = [pool.submit(one, i) for i in range(len(names))]
        infos = [f.result() for f in futures]
    except BaseException:  # Ctrl-C, SIGTERM or a failed run: stop every run's nodes
        cancel.set()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    runs = dict(zip(names, infos))
    logs: list[RunLog] = []
    traces: dict = {}
    for name, info in runs.items():
        kind = specs[name].controller.kind if specs else name
        logs.append(runlog_from_bag(out / "bags" / name, name, meta={
            "controller": kind, "description": f"{name} in lockstep over DDS (from its bag)",
            "wall_time_s": info["wall_time_s"], "real_time_factor": info["real_time_factor"]}))
        if specs:
            trace = actuator_trace_from_bag(out / "bags" / name, logs[-1],
                                            specs[name].allocator)
            info["actuator_trace_from_bag"] = trace is not None
            if trace is not None:
                traces[name] = (trace, specs[name])
            elif progress is not None:
                progress(f"  [{name}] WARNING: the bag's actuator commands do not match its "
                         "states one to one; no actuator metrics for this run")
        expected = round(scenario.experiment.duration_s * scenario.controller_node.rate_hz) + 1
        info["steps_in_bag"] = int(logs[-1].t.size)
        info["steps_expected"] = expected
        if progress is not None:
            progress(f"  [{name}] {logs[-1].t.size} of {expected} steps read back from the bag"
                     + ("" if logs[-1].t.size == expected else
                        " (WARNING: the recorder missed some; metrics use what it kept)"))
    result = write_outputs(scenario, logs, out, progress, plots, traces or None)
    total = time.perf_counter() - t0
    result["demo"] = {"total_wall_time_s": total, "runs": runs,
                      "settings": dataclasses.asdict(settings)}
    (out / "demo.json").write_text(json.dumps(result["demo"], indent=2) + "\n")
    if progress is not None:
        progress(f"demo finished in {total:.1f} s -> {out}")
    return result
