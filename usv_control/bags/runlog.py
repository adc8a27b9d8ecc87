"""Turn a recorded bag into a :class:`~usv_control.analysis.runlog.RunLog` (no ``rclpy``).

The bag needs ``odom`` (``nav_msgs/Odometry``), the commands and ``reference_path``
(``nav_msgs/Path``). Commands are taken from ``controller/command`` (``WrenchStamped``,
stamped with the state they were computed for) when present, else from ``cmd_wrench``
(``Wrench``) held from its reception time. Controller internals (``controller/*``) and the
simulator's ground truth (``ground_truth/*``) are used when recorded and left NaN otherwise
(a bag from a real vessel has no ground truth, so no estimation metrics are invented).

Rows are the odometry samples for which a command exists, in stamp order; duplicate stamps
(a lockstep simulator re-publishing its initial state while it waits) are kept once.
``t`` is relative to the first row; the reference is sampled at the absolute stamps.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from usv_control.analysis.runlog import RunLog
from usv_control.bags.reader import read_bag
from usv_control.bags.topics import namespaced
from usv_control.control.trajectories import SampledReference
from usv_msgs_py.conventions import InvalidMessage
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.odometry import state_from_odometry
from usv_msgs_py.path import reference_from_path
from usv_msgs_py.path_arrays import stamps_to_seconds
from usv_msgs_py.stamps import time_to_nanoseconds
from usv_msgs_py.vector3 import array_from_vector3
from usv_msgs_py.wrench import tau_from_wrench, tau_from_wrench_stamped
from usv_sim.kinematics import wrap_angle

__all__ = ["BagContentError", "TOPICS", "runlog_from_bag"]

#: Relative topic names read from a bag, by role.
TOPICS = {
    "odom": "odom",
    "path": "reference_path",
    "cmd": "cmd_wrench",
    "command": "controller/command",
    "surface": "controller/sliding_surface",
    "f_hat": "controller/uncertainty_estimate",
    "f_u": "ground_truth/lumped_uncertainty",
    "delta": "ground_truth/disturbance",
}


class BagContentError(ValueError):
    """The bag lacks what an analysis needs (the message says what)."""


def _by_stamp(series: Sequence[tuple[int, Any]], read) -> dict[int, np.ndarray]:
    out: dict[int, np.ndarray] = {}
    for _, msg in series:
        try:
            value, stamp_ns = read(msg)
        except InvalidMessage:
            continue
        out.setdefault(stamp_ns, value)
    return out


def _column(stamps_ns: np.ndarray, values: Mapping[int, np.ndarray]) -> np.ndarray:
    out = np.full((len(stamps_ns), 3), np.nan)
    for i, s in enumerate(stamps_ns.tolist()):
        v = values.get(s)
        if v is not None:
            out[i] = v
    return out


def _vector(msg: Any, convention: FrameConvention) -> tuple[np.ndarray, int]:
    return (array_from_vector3(msg.vector, "world", convention),
            time_to_nanoseconds(msg.header.stamp))


def _body_wrench(msg: Any, convention: FrameConvention) -> tuple[np.ndarray, int]:
    tau, _ = tau_from_wrench_stamped(msg, None, convention)
    return tau, time_to_nanoseconds(msg.header.stamp)


def _references(paths: Sequence[tuple[int, Any]], convention: FrameConvention
                ) -> list[SampledReference]:
    refs = []
    for _, msg in paths:
        try:
            stamps, poses = reference_from_path(msg, None, convention)
            refs.append(SampledReference(stamps, poses))
        except (InvalidMessage, ValueError):
            continue
    return refs


def runlog_from_bag(bag: str | Path, name: str | None = None, namespace: str = "",
                    meta: Mapping[str, Any] | None = None, state_topic: str = "odom",
                    convention: FrameConvention = FrameConvention.ENU_FLU) -> RunLog:
    """Read one run from a bag.

    Args:
        bag: Bag folder (closed, or left unfinished by a killed recorder).
        name: Run label (default: the bag folder's name).
        namespace: Namespace of the vessel's topics (e.g. ``/usv1``).
        meta: Extra entries for ``RunLog.meta``.
        state_topic: Odometry giving the rows' state. Another topic than ``odom`` (e.g.
            ``ground_truth/odom`` when the controller ran on an observer's estimate) is not
            what the commands were computed for, so each ``controller/command`` is then held
            from its stamp until the next one (zero-order hold by stamp).
        convention: The frames the bag's messages are in (the nodes' ``frame_convention``).

    Raises:
        BagContentError: No valid odometry, commands or reference path in the bag.
    """
    bag = Path(bag)
    topics = {role: namespaced(namespace, rel) for role, rel in
              {**TOPICS, "odom": state_topic}.items()}
    data = read_bag(bag, topics=set(topics.values()))
    series = {role: data.get(topic, []) for role, topic in topics.items()}

    states: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for _, msg in series["odom"]:
        try:
            eta, nu, _ = state_from_odometry(msg, None, None, convention)
        except InvalidMessage:
            continue
        states.setdefault(time_to_nanoseconds(msg.header.stamp), (eta, nu))
    if not states:
        raise BagContentError(f"{bag}: no valid odometry on {topics['odom']}")
    refs = _references(series["path"], convention)
    if not refs:
        raise BagContentError(f"{bag}: no valid reference path on {topics['path']}")

    stamps = np.array(sorted(states), dtype=np.int64)
    def world(msg: Any) -> tuple[np.ndarray, int]:
        return _vector(msg, convention)

    def body(msg: Any) -> tuple[np.ndarray, int]:
        return _body_wrench(msg, convention)

    commands = _by_stamp(series["command"], body)
    if commands and state_topic != TOPICS["odom"]:
        held = np.array(sorted(commands), dtype=np.int64)
        values = np.array([commands[s] for s in held.tolist()])
        idx = np.searchsorted(held, stamps, side="right") - 1
        tau = np.where((idx >= 0)[:, None], values[np.maximum(idx, 0)], np.nan)
        source = topics["command"] + " (held from its stamps)"
    elif commands:
        tau = _column(stamps, commands)
        source = topics["command"]
    elif series["cmd"]:
        recv = np.array([t for t, _ in series["cmd"]], dtype=np.int64)
        values = np.array([tau_from_wrench(m, convention) for _, m in series["cmd"]])
        idx = np.searchsorted(recv, stamps, side="right") - 1
        tau = np.where((idx >= 0)[:, None], values[np.maximum(idx, 0)], np.nan)
        source = topics["cmd"] + " (held from reception time)"
    else:
        raise BagContentError(f"{bag}: no commands on {topics['command']} or {topics['cmd']}")
    keep = np.isfinite(tau).all(axis=1)
    t_abs = stamps_to_seconds(stamps)  # what a node reads from each stamp
    covered = np.array([any(r.covers(t) for r in refs) for t in t_abs])
    keep &= covered
    if not keep.any():
        raise BagContentError(f"{bag}: no odometry sample has both a command and a reference")
    stamps, t_abs, tau = stamps[keep], t_abs[keep], tau[keep]

    eta = np.array([states[s][0] for s in stamps.tolist()])
    nu = np.array([states[s][1] for s in stamps.tolist()])
    x_r = np.empty((len(stamps), 3))
    x_r_dot = np.empty_like(x_r)
    x_r_ddot = np.empty_like(x_r)
    for i, t in enumerate(t_abs):
        ref = next(r for r in reversed(refs) if r.covers(t))
        s = ref.sample(float(t))
        x_r[i], x_r_dot[i], x_r_ddot[i] = s.x_r, s.x_r_dot, s.x_r_ddot
    error = eta - x_r
    error[:, 2] = wrap_angle(error[:, 2])
    info = {"source": "bag", "bag": str(bag), "command_topic": source,
            "samples": int(len(stamps)), "t0_s": float(t_abs[0]), **dict(meta or {})}
    return RunLog(
        name=name or bag.name, t=t_abs - t_abs[0], eta=eta, nu=nu, x_r=x_r, x_r_dot=x_r_dot,
        x_r_ddot=x_r_ddot, tau=tau, error=error,
        surface=_column(stamps, _by_stamp(series["surface"], world)),
        f_hat=_column(stamps, _by_stamp(series["f_hat"], world)),
        f_u=_column(stamps, _by_stamp(series["f_u"], world)),
        delta=_column(stamps, _by_stamp(series["delta"], body)),
        meta=info)
