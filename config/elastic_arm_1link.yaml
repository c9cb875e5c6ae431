# elastic_arm with one link: the flexible-joint benchmark (MODELS.md section 2).
/**:
  ros__parameters:
    system: elastic_arm
    links: 1
    I: 1.0       # kg m^2, link inertia about the joint
    MgL: 10.0    # N m, gravity torque amplitude (V = -MgL cos q1, q1 = 0 hanging down)
    J: 1.0       # kg m^2, rotor inertia
    K: 100.0     # N m/rad, joint stiffness
