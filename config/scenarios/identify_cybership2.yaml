# Identification of CyberShip II from a recorded manoeuvre (docs/identification.md):
#   usv excite config/scenarios/identify_cybership2.yaml --out runs/identify_cs2
#   usv identify runs/identify_cs2/bag --out runs/identify_cs2/cs2.yaml --truth B_completed
# The simulator runs the default plant in calm water with the lab's motion capture (50 Hz
# pose only, 1 mm, 0.1 deg, 10 ms latency): the bag holds what a basin's Qualisys gives, and
# the commands usv_excite sent. The manoeuvre: 240 s of force steps of 3 s within
# [2 N, 2 N, 1.5 N m], the limits of config/vessel.yaml.
usv_simulator:
  ros__parameters:
    parameter_set: B_completed
    disturbance_scale: 0.0
    initial_pose_ned: [0.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    step_s: 0.001
    odom_rate_hz: 100.0               # one lockstep step (and one command) per 10 ms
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
    limits: [2.0, 2.0, 1.5]
    hold_s: 3.0
    seed: 1
    duration_s: 240.0
    max_distance_m: 500.0             # open water in simulation; a basin: its size
