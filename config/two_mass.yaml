# two_mass defaults (MODELS.md section 1; paper Fig. 1, eq. 4.3).
# Usable as --params for ul-inverse and as --ros-args --params-file for the nodes.
/**:
  ros__parameters:
    system: two_mass
    m1: 1.0     # kg, mass 1 (driven by F)
    m2: 1.0     # kg, mass 2 (its position s = x2 is the output)
    k: 100.0    # N/m, spring stiffness
    d: 0.5      # m, spring rest length
