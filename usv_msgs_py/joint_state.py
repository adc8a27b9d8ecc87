"""``sensor_msgs/JointState`` <-> CyberShip II actuator values (commands and servo states).

The core's actuator vector is ``a = (n1, n2, n3, delta1, delta2)`` in the signs of
:mod:`usv_sim.actuators` (body FRD): propeller speeds [rad/s] positive for forward thrust
(``n1`` port, ``n2`` starboard) and for bow thrust to starboard (``n3``), rudder angles [rad]
positive for lift to starboard at the stern (trailing edge to port, bow swings to port).

On the wire every actuator is a named joint of ``base_link`` (FLU, REP-103) with the
right-hand rule about its axis (docs/actuators.md#on-the-wire):

=======================  ==========  =========  ===============================================
name                     field       axis       wire value
=======================  ==========  =========  ===============================================
``port_propeller``       velocity    +x         ``n1``: > 0 pushes forward
``starboard_propeller``  velocity    +x         ``n2``: > 0 pushes forward
``bow_thruster``         velocity    +y (port)  ``-n3``: > 0 pushes to port
``port_rudder``          position    +z (up)    ``-delta1``: > 0 trailing edge to starboard
``starboard_rudder``     position    +z (up)    ``-delta2``: > 0 trailing edge to starboard
=======================  ==========  =========  ===============================================

With :attr:`~usv_msgs_py.frames.FrameConvention.NED_FRD` the joints belong to the FRD body
frame (bow thruster axis +y to starboard, rudders about +z down) and every wire value is the
core value.

A positive speed pushes along the joint's axis (as Gazebo's ``Thruster`` system has it), so
the two signs that flip are those of the FRD -> FLU map (:func:`usv_msgs_py.frames.frd_to_flu`):
the sideways thrust and the angle about the vertical. A positive rudder position turns the
vessel to starboard (clockwise seen from above), a negative yaw rate in FLU.

Each message carries all five names, with ``position``, ``velocity`` and ``effort`` as long
as ``name``; an entry that does not apply (a propeller's position, a rudder's velocity, every
effort) is NaN, the convention of ros2_control's ``joint_state_broadcaster`` for an interface
a joint lacks. (``effort`` is filled rather than left empty because rosbags refuses the
alignment padding that Fast CDR writes after an empty trailing ``float64[]``.) A reader maps
by name (any order, further joints ignored), requires each actuator once and its value
finite, and ignores the entries that do not apply.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from sensor_msgs.msg import JointState

from usv_msgs_py.conventions import InvalidMessage
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.stamps import seconds_to_time, time_to_seconds
from usv_sim.actuators import ACTUATOR_NAMES  # joint names of (n1, n2, n3, delta1, delta2)

__all__ = ["ACTUATOR_NAMES", "WIRE_SIGNS", "actuators_from_joint_state",
           "faults_from_joint_state", "joint_state_from_actuators", "joint_state_from_faults",
           "wire_signs"]

#: Wire value = sign * core value (FRD -> FLU: the sideways thrust and the rudder angles flip).
WIRE_SIGNS = (1.0, 1.0, -1.0, -1.0, -1.0)
#: ``True`` where the value is a joint velocity (propellers), ``False`` a position (rudders).
_IS_VELOCITY = (True, True, True, False, False)
_NAN = float("nan")
_FRD_SIGNS = (1.0,) * 5
ENU = FrameConvention.ENU_FLU


def wire_signs(convention: FrameConvention = ENU) -> tuple[float, ...]:
    """Wire value = sign * core value, per actuator, for the frames of the wire."""
    return WIRE_SIGNS if convention is ENU else _FRD_SIGNS


def joint_state_from_actuators(values: Any, stamp_s: float, frame_id: str = "",
                               convention: FrameConvention = ENU) -> JointState:
    """Build a ``sensor_msgs/JointState`` from core actuator values.

    Args:
        values: ``(n1, n2, n3 [rad/s], delta1, delta2 [rad])`` in the core's signs.
        stamp_s: header stamp [s], non-negative.
        frame_id: header frame id (joint states have none; default empty).
        convention: the frames of the wire.

    Returns:
        The message: five names, velocities of the propellers and positions of the rudders
        in the wire signs, NaN where an entry does not apply (efforts: all NaN).

    Raises:
        ValueError: on a wrong shape, non-finite values or a negative stamp.
    """
    a = np.asarray(values, dtype=float)
    if a.shape != (5,):
        raise ValueError(f"actuator values must have shape (5,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"actuator values must be finite, got {a}")
    msg = JointState()
    msg.header.stamp = seconds_to_time(stamp_s)
    msg.header.frame_id = frame_id
    msg.name = list(ACTUATOR_NAMES)
    signs = wire_signs(convention)
    wire = [s * float(x) + 0.0 for s, x in zip(signs, a.tolist())]  # + 0.0: no -0.0
    msg.velocity = [w if v else _NAN for w, v in zip(wire, _IS_VELOCITY)]
    msg.position = [_NAN if v else w for w, v in zip(wire, _IS_VELOCITY)]
    msg.effort = [_NAN] * 5
    return msg


def actuators_from_joint_state(msg: JointState, convention: FrameConvention = ENU
                               ) -> tuple[np.ndarray, float]:
    """Read core actuator values and the stamp from a ``sensor_msgs/JointState``.

    Returns:
        ``(values, stamp_s)``: ``(n1, n2, n3 [rad/s], delta1, delta2 [rad])`` in the core's
        signs, and the header stamp [s].

    Raises:
        InvalidMessage: an actuator missing or named twice, ``position`` or ``velocity``
            not as long as ``name``, a needed value not finite, or an invalid stamp.
    """
    names = list(msg.name)
    index: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in ACTUATOR_NAMES:
            if name in index:
                raise InvalidMessage(f"joint state names {name!r} twice")
            index[name] = i
    missing = [n for n in ACTUATOR_NAMES if n not in index]
    if missing:
        raise InvalidMessage(f"joint state lacks {', '.join(missing)}")
    out = []
    for name, sign, is_velocity in zip(ACTUATOR_NAMES, wire_signs(convention), _IS_VELOCITY):
        field = "velocity" if is_velocity else "position"
        array = msg.velocity if is_velocity else msg.position
        if len(array) != len(names):
            raise InvalidMessage(f"joint state has {len(array)} {field} entries for "
                                 f"{len(names)} names")
        value = float(array[index[name]])
        if not math.isfinite(value):
            raise InvalidMessage(f"non-finite {field} of {name}: {value}")
        out.append(sign * value + 0.0)
    return np.array(out), time_to_seconds(msg.header.stamp)


def joint_state_from_faults(pinned: dict[int, float], stamp_s: float,
                            convention: FrameConvention = ENU) -> JointState:
    """The ``actuator_faults`` message: the failed units and the values they hold.

    Args:
        pinned: Index in ``(n1, n2, n3, delta1, delta2)`` -> the value the failed unit holds
            (core signs; 0 for a unit switched off). ``{}``: every unit in service.
        stamp_s: header stamp [s] (when the set changed).
        convention: the frames of the wire.

    Returns:
        A ``sensor_msgs/JointState`` naming only the failed units, with the held velocity of
        a propeller or position of a rudder in the wire signs (the other field NaN).
    """
    msg = JointState()
    msg.header.stamp = seconds_to_time(stamp_s)
    items = sorted(pinned.items())
    msg.name = [ACTUATOR_NAMES[i] for i, _ in items]
    signs = wire_signs(convention)
    wire = [(signs[i] * float(v) + 0.0, _IS_VELOCITY[i]) for i, v in items]
    msg.velocity = [w if vel else _NAN for w, vel in wire]
    msg.position = [_NAN if vel else w for w, vel in wire]
    msg.effort = [_NAN] * len(items)
    return msg


def faults_from_joint_state(msg: JointState, convention: FrameConvention = ENU
                            ) -> dict[int, float]:
    """Read an ``actuator_faults`` message (:func:`joint_state_from_faults`).

    A failed unit whose held value is missing or not finite is taken as switched off (0).

    Raises:
        InvalidMessage: An unknown joint name, or one named twice.
    """
    out: dict[int, float] = {}
    signs = wire_signs(convention)
    for k, name in enumerate(msg.name):
        if name not in ACTUATOR_NAMES:
            raise InvalidMessage(f"unknown actuator {name!r} in actuator_faults; valid: "
                                 + ", ".join(ACTUATOR_NAMES))
        i = ACTUATOR_NAMES.index(name)
        if i in out:
            raise InvalidMessage(f"actuator_faults names {name!r} twice")
        array = msg.velocity if _IS_VELOCITY[i] else msg.position
        value = float(array[k]) if k < len(array) else _NAN
        out[i] = signs[i] * value + 0.0 if math.isfinite(value) else 0.0
    return out
