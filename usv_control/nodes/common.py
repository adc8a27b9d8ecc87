"""Helpers shared by the nodes: parameter declaration from :class:`ParamSpec` and ``main``.

Parameters are declared from the same :class:`usv_control.params.ParamSpec` list the offline
loader validates with, so a value refused offline is refused by the node too, at start-up
(one clear line, exit code 2) and at run time through the parameter service.
"""

from __future__ import annotations

import os
import re
import signal
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import rclpy
import yaml
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from usv_control.nodes.managed import ManagedNode
from usv_control.params import ParamError, ParamSpec
from usv_sim.parameters import VesselModelError

__all__ = ["EXECUTOR_ENV", "ParameterSet", "analysis_publisher", "executor_choice",
           "heard_by_all", "listened", "make_executor", "publish_status", "run_node"]

_TYPES = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
          bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING,
          tuple: ParameterType.PARAMETER_DOUBLE_ARRAY}


def _descriptor(spec: ParamSpec, read_only: bool) -> ParameterDescriptor:
    desc = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind],
                               description=spec.description, read_only=read_only,
                               additional_constraints=f"valid: {spec.range_text()}")
    if spec.kind in (float, int) and (spec.low is not None or spec.high is not None):
        lo = -sys.float_info.max if spec.low is None else spec.low
        hi = sys.float_info.max if spec.high is None else spec.high
        if spec.kind is int:
            desc.integer_range = [IntegerRange(from_value=int(max(lo, -2**62)),
                                               to_value=int(min(hi, 2**62)), step=1)]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                            to_value=float(hi), step=0.0)]
    return desc


class ParameterSet:
    """Declares a node's parameters from specs and keeps them validated.

    Args:
        node: The node.
        specs: Declarations.
        dynamic: Names that may change at run time (the rest are read-only); ``None``
            means all are read-only.
        on_change: Called with ``({name: value}, changed names)`` before a run-time change
            is accepted; it may raise :class:`ParamError` to refuse it (a cross-field check,
            or a parameter that cannot change in the node's current state).
        defer_errors: Keep going on a refused start-up value (a managed node, which reports
            it when asked to configure): the parameter keeps its default, the one-line reason
            is kept in :attr:`problems` until a valid value is set.
    """

    def __init__(self, node: Node, specs: Iterable[ParamSpec],
                 dynamic: Iterable[str] | None = None,
                 on_change: Callable[[dict[str, Any], set[str]], None] | None = None,
                 defer_errors: bool = False) -> None:
        self._node = node
        self._specs = {s.name: s for s in specs}
        dynamic = set(dynamic or ())
        self._on_change = on_change
        self.values: dict[str, Any] = {}
        #: ``name -> reason`` of start-up values refused (only with ``defer_errors``).
        self.problems: dict[str, str] = {}
        where = f"{node.get_name()}: "
        for name, spec in self._specs.items():
            default = list(spec.default) if spec.kind is tuple else spec.default
            if default == []:  # an empty list has no type of its own
                default = rclpy.parameter.Parameter.Type.DOUBLE_ARRAY
            descriptor = _descriptor(spec, name not in dynamic)
            try:
                param = node.declare_parameter(name, default, descriptor)
                value = _plain(param.value)
                self.values[name] = spec.validate(() if value is None else value, where)
            except Exception as exc:  # rclpy raises several types for bad overrides
                reason = str(exc) if isinstance(exc, ParamError) else (
                    f"{where}{name}: {_declare_error(exc)}; expected {spec.range_text()}")
                if not defer_errors:
                    raise ParamError(reason) from None
                self.problems[name] = reason
                if not node.has_parameter(name):
                    node.declare_parameter(name, default, descriptor, ignore_override=True)
                else:
                    node.set_parameters([rclpy.parameter.Parameter(name, value=default)])
                self.values[name] = spec.default
        node.add_on_set_parameters_callback(self._validate)

    def _validate(self, params: Sequence[rclpy.parameter.Parameter]) -> SetParametersResult:
        changes = {}
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            try:
                changes[p.name] = spec.validate(_plain(p.value))
            except ParamError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        if changes and self._on_change is not None:
            try:
                self._on_change({**self.values, **changes}, set(changes))
            except (ParamError, ValueError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        self.values.update(changes)
        for name in changes:
            self.problems.pop(name, None)
        return SetParametersResult(successful=True)


def _plain(value: Any) -> Any:
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, list):
        return tuple(value)
    return value


def _declare_error(exc: Exception) -> str:
    """The gist of rclpy's refusal of an override (value out of range, wrong type)."""
    text = _short(exc)
    value = re.search(r"Invalid parameter value \((.*?)\)", text)
    if value:
        return f"value {value.group(1)} is out of range"
    typed = re.search(r"to '(.*?)' of type '(\w+)', expecting type '(\w+)'", text)
    if typed:
        hint = " (write floats with a decimal point, e.g. 5.0)" if typed.group(3) == "DOUBLE" \
            else ""
        return (f"value {typed.group(1)} is of type {typed.group(2).lower()}, expected "
                f"{typed.group(3).lower()}{hint}")
    return text


