"""A separate process for test_ros_action: send a FollowOutputs goal (YAML of the goal
message), cancel it after some seconds, print the cancel answer and the result.

    python action_cancel.py ACTION GOAL_YAML CANCEL_AFTER_S
"""
import sys
import time

import rclpy
import yaml
from rclpy.action import ActionClient
from rosidl_runtime_py.set_message import set_message_fields
from ul_inverse_interfaces.action import FollowOutputs


def wait(node, future, timeout):
    end = time.monotonic() + timeout
    while not future.done() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    if not future.done():
        print('timeout', flush=True)
        sys.exit(1)
    return future.result()


def main():
    name, goal_yaml, after = sys.argv[1], sys.argv[2], float(sys.argv[3])
    rclpy.init()
    node = rclpy.create_node('cancel_client')
    client = ActionClient(node, FollowOutputs, name)
    if not client.wait_for_server(timeout_sec=30):
        print('no server', flush=True)
        sys.exit(1)
    goal = FollowOutputs.Goal()
    set_message_fields(goal, yaml.safe_load(goal_yaml))
    handle = wait(node, client.send_goal_async(goal), 30)
    print('accepted' if handle.accepted else 'rejected', flush=True)
    if not handle.accepted:
        sys.exit(0)
    end = time.monotonic() + after
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    answer = wait(node, handle.cancel_goal_async(), 30)
    print(f'cancel answer: {len(answer.goals_canceling)} canceling', flush=True)
    res = wait(node, handle.get_result_async(), 60)
    print(f'result: status {res.status} error_code {res.result.error_code} '
          f'{res.result.error_string}', flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
