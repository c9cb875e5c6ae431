# The built-in elastic_arm (links 2) from its URDF: the motors are massless rotor links with
# reflected inertia, the joint elasticity springs between each motor and its link joint.
# test_urdf checks that M and Q are those of the built-in.
name: elastic_arm_urdf
description: two-link planar arm with elastic joints, from elastic_arm.urdf
urdf: elastic_arm.urdf
actuated: {theta1: tau1, theta2: tau2}           # the motor torques
parameters:
  J1: {value: 0.05, unit: kg m^2}                 # rotor inertias (reflected through the gears)
  J2: {value: 0.05, unit: kg m^2}
  K1: {value: 100.0, unit: N m/rad}               # joint stiffnesses
  K2: {value: 100.0, unit: N m/rad}
reflected_inertia: {theta1: J1, theta2: J2}
springs:
  q1: {to: theta1, stiffness: K1}                 # 1/2 K1 (theta1 - q1)^2
  q2: {to: theta2, stiffness: K2}
gravity: 9.81
outputs:
  q1: {joint: q1}
  q2: {joint: q2}
start: {q1: 0.0, q2: 0.0}
