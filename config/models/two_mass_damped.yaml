# The two-mass system of the paper (Fig. 1) with a damper c beside the spring.
# The damper makes x1 follow a first-order ODE, c x1' + k x1 = m2 s'' + k (s - d) + c s',
# so x1 is no longer algebraic in s: see README "Your own system" for the closed form.
name: two_mass_damped
coordinates: [x1, x2]
inputs: [F]
parameters: {m1: 1.0, m2: 1.0, k: 100.0, d: 0.5, c: 5.0}
kinetic_energy: "m1*x1_dot**2/2 + m2*x2_dot**2/2"
potential_energy: "k*(x2 - x1 - d)**2/2"
dissipation: "c*(x2_dot - x1_dot)**2/2"         # Rayleigh function
generalized_forces: {x1: "F"}
outputs: {s: "x2"}
nominal: {x1: "s - d", x2: "s"}
start: {s: 0.0}
