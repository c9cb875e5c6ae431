# The built-in overhead_crane (doc/models.md, overhead_crane) from its URDF: test_urdf checks that M, Q,
# the outputs and the solution are those of the built-in.
name: overhead_crane_urdf
description: overhead trolley crane from overhead_crane.urdf (girder, trolley, drum, point payload)
urdf: overhead_crane.urdf
actuated: {s1: F1, s2: F2, l: Mw}       # forces on s1, s2; the drum torque on the rope joint
parameters:
  J_w: {value: 0.1, unit: kg m^2}       # drum inertia
  rho: {value: 0.1, unit: m}            # drum radius
reflected_inertia: {l: "J_w/rho**2"}    # the drum seen at the rope length
input_scale: {Mw: "-1/rho"}             # positive Mw hoists: -Mw/rho on l
gravity: 9.81
outputs:
  x: {link: payload, axis: x}
  y: {link: payload, axis: y}
  z: {link: payload, axis: z}
margins:
  - name: rope_tension                  # S = m (r'' + g e_z) . e, e from the payload to the trolley
    expr: "mass_payload*(x_ddot*(s1 - x) + y_ddot*(s2 - y) + (z_ddot + g)*(-z))/l"
    meaning: "slack rope: the rope tension is not positive (the payload would need z'' <= -g)"
  - name: rope_length
    expr: "l"
    meaning: "rope length not positive: the payload would have to reach the trolley or rise above it"
nominal: {s1: "x", s2: "y", l: "-z"}
start: {x: 0.0, y: 0.0, z: -4.0}