def _node_section(value: Any) -> bool:
    """A node's section (``ros__parameters``), or namespaces nesting only such sections."""
    if not isinstance(value, dict) or not value:
        return False
    return "ros__parameters" in value or all(_node_section(v) for v in value.values())


def _params_file_problem(args: Sequence[str]) -> str | None:
    """Say which ``--params-file`` cannot be read or parsed, and why (None: all look fine)."""
    files = [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--params-file"]
    for name in files:
        path = Path(name)
        if not path.is_file():
            return f"parameter file {name} does not exist"
        try:
            content = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}" if mark is not None else ""
            return f"parameter file {name} is not valid YAML{where}"
        except OSError as exc:
            return f"parameter file {name} cannot be read: {exc.strerror}"
        if not isinstance(content, dict) or not content or not all(
                _node_section(v) for v in content.values()):
            return (f"parameter file {name} is not in the 'node_name: ros__parameters: ...' "
                    "layout")
    return None


def _short(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[-1] if text else type(exc).__name__


class _StopRequest:
    """SIGINT/SIGTERM handler of :func:`run_node`.

    The first signal only records itself: the spin loop ends after the callback that is
    running, so no callback ever runs on a shut-down context. A second one raises
    :class:`KeyboardInterrupt` to interrupt a callback that does not return.
    """

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum


_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


#: Environment variable choosing the nodes' executor: ``events`` (default) or
#: ``single_threaded``.
EXECUTOR_ENV = "USV_EXECUTOR"
_EXECUTORS = ("events", "single_threaded")


def executor_choice() -> str:
    """The executor named by ``$USV_EXECUTOR`` (default ``events``).

    Raises:
        ParamError: An unknown name.
    """
    choice = os.environ.get(EXECUTOR_ENV, "events") or "events"
    if choice not in _EXECUTORS:
        raise ParamError(f"{EXECUTOR_ENV}={choice!r}: expected one of {', '.join(_EXECUTORS)}")
    return choice


def make_executor() -> rclpy.executors.Executor:
    """The nodes' executor: rclpy's ``EventsExecutor`` unless ``$USV_EXECUTOR`` says otherwise.

    Both run one callback at a time in the spinning thread. The events executor waits on
    middleware events in C++ instead of rebuilding a wait set in Python at every wake-up:
    1.5x the lockstep rate of the single-threaded one here (``docs/performance.md``).
    """
    if executor_choice() == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    return rclpy.executors.SingleThreadedExecutor()


def run_node(factory: Callable[[], Node], argv: Sequence[str] | None = None) -> int:
    """Standard node ``main``: init, spin, clean shutdown; one-line errors, exit codes.

    SIGINT and SIGTERM are handled here, not by rclpy (whose handlers shut the context down
    while a callback may still be publishing): from before ``rclpy.init`` on, a signal asks
    the spin loop to stop between callbacks; the node waits (at most 2 s) until its reliable
    subscribers acknowledged what it published, is destroyed, and only then is the context
    shut down. A signal during start-up stops the node as soon as it is built.

    A managed node (:class:`ManagedNode`) is started with :meth:`ManagedNode.start` (its
    ``autostart``) and taken through its shutdown transition before it is destroyed.

    A node ends its own run by setting an int ``exit_code`` attribute in a callback: the spin
    loop stops after that callback and the process exits with that code.

    Returns 0 on a clean stop (SIGINT/SIGTERM), 2 on a configuration error, 1 when an
    autostarted node failed to activate, else the node's ``exit_code``.
    """
    args = list(sys.argv if argv is None else argv)
    problem = _params_file_problem(args)
    try:
        executor_choice()
    except ParamError as exc:
        problem = problem or str(exc)
    if problem:  # before rcl, which would add its own less helpful error lines
        print(f"error: {problem}", file=sys.stderr)
        return 2
    stop = _StopRequest()
    previous = {s: signal.signal(s, stop) for s in _STOP_SIGNALS}
    try:
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        except Exception as exc:  # e.g. RCLError for a malformed --params-file
            print(f"error: cannot start ROS: {_short(exc)}", file=sys.stderr)
            return 2
        return _spin(factory, stop)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _spin(factory: Callable[[], Node], stop: _StopRequest) -> int:
    node = None
    code = 0
    try:
        node = factory()
        if isinstance(node, ManagedNode):
            node.start()  # autostart: configure and activate, else stay unconfigured
        executor = make_executor()  # callbacks run one at a time
        executor.add_node(node)
        # a node ends its own run by setting ``exit_code`` in a callback (the simulator at
        # its stop time): raising SystemExit there instead would make the events executor
        # log the exit as a FATAL callback exception
        while stop.signum is None and getattr(node, "exit_code", None) is None:
            executor.spin_once(timeout_sec=0.1)  # the signal is seen within 0.1 s
        if getattr(node, "exit_code", None) is not None:
            code = node.exit_code
    except (ParamError, VesselModelError) as exc:  # a bad value or vessel file: one line
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    except ManagedNode.TransitionFailed as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:  # raised by a node's own code outside a callback
        code = exc.code if isinstance(exc.code, int) else 1
    finally:
        for s in _STOP_SIGNALS:  # a further signal during the clean-up ends the process
            signal.signal(s, signal.SIG_DFL)
        if node is not None:
            if stop.signum is not None:
                node.get_logger().info(f"{signal.Signals(stop.signum).name}: stopping")
            if node.context.ok():
                if isinstance(node, ManagedNode):
                    node.stop()  # shutdown transition: the safe command first if active
                _deliver(node, _FLUSH_TIMEOUT_S)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


#: Longest wait [s] of a stopping node for its reliable subscribers' acknowledgements.
_FLUSH_TIMEOUT_S = 2.0


def _deliver(node: Node, timeout_s: float) -> None:
    """Wait until reliable subscribers acknowledged what the node published (bounded).

    A writer's unacknowledged samples die with its process: without this, a recorder that
    lags under load loses the last messages of a node that exits (the lockstep simulator at
    its stop time, any node on SIGINT).
    """
    deadline = time.monotonic() + timeout_s
    for pub in list(node.publishers):
        left = deadline - time.monotonic()
        if left <= 0.0:
            return
        pub.wait_for_all_acked(Duration(seconds=left))


def publish_status(node: Node, publisher: Any, message: str, level: int,
                   values: dict[str, str], stamp_s: float) -> None:
    """Publish one ``DiagnosticStatus`` named after ``node`` on ``/diagnostics``.

    Args:
        node: The reporting node (its fully qualified name and namespace label the status).
        publisher: Its ``diagnostic_msgs/DiagnosticArray`` publisher.
        message: What the node is doing.
        level: ``DiagnosticStatus.OK``, ``WARN`` or ``ERROR``.
        values: Key/value pairs, already formatted.
        stamp_s: Header stamp [s] on the node clock (negative values are clamped to 0).
    """
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from usv_msgs_py.stamps import seconds_to_time

    status = DiagnosticStatus(level=level, name=node.get_fully_qualified_name(),
                              message=message, hardware_id=node.get_namespace(),
                              values=[KeyValue(key=k, value=v) for k, v in values.items()])
    array = DiagnosticArray(status=[status])
    array.header.stamp = seconds_to_time(max(stamp_s, 0.0))
    publisher.publish(array)


def heard_by_all(node: Node, publisher: Any, at_least: int = 1) -> bool:
    """Whether every subscription of the graph that ``publisher`` can serve is matched.

    And at least ``at_least`` are: a lockstep start gate. A message published before a
    subscription is matched is lost to it; counting only matched subscriptions would let a
    viewer or a recorder make up the number while the one that matters is still unmatched.
    Subscriptions the publisher can never serve (a transient-local reader of a volatile
    writer, a reliable reader of a best-effort one) are not waited for.
    """
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    offered = publisher.qos_profile
    known = 0
    for info in node.get_subscriptions_info_by_topic(publisher.topic_name):
        wanted = info.qos_profile
        if (offered.durability == DurabilityPolicy.VOLATILE
                and wanted.durability == DurabilityPolicy.TRANSIENT_LOCAL):
            continue
        if (offered.reliability == ReliabilityPolicy.BEST_EFFORT
                and wanted.reliability == ReliabilityPolicy.RELIABLE):
            continue
        known += 1
    return publisher.get_subscription_count() >= max(at_least, known)


def listened(publisher: Any) -> bool:
    """True when the publisher has at least one subscriber (skip building unread messages)."""
    return publisher.get_subscription_count() > 0


def analysis_publisher(node: Node, msg_type: Any, topic: str, qos: Any,
                       managed: bool = False) -> Any:
    """A publisher for analysis-only topics (ground truth, diagnostics vectors).

    It has no QoS event handlers: rclpy otherwise adds two waitables per publisher to every
    executor spin, which costs more than the control step at 1 kHz. The interface topics
    (odom, cmd_wrench, reference_path) keep theirs, so QoS mismatches there are reported.
    With ``managed`` it is a lifecycle publisher of the (lifecycle) ``node``: silent unless
    the node is active.
    """
    create = node.create_lifecycle_publisher if managed else node.create_publisher
    return create(msg_type, topic, qos,
                  event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))
