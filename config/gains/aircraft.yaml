# Feedback gains of the plant simulator for aircraft (doc/loop.md, gains): a ROS
# parameter file (--ros-args --params-file), read by the plant as its defaults too.
#   gains: {<input>: {<coordinate or output>: [kp, kd]}}; -p gains.<input>.<name>:=[kp, kd]
# overrides one pair.
# Aircraft, the full model (control_forces true) in trim at 53.64 m/s: weights 100 on x,
# 10 on y, z, 100 on the angles, 1 on the velocities and rates, 100 on the surfaces (rad),
# 1e-6 on T (N).
/**:
  ros__parameters:
    gains:
      delta_a: {y: [-0.302, -0.335], phi: [-2.09, -0.187], psi: [-19.1, -0.396]}
      delta_e: {x: [0.116, 0.0371], z: [0.314, 0.12], theta: [-13.1, -0.979]}
      delta_r: {y: [-0.0928, -0.0411], phi: [-0.307, 0.00569], psi: [-6.97, -1.3]}
      T: {x: [9930.0, 5020.0], z: [-374.0, -115.0], theta: [2210.0, -170.0]}
