# Limits of ship (Clarke 1983 linear model, L = 50 m, 1.26e6 kg) for retiming
# (ul_inverse/core/limits.py, doc/retime.md). Each number gives its source or reason.
system: ship
limits:
  delta: [-0.6108652381980153, 0.6108652381980153]  # rad, 35 deg. source: the hard-over
                       # angle of SOLAS chapter II-1 regulation 29 (the model's delta_max)
  T: [-100000.0, 250000.0]  # N. reason: ahead, the model's steady speed at full thrust is
                       # T (1 - t_d) T_surge / (m - Xudot) = 8.1 m/s (15.8 kn), typical of a
                       # 50 m vessel; astern about 40 % of ahead (fixed-pitch propeller)
rate_limits:
  delta: 0.04049       # rad/s, 2.32 deg/s. source: SOLAS II-1/29.3.2, the steering gear
                       # puts the rudder from 35 deg on one side to 30 deg on the other in
                       # not more than 28 s (65 deg / 28 s); the minimum a ship must meet
  T: 10000.0           # N/s. reason: full ahead thrust in 25 s (a diesel's load-up in the
                       # manoeuvring range); the shipped example needs 4954 N/s
margins:
  "delta_max - |delta|": {fraction: 0.1}  # keep 10 % of the rudder (3.5 deg) for the
                       # feedback: |delta| <= 31.5 deg for the feedforward
retime:
  rate_outputs: [x_P, y_P]   # retime the ship's velocity, not its track: the same speeds
                       # and courses, more slowly (a wider turn); see doc/retime.md
