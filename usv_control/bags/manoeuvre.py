"""A recorded manoeuvre for identification: measured poses (or odometry) and the body wrench.

What a vessel's bag holds and ``usv identify`` needs: the measured motion, from ``pose``
(``geometry_msgs/PoseWithCovarianceStamped``, motion capture or GNSS) when it is in the bag,
else from ``odom`` (``nav_msgs/Odometry``), and the wrench sent, from the first stamped command
topic present (``excite/command``, ``controller/command``: ``WrenchStamped`` stamped with the
state it was computed for, held from that stamp) or else ``cmd_wrench`` (held from its reception
time). The measurements are put on a uniform grid at their median interval (a dropout is
bridged by linear interpolation, counted in ``info``); the body velocity is the odometry's own
when it has one, else a Savitzky-Golay fit of the poses
(:func:`usv_control.studies.identification.fit.velocity_from_pose`). Frames: the nodes'
``frame_convention`` on the wire, world NED / body FRD returned.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from usv_control.bags.reader import read_bag
from usv_control.bags.runlog import BagContentError
from usv_control.bags.topics import namespaced
from usv_control.studies.identification.fit import Record, velocity_from_pose
from usv_msgs_py.conventions import InvalidMessage
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.odometry import state_from_odometry
from usv_msgs_py.pose_covariance import pose_from_pose_with_covariance
from usv_msgs_py.stamps import time_to_nanoseconds
from usv_msgs_py.wrench import tau_from_wrench, tau_from_wrench_stamped
from usv_sim.kinematics import wrap_angle

__all__ = ["COMMAND_TOPICS", "record_from_bag"]

#: Stamped command topics, in order of preference, then the unstamped one.
COMMAND_TOPICS = ("excite/command", "controller/command")
_HELD_TOPIC = "cmd_wrench"


def _measurements(series: list, odometry: bool, convention: FrameConvention
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    stamps, poses, twists = [], [], []
    for _, msg in series:
        try:
            if odometry:
                eta, nu, stamp = state_from_odometry(msg, None, None, convention)
                twists.append(nu)
            else:
                eta, _, stamp = pose_from_pose_with_covariance(msg, None, convention)
        except InvalidMessage:
            continue
        stamps.append(stamp)
        poses.append(eta)
    t = np.array(stamps)
    order = np.argsort(t, kind="stable")
    t, keep = np.unique(t[order], return_index=True)
    eta = np.array(poses)[order][keep]
    nu = np.array(twists)[order][keep] if odometry else None
    return t, eta, nu


def _commands(data: dict, namespace: str, convention: FrameConvention
              ) -> tuple[np.ndarray, np.ndarray, str]:
    for rel in COMMAND_TOPICS:
        series = data.get(namespaced(namespace, rel), [])
        stamps, values = [], []
        for _, msg in series:
            try:
                tau, _ = tau_from_wrench_stamped(msg, None, convention)
            except InvalidMessage:
                continue
            stamps.append(time_to_nanoseconds(msg.header.stamp) * 1e-9)
            values.append(tau)
        if stamps:
            return np.array(stamps), np.array(values), namespaced(namespace, rel) + " (stamped)"
    series = data.get(namespaced(namespace, _HELD_TOPIC), [])
    if series:
        return (np.array([t_ns * 1e-9 for t_ns, _ in series]),
                np.array([tau_from_wrench(m, convention) for _, m in series]),
                namespaced(namespace, _HELD_TOPIC) + " (held from reception)")
    raise BagContentError("no commands on " + ", ".join(
        namespaced(namespace, t) for t in (*COMMAND_TOPICS, _HELD_TOPIC)))


def record_from_bag(bag: str | Path, namespace: str = "",
                    convention: FrameConvention = FrameConvention.ENU_FLU,
                    velocity_window_s: float = 1.0) -> tuple[Record, dict[str, Any]]:
    """The manoeuvre of a bag (see the module text) and what was read (``info``).

    Raises:
        BagContentError: No pose or odometry, no commands, or fewer than 10 samples with a
            command.
    """
    bag = Path(bag)
    pose_topic, odom_topic = namespaced(namespace, "pose"), namespaced(namespace, "odom")
    wanted = {pose_topic, odom_topic} | {namespaced(namespace, t)
                                        for t in (*COMMAND_TOPICS, _HELD_TOPIC)}
    data = read_bag(bag, topics=wanted)
    if data.get(pose_topic):
        t, eta, nu = _measurements(data[pose_topic], False, convention)
        source = pose_topic
    elif data.get(odom_topic):
        t, eta, nu = _measurements(data[odom_topic], True, convention)
        source = odom_topic
    else:
        raise BagContentError(f"{bag}: no measurements on {pose_topic} or {odom_topic}")
    if nu is not None and not np.any(nu):
        nu = None  # an odometry without a twist: derive it like a pose
    cmd_t, cmd, cmd_source = _commands(data, namespace, convention)
    start = max(t[0], cmd_t[0])
    keep = t >= start
    t, eta = t[keep], eta[keep]
    nu = nu[keep] if nu is not None else None
    if t.size < 10:
        raise BagContentError(f"{bag}: fewer than 10 measurements with a command")
    step = float(np.median(np.diff(t)))
    grid = t[0] + step * np.arange(int(round((t[-1] - t[0]) / step)) + 1)
    bridged = int(grid.size - t.size)
    unwrapped = np.column_stack([eta[:, 0], eta[:, 1], np.unwrap(eta[:, 2])])
    eta_g = np.column_stack([np.interp(grid, t, unwrapped[:, k]) for k in range(3)])
    if nu is None:
        eta_g, nu_g = velocity_from_pose(grid, eta_g, velocity_window_s)
        velocity = f"Savitzky-Golay fit of the poses over {velocity_window_s:g} s"
    else:
        nu_g = np.column_stack([np.interp(grid, t, nu[:, k]) for k in range(3)])
        eta_g[:, 2] = wrap_angle(eta_g[:, 2])
        velocity = "the odometry's twist"
    index = np.searchsorted(cmd_t, grid + 1e-9, side="right") - 1
    tau = cmd[np.maximum(index, 0)]
    info = {"bag": str(bag), "measurements": source, "commands": cmd_source,
            "samples": int(grid.size), "bridged": bridged, "interval_s": step,
            "duration_s": float(grid[-1] - grid[0]), "velocity": velocity}
    return Record(grid - grid[0], eta_g, nu_g, tau), info
