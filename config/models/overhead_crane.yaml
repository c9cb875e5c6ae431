# The built-in overhead_crane (doc/models.md, overhead_crane) written in the model-file format:
# test_modelfile checks that both give the same solution, and the benchmark their speed.
name: overhead_crane_file
coordinates: [s1, s2, l, theta1, theta2]
inputs: [F1, F2, Mw]
parameters: {m_g: 100.0, m_t: 10.0, m: 100.0, J_w: 0.1, rho: 0.1, g: 9.81}
kinetic_energy: >-
  (m_g + m_t)*s1_dot**2/2 + m_t*s2_dot**2/2 + J_w/rho**2*l_dot**2/2
  + m*((s1_dot + l_dot*sin(theta1)*cos(theta2) + l*cos(theta1)*cos(theta2)*theta1_dot
        - l*sin(theta1)*sin(theta2)*theta2_dot)**2
     + (s2_dot + l_dot*sin(theta2) + l*cos(theta2)*theta2_dot)**2
     + (-l_dot*cos(theta1)*cos(theta2) + l*sin(theta1)*cos(theta2)*theta1_dot
        + l*cos(theta1)*sin(theta2)*theta2_dot)**2)/2
potential_energy: "-m*g*l*cos(theta1)*cos(theta2)"
generalized_forces: {s1: "F1", s2: "F2", l: "-Mw/rho"}
outputs:
  x: "s1 + l*sin(theta1)*cos(theta2)"
  y: "s2 + l*sin(theta2)"
  z: "-l*cos(theta1)*cos(theta2)"
nominal: {s1: "x", s2: "y", l: "-z"}
start: {x: 0.0, y: 0.0, z: -5.0}
