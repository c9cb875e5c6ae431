# A 4-joint arm carrying a payload on a rope (payload_arm.urdf): the feedforward moves the
# payload (x, y, z) and the wrist angle; the two rope angles are passive (n = 6, m = 4).
name: payload_arm_urdf
description: 4-joint arm with a payload on a two-axis pendulum under the tool, from payload_arm.urdf
urdf: payload_arm.urdf
actuated: {j1: tau1, j2: tau2, j3: tau3, j4: tau4}       # motor torques at the joints
reflected_inertia: {j1: 0.4, j2: 0.4, j3: 0.15, j4: 0.03}  # rotor inertia x gear ratio^2
gravity: 9.81
outputs:
  x: {link: payload, axis: x}
  y: {link: payload, axis: y}
  z: {link: payload, axis: z}
  wrist: {joint: j4}                                     # the tool's pitch on the forearm
margins:
  - name: rope_tension          # S = m (r'' + g e_z) . e, e the unit vector up the rope
    expr: >-
      mass_payload*(x_ddot*(sin(swing_b)*sin(j1) - sin(j2 + j3 + j4 + swing_a)*cos(swing_b)*cos(j1))
      - y_ddot*(sin(swing_b)*cos(j1) + sin(j2 + j3 + j4 + swing_a)*cos(swing_b)*sin(j1))
      + (z_ddot + g)*cos(j2 + j3 + j4 + swing_a)*cos(swing_b))
    meaning: "slack rope: the rope tension is not positive (the payload would need z'' <= -g)"
# a first guess of q from the outputs: the rope vertical under the tool flange (0.6 m),
# the arm's inverse kinematics elbow up (upper arm 0.45 m, forearm + flange: 0.35 m and
# 0.1 m at the wrist angle, shoulder 0.35 m above the ground; a coordinate may use those
# given before it)
nominal:
  j1: "atan2(y, x)"
  j2: >-
    atan2(z + 0.25, sqrt(x**2 + y**2))
    - atan2(sqrt(0.1325 + 0.07*cos(wrist))*sin(-acos((x**2 + y**2 + (z + 0.25)**2 - 0.335 - 0.07*cos(wrist))/(0.9*sqrt(0.1325 + 0.07*cos(wrist))))),
            0.45 + sqrt(0.1325 + 0.07*cos(wrist))*cos(acos((x**2 + y**2 + (z + 0.25)**2 - 0.335 - 0.07*cos(wrist))/(0.9*sqrt(0.1325 + 0.07*cos(wrist))))))
  j3: >-
    -acos((x**2 + y**2 + (z + 0.25)**2 - 0.335 - 0.07*cos(wrist))/(0.9*sqrt(0.1325 + 0.07*cos(wrist))))
    - atan2(0.1*sin(wrist), 0.35 + 0.1*cos(wrist))
  j4: "wrist"
  swing_a: "-(j2 + j3 + j4)"                             # the rope vertical
start: {x: 0.55, y: 0.0, z: -0.1, wrist: 0.0}
