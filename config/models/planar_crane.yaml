# A planar crane: a cart on rails, a winch, a pendulum rope, a point payload in the x-z plane.
# The overhead_crane restricted to y = 0 (m_cart = m_g + m_t); test_modelfile checks that.
name: planar_crane
description: cart, winch and pendulum with a point payload (x right, z up)
coordinates: [cart, rope, swing]            # cart position, rope length, rope angle
inputs: [push, winch]                        # force on the cart, drum torque (hoists)
parameters:
  mc: {value: 110.0, unit: kg}               # cart (girder + trolley)
  mp: {value: 100.0, unit: kg}               # payload
  Jw: {value: 0.1, unit: kg m^2}             # drum inertia
  rd: {value: 0.1, unit: m}                  # drum radius
  g: {value: 9.81, unit: m/s^2}
kinetic_energy: >-
  mc*cart_dot**2/2 + Jw/rd**2*rope_dot**2/2
  + mp*((cart_dot + rope_dot*sin(swing) + rope*cos(swing)*swing_dot)**2
        + (-rope_dot*cos(swing) + rope*sin(swing)*swing_dot)**2)/2
potential_energy: "-mp*g*rope*cos(swing)"
generalized_forces: {cart: "push", rope: "-winch/rd", swing: "0"}
outputs: {px: "cart + rope*sin(swing)", pz: "-rope*cos(swing)"}
nominal: {cart: "px", rope: "-pz", swing: "0"}    # a first guess: the rope hanging straight
start: {px: 0.0, pz: -5.0}                       # the payload at rest 5 m below the cart
margins:
  - name: rope_length
    expr: "rope"
    meaning: "rope length not positive"
