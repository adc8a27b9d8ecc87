# Identification of the 60 kg box workboat (config/vessels/box_60kg.yaml), the second vessel of
# docs/identification.md's identify -> tune -> track sequence:
#   usv excite config/scenarios/identify_box60.yaml --out runs/box60
#   usv identify runs/box60/bag --out runs/box60/box60.yaml --truth config/vessels/box_60kg.yaml
# The same lab motion capture as identify_cybership2.yaml (50 Hz pose only, 1 mm, 0.1 deg,
# 10 ms latency); force steps of 3 s within [6 N, 6 N, 4 N m] for 240 s, calm water.
usv_simulator:
  ros__parameters:
    parameter_set: config/vessels/box_60kg.yaml
    disturbance_scale: 0.0
    initial_pose_ned: [0.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    step_s: 0.001
    odom_rate_hz: 100.0
    sensor:
      enabled: true
      mode: pose
      rate_hz: 50.0
      position_sigma_m: 0.001
      heading_sigma_rad: 0.001745
      latency_s: 0.01
      jitter_s: 0.002
      seed: 7

usv_excite:
  ros__parameters:
    limits: [6.0, 6.0, 4.0]
    hold_s: 3.0
    seed: 1
    duration_s: 240.0
    max_distance_m: 500.0
