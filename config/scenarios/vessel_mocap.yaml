# config/vessel.yaml's stack on a simulated CyberShip II in a motion-capture lab: the vessel
# driver is the simulator, which publishes only the pose (50 Hz, 1 mm / 0.1 deg, 10 ms late,
# docs/sensing.md) for usv_observer to turn into odometry; force limits [2 N, 2 N, 1.5 N m] as
# config/vessel.yaml has them; the disturbance at the scale these limits can hold along the
# figure-eight (docs/practical.md#feasible-disturbance). `usv tune` on this file found the
# gains of config/vessel.yaml (docs/tuning.md#vessel-on-motion-capture); bench/bench_vessel_mocap.py
# measures the tracking. World NED in the core, ENU/FLU on the wire (REP-103).
usv_simulator:
  ros__parameters:
    parameter_set: B_completed
    disturbance_scale: 0.45
    initial_pose_ned: [0.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    step_s: 0.001
    sensor:                           # realtime mode only (usv bringup --mode realtime)
      enabled: true
      mode: pose
      rate_hz: 50.0
      position_sigma_m: 0.001
      heading_sigma_rad: 0.001745
      latency_s: 0.01
      jitter_s: 0.002

usv_trajectory:
  ros__parameters:
    shape: figure_eight
    origin_ned: [0.0, 0.0]
    horizon_s: 120.0
    republish_period_s: 10.0

usv_controller:
  ros__parameters:
    autostart: true                   # simulation: configure and activate at start
    controller: rbf_ftfosmc
    rate_hz: 100.0
    trigger: timer
    input_timeout_s: 0.3
    saturation: [2.0, 2.0, 1.5]
    auxiliary_system: true

usv_observer:
  ros__parameters:
    nominal_model: B_completed
    measurement_timeout_s: 0.5

usv_experiment:
  ros__parameters:
    duration_s: 60.0
    position_band_m: 0.01
    heading_band_rad: 0.01
    steady_window_s: 10.0
    controllers: [rbf_ftfosmc]

# usv tune config/scenarios/vessel_mocap.yaml (docs/tuning.md): every run through the
# motion-capture model and the EKF, calm to the feasible disturbance, noise x0.5-2.
usv_tune:
  ros__parameters:
    controller: rbf_ftfosmc
    trials: 80
    seed: 3
    held_out_seed: 1003
    starts: 8
    held_out_starts: 40
    duration_s: 20.0
    hold_s: 5.0
    position_error_m: [0.02, 0.5]
    heading_error_rad: 3.0            # any heading: a boat is switched on pointing anywhere
    body_velocity_max: [0.02, 0.02, 0.02]
    disturbance_scale: [0.0, 0.45]
    sensor: scenario                  # the usv_simulator sensor above
    sensor_noise_scale: [0.5, 2.0]
    rbf_ftfosmc:
      parameters: [ftfosmc.alpha_s, ftfosmc.beta_s, ftfosmc.alpha_r, ftfosmc.beta_r, rbf.gain,
                   auxiliary_frequency, auxiliary_damping, ftfosmc_options.reaching_filter_hz]
      ranges:
        ftfosmc: {alpha_s: [0.05, 2.0], beta_s: [0.05, 2.0], alpha_r: [0.1, 10.0],
                  beta_r: [0.1, 10.0]}
        rbf: {gain: [0.05, 20.0]}
        auxiliary_frequency: [0.3, 5.0]
        auxiliary_damping: [0.4, 2.0]
        ftfosmc_options: {reaching_filter_hz: [0.3, 20.0]}
    quick:
      trials: 3
      starts: 2
      held_out_starts: 2
      duration_s: 4.0
      hold_s: 1.0
