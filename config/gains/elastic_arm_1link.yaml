# Feedback gains of the plant simulator for elastic_arm_1link (doc/loop.md, gains): a ROS
# parameter file (--ros-args --params-file), read by the plant as its defaults too.
#   gains: {<input>: {<coordinate or output>: [kp, kd]}}; -p gains.<input>.<name>:=[kp, kd]
# overrides one pair.
/**:
  ros__parameters:
    gains:
      tau1: {theta1: [88.0, 13.0], q1: [-5.0, 9.0]}   # N m/rad, N m s/rad (LQR, rounded)
