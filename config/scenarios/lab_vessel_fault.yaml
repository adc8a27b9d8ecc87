# The lab vessel loses its bow thruster mid-lap: config/scenarios/lab_vessel.yaml's
# lap through the thrust allocator and the CyberShip II actuators, the laws' working settings,
# and at t = 30 s the bow thruster is switched off (it runs down at its servo's pace). The
# simulator, as the vessel's driver, reports the failed unit at once (actuator_faults); the
# allocator then pins it at zero and allocates over the propellers and rudders. Without the bow
# thruster the actuators give 1.15 N of sway and 0.63 N m of yaw at rest (0.81 N m with it),
# so the lap stays attainable up to a disturbance of 0.168 of eq. 48 (0.51 with it;
# analysis.feasibility): the disturbance here is 0.15. docs/nodes.md#actuator-faults.
#   usv experiment config/scenarios/lab_vessel_fault.yaml --out runs/lab_fault
# World NED in the core, ENU/FLU on the wire (REP-103).
usv_simulator:
  ros__parameters:
    parameter_set: B_completed        # x_g = 0.046 m: docs/paper.md#parameter-sets
    disturbance_scale: 0.15           # attainable without the bow thruster (up to 0.168)
    initial_pose_ned: [0.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    step_s: 0.001                     # RK4 step [s] (hull, servos, force model)
    input_mode: actuators             # actuator_commands (sensor_msgs/JointState) in
    fault:                            # usv_sim.faults: the bow thruster is switched off
      enabled: true
      actuator: bow_thruster
      at_s: 30.0
      kind: zero
      reported: true                  # the driver tells the allocator (actuator_faults)
    # actuators.*: limits and servo dynamics; the defaults of docs/actuators.md (2000 rpm,
    # +-35 deg, 4000 rpm/s, 300 deg/s, 0.2 s / 0.05 s lags)

usv_trajectory:
  ros__parameters:
    shape: circle                     # the paper gives none: docs/paper.md#reference-trajectory
    origin_ned: [0.1, 0.1]            # x_r(0) = [0.1, 0.1, 0]
    ramp_time_s: 2.0
    circle_radius_m: 2.0
    circle_rate_rad_s: 0.1            # 0.2 m/s, one lap in 62.8 s
    path_period_s: 0.05

usv_controller:
  ros__parameters:
    autostart: true                   # simulation: configure and activate at start
    controller: rbf_ftfosmc
    rate_hz: 100.0                    # a lab vessel's control rate (the allocator's period)
    nominal_model: B_completed
    compensation: none                # for ftfosmc / afntsmc / nftsmc; rbf_ftfosmc always uses the RBF
    # just above the actuators' capability (docs/actuators.md: 8.1/11.3 N, 1.4 N, 0.8 N m),
    # so every request stays far inside the allocator's request_limit (100 N, refused beyond)
    # and the allocator, not this clip, decides what is achieved
    saturation: [12.0, 3.0, 2.0]
    # The working settings of this vessel (docs/practical.md): what the actuators could not
    # deliver goes into the auxiliary system, not into the laws' memories; its filter and the
    # RBF-FTFOSMC and NFTSMC gains found by usv tune (the usv_tune section below, calm water,
    # docs/tuning.md#lab-vessel-on-its-actuators); AFNTSMC keeps Table 3, which usv tune did not improve.
    auxiliary_system: true
    auxiliary_frequency: 1.322
    auxiliary_damping: 0.578
    anti_windup: none                 # the node's mode; usv_experiment runs each listed one
    anti_windup_gain: 1.0             # back-calculation gain k_b [s]
    anti_windup_tolerance: 1.0e-6     # deficit counted as "not achieved" [m/s^2, rad/s^2]
    ftfosmc:                          # usv tune (Table 3: 0.2, 0.2, 2.3, 2.3); exponents Table 3
      alpha_s: 0.1049
      beta_s: 0.07902
      m1: 1.6666666666666667
      m2: 0.5555555555555556
      eps: 0.1
      vartheta: 0.3
      alpha_r: 1.535
      beta_r: 1.385
      m3: 1.6666666666666667
      m4: 0.7777777777777778
    ftfosmc_options:
      reading: R1                     # d = 1 + vartheta (docs/paper.md#fractional-order-readings)
      initialisation: caputo
      reaching_exponents: switching
      boundary_layer: 0.0
      memory: bounded
      adapt_signal: sigma
      reaching_filter_hz: 0.0         # the paper: no filter on the reaching term
    rbf:                              # 8 nodes, centres in [-1.5, 1.5], b = 3 (paper §4)
      nodes: 8
      center_min: -1.5
      center_max: 1.5
      width: 3.0
      two_b_squared: true
      gain: 0.6304                    # usv tune (the paper: 20)
      leakage: 0.01
      weight_max: 5.0
      law: integer
    afntsmc:                          # Table 3 (+ adaptive law, docs/paper.md#afntsmc)
      alpha_s: 0.2
      beta_s: 0.2
      m1: 5.0
      n1: 3.0
      q1: 5.0
      p1: 9.0
      eps: 0.1
      alpha_r: 2.3
      beta_r: 2.3
      m2: 5.0
      n2: 3.0
      q2: 7.0
      p2: 9.0
      gamma_k: 1.0
      sigma_k: 0.0
      k_max: 10.0
      boundary_layer: 0.01
    nftsmc:                           # usv tune (Table 3: 0.2, 0.2, 0.1, 0.2, 2.3, 2.3)
      alpha_s: 0.1632
      beta_s: 0.2248
      m1: 1.6666666666666667
      m2: 0.5555555555555556
      eps: 0.1
      h: 0.01586
      D: 0.5649
      alpha_r: 2.366
      beta_r: 0.155
      n1: 1.6666666666666667
      n2: 0.7777777777777778

usv_allocator:
  ros__parameters:
    autostart: true
    input_timeout_s: 0.5
    rate_window_s: 0.01               # the controller's period
    allocation:
      # heading first, then sway, then surge (docs/actuators.md#lab-vessel-scenario): with
      # equal weights a saturated surge request takes the yaw moment away and the heading
      # is lost even without a disturbance
      error_weights: [1.0, 10.0, 1000.0]
      effort_weights: [1.0, 1.0, 1.0]
      smoothing_weight: 1.0
      effort_weight: 1.0e-6

usv_experiment:
  ros__parameters:
    duration_s: 63.0                  # one lap
    # the reference and the state as the nodes' messages carry them (a Path, nanosecond
    # stamps, quaternion headings): offline is then the DDS demo bit for bit; with the
    # analytic reference this saturated loop drifts apart by round-off (docs/actuators.md)
    reference_pipeline: path
    position_band_m: 0.01
    heading_band_rad: 0.01
    steady_window_s: 10.0
    controllers: [rbf_ftfosmc, ftfosmc, afntsmc, nftsmc]   # each once, with the file's settings
