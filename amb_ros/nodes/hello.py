"""hello: publishes a sensor_msgs/JointState on amb/hello (relative) once a second.

The smallest node of the package, kept as a check that `ros2 run amb_ros hello`
works on an install: ros2 topic echo /amb/hello shows it.
"""
import sys

from rclpy.node import Node
from sensor_msgs.msg import JointState

from amb_ros.nodes.base import node_main


class Hello(Node):
    def __init__(self, context=None, period_s=1.0):
        super().__init__('amb_hello', context=context)
        self.pub = self.create_publisher(JointState, 'amb/hello', 10)
        self.count = 0
        self.timer = self.create_timer(period_s, self.tick)

    def tick(self):
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = ['z', 'xa', 'ya', 'xb', 'yb']
        msg.position = [0.0] * 5
        self.pub.publish(msg)
        self.count += 1
        self.get_logger().info('hello %d' % self.count)


def main(args=None):
    return node_main(Hello, args)


if __name__ == '__main__':
    sys.exit(main())
