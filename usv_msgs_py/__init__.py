"""usv_msgs_py: the one place where the core's arrays are converted to and from ROS messages.

Only the pure-numpy frame helpers of :mod:`usv_msgs_py.frames` are imported here, so
``import usv_msgs_py`` works without ROS. The submodules :mod:`usv_msgs_py.messages`
(message conversions; needs ``nav_msgs``, ``geometry_msgs``, ``builtin_interfaces``) and
:mod:`usv_msgs_py.qos` (QoS profiles; needs ``rclpy.qos``) require ROS and must be imported
explicitly.
"""

from usv_msgs_py.frames import (
    QUATERNION_NORM_EPS,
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
    "QUATERNION_NORM_EPS",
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
