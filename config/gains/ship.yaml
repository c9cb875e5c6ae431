# Feedback gains of the plant simulator for ship (doc/loop.md, gains): a ROS
# parameter file (--ros-args --params-file), read by the plant as its defaults too.
#   gains: {<input>: {<coordinate or output>: [kp, kd]}}; -p gains.<input>.<name>:=[kp, kd]
# overrides one pair.
# The vehicles (q' = A(q) v): their coordinate errors are taken along the desired body
# axes, A(q_d)^-1 (q_d - q), so x is the along-track and y the cross-track error whatever
# the heading, and the same gains hold on every course. LQR on the plant's model linearized
# about the steady straight motion (ul_inverse.nodes.simulation.lqr_gains with v), rounded
# to 3 digits; the closed loop about the steady motion over the speed range is checked in
# test/test_loop_ship_aircraft.py.
# Ship at 3 m/s: weights 1 on x, y, 100 on psi, 1, 1, 100 on the velocities, 100 on delta
# (rad), 1e-10 on T (N). Rudder on cross-track and heading, thrust on surge.
/**:
  ros__parameters:
    gains:
      delta: {y: [-0.1, -0.206], psi: [-4.63, -19.7]}    # rad/m, rad s/m; rad/rad, rad s/rad
      T: {x: [100000.0, 533000.0]}                        # N/m, N s/m
