# ship defaults (doc/models.md, ship; Clarke, Gedling & Hine 1983 linear manoeuvring model,
# after Fossen). Usable as --params for ul-inverse and as --ros-args --params-file.
/**:
  ros__parameters:
    system: ship
    L: 50.0             # m, length between perpendiculars
    B: 7.0              # m, beam
    draft: 5.0          # m, draft (T in the formulas of doc/models.md)
    Cb: 0.7             # block coefficient
    rho: 1025.0         # kg/m^3, water density
    T_surge: 50.0       # s, surge time constant
    delta_max: 0.6108652381980153   # rad, rudder limit (35 deg)
    # x_P (m, output point ahead of the CG) is left out: the default point, where the rudder
    # alone makes no lateral acceleration (6.527 m for these values; p = 1). x_P: 0.0 puts
    # the output at the CG (p = 2, unstable internal yaw dynamics).
