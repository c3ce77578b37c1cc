"""recorder: writes the contract's topics to a rosbag2 MCAP bag with ``rosbags``.

Subscribes with ``raw=True`` (the CDR bytes as delivered; nothing is re-serialized)
with the same QoS as the publishers, records every message it receives in arrival
order (stamps are checked when the bag is read, not here: a foreign publisher
cannot displace real data), and closes the bag on every way out (end of run,
Ctrl-C, SIGTERM, an error), so that it is readable up to the stop. A write error
(a full disk) is a named fault; the bag is closed readable up to its last
complete message.
"""
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from amb_ros.bag import TYPES, BagWriter
from amb_ros.nodes.common import QOS, declare_schema, node_main
from amb_ros.params import NODE_SCHEMAS

MSG = {'clock': Clock, 'diagnostics': DiagnosticArray, 'amb/protection/trip': DiagnosticArray}


class Recorder(Node):
    def __init__(self, **kw):
        super().__init__('recorder', **kw)
        p = declare_schema(self, NODE_SCHEMAS['recorder'])
        self.fault = None
        resolved = {}
        self.subs = {}
        for topic in p['topics']:
            sub = self.create_subscription(MSG.get(topic, JointState), topic,
                                           self._writer(topic), QOS, raw=True)
            resolved[topic] = sub.topic_name
            self.subs[topic] = sub
        self.names = resolved
        self.bag = BagWriter(p['path'], {resolved[t]: TYPES[t] for t in p['topics']})
        self.get_logger().info('recorder: %d topics into %s' % (len(resolved), p['path']))

    def _writer(self, topic):
        def on_raw(raw):
            bag = self.bag
            bag.write(self.names[topic], raw)
            if bag.error is not None and self.fault is None:
                self.fault = 'recorder fault: %s' % bag.error
                self.get_logger().error(self.fault)
        return on_raw

    def destroy_node(self):
        self.bag.close()
        if self.bag.error is not None and self.fault is None:
            self.fault = 'recorder fault: %s' % self.bag.error
        return super().destroy_node()


def main(args=None):
    return node_main(Recorder, args)


if __name__ == '__main__':
    raise SystemExit(main())
