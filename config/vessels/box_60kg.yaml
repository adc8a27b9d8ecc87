# A 60 kg box-shaped workboat model, 2.0 m x 0.5 m x 0.06 m of water (m = rho L B T),
# Iz = m (L^2 + B^2) / 12, added mass 10 % / 30 % / 20 % of the rigid body in surge / sway /
# yaw, linear and quadratic damping on each axis, no sway-yaw coupling. Not CyberShip II (2.5
# times its mass, 1.6 times its length): the second vessel of the identify -> tune -> track
# sequence of docs/identification.md, defined only here.
vessel:
  name: box_60kg
  m: 60.0               # kg
  Iz: 21.25             # kg m^2, about the body origin
  xg: 0.0               # m
  X_udot: -6.0          # kg
  Y_vdot: -18.0         # kg
  N_rdot: -4.25         # kg m^2
  X_u: -6.0             # kg/s
  X_uu: -15.0           # kg/m
  Y_v: -30.0            # kg/s
  Y_vv: -60.0           # kg/m
  N_r: -8.0             # kg m^2/s
  N_rr: -6.0            # kg m^2
