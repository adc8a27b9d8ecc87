# The lab vessel: the paper's scenario (docs/paper.md: reference, eq. 48 disturbance) driven
# through the real CyberShip II actuators (docs/actuators.md), with the laws' working settings
# for this vessel (below; the paper's Table 3 settings do not settle here): the controller's
# body wrench goes to the thrust allocator (usv_allocator), whose propeller speeds and rudder
# angles drive the simulator's actuator model (input_mode: actuators); the allocator's achieved
# wrench is fed back to the controller for anti-windup (docs/actuators.md#anti-windup).
# `usv experiment config/scenarios/lab_vessel.yaml` runs each controller with each anti-windup
# mode of usv_experiment.anti_windup; `usv demo config/scenarios/lab_vessel.yaml` runs the same
# 12 runs in lockstep over DDS (docs/actuators.md#over-dds-usv-demo). The disturbance needs
# ~1.5 N m of yaw moment, the actuators give ~0.8 N m: the heading cannot be held
# (docs/actuators.md#capability).
# Positions and headings world NED; messages on the wire ENU/FLU (REP-103).
usv_simulator:
  ros__parameters:
    parameter_set: B_completed        # x_g = 0.046 m: docs/paper.md#parameter-sets
    disturbance_scale: 1.0            # eq. 48, body frame
    initial_pose_ned: [0.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    step_s: 0.001                     # RK4 step [s] (hull, servos, force model)
    input_mode: actuators             # actuator_commands (sensor_msgs/JointState) in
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
    controllers: [rbf_ftfosmc, ftfosmc, afntsmc, nftsmc]
    anti_windup: [none, freeze, back_calculation]

# usv tune config/scenarios/lab_vessel.yaml --controller rbf_ftfosmc (docs/tuning.md): the
# law's gains searched in calm water (the lab tank) over 8 seeded starts per trial (the file's
# own start first), checked on 40 held-out starts; servo lags varied by x0.8-1.25 around the
# model's, which the allocator does not know.
usv_tune:
  ros__parameters:
    controller: rbf_ftfosmc
    trials: 80
    seed: 1
    held_out_seed: 1001
    starts: 8
    held_out_starts: 40
    duration_s: 20.0
    hold_s: 5.0
    position_band_m: 0.01
    heading_band_rad: 0.01
    position_error_m: [0.02, 0.3]
    heading_error_rad: 0.1
    body_velocity_max: [0.02, 0.02, 0.02]
    disturbance_scale: [0.0, 0.0]
    actuator_lag_scale: [0.8, 1.25]
    # each law's space: its surface and reaching gains, what adapts, and the auxiliary
    # system's filter, within ranges a model ship can use (docs/tuning.md#lab-vessel-on-its-actuators)
    rbf_ftfosmc:
      parameters: [ftfosmc.alpha_s, ftfosmc.beta_s, ftfosmc.alpha_r, ftfosmc.beta_r, rbf.gain,
                   auxiliary_frequency, auxiliary_damping]
      ranges:
        ftfosmc: {alpha_s: [0.05, 2.0], beta_s: [0.05, 2.0], alpha_r: [0.1, 10.0],
                  beta_r: [0.1, 10.0]}
        rbf: {gain: [0.05, 20.0]}
        auxiliary_frequency: [0.3, 5.0]
        auxiliary_damping: [0.4, 2.0]
    afntsmc:
      parameters: [afntsmc.alpha_s, afntsmc.beta_s, afntsmc.alpha_r, afntsmc.beta_r,
                   afntsmc.gamma_k, afntsmc.k_max, afntsmc.boundary_layer, auxiliary_frequency,
                   auxiliary_damping]
      ranges:
        afntsmc: {alpha_s: [0.05, 2.0], beta_s: [0.05, 2.0], alpha_r: [0.1, 10.0],
                  beta_r: [0.1, 10.0], gamma_k: [0.05, 20.0], k_max: [0.1, 20.0],
                  boundary_layer: [0.002, 0.5]}
        auxiliary_frequency: [0.3, 5.0]
        auxiliary_damping: [0.4, 2.0]
    nftsmc:
      parameters: [nftsmc.alpha_s, nftsmc.beta_s, nftsmc.alpha_r, nftsmc.beta_r, nftsmc.D,
                   nftsmc.h, auxiliary_frequency, auxiliary_damping]
      ranges:
        nftsmc: {alpha_s: [0.05, 2.0], beta_s: [0.05, 2.0], alpha_r: [0.1, 10.0],
                 beta_r: [0.1, 10.0], D: [0.01, 2.0], h: [0.01, 1.0]}
        auxiliary_frequency: [0.3, 5.0]
        auxiliary_damping: [0.4, 2.0]
    quick:
      trials: 3
      starts: 2
      held_out_starts: 2
      duration_s: 4.0
      hold_s: 1.0
