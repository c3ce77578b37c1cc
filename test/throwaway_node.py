"""A throwaway node for test_interfaces_register: counts the steps of the plant's state
messages (their distinct stamps: a step the plant sent again while it waited for an
answer, on a loaded machine, is one step) and writes the count to ``marker`` when it is
destroyed (no amb_ros base class: what a user's own node added to the stack would be),
and its station, what the core engine steps in its place: the same count from the bytes
it is handed."""
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState

from amb_ros.config import Schema
from amb_ros.interfaces import NAMES
from amb_ros.nodes.base import QOS

SCHEMA = Schema()
SCHEMA.add('marker', '', 'file the count of state steps is written to')


class Counter(Node):
    def __init__(self, **kw):
        super().__init__('counter', **kw)
        self.marker = self.declare_parameter('marker', '').value
        self.steps = set()
        self.create_subscription(JointState, NAMES['state'], self._take, QOS)

    def _take(self, msg):
        self.steps.add((msg.header.stamp.sec, msg.header.stamp.nanosec))

    def destroy_node(self):
        if self.marker:
            with open(self.marker, 'w') as f:
                f.write(str(len(self.steps)))
        return super().destroy_node()


class CounterStation:
    """The counter without ROS: the core engine hands it every state message."""
    topics = ('state',)

    def __init__(self, params, name, say):
        self.marker = params['marker']
        self.steps = set()

    def take(self, key, stamp_ns, raw):
        assert key == 'state' and isinstance(raw, bytes) and stamp_ns >= 0
        self.steps.add(stamp_ns)

    def close(self):
        if self.marker:
            with open(self.marker, 'w') as f:
                f.write(str(len(self.steps)))


def main(args=None):
    rclpy.init(args=args)
    node = Counter()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
