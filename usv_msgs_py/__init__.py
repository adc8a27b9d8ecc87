"""usv_msgs_py: the one place where the core's arrays are converted to and from ROS messages.

Only the ROS-free pieces are imported here, so ``import usv_msgs_py`` works without ROS: the
pure-numpy frame maps of :mod:`usv_msgs_py.frames` (with
:class:`~usv_msgs_py.frames.FrameConvention`, REP-103 ENU/FLU or marine NED/FRD on the wire) and,
from :mod:`usv_msgs_py.conventions`, the default frame ids and
:class:`~usv_msgs_py.conventions.InvalidMessage`. The message converters need the ROS message
packages and must be imported explicitly from their module: :mod:`usv_msgs_py.stamps`
(``builtin_interfaces/Time``), :mod:`usv_msgs_py.odometry` (``nav_msgs/Odometry``),
:mod:`usv_msgs_py.wrench` (``geometry_msgs/Wrench[Stamped]``), :mod:`usv_msgs_py.path`
(``nav_msgs/Path``), :mod:`usv_msgs_py.vector3` (``geometry_msgs/Vector3[Stamped]``),
:mod:`usv_msgs_py.pose_covariance` (``geometry_msgs/PoseWithCovarianceStamped``) and
:mod:`usv_msgs_py.joint_state` (``sensor_msgs/JointState`` of the actuators); likewise
:mod:`usv_msgs_py.qos` (QoS profiles; needs ``rclpy.qos``). :mod:`usv_msgs_py.cdr` (a raw-CDR
``nav_msgs/Path`` read straight into the reference arrays) and :mod:`usv_msgs_py.path_arrays` (the
Path rules it shares with :mod:`usv_msgs_py.path`) need no ROS, nor do
:mod:`usv_msgs_py.covariance` (the 3x3 <-> 6x6 covariance maps) and :mod:`usv_msgs_py.wire` (what a
message round trip does to a state and a path, for offline loops that must see what a node sees).
"""

from usv_msgs_py.conventions import BODY_FRAME, WORLD_FRAME, InvalidMessage
from usv_msgs_py.frames import (
    QUATERNION_NORM_EPS,
    FrameConvention,
    enu_pose_to_ned,
    enu_rate_to_ned,
    enu_yaw_to_ned_heading,
    flu_to_frd,
    frd_to_flu,
    ned_heading_to_enu_yaw,
    ned_pose_to_enu,
    ned_rate_to_enu,
    quaternion_to_yaw,
    yaw_to_quaternion,
)

__all__ = [
    "BODY_FRAME",
    "QUATERNION_NORM_EPS",
    "FrameConvention",
    "WORLD_FRAME",
    "InvalidMessage",
    "enu_pose_to_ned",
    "enu_rate_to_ned",
    "enu_yaw_to_ned_heading",
    "flu_to_frd",
    "frd_to_flu",
    "ned_heading_to_enu_yaw",
    "ned_pose_to_enu",
    "ned_rate_to_enu",
    "quaternion_to_yaw",
    "yaw_to_quaternion",
]
