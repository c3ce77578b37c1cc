"""recorder: writes the contract's topics to a rosbag2 MCAP bag with ``rosbags``.

Subscribes with ``raw=True`` (the CDR bytes as delivered; nothing is re-serialized)
with the same QoS as the publishers, and closes the bag on every way out (end of
run, Ctrl-C, SIGTERM, an error), so that it is readable up to the stop.
"""
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from amb_ros.bag import BagWriter, stamp_of
from amb_ros.nodes.common import QOS, declare_schema, node_main
from amb_ros.stack import NODE_SCHEMAS

MSG = {'/clock': Clock, '/diagnostics': DiagnosticArray}


class Recorder(Node):
    def __init__(self, **kw):
        super().__init__('recorder', **kw)
        p = declare_schema(self, NODE_SCHEMAS['recorder'])
        self.bag = BagWriter(p['path'], p['topics'])
        for topic in p['topics']:
            self.create_subscription(MSG.get(topic, JointState), topic,
                                     self._writer(topic), QOS, raw=True)

    def _writer(self, topic):
        write = self.bag.write
        if topic == '/diagnostics':
            return lambda raw: write(topic, raw)
        last = [-1]

        def on_raw(raw):
            ns = stamp_of(raw)
            if ns > last[0]:               # a re-published step is recorded once
                last[0] = ns
                write(topic, raw)
        return on_raw

    def destroy_node(self):
        self.bag.close()
        return super().destroy_node()


def main(args=None):
    return node_main(Recorder, args)


if __name__ == '__main__':
    raise SystemExit(main())
