"""Helpers of the DDS tests: isolated environments, node processes, a probe node, polling.

Every DDS test picks its own ``ROS_DOMAIN_ID``, restricts discovery to localhost and logs into
its temporary folder. Waits poll a condition against a deadline (no fixed sleeps).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "config" / "scenarios" / "paper.yaml"


def ros_env(domain: int, tmp_path: Path) -> dict[str, str]:
    """Environment of one DDS test (its own domain, localhost discovery, private logs)."""
    assert 1 <= domain <= 101
    log_dir = tmp_path / "ros_log"
    log_dir.mkdir(exist_ok=True)
    env = dict(os.environ)
    env.pop("ROS_STATIC_PEERS", None)
    env.update({"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                "ROS_LOG_DIR": str(log_dir), "PYTHONUNBUFFERED": "1",
                "RCUTILS_COLORIZED_OUTPUT": "0"})
    return env


def node_command(module: str, *ros_args: str, params_file: Path | None = SCENARIO) -> list[str]:
    """Command line of a node module with ``--ros-args``."""
    cmd = [sys.executable, "-m", module, "--ros-args"]
    if params_file is not None:
        cmd += ["--params-file", str(params_file)]
    return cmd + list(ros_args)


def with_sigint_ignored(cmd: Sequence[str]) -> list[str]:
    """``cmd`` started with SIGINT ignored, as a background job of a non-interactive shell is.

    Such a process (CI, ``nohup``, cron) inherits SIGINT as ignored, and Python keeps it so
    unless the program installs its own handler: a test of Ctrl-C run this way proves the
    program does. (An ``exec`` keeps ignored signals; no ``preexec_fn`` in a threaded test.)
    """
    code = ("import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); "
            "os.execv(sys.argv[1], sys.argv[1:])")
    return [sys.executable, "-c", code, *cmd]


class Proc:
    """A node process whose output goes to a file."""

    def __init__(self, cmd: Sequence[str], env: dict, log: Path) -> None:
        self.log = log
        self._out = log.open("w")
        self.proc = subprocess.Popen(list(cmd), env=env, cwd=REPO, stdout=self._out,
                                     stderr=subprocess.STDOUT)

    def text(self) -> str:
        if not self._out.closed:
            self._out.flush()
        return self.log.read_text(errors="replace")

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=timeout)
        self._out.close()
        return self.proc.returncode


@contextmanager
def processes(env: dict, tmp_path: Path) -> Iterator[Callable[..., Proc]]:
    """Start processes with ``start(name, cmd)``; all are stopped (SIGINT, then kill) at exit."""
    started: list[Proc] = []

    def start(name: str, cmd: Sequence[str]) -> Proc:
        p = Proc(cmd, env, tmp_path / f"{name}.log")
        started.append(p)
        return p

    try:
        yield start
    finally:
        killed = False
        for p in reversed(started):
            code = p.stop()
            killed |= code == -signal.SIGKILL
        if killed:
            fastdds = Path(sys.executable).with_name("fastdds")
            subprocess.run([str(fastdds), "shm", "clean"], env=env, timeout=30, check=False,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


class Probe:
    """A node in this test process (own context and domain) with helpers to wait and record."""

    def __init__(self, env: dict) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        # this process's node reads the discovery range from os.environ, not from ``env``
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        os.environ.pop("ROS_STATIC_PEERS", None)
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node = rclpy.create_node("test_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received: dict[str, list[Any]] = {}

    def record(self, msg_type: Any, topic: str, qos: Any) -> list[Any]:
        """Subscribe and keep every message of ``topic``; returns the (growing) list."""
        box = self.received.setdefault(topic, [])
        self.node.create_subscription(msg_type, topic, box.append, qos)
        return box

    def spin_until(self, cond: Callable[[], bool], timeout: float, what: str,
                   procs: Sequence[Proc] = ()) -> None:
        """Spin this node until ``cond()`` holds; fail after ``timeout`` s or if a process died."""
        deadline = time.monotonic() + timeout
        while not cond():
            for p in procs:
                if p.proc.poll() is not None:
                    raise AssertionError(f"{p.log.stem} exited ({p.proc.returncode}) while "
                                         f"waiting for {what}:\n{p.text()[-2000:]}")
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.01)

    def call(self, client: Any, request: Any, what: str, procs: Sequence[Proc] = (),
             timeout: float = 60.0, resend_s: float = 5.0) -> Any:
        """Answer of an idempotent service call (get/set parameters, get_state).

        Waits for the service, sends ``request`` and sends it again every ``resend_s`` s
        until an answer came: a server that has not yet matched this client's response
        reader drops its answer (``service_is_ready`` sees only the request side), which
        under load can last seconds. Fails after ``timeout`` s or if a process died.
        """
        self.spin_until(client.service_is_ready, timeout, f"the service of {what}", procs)
        deadline = time.monotonic() + timeout
        while True:
            future = client.call_async(request)
            resend = min(deadline, time.monotonic() + resend_s)
            try:
                self.spin_until(future.done, max(0.0, resend - time.monotonic()), what, procs)
                return future.result()
            except AssertionError as exc:
                if not str(exc).startswith("timed out"):
                    raise  # a process died
                if time.monotonic() >= deadline:
                    raise AssertionError(f"timed out after {timeout} s waiting for {what}"
                                         ) from None
                client.remove_pending_request(future)

    def spin_for(self, seconds: float) -> None:
        """Spin for a fixed span (to observe that something does *not* happen, or to pace)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


