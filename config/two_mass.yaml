# two_mass defaults (doc/models.md, two_mass; paper Fig. 1, eq. 4.3).
# Usable as --params for ul-inverse and as --ros-args --params-file for the nodes.
/**:
  ros__parameters:
    system: two_mass
    m1: 1.0     # kg, mass 1 (driven by F)
    m2: 1.0     # kg, mass 2 (its position s = x2 is the output)
    k: 100.0    # N/m, spring stiffness
    d: 0.5      # m, spring rest length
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
