# Three masses in a chain, driven at the first, the last one prescribed. Not in the class
# the method handles: rank [C; B] = 2 < n = 3 (condition 3.3 of the paper fails), and
# `ul-inverse analyze` says so.
name: three_mass_chain
coordinates: [x1, x2, x3]
inputs: [F]
parameters: {m: 1.0, k: 100.0, d: 0.5}
kinetic_energy: "m*(x1_dot**2 + x2_dot**2 + x3_dot**2)/2"
potential_energy: "k*((x2 - x1 - d)**2 + (x3 - x2 - d)**2)/2"
generalized_forces: {x1: "F"}
outputs: {s: "x3"}
nominal: {x1: "s - 2*d", x2: "s - d", x3: "s"}
start: {s: 1.0}
