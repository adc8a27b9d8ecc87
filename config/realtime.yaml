# Realtime operation, as on a robot computer: 100 Hz odometry, the controller stepping on
# each odometry message (lowest latency, see bench/bench_dds.py), a figure-eight reference
# re-published as a rolling window. The controller runs its defaults, a CyberShip II-class
# boat's working settings (force limits 2 N, 2 N, 1.5 N m, the auxiliary system, tuned gains:
# docs/practical.md), so the simulated disturbance is the scale those limits can hold along
# the figure-eight (0.45 of eq. 48; docs/practical.md#feasible-disturbance), and the vessel
# starts 0.14 m off the path pointing along it. The paper's full parameter set is
# config/scenarios/paper.yaml.
#   usv bringup config/realtime.yaml            (here)
#   ros2 launch usv_control usv_stack.launch.py scenario:=<share>/config/realtime.yaml
usv_simulator:
  ros__parameters:
    mode: realtime
    disturbance_scale: 0.45
    initial_pose_ned: [0.0, 0.0, 2.356194490192345]  # heading of the path's start (135 deg)
    odom_rate_hz: 100.0
    step_s: 0.001
    watchdog_s: 0.5

usv_controller:
  ros__parameters:
    autostart: true                   # simulation: no operator needed to activate
    controller: rbf_ftfosmc
    rate_hz: 100.0                    # the control period of the fractional operators
    trigger: odometry
    input_timeout_s: 0.3
    diagnostics_period_s: 1.0

usv_trajectory:
  ros__parameters:
    shape: figure_eight
    origin_ned: [0.1, 0.1]
    horizon_s: 120.0
    republish_period_s: 10.0
