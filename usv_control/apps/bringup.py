"""Start the stack's nodes as separate processes (``usv bringup``).

A small stand-in for ``ros2 launch``, which the PyPI ROS wheels do not provide. Every node
is its own process (``python -m usv_control.nodes.<node> --ros-args ...``, the same code
``ros2 run usv_control <exe>`` starts), reading its section of one scenario file. The group
gets localhost-only discovery and its own ``ROS_DOMAIN_ID`` unless told otherwise, each
node's output goes to ``<log_dir>/<node>.log`` (and, on request, to the terminal with a
prefix), SIGINT/SIGTERM are forwarded to every node, and the group stops, non-zero, when a
node dies. No ``rclpy`` here: this module only manages processes.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

__all__ = ["DEFAULT_DOMAIN", "LOCKSTEP_WATCHDOG_S", "MANAGED_NODES", "NODE_MODULES",
           "RECORDED_LOCKSTEP_GATES", "STACK_TOPICS", "NodeDied", "NodeSpec", "ProcessGroup",
           "clean_shared_memory", "lockstep_overrides", "log_tail", "namespaced_params_file",
           "ros_environment", "run_bringup", "wait_for"]

#: Python module of each node (the console scripts call their ``main``).
NODE_MODULES = {
    "usv_simulator": "usv_control.nodes.simulator",
    "usv_controller": "usv_control.nodes.controller",
    "usv_trajectory": "usv_control.nodes.trajectory",
    "usv_recorder": "usv_control.nodes.recorder",
    "usv_allocator": "usv_control.nodes.allocator",
    "usv_observer": "usv_control.nodes.observer",
    "usv_excite": "usv_control.nodes.excite",
    "usv_foxglove": "usv_control.nodes.foxglove",
}
#: Managed (lifecycle) nodes: ``usv bringup`` takes them through their transitions, in this
#: order (the actuators last). ``usv_allocator`` runs only for a scenario with a
#: ``usv_allocator`` section (see :func:`run_bringup`).
MANAGED_NODES = ("usv_controller", "usv_allocator")
#: Topics of one vessel's stack (relative names), what ``usv demo`` records (no ``/clock``:
#: lockstep runs on message stamps).
STACK_TOPICS = ("odom", "cmd_wrench", "reference_path", "controller/command",
                "controller/tracking_error", "controller/sliding_surface",
                "controller/uncertainty_estimate", "/diagnostics",
                "ground_truth/lumped_uncertainty", "ground_truth/disturbance",
                "ground_truth/applied_wrench")
#: Start gates of a recorded lockstep run: the simulator publishes its first state only when
#: the controller and the recorder subscribe, the controller sends its first command only when
#: the simulator and the recorder do, so the bag holds the run from its first step.
RECORDED_LOCKSTEP_GATES = {
    "usv_simulator": {"min_odom_subscribers": "2", "min_ground_truth_subscribers": "1"},
    "usv_controller": {"min_command_subscribers": "2", "min_diagnostics_subscribers": "1"},
}
#: Simulator watchdog of a lockstep run [s, wall]: long, so that a loaded machine that stalls
#: the loop for seconds changes nothing (only a commander that died trips it).
LOCKSTEP_WATCHDOG_S = 30.0


def lockstep_overrides(rate_hz: float, recorded: bool) -> dict[str, dict[str, str]]:
    """Per-node parameter overrides of a deterministic lockstep run.

    The simulator advances one control period per command, the controller steps on each
    odometry message (its stamps are the clock), the reference starts at t = 0, no wall-clock
    timeout acts on a loop that is only slow (:data:`LOCKSTEP_WATCHDOG_S`); with
    ``recorded`` the start gates of :data:`RECORDED_LOCKSTEP_GATES` are added.
    """
    out = {"usv_trajectory": {"start_at_now": "false", "start_time_s": "0.0"},
           # a stalled loop (a loaded machine) is waited for: no wall-clock timeout acts
           "usv_controller": {"trigger": "odometry", "achieved_wrench_timeout_s": "60.0",
                              # a first command sent before the simulator's subscription is
                              # matched is lost, and the re-published state is a duplicate
                              # the controller does not answer again: the loop would stall
                              "min_command_subscribers": "1"},
           "usv_simulator": {"mode": "lockstep", "odom_rate_hz": repr(float(rate_hz)),
                             "watchdog_s": repr(LOCKSTEP_WATCHDOG_S)}}
    if recorded:
        for node, gates in RECORDED_LOCKSTEP_GATES.items():
            out[node].update(gates)
    return out


#: Domain of ``usv bringup`` when neither ``--domain`` nor ``ROS_DOMAIN_ID`` is given.
DEFAULT_DOMAIN = 42


class NodeDied(RuntimeError):
    """A node of the group exited with a non-zero code."""


@dataclass(frozen=True)
class NodeSpec:
    """One node process.

    Attributes:
        node: Node executable name (a key of :data:`NODE_MODULES`).
        params_file: ROS parameter file (``--params-file``), or None.
        overrides: ``name -> value`` given as ``-p name:=value`` (values in YAML syntax).
        namespace: ROS namespace (``-r __ns:=...``), or None.
    """

    node: str
    params_file: Path | None = None
    overrides: Mapping[str, str] = field(default_factory=dict)
    namespace: str | None = None

    def command(self) -> list[str]:
        """The command line that runs this node with the current interpreter."""
        if self.node not in NODE_MODULES:
            raise ValueError(f"unknown node {self.node!r}; one of {sorted(NODE_MODULES)}")
        cmd = [sys.executable, "-m", NODE_MODULES[self.node], "--ros-args"]
        if self.params_file is not None:
            cmd += ["--params-file", str(self.params_file)]
        if self.namespace:
            cmd += ["-r", f"__ns:={self.namespace}"]
        for name, value in self.overrides.items():
            cmd += ["-p", f"{name}:={value}"]
        return cmd


def ros_environment(domain: int, localhost: bool = True, log_dir: Path | None = None,
                    base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment of a node group: its domain, localhost-only discovery by default.

    Args:
        domain: ``ROS_DOMAIN_ID`` (0-101 with the default Fast DDS port mapping).
        localhost: Restrict discovery to this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE``).
        log_dir: ``ROS_LOG_DIR`` of the nodes (default: unchanged).
        base: Environment to start from (default: ``os.environ``).
    """
    if not 0 <= domain <= 101:
        raise ValueError(f"ROS_DOMAIN_ID must be in [0, 101], got {domain}")
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST" if localhost else "SUBNET"
    env.pop("ROS_STATIC_PEERS", None)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    if log_dir is not None:
        env["ROS_LOG_DIR"] = str(log_dir)
    return env


