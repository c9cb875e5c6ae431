"""Baseline for the loop's jitter: a bare rclpy node whose timer publishes a stamped
JointState on ``topic`` at ``rate`` Hz, spun like our nodes (SingleThreadedExecutor.spin_once),
for ``seconds``. Prints the jitter of its callbacks as JSON: what any rclpy node gets on this
machine under the load it runs beside.

    python benchmarks/timer_probe.py [SECONDS [RATE [TOPIC]]]
"""
import json
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState


def main(seconds: float, rate: float, topic: str) -> None:
    rclpy.init()
    node = Node('timer_probe')
    pub = node.create_publisher(JointState, topic, 10)
    times = []

    def tick():
        times.append(time.monotonic())
        msg = JointState()
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.name, msg.effort = ['probe'], [1.0]
        pub.publish(msg)
    node.create_timer(1.0 / rate, tick)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        ex.spin_once(timeout_sec=0.1)
    dev = np.abs(np.diff(times) - 1.0 / rate) * 1e3
    print(json.dumps({'p50_ms': float(np.percentile(dev, 50)), 'p99_ms': float(np.percentile(dev, 99)),
                      'max_ms': float(dev.max()), 'callbacks': len(times),
                      'expected': int(seconds * rate)}))
    rclpy.shutdown()


if __name__ == '__main__':
    args = sys.argv[1:]
    main(float(args[0]) if args else 20.0, float(args[1]) if len(args) > 1 else 200.0,
         args[2] if len(args) > 2 else 'probe')
