# Feedback gains of the plant simulator for two_mass (doc/loop.md, gains): a ROS
# parameter file (--ros-args --params-file), read by the plant as its defaults too.
#   gains: {<input>: {<coordinate or output>: [kp, kd]}}; -p gains.<input>.<name>:=[kp, kd]
# overrides one pair.
/**:
  ros__parameters:
    gains:
      F: {x1: [100.0, 20.0]}          # N/m, N s/m: a PD on mass 1 also damps the spring mode
