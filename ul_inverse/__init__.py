"""ul_inverse: inverse dynamics of underactuated systems in partly specified motion.

The numerical core (``ul_inverse.core``) imports numpy, scipy and CasADi only; the ROS 2
nodes (``ul_inverse.ros``) are thin adapters around it.
"""
__version__ = '0.1.0'
