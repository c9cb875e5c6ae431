# Limits of elastic_arm with one link (links: 1; the flexible-joint benchmark) for
# retiming (ul_inverse/core/limits.py, doc/retime.md). Each number gives its reason.
system: elastic_arm
limits:
  tau1: [-20.0, 20.0]  # N m. reason: twice the largest gravity torque MgL = 10 N m
rate_limits:
  tau1: 200.0          # N m/s. reason: the full range in 0.2 s (a torque loop of ~5 Hz)
