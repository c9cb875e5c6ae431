"""A separate process for test_ros_action_late: a plant that lags its clock. It publishes
``outputs`` (sensor_msgs/JointState, one output ``s`` at rest at 0) at 100 Hz, each stamped
``LAG_S`` seconds before it is sent, as a plant far behind the wall clock does.

    python late_outputs.py LAG_S
"""
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState


def main():
    lag_ns = int(float(sys.argv[1]) * 1e9)
    rclpy.init()
    node = rclpy.create_node('late_plant')
    pub = node.create_publisher(JointState, 'outputs',
                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    print('publishing', flush=True)
    try:
        while rclpy.ok():
            ns = node.get_clock().now().nanoseconds - lag_ns
            msg = JointState(name=['s'], position=[0.0], velocity=[0.0])
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 10**9)
            pub.publish(msg)
            time.sleep(0.01)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
