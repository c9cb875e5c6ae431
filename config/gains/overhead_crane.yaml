# Feedback gains of the plant simulator for overhead_crane (doc/loop.md, gains): a ROS
# parameter file (--ros-args --params-file), read by the plant as its defaults too.
#   gains: {<input>: {<coordinate or output>: [kp, kd]}}; -p gains.<input>.<name>:=[kp, kd]
# overrides one pair.
# Trolley forces on the girder/trolley positions plus the payload position (which damps
# the swing for any rope length: a pair on the rope angle would have to scale with l);
# drum torque on the rope length (stiff: a 10 % payload error then costs < 1 cm in z).
/**:
  ros__parameters:
    gains:
      F1: {s1: [5050.0, 1060.0], x: [-1890.0, 535.0]}
      F2: {s2: [3030.0, 640.0], y: [-570.0, 320.0]}
      Mw: {l: [-10000.0, -480.0]}     # N m/m, N m s/m (Mw > 0 shortens the rope)
