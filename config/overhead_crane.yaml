# overhead_crane defaults (doc/models.md, overhead_crane; paper Fig. 3).
# Usable as --params for ul-inverse and as --ros-args --params-file for the nodes.
/**:
  ros__parameters:
    system: overhead_crane
    m_g: 100.0   # kg, girder (moves in x only, carries the trolley)
    m_t: 10.0    # kg, trolley (moves in y along the girder)
    m: 100.0     # kg, payload (point mass)
    J_w: 0.1     # kg m^2, drum inertia
    rho: 0.1     # m, drum radius (Mw / rho pulls the rope in)
    # node settings (the feedforward's and the plant's; each node takes its own and
    # ignores the others, analyze and solve ignore them all). Everything is under /** so
    # that -p overrides it and it holds for any node name or namespace. The plant's
    # feedback gains: config/gains/<system>.yaml.
    dt: 0.001            # s, solver step
    horizon: 2.0         # s, receding window
    replan_period: 0.1   # s, between windows
    publish_rate: 200.0  # Hz, control and predicted_state (wall clock; sim time: each tick)
    method: bdf4
    rate: 1000.0         # Hz, RK4 integration
