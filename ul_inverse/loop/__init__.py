"""The loop without ROS: the receding-window planner and its goals, the plant simulation
and its gains, latency statistics, and the runner that starts the nodes as processes.

Everything here imports numpy, scipy and ``ul_inverse.core`` only; ``ul_inverse.ros`` adapts
it to ROS 2 messages and parameters."""