def clean_shared_memory(env: Mapping[str, str]) -> None:
    """Remove the Fast DDS shared-memory segments that killed processes left behind."""
    fastdds = Path(sys.executable).with_name("fastdds")
    if fastdds.exists():
        subprocess.run([str(fastdds), "shm", "clean"], env=dict(env), timeout=30,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)


_PR_SET_PDEATHSIG = 1


def _libc_prctl() -> Callable[..., int] | None:
    """The C library's ``prctl``, looked up in the launching process (None: there is none)."""
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


def _die_with_parent(parent: int, prctl: Callable[..., int] | None) -> None:  # pragma: no cover
    """In the child before exec: SIGTERM it when the launching thread dies (even by SIGKILL).

    ``PR_SET_PDEATHSIG`` acts on deaths after the call, so a launcher that died between the
    fork and the call (the child already belongs to another process) ends the child here.
    """
    if prctl is not None:
        prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent:
        os._exit(1)


class _Running:
    def __init__(self, spec: NodeSpec, proc: subprocess.Popen, log_path: Path) -> None:
        self.spec, self.proc, self.log_path = spec, proc, log_path
        self.echoed = 0  # bytes of the log already echoed


class ProcessGroup:
    """Node processes started and stopped together.

    Each node's stdout and stderr go straight to ``<log_dir>/<name>.log``; :meth:`follow`
    echoes new lines. Nodes get SIGTERM from Linux if the thread that started them dies
    (``PR_SET_PDEATHSIG``: keep that thread alive as long as the group), also by SIGKILL.

    Args:
        env: Environment of every node (see :func:`ros_environment`).
        log_dir: Where the node logs go.
        echo: Called by :meth:`follow` with each new line, prefixed with ``[name]``.
    """

    def __init__(self, env: Mapping[str, str], log_dir: Path,
                 echo: Callable[[str], None] | None = None) -> None:
        self.env = dict(env)
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.echo = echo
        self._nodes: dict[str, _Running] = {}
        self._prctl = _libc_prctl()  # resolved here: the child only calls it

    def start(self, spec: NodeSpec, name: str | None = None) -> subprocess.Popen:
        """Start one node (in its own session, so only this group signals it)."""
        name = name or spec.node
        if name in self._nodes:
            raise ValueError(f"a node named {name!r} is already in the group")
        log_path = self.log_dir / f"{name}.log"
        die_with_us = partial(_die_with_parent, os.getpid(), self._prctl)
        with log_path.open("wb") as log:
            proc = subprocess.Popen(spec.command(), env=self.env, stdout=log,
                                    stderr=subprocess.STDOUT, start_new_session=True,
                                    preexec_fn=die_with_us)  # noqa: PLW1509
        self._nodes[name] = _Running(spec, proc, log_path)
        return proc

    def follow(self) -> None:
        """Echo the complete lines the nodes wrote since the last call."""
        if self.echo is None:
            return
        for name, r in self._nodes.items():
            with r.log_path.open("rb") as f:
                f.seek(r.echoed)
                chunk = f.read()
            end = chunk.rfind(b"\n") + 1
            if end:
                r.echoed += end
                for line in chunk[:end].decode(errors="replace").splitlines():
                    self.echo(f"[{name}] {line}")

    def returncode(self, name: str) -> int | None:
        """Exit code of a node, None while it runs."""
        return self._nodes[name].proc.poll()

    def exited(self) -> dict[str, int]:
        """Nodes that have exited, with their codes."""
        return {n: r.proc.returncode for n, r in self._nodes.items() if r.proc.poll() is not None}

    def log_text(self, name: str) -> str:
        """Output of a node so far."""
        return (self.log_dir / f"{name}.log").read_text(errors="replace")

    def stop(self, names: Sequence[str] | None = None, timeout_s: float = 10.0) -> dict[str, int]:
        """SIGINT the nodes (default: all), escalating to SIGTERM and SIGKILL after timeouts.

        Recorders are stopped after the other nodes have exited: a node delivers what it
        published before it exits (see :func:`usv_control.nodes.common.run_node`), and the
        recorder must still be there to take it.

        Returns:
            Exit code of every stopped node.
        """
        chosen = [self._nodes[n] for n in (names if names is not None else list(self._nodes))]
        recorders = [r for r in chosen if r.spec.node == "usv_recorder"]
        for batch in ([r for r in chosen if r not in recorders], recorders):
            self._signal_until_exit(batch, timeout_s)
        self.follow()
        if any(r.proc.returncode == -signal.SIGKILL for r in chosen):
            clean_shared_memory(self.env)
        return {name: r.proc.returncode for name, r in self._nodes.items() if r in chosen}

    @staticmethod
    def _signal_until_exit(chosen: Sequence[_Running], timeout_s: float) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [r for r in chosen if r.proc.poll() is None]
            if not alive:
                break
            for r in alive:
                try:
                    r.proc.send_signal(sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + timeout_s
            for r in alive:
                try:
                    r.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


class _LifecycleDriver:
    """Configures (and activates) the managed nodes from a ``usv lifecycle`` process."""

    def __init__(self, nodes: Sequence[str], activate: bool, env: Mapping[str, str],
                 log_dir: Path, say: Callable[[str], None]) -> None:
        self.nodes, self.activate, self.say = nodes, activate, say
        self.log_path = Path(log_dir) / "lifecycle.log"
        with self.log_path.open("wb") as log:
            self.proc = subprocess.Popen(_lifecycle_command(nodes, activate), env=dict(env),
                                         stdout=log, stderr=subprocess.STDOUT)
        self.done: bool | None = None

    def poll(self) -> bool | None:
        """None while it runs; then True once (all transitions done) or False (refused)."""
        if self.done is not None or self.proc.poll() is None:
            return None if self.done is None else True
        self.done = self.proc.returncode == 0
        for line in self.log_path.read_text(errors="replace").splitlines():
            self.say(f"[lifecycle] {line}")
        if self.done and not self.activate:
            for name in self.nodes:
                self.say(f"usv bringup: {name} is configured and inactive (no thrust); arm it "
                         f"with: usv lifecycle set {name} activate (full ROS install: "
                         f"ros2 lifecycle set {name} activate)")
        return self.done

    def stop(self) -> None:
        """End the driver if it still runs (a signal came first)."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


@contextmanager
def forwarded_signals() -> Iterator[list[int]]:
    """Collect SIGINT/SIGTERM while the block runs (the caller stops its nodes)."""
    received: list[int] = []

    def handler(signum: int, frame: object) -> None:
        received.append(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield received
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def _qualified(node: str, namespace: str | None) -> str:
    ns = (namespace or "").strip("/")
    return f"/{ns}/{node}" if ns else f"/{node}"


def namespaced_params_file(scenario: Path, namespace: str | None, out_dir: Path) -> Path:
    """``scenario`` itself, or a copy whose sections apply to nodes in ``namespace``.

    rcl applies a parameter-file section ``usv_controller:`` only to the node
    ``/usv_controller``; for ``/usv1/usv_controller`` the sections must be nested under
    ``usv1:``. Bringup writes that copy into ``out_dir`` rather than asking for two files.
    """
    parts = [p for p in (namespace or "").split("/") if p]
    if not parts:
        return scenario
    import yaml

    doc = yaml.safe_load(scenario.read_text())
    for part in reversed(parts):
        doc = {part: doc}
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / f"params_{'_'.join(parts)}.yaml"
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def _has_section(scenario: Path, node: str) -> bool:
    """True when the parameter file has a section for ``node`` (at its top level)."""
    import yaml

    try:
        doc = yaml.safe_load(Path(scenario).read_text())
    except (OSError, yaml.YAMLError):
        return False  # the nodes report the file's problem themselves
    return isinstance(doc, dict) and node in doc


def _sim_mode(scenario: Path, overrides: Mapping[str, str]) -> tuple[str, bool]:
    """The simulator's mode in this run and whether it publishes ``/clock``."""
    from usv_control.config.scenario import load_scenario

    try:
        node = load_scenario(scenario).simulator_node
    except (OSError, ValueError):
        return overrides.get("mode", "realtime"), False  # the simulator reports the file
    mode = overrides.get("mode", node.mode.value)
    return mode, mode == "lockstep" or node.publish_clock


def _sensor_on(scenario: Path) -> bool:
    """True when the file's simulator has its sensor model on (``sensor.enabled: true``)."""
    import yaml

    try:
        doc = yaml.safe_load(Path(scenario).read_text())
        params = doc["usv_simulator"]["ros__parameters"]
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return False
    if not isinstance(params, dict):
        return False
    from usv_control.params import flatten

    return flatten(params).get("sensor.enabled") is True  # nested or dotted, as ROS 2 reads it


def wait_for(cond: Callable[[], bool], timeout_s: float, what: str, group: ProcessGroup,
             cancel: Any = None, cancelled: type[Exception] = InterruptedError) -> None:
    """Poll ``cond`` until it holds, following the group's logs.

    Raises:
        NodeDied: A node of ``group`` exited with a non-zero code (with its last log lines).
        TimeoutError: ``cond`` did not hold within ``timeout_s``.
        cancelled: ``cancel`` (a ``threading.Event``) was set.
    """
    deadline = time.monotonic() + timeout_s
    while not cond():
        if cancel is not None and cancel.is_set():
            raise cancelled(f"interrupted while waiting for {what}")
        group.follow()
        failed = {n: c for n, c in group.exited().items() if c != 0}
        if failed:
            name = next(iter(failed))
            raise NodeDied(f"{name} exited with code {failed[name]} while waiting for {what}:\n"
                           + log_tail(group.log_text(name)))
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(0.02)


def log_tail(text: str, lines: int = 15) -> str:
    """The last ``lines`` lines of a node log, indented."""
    return "\n".join("    " + s for s in text.splitlines()[-lines:])


def _lifecycle_command(nodes: Sequence[str], activate: bool) -> list[str]:
    """The ``usv lifecycle`` process that configures (and activates) ``nodes`` in turn."""
    transitions = ["configure", "activate"] if activate else ["configure"]
    return [sys.executable, "-m", "usv_control.apps.lifecycle", "set", ",".join(nodes),
            *transitions]


def run_bringup(scenario: Path, *, domain: int | None = None, namespace: str | None = None,
                record: Path | None = None, mode: str | None = None,
                duration_s: float | None = None, localhost: bool = True,
                log_dir: Path | None = None, echo: Callable[[str], None] | None = print,
                poll_s: float = 0.05, activate: bool = True, simulate: bool = True,
                foxglove_port: int | None = None) -> int:
    """Run simulator, controller, trajectory (and a recorder) until stopped or a node dies.

    ``usv_observer`` runs too when the file has its section and the simulator's sensor model is
    on (or no simulator runs: a pose-only driver). The managed nodes (:data:`MANAGED_NODES`)
    start unconfigured whatever the scenario's
    ``autostart`` says; bringup then configures and activates them through their lifecycle
    services (with ``activate`` false it only configures them and says how to activate).

    Args:
        scenario: Parameter file with the ``usv_simulator``, ``usv_controller`` and
            ``usv_trajectory`` sections.
        domain: ``ROS_DOMAIN_ID``; default ``$ROS_DOMAIN_ID`` or :data:`DEFAULT_DOMAIN`.
        namespace: Namespace of every node, e.g. ``/usv1``.
        record: Record every topic into this bag folder.
        mode: Simulator mode override (``realtime`` or ``lockstep``).
        duration_s: Stop after this much simulated time (the simulator's ``stop_after_s``).
        localhost: Localhost-only discovery.
        log_dir: Node logs (default ``runs/bringup_logs``).
        echo: Where prefixed node output goes (None: log files only).
        poll_s: How often the processes are checked [s].
        activate: Activate the managed nodes after configuring them.
        simulate: Start the simulator (False: a vessel driver publishes ``odom`` and takes
            ``cmd_wrench`` instead).
        foxglove_port: Also run the live view (``usv_foxglove``) on this port (0: any free
            one, logged), on the simulator's ``/clock`` when it publishes one.

    Returns:
        0 when stopped by a signal or when the simulation reached ``duration_s``; 1 when a
        node died or a managed node refused a transition.
    """
    scenario = Path(scenario)
    if not scenario.is_file():
        raise FileNotFoundError(f"scenario file not found: {scenario}")
    if domain is None:
        domain = int(os.environ.get("ROS_DOMAIN_ID", DEFAULT_DOMAIN))
    log_dir = Path(log_dir or "runs/bringup_logs")
    env = ros_environment(domain, localhost, log_dir / "ros")
    overrides: dict[str, dict[str, str]] = {n: {} for n in
                                            ("usv_trajectory", "usv_controller", "usv_simulator")}
    if mode == "lockstep":
        from usv_control.config.scenario import load_scenario

        rate = load_scenario(scenario).controller_node.rate_hz
        overrides = lockstep_overrides(rate, recorded=record is not None)
    elif mode is not None:
        overrides["usv_simulator"]["mode"] = mode
    if duration_s is not None:
        overrides["usv_simulator"]["stop_after_s"] = repr(float(duration_s))
    if _has_section(scenario, "usv_allocator"):
        overrides["usv_allocator"] = {}
        if mode == "lockstep":
            # the allocator's input timeout on simulated time (a stalled loop is no timeout),
            # and the controller's first command only once the armed allocator subscribes
            overrides["usv_allocator"]["use_sim_time"] = "true"
            # each request at the state it answers (DDS orders no two topics)
            overrides["usv_allocator"]["lockstep"] = "true"
            gate = overrides["usv_controller"].get("min_command_subscribers", "1")
            overrides["usv_controller"]["min_command_subscribers"] = gate
    if _has_section(scenario, "usv_observer") and (not simulate or _sensor_on(scenario)):
        overrides["usv_observer"] = {}  # pose-only measurements in, odom out
    for node in MANAGED_NODES:
        if node in overrides:
            overrides[node]["autostart"] = "false"  # bringup drives the transitions
    if not simulate:
        if mode is not None or duration_s is not None:
            raise ValueError("--mode and --duration drive the simulator; not with "
                             "--no-simulator")
        del overrides["usv_simulator"]
    sim_mode, sim_clock = _sim_mode(scenario, overrides.get("usv_simulator", {}))
    if foxglove_port is not None:
        overrides["usv_foxglove"] = {"port": str(int(foxglove_port))}
        if simulate and sim_clock:
            overrides["usv_foxglove"]["use_sim_time"] = "true"
    managed = [_qualified(n, namespace) for n in MANAGED_NODES if n in overrides]
    node_params = namespaced_params_file(scenario, namespace, log_dir)
    say = echo or (lambda _line: None)
    say(f"usv bringup: ROS_DOMAIN_ID={domain}, discovery "
        f"{'localhost only' if localhost else 'subnet'}, logs in {log_dir}")
    with forwarded_signals() as signals, ProcessGroup(env, log_dir, echo) as group:
        if record is not None:
            group.start(NodeSpec("usv_recorder", overrides={
                "output": str(record)},
                namespace=namespace))
        # lockstep: simulated time starts once the managed nodes are through their
        # transitions, so the first state is answered by an armed stack (a command sent to an
        # allocator not yet active is lost, and the loop would stall on it)
        held = [NodeSpec(node, node_params, params, namespace)
                for node, params in overrides.items()]
        later = [spec for spec in held if spec.node == "usv_simulator" and
                 sim_mode == "lockstep" and managed]
        for spec in held:
            if spec not in later:
                group.start(spec)
        driver = _LifecycleDriver(managed, activate, env, log_dir, say)
        try:
            return _supervise(group, driver, signals, say, poll_s, later)
        finally:
            driver.stop()  # an orphan would take the next run's nodes through transitions


def _supervise(group: ProcessGroup, driver: _LifecycleDriver, signals: list[int],
               say: Callable[[str], None], poll_s: float, later: list[NodeSpec]) -> int:
    """Watch the nodes until a signal, a refused transition, a death or the simulation's end.

    ``later`` are started once the lifecycle driver is done.
    """
    while True:
        if signals:
            say("usv bringup: stopping (signal)")
            driver.stop()
            group.stop()
            return 0
        done = driver.poll()
        if done is False:
            say("usv bringup: a managed node refused a transition; stopping the nodes")
            group.stop()
            return 1
        if done and later:
            for spec in later:
                group.start(spec)
            later = []
        exited = group.exited()
        failed = {n: c for n, c in exited.items() if c != 0}
        if failed:
            say(f"usv bringup: node(s) died: {failed}; stopping the rest")
            group.stop()
            return 1
        group.follow()
        if "usv_simulator" in exited:  # reached stop_after_s
            say("usv bringup: simulation finished; stopping the nodes")
            codes = group.stop()
            bad = {n: c for n, c in codes.items() if c not in (0, None)}
            return 1 if bad else 0
        time.sleep(poll_s)
