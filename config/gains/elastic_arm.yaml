# Feedback gains of the plant simulator for elastic_arm (doc/loop.md, gains): a ROS
# parameter file (--ros-args --params-file), read by the plant as its defaults too.
#   gains: {<input>: {<coordinate or output>: [kp, kd]}}; -p gains.<input>.<name>:=[kp, kd]
# overrides one pair.
# two links: LQR about the horizontal rest (weights 1e4 on q, 1e2 on theta, 1 on rates
# and torques), rounded; the joint-coupling terms are needed for the damping.
/**:
  ros__parameters:
    gains:
      tau1: {theta1: [35.0, 2.0], q1: [66.0, 11.0], q2: [40.0, 3.4], theta2: [-40.0, -0.7]}
      tau2: {theta2: [145.0, 3.9], q2: [-45.0, 1.5], q1: [40.0, 3.4], theta1: [-40.0, -0.7]}
