# Limits of elastic_arm with two links (the default; the one-link variant reads
# elastic_arm_1link.yaml) for retiming (ul_inverse/core/limits.py, doc/retime.md).
# doc/models.md (Spong 1987 reduced model) states no motor data; each number gives its reason.
system: elastic_arm
limits:
  tau1: [-20.0, 20.0]  # N m. reason: twice the largest static torque of joint 1 (9.81 N m,
                       # the stretched arm horizontal: g (m1 l1/2 + m2 (l1 + l2/2))): a motor
                       # sized for gravity plus as much again for acceleration
  tau2: [-5.0, 5.0]    # N m. reason: twice the largest static torque of joint 2
                       # (g m2 l2/2 = 2.45 N m); the shipped example peaks at 10.8 and 2.65
rate_limits:
  tau1: 200.0          # N m/s. reason: the full range in 0.2 s (a torque loop of ~5 Hz)
  tau2: 50.0           # N m/s. reason: the same, 0.2 s for the full range
