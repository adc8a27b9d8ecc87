"""Managed (lifecycle) nodes: what every node that can drive actuators shares.

The standard ROS 2 state machine (``rclpy.lifecycle``, the design of ``ros2 lifecycle``)::

    unconfigured --configure--> inactive --activate--> active
         ^  |                    |  ^ |                  |
         |  +-----cleanup--------+  | +---deactivate-----+
         |                          +---------------------+
    (every state) --shutdown--> finalized

* **configure** validates the parameters and builds the publishers, subscriptions and the
  core objects; a bad parameter makes it fail with one line in the log (kept in
  :attr:`ManagedNode.configure_error`) and the node stays unconfigured.
* **activate** starts commanding; **deactivate** publishes one safe (zero) command, then
  silence; **cleanup** drops everything configure built; **shutdown** (also on
  SIGINT/SIGTERM, see :func:`usv_control.nodes.common.run_node`) sends the safe command first
  when the node was active.

The services ``<node>/get_state``, ``<node>/change_state``,
``<node>/get_available_transitions`` and the topic ``<node>/transition_event`` are rcl's,
so ``ros2 lifecycle`` and launch's lifecycle event handlers work on a full install, and
``usv lifecycle`` here. With the parameter ``autostart`` true the node configures and
activates itself at start (simulation); a real vessel's configuration leaves it false, so
nothing pushes water before an operator activates the node.
"""

from __future__ import annotations

import abc

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from usv_control.params import ParamError

__all__ = ["ManagedNode"]

_OK = TransitionCallbackReturn.SUCCESS


class ManagedNode(LifecycleNode, abc.ABC):
    """A lifecycle node whose transitions never raise into rclpy.

    rclpy turns an exception in a transition callback into a silent ``ERROR``; here a
    :class:`ParamError` in :meth:`_configure` is a ``FAILURE`` with its message logged, and any
    other exception is logged before the transition fails. Subclasses declare a boolean
    parameter ``autostart`` and implement the four ``_`` hooks.
    """

    class TransitionFailed(RuntimeError):
        """A transition requested at start-up (``autostart``) failed for another reason."""

    def __init__(self, node_name: str) -> None:
        super().__init__(node_name)
        #: One-line reason of the last failed configure (None after a successful one).
        self.configure_error: str | None = None

    # ---------------------------------------------------------------- subclass hooks

    @abc.abstractmethod
    def _configure(self) -> None:
        """Validate parameters and build entities; raise :class:`ParamError` to refuse."""

    @abc.abstractmethod
    def _activate(self) -> None:
        """Start commanding (lifecycle publishers are already enabled)."""

    @abc.abstractmethod
    def _deactivate(self) -> None:
        """Stop commanding: publish the safe command (publishers still enabled)."""

    @abc.abstractmethod
    def _cleanup(self) -> None:
        """Drop what :meth:`_configure` built (also after a failed configure)."""

    # ------------------------------------------------------------------------- state

    @property
    def lifecycle_state(self) -> str:
        """Label of the current state: ``unconfigured``, ``inactive``, ``active``, ..."""
        return self._state_machine.current_state[1]

    def start(self) -> None:
        """At start-up: configure and activate when ``autostart`` is set, else wait.

        Raises:
            ParamError: ``autostart`` is set and configure failed (the message says why).
        """
        name = self.get_fully_qualified_name()
        if not self.get_parameter("autostart").value:
            self.get_logger().info(
                f"unconfigured, commanding nothing: configure and activate with "
                f"'ros2 lifecycle set {name} configure' then '... activate' "
                f"(here: usv lifecycle set {name} configure|activate)")
            return
        if self.trigger_configure() != _OK:
            raise ParamError(self.configure_error or f"{name}: configure failed")
        if self.trigger_activate() != _OK:
            raise self.TransitionFailed(f"{name}: activate failed (see the log)")

    def stop(self) -> None:
        """Shutdown transition from whatever state the node is in (the safe command first)."""
        if self.lifecycle_state in ("unconfigured", "inactive", "active"):
            self.trigger_shutdown()

    # ------------------------------------------------------------- rclpy callbacks

    def _guarded(self, what: str, hook, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            hook()
        except Exception as exc:  # a bug: rclpy would hide it
            self.get_logger().error(f"{what} failed: {type(exc).__name__}: {exc}")
            return TransitionCallbackReturn.ERROR
        return _OK

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Unconfigured -> inactive."""
        try:
            self._configure()
        except ParamError as exc:
            self.configure_error = str(exc)
            self.get_logger().error(f"configure failed: {exc}")
            self._cleanup()
            return TransitionCallbackReturn.FAILURE
        except Exception as exc:
            self.configure_error = f"{type(exc).__name__}: {exc}"
            self.get_logger().error(f"configure failed: {self.configure_error}")
            self._cleanup()
            return TransitionCallbackReturn.FAILURE
        self.configure_error = None
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Inactive -> active."""
        ret = super().on_activate(state)  # enables the lifecycle publishers
        if ret != _OK:
            return ret
        return self._guarded("activate", self._activate, state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Active -> inactive: the safe command, then the publishers are disabled."""
        ret = self._guarded("deactivate", self._deactivate, state)
        super().on_deactivate(state)
        return ret

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Inactive -> unconfigured."""
        ret = self._guarded("cleanup", self._cleanup, state)
        return ret if ret != _OK else super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Any state -> finalized; ``state`` is the one left."""
        if state.label == "active":
            self._guarded("deactivate", self._deactivate, state)
        return self._guarded("cleanup", self._cleanup, state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """After a transition raised: drop everything, back to unconfigured."""
        self._guarded("cleanup", self._cleanup, state)
        return _OK
