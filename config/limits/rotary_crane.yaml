# Limits of rotary_crane for retiming (ul_inverse/core/limits.py, doc/retime.md).
# The paper's laboratory-scale crane (J_b 500 kg m^2, m_t 10 kg, payload 100 kg) states no
# drives; each number gives its source or reason.
system: rotary_crane
limits:
  Mb: [-1000.0, 1000.0]  # N m. reason: 1.5 x the slewing torque of the shipped example
                       # (650 N m): 0.42 rad/s^2 for the jib with the payload at 4 m
  F: [-130.0, 130.0]   # N. reason: trolley adhesion, mu = 0.12 times (m_t + m) g (as the
                       # overhead crane's trolley)
  Mw: [-150.0, 150.0]  # N m. reason: a four-quadrant hoist drive rated at 1.5 x the static
                       # torque rho m g = 98.1 N m
rate_limits:
  Mb: 10000.0          # N m/s. reason: the full torque in 0.1 s. The shipped example needs
                       # 1204 N m/s at 10 ms steps where its motion starts (a jump of its jerk)
  F: 1300.0            # N/s. reason: the full force in 0.1 s
  Mw: 1500.0           # N m/s. reason: the full torque in 0.1 s
margins:
  rope_tension: {fraction: 0.1}  # above 10 % of the static tension m g (see overhead_crane)
  rope_length: {min: 0.3}        # m. reason: hook block and upper limit switch
  trolley_radius: {min: 0.5}     # m. reason: the trolley's end stop keeps it 0.5 m off the
                       # slewing axis (the mast)
