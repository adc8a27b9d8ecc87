"""``usv lifecycle``: what ``ros2 lifecycle`` does, for installs without the ``ros2`` CLI.

    usv lifecycle get /usv_controller
    usv lifecycle list /usv_controller            # transitions available now
    usv lifecycle set /usv_controller configure activate

It calls the standard services of a managed node (``<node>/get_state``,
``<node>/change_state``, ``<node>/get_available_transitions``, ``lifecycle_msgs``), so it
works on any ROS 2 lifecycle node. ``usv bringup`` uses it to take its managed nodes through
their transitions. Discovery is localhost-only unless ``ROS_AUTOMATIC_DISCOVERY_RANGE`` says
otherwise.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["LifecycleClient", "LifecycleError", "main"]

#: Longest wait [s] for a node's lifecycle services to appear.
DEFAULT_TIMEOUT_S = 30.0


class LifecycleError(RuntimeError):
    """A lifecycle service is missing or refused a transition."""


#: Seconds after which an unanswered lifecycle query is sent again.
_RESEND_S = 3.0


class LifecycleClient:
    """Calls the lifecycle services of other nodes.

    Args:
        timeout_s: Longest wait for a service to appear and for each call to be answered.
        node: Node to call from, spun with ``spin_once(timeout_s)`` (default: a node of its
            own in the default context, started and shut down by this object).
        spin_once: How to spin ``node`` (required with ``node``).
    """

    def __init__(self, timeout_s: float = DEFAULT_TIMEOUT_S, node: Any = None,
                 spin_once: Callable[[float], None] | None = None) -> None:
        self.timeout_s = timeout_s
        self._clients: dict[tuple[str, str], Any] = {}
        self._own_node = node is None
        self._own_context = False
        if node is not None:
            if spin_once is None:
                raise ValueError("spin_once is required with node")
            self.node, self._spin_once = node, spin_once
            return
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        self._rclpy = rclpy
        self._own_context = not rclpy.ok()
        if self._own_context:
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"usv_lifecycle_{os.getpid()}")
        self._spin_once = lambda t: rclpy.spin_once(self.node, timeout_sec=t)

    def close(self) -> None:
        """Destroy the clients (and the node and context this object started)."""
        for client in self._clients.values():
            self.node.destroy_client(client)
        self._clients.clear()
        if self._own_node:
            self.node.destroy_node()
        if self._own_context:
            self._rclpy.try_shutdown()

    def __enter__(self) -> LifecycleClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _call(self, node: str, service: str, srv_type: type, request: object) -> object:
        key = (node, service)
        client = self._clients.get(key)
        if client is None:
            client = self.node.create_client(srv_type, f"{node.rstrip('/')}/{service}")
            self._clients[key] = client
        deadline = time.monotonic() + self.timeout_s
        while not client.service_is_ready():
            if time.monotonic() > deadline:
                raise LifecycleError(f"{node}: no {service} service after {self.timeout_s:g} s "
                                     "(is it a managed node, on this ROS_DOMAIN_ID?)")
            self._spin_once(0.05)
        # a server that has not yet matched this client's response reader drops its answer:
        # a query (get_state, get_available_transitions) is sent again every few seconds; a
        # transition, which is not idempotent, only once
        resend_s = None if service == "change_state" else _RESEND_S
        future = client.call_async(request)
        sent = time.monotonic()
        while not future.done():
            now = time.monotonic()
            if now > deadline:
                raise LifecycleError(f"{node}: {service} did not answer in {self.timeout_s:g} s")
            if resend_s is not None and now - sent > resend_s:
                client.remove_pending_request(future)
                future, sent = client.call_async(request), now
            self._spin_once(0.05)
        return future.result()

    def get_state(self, node: str) -> str:
        """Label of ``node``'s current state (``unconfigured``, ``inactive``, ``active``...)."""
        from lifecycle_msgs.srv import GetState

        return self._call(node, "get_state", GetState, GetState.Request()).current_state.label

    def available_transitions(self, node: str) -> list[tuple[str, str]]:
        """``(transition, goal state)`` pairs ``node`` accepts now."""
        from lifecycle_msgs.srv import GetAvailableTransitions

        answer = self._call(node, "get_available_transitions", GetAvailableTransitions,
                            GetAvailableTransitions.Request())
        return [(t.transition.label, t.goal_state.label) for t in answer.available_transitions]

    def change_state(self, node: str, transition: str) -> str:
        """Trigger ``transition`` (its label, e.g. ``configure``) and return the new state.

        Raises:
            LifecycleError: The transition is not available now, or the node refused it
                (e.g. configure with a bad parameter: the node's log says why).
        """
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        available = [label for label, _ in self.available_transitions(node)]
        if transition not in available:
            raise LifecycleError(f"{node}: '{transition}' is not possible in state "
                                 f"{self.get_state(node)}; possible: {', '.join(available)}")
        request = ChangeState.Request(transition=Transition(label=transition))
        if not self._call(node, "change_state", ChangeState, request).success:
            raise LifecycleError(f"{node}: {transition} failed, the node is "
                                 f"{self.get_state(node)} (its log and /diagnostics say why)")
        return self.get_state(node)


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """Arguments of ``usv lifecycle`` (added to ``parser`` when given)."""
    parser = parser or argparse.ArgumentParser(prog="usv lifecycle", description=__doc__)
    sub = parser.add_subparsers(dest="lifecycle_command", required=True)
    get = sub.add_parser("get", help="current state of a managed node")
    get.add_argument("node", help="fully qualified node name, e.g. /usv_controller")
    lst = sub.add_parser("list", help="transitions the node accepts now")
    lst.add_argument("node")
    st = sub.add_parser("set", help="trigger transitions in order (e.g. configure activate)")
    st.add_argument("node", help="node name; several comma-separated ones in turn")
    st.add_argument("transitions", nargs="+",
                    help="configure, activate, deactivate, cleanup or shutdown")
    for p in (get, lst, st):
        p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S,
                       help=f"longest wait for the node [s] (default {DEFAULT_TIMEOUT_S:g})")
    parser.set_defaults(func=run)
    return parser


def run(args: argparse.Namespace) -> int:
    """Run one ``usv lifecycle`` command; exit code 1 on a refused or impossible transition."""
    nodes = [n if n.startswith("/") else f"/{n}" for n in args.node.split(",") if n]
    with LifecycleClient(args.timeout) as client:
        try:
            for node in nodes:
                if args.lifecycle_command == "get":
                    print(client.get_state(node))
                elif args.lifecycle_command == "list":
                    for label, goal in client.available_transitions(node):
                        print(f"- {label} [{goal}]")
                else:
                    for transition in args.transitions:
                        state = client.change_state(node, transition)
                        print(f"{node}: {transition} -> {state}", flush=True)
        except LifecycleError as exc:
            print(f"usv lifecycle: error: {exc}", file=sys.stderr)
            return 1
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m usv_control.apps.lifecycle``: the same as ``usv lifecycle``."""
    return run(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
