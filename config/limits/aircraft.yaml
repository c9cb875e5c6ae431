# Limits of aircraft (Navion, linear aerodynamics) for retiming
# (ul_inverse/core/limits.py, doc/retime.md). Each number gives its source or reason.
system: aircraft
limits:
  T: [0.0, 3000.0]     # N. reason: eta P / V at 53.64 m/s with P = 190 kW and a propeller
                       # efficiency eta = 0.85: 3011 N, rounded (an assumption: doc/models.md
                       # gives no engine; the trim needs 1498 N, the shipped sidestep 2759 N)
  delta_a: [-0.5, 0.5] # rad. source: the model's delta_max (doc/models.md), the stops of the
  delta_e: [-0.5, 0.5] # surfaces: what the plant saturates at (the feedforward keeps 10 %
  delta_r: [-0.5, 0.5] # of it for the feedback: the margins below)
rate_limits:
  delta_a: 1.0         # rad/s. reason: a surface servo of 57 deg/s (the F-16 model of
  delta_e: 1.0         # Stevens & Lewis uses 60-120 deg/s; a light aircraft's servos are
  delta_r: 1.0         # slower); the shipped examples need < 0.01 rad/s
  T: 1000.0            # N/s. reason: a piston engine from idle to full power in ~3 s
margins:
  delta_a_limit: {fraction: 0.1}  # keep 10 % of delta_max (0.05 rad) for the feedback
  delta_e_limit: {fraction: 0.1}  # the same for the elevator
  delta_r_limit: {fraction: 0.1}  # and for the rudder
  thrust: {min: 0.0}   # the model's own margin (no braking); the input limit says the same
  pitch: {min: 0.0}    # the model's own margin (Euler angles singular at +-90 deg)
retime:
  rate_outputs: [x, y] # retime the horizontal velocity (airspeed kept, a turn or a speed
                       # change takes longer); altitude and bank are retimed as positions
