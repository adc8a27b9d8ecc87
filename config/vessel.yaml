# A real CyberShip II-class vessel: the vessel driver replaces usv_simulator. It publishes
# nav_msgs/Odometry on `odom` (pose in `odom` ENU, twist in `base_link` FLU) and takes
# geometry_msgs/Wrench on `cmd_wrench` (body FLU). There is deliberately no `autostart` here:
# the controller starts unconfigured and commands nothing until an operator arms it.
#   usv bringup config/vessel.yaml --no-simulator --subnet      (then, to arm:)
#   usv lifecycle set /usv_controller configure activate
#   ros2 launch usv_control usv_stack.launch.py scenario:=<share>/config/vessel.yaml \
#       simulate:=false activate:=false
#   ros2 lifecycle set /usv_controller configure    (then activate, when ready)
# The law runs its defaults, the working settings of a CyberShip II-class vessel with these
# force limits on a 50 Hz motion-capture pose through usv_observer (the auxiliary system and
# the gains usv tune found on config/scenarios/vessel_mocap.yaml; docs/practical.md): tracking
# 0.4 mm RMS in calm water, 0.8 mm at the largest disturbance those limits can hold. Another
# hull: identify and tune it (docs/tuning.md).
usv_controller:
  ros__parameters:
    controller: rbf_ftfosmc
    rate_hz: 100.0                    # a fixed-rate timer: the fractional operators' period
    trigger: timer
    input_timeout_s: 0.3              # zero thrust when odometry or the path is older
    saturation: [2.0, 2.0, 1.5]       # |X| N, |Y| N, |N| N m: the vessel's force limits
    diagnostics_period_s: 1.0
    diagnostics_decimation: 10        # controller/* vectors at 10 Hz

usv_trajectory:
  ros__parameters:
    shape: figure_eight
    origin_ned: [0.0, 0.0]
    horizon_s: 120.0
    republish_period_s: 10.0
