# elastic_arm with one link: the flexible-joint benchmark (doc/models.md, elastic_arm).
/**:
  ros__parameters:
    system: elastic_arm
    links: 1
    I: 1.0       # kg m^2, link inertia about the joint
    MgL: 10.0    # N m, gravity torque amplitude (V = -MgL cos q1, q1 = 0 hanging down)
    J: 1.0       # kg m^2, rotor inertia
    K: 100.0     # N m/rad, joint stiffness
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
