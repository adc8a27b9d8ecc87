# Tracking on the 60 kg box workboat with the model identified from its bag (the second vessel
# of docs/identification.md): the plant is config/vessels/box_60kg.yaml, the controller's model
# the file `usv identify` wrote. Run from the repository root, after
#   usv excite config/scenarios/identify_box60.yaml --out runs/box60
#   usv identify runs/box60/bag --out runs/box60/box60.yaml
# then
#   usv tune config/scenarios/box60.yaml --controller rbf_ftfosmc --out runs/box60/tune
#   usv experiment runs/box60/tune/tuned.yaml --out runs/box60/track
# Force limits [6 N, 6 N, 4 N m] (its thrusters), 100 Hz, the figure-eight of
# config/vessel.yaml, calm water, the exact state (the identification saw the motion capture).
usv_simulator:
  ros__parameters:
    parameter_set: config/vessels/box_60kg.yaml
    disturbance_scale: 0.0
    initial_pose_ned: [0.0, 0.0, 0.0]
    initial_velocity: [0.0, 0.0, 0.0]
    step_s: 0.001

usv_trajectory:
  ros__parameters:
    shape: figure_eight
    origin_ned: [0.0, 0.0]
    horizon_s: 120.0

usv_controller:
  ros__parameters:
    autostart: true
    controller: rbf_ftfosmc
    nominal_model: runs/box60/box60.yaml
    rate_hz: 100.0
    trigger: odometry
    input_timeout_s: 0.3
    saturation: [6.0, 6.0, 4.0]
    command_bound: [6.0, 6.0, 4.0]
    auxiliary_system: true

usv_experiment:
  ros__parameters:
    duration_s: 60.0
    position_band_m: 0.01
    heading_band_rad: 0.01
    steady_window_s: 10.0
    controllers: [rbf_ftfosmc]

usv_tune:
  ros__parameters:
    controller: rbf_ftfosmc
    trials: 40
    seed: 3
    held_out_seed: 1003
    starts: 8
    held_out_starts: 20
    duration_s: 20.0
    hold_s: 5.0
    position_error_m: [0.02, 0.5]
    heading_error_rad: 1.0
    body_velocity_max: [0.02, 0.02, 0.02]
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
