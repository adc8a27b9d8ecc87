# The fixed-time study (docs/fixed_time.md): usv study fixed-time config/scenarios/fixed_time.yaml
# Plant, reference, disturbance and gains are those of the paper scenario (paper.yaml, copied
# below unchanged but for usv_experiment, whose bands define the settling time); the usv_study
# section holds the Monte Carlo settings. World NED, as in paper.yaml. The usv_allocator section
# (lab_vessel.yaml's weights) and the CyberShip II actuator set (usv_simulator actuators.*, the
# defaults of docs/actuators.md) serve only the variants with actuators: true.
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

usv_allocator:                        # as lab_vessel.yaml (docs/actuators.md#lab-vessel-scenario)
  ros__parameters:
    allocation:
      error_weights: [1.0, 10.0, 1000.0]  # heading first, then sway, then surge
      effort_weights: [1.0, 1.0, 1.0]
      smoothing_weight: 1.0
      effort_weight: 1.0e-6

usv_experiment:
  ros__parameters:
    position_band_m: 0.01             # settling band of ||e_xy|| (as paper.yaml)
    heading_band_rad: 0.01            # settling band of |e_psi|
    controllers: [rbf_ftfosmc, ftfosmc, afntsmc, nftsmc]

usv_study:
  ros__parameters:
    seed: 20220305
    controllers: [rbf_ftfosmc, ftfosmc, afntsmc, nftsmc]
    position_error_m: [0.01, 100.0]   # log-uniform initial planar error, random direction
    heading_error_rad: 3.141592653589793  # uniform in +-pi
    body_velocity_max: [0.5, 0.5, 0.5]    # uniform u, v [m/s], r [rad/s] in +-
    surface_band: 0.05                # eps: reached when max_i |s_i| <= eps from then on
    horizon_s: 35.0                   # default horizon of a run [s]
    chunk: 1000                       # vessels per work unit
    exact: false                      # fast batch arithmetic (states to ~1e-11, docs/batch.md)
    # Each (variant, controller) costs ~0.2 ms of wall time per simulated step whatever its
    # number of starts (docs/fixed_time.md#cost): the variants run the paper's three controllers
    # (FTFOSMC without its estimator is in paper and disturbance_0), with many starts each.
    variants:                         # the first one is the primary (unsaturated) variant
      paper:
        starts: 1000
        description: "the paper's setting: plant B-completed, disturbance x1, unsaturated"
      disturbance_0:
        starts: 200
        disturbance_scale: 0.0
        description: "no disturbance (the setting of the eq. 24 proof)"
      disturbance_3:
        starts: 200
        disturbance_scale: 3.0
        controllers: [rbf_ftfosmc, afntsmc, nftsmc]
        description: "disturbance x3"
      model_mismatch:
        starts: 200
        plant: A
        nominal_model: B_completed
        controllers: [rbf_ftfosmc, afntsmc, nftsmc]
        description: "plant set A, controllers' nominal model B-completed"
      saturated:
        starts: 150
        horizon_s: 60.0
        saturation: [2.0, 2.0, 1.5]
        controllers: [rbf_ftfosmc, afntsmc, nftsmc]
        description: "|tau| <= [2 N, 2 N, 1.5 N m], disturbance x1"
      saturated_calm:
        starts: 150
        horizon_s: 60.0
        saturation: [2.0, 2.0, 1.5]
        disturbance_scale: 0.0
        controllers: [rbf_ftfosmc, afntsmc, nftsmc]
        description: "|tau| <= [2 N, 2 N, 1.5 N m], no disturbance (saturation alone)"
      # The real actuators (docs/actuators.md): each start alone through the thrust allocator
      # (a QP per step) and the CyberShip II propellers, rudders and bow thruster with their
      # servo dynamics, at the lab vessel's 100 Hz with its clip [12 N, 3 N, 2 N m] just above
      # the capability (8.1/11.3 N, 1.37 N, 0.81 N m). About 0.1 s of one core per simulated
      # second and run (docs/fixed_time.md#cost), so few starts (the first ones of the same
      # stream) in units of a few, and the two controllers with adaptive memory.
      # The controllers run the lab vessel's working settings (its usv_controller section:
      # the auxiliary system and the gains usv tune found, docs/practical.md); with the
      # paper's Table 3 settings none of the 40 calm starts settled (docs/fixed_time.md).
      actuators_calm:
        actuators: true
        starts: 40
        horizon_s: 40.0
        control_rate_hz: 100.0
        controller_file: lab_vessel.yaml
        disturbance_scale: 0.0
        chunk: 4
        controllers: [rbf_ftfosmc, afntsmc]  # NFTSMC misses the 0.01 rad band on these actuators
        description: "CyberShip II actuators, no disturbance (the actuators alone), working settings"
      actuators:
        actuators: true
        starts: 20
        horizon_s: 20.0               # > the 15.86 s bound, so a censored run decides
        control_rate_hz: 100.0
        controller_file: lab_vessel.yaml
        disturbance_scale: 1.0
        chunk: 4
        controllers: [rbf_ftfosmc, afntsmc]
        description: "CyberShip II actuators, disturbance x1 (its 1.49 N m mean yaw moment > the 0.81 N m capability), working settings"
      # The paper's plant and disturbance with a real boat's working settings (the laws'
      # defaults: force limits 2/2/1.5, the auxiliary system, usv tune's gains; 100 Hz):
      # the paper's setting diverges from 129 of 1000 starts, all beyond 6 m.
      paper_working:
        starts: 1000
        control_rate_hz: 100.0
        controller_file: ../vessel.yaml
        controllers: [rbf_ftfosmc]
        description: "the paper's plant and disturbance x1, a boat's working settings (limits [2 N, 2 N, 1.5 N m])"
    sweep:                            # eq. 24 bound vs worst settling, one gain at a time
      controller: rbf_ftfosmc
      gains: [alpha_r, beta_r, surface]   # surface: alpha_s and beta_s together
      factors: [0.31622776601683794, 3.1622776601683795]  # a decade around Table 3
      starts: 100
      horizon_s: 20.0                 # shortest horizon of a point [s]
      horizon_factor: 1.25            # a point runs >= 1.25 x its eq. 24 bound
    quick:                            # --quick: the whole pipeline on a few starts
      starts: 3
      horizon_s: 2.0
      chunk: 3
      sweep_starts: 2
      sweep_factors: [3.1622776601683795]
      actuated_chunk: 2               # starts per unit of an actuated variant
