# Limits of overhead_crane for retiming (ul_inverse/core/limits.py, doc/retime.md).
# The paper's laboratory-scale crane (m_g 100 kg, m_t 10 kg, payload 100 kg, drum radius
# 0.1 m) states no drives; each number gives its source or reason.
system: overhead_crane
limits:
  F1: [-250.0, 250.0]  # N. reason: a wheel drive cannot push harder than adhesion allows:
                       # mu = 0.12 (a cautious steel-on-steel value for crane wheels; dry
                       # steel reaches 0.2-0.3) times the weight on the girder's wheels,
                       # (m_g + m_t + m) g = 2060 N: 247 N, rounded. Example peak: 176 N
  F2: [-130.0, 130.0]  # N. reason: the same for the trolley, mu (m_t + m) g = 129 N
  Mw: [-150.0, 150.0]  # N m. reason: a four-quadrant hoist drive rated at 1.5 x the static
                       # torque rho m g = 98.1 N m (hoisting with up to 0.5 g), both ways
rate_limits:
  F1: 2500.0           # N/s. reason: the full force in 0.1 s (frequency-converter drive).
                       # The shipped example needs 790 N/s at 10 ms steps where its motion
                       # starts (a jump of its jerk), 365 N/s at 1 ms
  F2: 1300.0           # N/s. reason: the full force in 0.1 s
  Mw: 1500.0           # N m/s. reason: the full torque in 0.1 s
margins:
  rope_tension: {fraction: 0.1}  # the tension stays above 10 % of the static one (m g, the
                       # example of the retiming issue): a rope near zero tension goes slack
                       # at the next gust or feedback correction and the payload jerks
  rope_length: {min: 0.3}        # m. reason: the hook block and the upper limit switch keep
                       # the payload at least 0.3 m below the trolley