@contextmanager
def probe(env: dict) -> Iterator[Probe]:
    """A :class:`Probe`, shut down at exit."""
    p = Probe(env)
    try:
        yield p
    finally:
        p.close()


def diagnostics_values(msgs: list[Any], name_part: str) -> dict[str, str]:
    """Key/values of the newest ``/diagnostics`` status whose name contains ``name_part``."""
    for array in reversed(msgs):
        for status in array.status:
            if name_part in status.name:
                return {kv.key: kv.value for kv in status.values} | {"_message": status.message}
    return {}


_PR_SET_CHILD_SUBREAPER = 36


@contextmanager
def subreaper() -> Iterator[None]:
    """Make this process the reaper of its orphaned descendants while the block runs.

    A launcher killed by SIGKILL leaves its children to the nearest subreaper: this process,
    which can then ``os.waitpid`` them and read their exit status.
    """
    import ctypes

    prctl = ctypes.CDLL(None, use_errno=True).prctl
    assert prctl(_PR_SET_CHILD_SUBREAPER, 1) == 0
    try:
        yield
    finally:
        prctl(_PR_SET_CHILD_SUBREAPER, 0)


def children(ppid: int, needle: bytes = b"usv_control.nodes.") -> dict[int, str]:
    """Running children of ``ppid`` whose command line contains ``needle``: ``{pid: cmd}``."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text().rsplit(") ", 1)[1].split()
            cmd = (entry / "cmdline").read_bytes()
        except (OSError, IndexError):
            continue
        if int(stat[1]) == ppid and stat[0] != "Z" and needle in cmd:
            found[int(entry.name)] = cmd.replace(b"\0", b" ").decode(errors="replace")
    return found


def node_pids(domain: int, node: str | None = None) -> list[int]:
    """PIDs of the ``usv_control.nodes.<node>`` processes (any node if None) on ``domain``.

    Read from /proc: the command line and the ``ROS_DOMAIN_ID`` of each process's environment.
    """
    needle = f"usv_control.nodes.{node or ''}".encode()
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes()
            env = (entry / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if needle in cmd and f"ROS_DOMAIN_ID={domain}".encode() in env:
            pids.append(int(entry.name))
    return pids


def assert_within_limits(tau: Any, limits: Sequence[float], what: str = "command") -> None:
    """Every row of ``tau`` (N x 3, [X N, Y N, N N m]) within ``|tau_i| <= limits_i``.

    The rule for every test that reads commands back from a bag: nothing beyond the
    configured limits is ever published (a limit of 0 or inf means unlimited).
    """
    import numpy as np

    a = np.asarray(tau, dtype=float).reshape(-1, 3)
    lim = np.where(np.asarray(limits, dtype=float) > 0.0, np.asarray(limits, dtype=float),
                   np.inf)
    bad = np.nonzero(~(np.abs(a) <= lim).all(axis=1))[0]
    assert bad.size == 0, (f"{bad.size} {what}s beyond {lim.tolist()}, first at row "
                           f"{int(bad[0]) if bad.size else -1}: "
                           f"{a[bad[0]].tolist() if bad.size else ''}")
