# A 24 kg "shoebox" model hull of the size of NTNU's lab vessels (Voyager, Enterprise):
# 1.0 m x 0.3 m x 0.08 m of water (m = rho L B T), Iz = m (L^2 + B^2) / 12 about its centre,
# added mass 10 % / 30 % / 20 % of the rigid body in surge / sway / yaw, linear damping and a
# quadratic surge drag; no sway-yaw coupling. Not CyberShip II: a second vessel defined only
# here. Use it as the simulator's plant or the controller's model:
#   usv_simulator --ros-args -p parameter_set:=config/vessels/shoebox_24kg.yaml
#   usv_controller --ros-args -p nominal_model:=config/vessels/shoebox_24kg.yaml
# Fields: usv_sim.parameters.CyberShip2Params (SI units, Fossen's signs: added-mass and
# damping derivatives of a stable hull are <= 0); a term not given is 0.
vessel:
  name: shoebox_24kg
  m: 24.0               # kg
  Iz: 2.18              # kg m^2, about the body origin
  xg: 0.0               # m, centre of gravity forward of the origin
  X_udot: -2.4          # kg
  Y_vdot: -7.2          # kg
  N_rdot: -0.436        # kg m^2
  X_u: -4.0             # kg/s
  X_uu: -10.0           # kg/m
  Y_v: -15.0            # kg/s
  N_r: -1.5             # kg m^2/s
