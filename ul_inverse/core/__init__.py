"""The numerical core: models, the servo-constraint DAE, solvers, trajectories, analysis.

No ROS import here (a test checks it): numpy, scipy and CasADi only.
"""
