# elastic_arm defaults (MODELS.md section 2; Spong 1987 reduced model), links = 2.
# For links = 1 use the scalars I, MgL, J, K instead (see config/elastic_arm_1link.yaml).
/**:
  ros__parameters:
    system: elastic_arm
    links: 2
    m: [1.0, 1.0]        # kg, link masses (uniform rods)
    l: [0.5, 0.5]        # m, link lengths
    J: [0.05, 0.05]      # kg m^2, rotor inertias reflected through the gears
    K: [100.0, 100.0]    # N m/rad, joint stiffnesses
