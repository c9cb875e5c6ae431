# Limits of two_mass for retiming (ul_inverse/core/limits.py, doc/retime.md).
# The paper's benchmark (m1 = m2 = 1 kg, k = 100 N/m) states no actuator, so these are the
# sizing of a small linear drive for it; each number gives its reason.
system: two_mass
limits:
  F: [-10.0, 10.0]     # N. reason: 5 m/s^2 (0.5 g) for both masses together; 2.3 x the
                       # peak of the shipped example (4.30 N), which stays within its limits
rate_limits:
  F: 200.0             # N/s. reason: the full range in 0.1 s (a force loop of ~10 Hz);
                       # the shipped example needs 17.9 N/s
