# overhead_crane defaults (MODELS.md section 3; paper Fig. 3).
# Usable as --params for ul-inverse and as --ros-args --params-file for the nodes.
/**:
  ros__parameters:
    system: overhead_crane
    m_g: 100.0   # kg, girder (moves in x only, carries the trolley)
    m_t: 10.0    # kg, trolley (moves in y along the girder)
    m: 100.0     # kg, payload (point mass)
    J_w: 0.1     # kg m^2, drum inertia
    rho: 0.1     # m, drum radius (Mw / rho pulls the rope in)
