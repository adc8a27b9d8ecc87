# The controller and the reference inside NTNU's CyberShip Software Suite (ROS 2 Jazzy) or a lab
# stack like it, with no relay: marine frames and that stack's topics. Its vessel (simulator or
# motion capture and observer) publishes nav_msgs/Odometry on measurement/odom, the pose in
# `world` (NED, z down, the quaternion the NED attitude) and the twist in `base_link_ned` (FRD);
# its thrust allocation takes geometry_msgs/Wrench on control/force/command (body FRD). The
# hulls of that lab (Voyager, Enterprise: about 1.0 m x 0.3 m, 24 kg) give about 2 N of surge,
# 1.5 N of sway and 0.5 N m of yaw moment: the saturation below. No autostart: the controller
# commands nothing until an operator arms it.
#   ros2 run usv_control usv_trajectory --ros-args --params-file config/cybership_suite.yaml
#   ros2 run usv_control usv_controller --ros-args --params-file config/cybership_suite.yaml
#   ros2 lifecycle set /usv_controller configure      (then activate, when ready)
# In a namespace (e.g. /voyager), add `-r __ns:=/voyager` to both. The reference is a 2 m circle
# at 0.2 m/s started at the vessel's position at rest (origin_ned: where it lies, heading north);
# set shape / origin_ned for another manoeuvre. Measured against a simulated 24 kg hull of this
# kind and the stack's own PID with feed-forward: README.md#a-lab-stack-in-marine-frames.
usv_controller:
  ros__parameters:
    controller: rbf_ftfosmc
    frame_convention: ned             # world NED, body FRD on every topic
    world_frame: world
    body_frame: base_link_ned
    odom_topic: measurement/odom
    command_topic: control/force/command
    path_topic: reference_path
    rate_hz: 100.0                    # a fixed-rate timer: the fractional operators' period
    trigger: timer
    input_timeout_s: 0.3              # zero thrust when odometry or the path is older
    saturation: [2.0, 1.5, 0.5]       # |X| N, |Y| N, |N| N m: the hull's thrust
    command_bound: [2.0, 1.5, 0.5]    # nothing beyond it is ever published
    diagnostics_period_s: 1.0
    diagnostics_decimation: 10        # controller/* vectors at 10 Hz

usv_trajectory:
  ros__parameters:
    frame_convention: ned
    world_frame: world
    path_topic: reference_path
    shape: circle
    circle_radius_m: 2.0
    circle_rate_rad_s: 0.1            # 0.2 m/s, one lap in 62.8 s
    origin_ned: [0.0, 0.0]
    horizon_s: 120.0
    republish_period_s: 10.0
