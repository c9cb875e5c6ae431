# Feedback gains of the plant simulator (ul-inverse plant), per system:
#   <input>: {<coordinate or output>: [kp, kd], ...}
# meaning u = u_ff + sum kp (desired - actual) + kd (desired rate - actual rate), the
# desired values from the feedforward's plan. The first pair of each input is on the
# coordinate it drives; extra pairs are used where the driven coordinate alone leaves a
# mode undamped. A system without an entry gets one pair per input on the coordinate with
# the largest entry of B = dQ/du (kp = M_cc w^2, kd = 2 M_cc w, w = 2 pi 0.5 rad/s).
# Override any pair with the plant parameter gains.<input>.<name>:=[kp, kd].
# Closed-loop stability about the rest states is checked in test/test_online.py.

two_mass:
  F: {x1: [100.0, 20.0]}          # N/m, N s/m: a PD on mass 1 also damps the spring mode

# two links: LQR about the horizontal rest (weights 1e4 on q, 1e2 on theta, 1 on rates
# and torques), rounded; the joint-coupling terms are needed for the damping.
elastic_arm:
  tau1: {theta1: [35.0, 2.0], q1: [66.0, 11.0], q2: [40.0, 3.4], theta2: [-40.0, -0.7]}
  tau2: {theta2: [145.0, 3.9], q2: [-45.0, 1.5], q1: [40.0, 3.4], theta1: [-40.0, -0.7]}

elastic_arm_1link:
  tau1: {theta1: [88.0, 13.0], q1: [-5.0, 9.0]}   # N m/rad, N m s/rad (LQR, rounded)

# Trolley forces on the girder/trolley positions plus the payload position (which damps
# the swing for any rope length: a pair on the rope angle would have to scale with l);
# drum torque on the rope length (stiff: a 10 % payload error then costs < 1 cm in z).
overhead_crane: &overhead_crane
  F1: {s1: [5050.0, 1060.0], x: [-1890.0, 535.0]}
  F2: {s2: [3030.0, 640.0], y: [-570.0, 320.0]}
  Mw: {l: [-10000.0, -480.0]}     # N m/m, N m s/m (Mw > 0 shortens the rope)
# the same crane from its URDF (config/models/overhead_crane_urdf.yaml): the same names
overhead_crane_urdf: *overhead_crane

# The vehicles (q' = A(q) v): their coordinate errors are taken along the desired body
# axes, A(q_d)^-1 (q_d - q), so x is the along-track and y the cross-track error whatever
# the heading, and the same gains hold on every course. LQR on the plant's model linearized
# about the steady straight motion (ul_inverse.nodes.simulation.lqr_gains with v), rounded
# to 3 digits; the closed loop about the steady motion over the speed range is checked in
# test/test_loop_ship_aircraft.py.
# Ship at 3 m/s: weights 1 on x, y, 100 on psi, 1, 1, 100 on the velocities, 100 on delta
# (rad), 1e-10 on T (N). Rudder on cross-track and heading, thrust on surge.
ship:
  delta: {y: [-0.1, -0.206], psi: [-4.63, -19.7]}    # rad/m, rad s/m; rad/rad, rad s/rad
  T: {x: [100000.0, 533000.0]}                        # N/m, N s/m

# Aircraft, the full model (control_forces true) in trim at 53.64 m/s: weights 100 on x,
# 10 on y, z, 100 on the angles, 1 on the velocities and rates, 100 on the surfaces (rad),
# 1e-6 on T (N).
aircraft:
  delta_a: {y: [-0.302, -0.335], phi: [-2.09, -0.187], psi: [-19.1, -0.396]}
  delta_e: {x: [0.116, 0.0371], z: [0.314, 0.12], theta: [-13.1, -0.979]}
  delta_r: {y: [-0.0928, -0.0411], phi: [-0.307, 0.00569], psi: [-6.97, -1.3]}
  T: {x: [9930.0, 5020.0], z: [-374.0, -115.0], theta: [2210.0, -170.0]}
