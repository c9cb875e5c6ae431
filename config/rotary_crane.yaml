# rotary_crane defaults (doc/models.md, rotary_crane; paper Fig. 4).
# Usable as --params for ul-inverse and as --ros-args --params-file for the nodes.
/**:
  ros__parameters:
    system: rotary_crane
    J_b: 500.0   # kg m^2, jib inertia about the slewing (z) axis
    m_t: 10.0    # kg, trolley (moves radially on the jib)
    m: 100.0     # kg, payload (point mass)
    J_w: 0.1     # kg m^2, drum inertia
    rho: 0.1     # m, drum radius (Mw / rho pulls the rope in)
