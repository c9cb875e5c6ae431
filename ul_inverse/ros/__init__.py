"""ROS 2 nodes: thin adapters between topics and the numerical core.

Each node module has ``main(argv: list[str]) -> int``; the shared start-up, spin loop and
shutdown live in :mod:`ul_inverse.ros.common`. Importing this package does not import
rclpy.
"""
