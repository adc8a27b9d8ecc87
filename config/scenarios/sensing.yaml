# The sensing study (docs/sensing_study.md): usv study sensing config/scenarios/sensing.yaml
# How each controller degrades with real measurements. Plant, reference, disturbance and gains
# are the paper scenario's (paper.yaml, copied unchanged but for usv_experiment: its bands and
# steady window score every run on the TRUE state); usv_observer is the filter the
# usv_observer node would run; usv_study the nominal lab condition and the levels of each
# factor, varied one at a time. World NED, as in paper.yaml.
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
    position_band_m: 0.01             # settling band of the true planar error [m]
    heading_band_rad: 0.01            # settling band of the true heading error [rad]
    steady_window_s: 10.0             # steady RMSE and seen-state error over the last 10 s
    controllers: [rbf_ftfosmc, ftfosmc, afntsmc, nftsmc]

usv_observer:
  ros__parameters:
    nominal_model: B_completed        # the controllers' nominal model
    measurement_timeout_s: 0.5        # older state: zero thrust (the controller is not stepped)
    ekf:                              # docs/observer.md (defaults written out)
      history_s: 0.5
      max_step_s: 0.02
      linear_accel_noise: 0.02
      yaw_accel_noise: 0.02
      bias_force_noise: 0.2
      bias_moment_noise: 0.2

usv_study:
  ros__parameters:
    controllers: [rbf_ftfosmc, ftfosmc, afntsmc, nftsmc]
    seeds: [1, 2, 3]                  # sensor seeds; every condition runs each (common random numbers)
    duration_s: 63.0
    nominal:                          # motion capture in a basin, the EKF on
      rate_hz: 50.0                   # control rate = measurement rate
      preset: lab_mocap               # pose only, 1 mm, 0.1 deg, jitter up to 2 ms
      latency_s: 0.01
      observer: true
      raw_velocity_sigma: [0.005, 0.005]  # observer off: the sensor also gives u, v [m/s], r [rad/s]
    controller_variants:              # run beside the paper's controllers, never ranked with them
      rbf_ftfosmc_lp:                 # with the optional low-pass on its fractional reaching term
        controller: rbf_ftfosmc
        ftfosmc_options:
          reaching_filter_hz: 5.0     # ~5x the closed-loop bandwidth (settling ~2 s); docs/sensing_study.md
      rbf_ftfosmc_working:            # the working gains of a real boat (the law's defaults,
        controller: rbf_ftfosmc       # docs/practical.md), here without its force limits
        ftfosmc: {alpha_s: 0.199, beta_s: 0.0843, alpha_r: 0.105, beta_r: 0.345}
        ftfosmc_options: {reaching_filter_hz: 0.664}
        rbf: {gain: 0.401}
    # one factor at a time; each list in order of degradation, the nominal level among them
    rate_hz: [1000.0, 100.0, 50.0, 20.0, 10.0]
    noise:                            # [position sigma m, heading sigma rad]
      none: [0.0, 0.0]
      motion_capture: [0.001, 0.0017453292519943296]     # 1 mm, 0.1 deg (nominal)
      rtk_gnss: [0.02, 0.008726646259971648]             # 2 cm, 0.5 deg
      rtk_gnss_x2: [0.04, 0.017453292519943295]          # 4 cm, 1 deg
    latency_s: [0.0, 0.01, 0.05, 0.1]
    dropouts:                         # [long-run fraction lost, outage length s]
      none: [0.0, 0.0]
      random_5pct: [0.05, 0.0]        # single samples
      bursts_500ms: [0.05, 0.5]       # 0.5 s outages, 5 % of the time
    observer: [true, false]
    quick:                            # --quick: the pipeline end to end in seconds
      duration_s: 4.0
      seeds: [1]
      controllers: [rbf_ftfosmc, nftsmc]
      levels: 2
