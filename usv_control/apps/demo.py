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
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from usv_control.analysis.runlog import RunLog
from usv_control.apps.bringup import (
    STACK_TOPICS,
    NodeDied,
    NodeSpec,
    ProcessGroup,
    lockstep_overrides,
    ros_environment,
)
from usv_control.apps.experiment import write_outputs
from usv_control.bags.runlog import runlog_from_bag
from usv_control.config.scenario import Scenario, load_scenario

__all__ = ["Cancelled", "DemoSettings", "lockstep_run", "run_demo"]

Progress = Callable[[str], None]


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


@dataclasses.dataclass(frozen=True)
class DemoSettings:
    """Knobs of the DDS runs (not of the control problem).

    Attributes:
        domain: ``ROS_DOMAIN_ID`` of the first run; run ``i`` uses ``domain + i``.
        ground_truth_decimation: Simulator publishes ``ground_truth/*`` every n-th state.
        diagnostics_decimation: Controller publishes ``controller/*`` vectors every n-th step.
        watchdog_s: Simulator command watchdog [s] (wall time).
        timeout_factor: A run is aborted after ``duration * timeout_factor + 60`` s of wall time.
        parallel: Runs at a time (each on its own domain). A lockstep loop waits on DDS
            wake-ups more than it computes, so two runs share two cores well.
    """

    domain: int = 60
    ground_truth_decimation: int = 10
    diagnostics_decimation: int = 10
    watchdog_s: float = 5.0
    timeout_factor: float = 20.0
    parallel: int = 2


class Cancelled(RuntimeError):
    """The demo was interrupted (SIGINT/SIGTERM): every run stops its nodes."""


def _wait(cond: Callable[[], bool], timeout_s: float, what: str, group: ProcessGroup,
          cancel: threading.Event | None = None) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if cancel is not None and cancel.is_set():
            raise Cancelled(f"interrupted while waiting for {what}")
        group.follow()
        failed = {n: c for n, c in group.exited().items() if c != 0}
        if failed:
            name = next(iter(failed))
            raise NodeDied(f"{name} exited with code {failed[name]} while waiting for {what}:\n"
                           + _tail(group.log_text(name)))
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(0.02)


def _tail(text: str, lines: int = 15) -> str:
    return "\n".join("    " + s for s in text.splitlines()[-lines:])


def lockstep_run(scenario_file: Path, scenario: Scenario, controller: str, bag: Path,
                 log_dir: Path, domain: int, settings: DemoSettings = DemoSettings(),
                 progress: Progress | None = _stderr, namespace: str | None = None,
                 cancel: threading.Event | None = None) -> dict:
    """Run one controller in lockstep over DDS and record the bag.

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
    # The recorded runs keep the single-threaded executor unless told otherwise: with the
    # events executor the lockstep pair outruns the recorder on two cores and a bag lost
    # 944 of 63 001 steps (docs/performance.md); a complete bag matters more than speed here.
    env.setdefault("USV_EXECUTOR", "single_threaded")
    echo = None
    if progress is not None:
        def echo(line: str) -> None:
            if line.startswith("[usv_simulator]") or "ERROR" in line or "FATAL" in line:
                progress(f"  [{controller}] {line.split('] ', 1)[-1]}")
    common = {"use_sim_time": "false"}  # lockstep runs on odometry stamps, no /clock needed
    params = lockstep_overrides(rate, recorded=True)
    params["usv_trajectory"].update(common, horizon_s=repr(float(horizon)))
    params["usv_controller"].update(
        common, controller=controller,
        diagnostics_decimation=str(settings.diagnostics_decimation))
    params["usv_simulator"].update(
        stop_after_s=repr(float(duration)), watchdog_s=repr(settings.watchdog_s),
        ground_truth_decimation=str(settings.ground_truth_decimation),
        progress_period_s=repr(max(duration / 10.0, 0.1)))
    nodes = [NodeSpec(node, scenario_file, p, namespace) for node, p in params.items()]
    start = time.perf_counter()
    with ProcessGroup(env, log_dir, echo) as group:
        topics = "[" + ", ".join(f"'{t}'" for t in STACK_TOPICS) + "]"
        group.start(NodeSpec("usv_recorder", overrides={
            "output": str(bag), "topics": topics, **common}, namespace=namespace))
        _wait(lambda: any(bag.glob("*.mcap")), 30.0, "the recorder to open the bag", group,
              cancel)
        for spec in nodes:
            group.start(spec)
        timeout = duration * settings.timeout_factor + 60.0
        _wait(lambda: group.returncode("usv_simulator") is not None, timeout,
              f"the simulation of {controller} to finish", group, cancel)
        sim_code = group.returncode("usv_simulator")
        if sim_code != 0:
            raise NodeDied(f"usv_simulator exited with code {sim_code}:\n"
                           + _tail(group.log_text("usv_simulator")))
        wall = time.perf_counter() - start
        codes = group.stop(["usv_controller", "usv_trajectory"])
        codes.update(group.stop(["usv_recorder"], timeout_s=30.0))
    codes["usv_simulator"] = sim_code
    bad = {n: c for n, c in codes.items() if c != 0}
    if bad:
        raise NodeDied(f"nodes exited with errors {bad}; logs in {log_dir}")
    return {"wall_time_s": wall, "real_time_factor": duration / wall, "exit_codes": codes}


def run_demo(scenario_file: str | Path, out_dir: str | Path,
             controllers: Sequence[str] | None = None, duration_s: float | None = None,
             settings: DemoSettings = DemoSettings(), progress: Progress | None = _stderr,
             plots: bool = True) -> dict:
    """Run every controller of the scenario over DDS, then analyse the bags.

    Writes ``<out>/bags/<controller>/`` (rosbag2, MCAP), ``<out>/logs/<controller>/`` (node
    output), ``metrics.json``, the figures and ``report.md``.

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
    names = list(scenario.controllers)

    def one(i: int) -> dict:
        name = names[i]
        bag = out / "bags" / name
        if progress is not None:
            progress(f"run {i + 1}/{len(names)}: {name} in lockstep over DDS "
                     f"(ROS_DOMAIN_ID {settings.domain + i}) -> {bag}")
        info = lockstep_run(scenario_file, scenario, name, bag, out / "logs" / name,
                            settings.domain + i, settings, progress, cancel=cancel)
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
    for name, info in runs.items():
        logs.append(runlog_from_bag(out / "bags" / name, name, meta={
            "controller": name, "description": f"{name} in lockstep over DDS (from its bag)",
            "wall_time_s": info["wall_time_s"], "real_time_factor": info["real_time_factor"]}))
        expected = round(scenario.experiment.duration_s * scenario.controller_node.rate_hz) + 1
        info["steps_in_bag"] = int(logs[-1].t.size)
        info["steps_expected"] = expected
        if progress is not None:
            progress(f"  [{name}] {logs[-1].t.size} of {expected} steps read back from the bag"
                     + ("" if logs[-1].t.size == expected else
                        " (WARNING: the recorder missed some; metrics use what it kept)"))
    result = write_outputs(scenario, logs, out, progress, plots)
    total = time.perf_counter() - t0
    result["demo"] = {"total_wall_time_s": total, "runs": runs,
                      "settings": dataclasses.asdict(settings)}
    (out / "demo.json").write_text(json.dumps(result["demo"], indent=2) + "\n")
    if progress is not None:
        progress(f"demo finished in {total:.1f} s -> {out}")
    return result
