# The paper's simulation study (docs/paper.md): CyberShip II, eq. 48 disturbance, Table 3 gains.
# One file in the ROS 2 parameter-file layout: each node reads its own section
# (ros2 run usv_control <exe> --ros-args --params-file paper.yaml), and `usv experiment`
# reads them all. Positions and headings here are world NED (x north, y east, psi clockwise
# from north), as in the paper; messages on the wire are ENU/FLU (REP-103).
usv_simulator:
  ros__parameters:
    parameter_set: B_completed        # x_g = 0.046 m: docs/paper.md#parameter-sets
    disturbance_scale: 1.0            # eq. 48, body frame
    initial_pose_ned: [0.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    step_s: 0.001                     # RK4 step [s]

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
    rate_hz: 1000.0
    nominal_model: B_completed
    compensation: none                # for ftfosmc / afntsmc / nftsmc; rbf_ftfosmc always uses the RBF
    saturation: [0.0, 0.0, 0.0]       # 0 = unlimited
    auxiliary_system: false           # the paper: the law sees the whole error
    ftfosmc:                          # Table 3
      alpha_s: 0.2
      beta_s: 0.2
      m1: 1.6666666666666667
      m2: 0.5555555555555556
      eps: 0.1
      vartheta: 0.3
      alpha_r: 2.3
      beta_r: 2.3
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
      gain: 20.0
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
    nftsmc:                           # Table 3 (h = boundary layer, D = switching gain)
      alpha_s: 0.2
      beta_s: 0.2
      m1: 1.6666666666666667
      m2: 0.5555555555555556
      eps: 0.1
      h: 0.1
      D: 0.2
      alpha_r: 2.3
      beta_r: 2.3
      n1: 1.6666666666666667
      n2: 0.7777777777777778

usv_experiment:
  ros__parameters:
    duration_s: 63.0                  # one lap
    reference_pipeline: analytic
    position_band_m: 0.01
    heading_band_rad: 0.01
    steady_window_s: 10.0
    controllers: [rbf_ftfosmc, ftfosmc, afntsmc, nftsmc]
    ablations: [reading_r2, rl_init, model_mismatch, saturation, full_memory, afntsmc_rbf,
                nftsmc_rbf, model_comp]
