# aircraft defaults (doc/models.md, aircraft; Navion, Nelson: Flight Stability and Automatic
# Control, sea level, V0 = 53.64 m/s). Usable as --params for ul-inverse and as
# --ros-args --params-file. control_forces: false is the inverse model (the control
# surfaces make moments only, p = 2); true is the plant (CLde, CYdr included, p = 4). It is
# left out here so that each node takes its own default: the feedforward (and analyze,
# solve) false, the plant node true (the full model; -p control_forces:=false to change).
/**:
  ros__parameters:
    system: aircraft
    m: 1247.4           # kg
    Ix: 1420.9          # kg m^2
    Iy: 4067.5          # kg m^2
    Iz: 4786.0          # kg m^2
    Ixz: 0.0            # kg m^2
    S: 17.09            # m^2, wing area
    b: 10.18            # m, span
    c: 1.737            # m, mean aerodynamic chord
    rho: 1.225          # kg/m^3, air density
    CL0: 0.41
    CLa: 4.44           # 1/rad
    CLq: 3.8
    CLde: 0.355
    CD0: 0.05
    CDa: 0.33
    Cm0: 0.0
    Cma: -0.683
    Cmq: -9.96
    Cmde: -0.923
    CYb: -0.564
    CYdr: 0.157
    Clb: -0.074
    Clp: -0.410
    Clr: 0.107
    Clda: -0.134
    Cldr: 0.0107
    Cnb: 0.0701
    Cnp: -0.0575
    Cnr: -0.125
    Cnda: -0.0035
    Cndr: -0.072
