"""Baseline for the loop's jitter: a bare rclpy node whose 200 Hz timer publishes a
JointState, spun like our nodes (SingleThreadedExecutor.spin_once). Prints the jitter of its
callbacks as JSON: what any rclpy node gets on this machine at this moment."""
import json
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState


def main(seconds: float) -> None:
    rclpy.init()
    node = Node('timer_probe')
    pub = node.create_publisher(JointState, 'probe', 10)
    times = []

    def tick():
        times.append(time.monotonic())
        msg = JointState()
        msg.name, msg.effort = ['a'], [1.0]
        pub.publish(msg)
    node.create_timer(0.005, tick)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        ex.spin_once(timeout_sec=0.1)
    dev = np.abs(np.diff(times) - 0.005) * 1e3
    print(json.dumps({'p50_ms': float(np.percentile(dev, 50)), 'p99_ms': float(np.percentile(dev, 99)),
                      'max_ms': float(dev.max()), 'callbacks': len(times),
                      'expected': int(seconds / 0.005)}))
    rclpy.shutdown()


if __name__ == '__main__':
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 20.0)
