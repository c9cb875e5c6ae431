# elastic_arm defaults (doc/models.md, elastic_arm; Spong 1987 reduced model), links = 2.
# For links = 1 use the scalars I, MgL, J, K instead (see config/elastic_arm_1link.yaml).
/**:
  ros__parameters:
    system: elastic_arm
    links: 2
    m: [1.0, 1.0]        # kg, link masses (uniform rods)
    l: [0.5, 0.5]        # m, link lengths
    J: [0.05, 0.05]      # kg m^2, rotor inertias reflected through the gears
    K: [100.0, 100.0]    # N m/rad, joint stiffnesses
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
