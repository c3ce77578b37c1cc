"""recorder: writes the contract's topics to a rosbag2 MCAP bag with ``rosbags``.

Listens through a tap (amb_ros.nodes.tap: subscriptions drained in batches from a
20 ms wall timer, held up to 0.1 s, with the same reliability as the publishers and a
queue of 5,000 messages) instead of a callback per message, and writes each batch in one go
(``BagWriter.write_batch``): the CDR bytes as DDS delivered them (nothing is
re-serialized), in arrival order per topic, each with its DDS reception time as the
log time (as rosbag2 does). Stamps are checked when the bag is read, not here: a
foreign publisher cannot displace real data. On each stepped topic the tap tells the
stack's own messages from foreign ones (by the bytes the stack published in one
process, by the publisher's GID through DDS: ``nodes.tap``), and the recorder keeps
the foreign ones' marks beside the bag (``amb_ros.provenance``) for the summary.
The bag is closed on every way out (end of run, Ctrl-C, SIGTERM, an error) after a
last drain, so that it is readable up to the stop. A write error (a full disk) is a
named fault; the bag is closed readable up to its last complete message.
"""
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from amb_ros.bag import TYPES, BagWriter
from amb_ros.interfaces import BY_NAME, CLOCK, DIAGNOSTIC_ARRAY, JOINT_STATE, TOPICS
from amb_ros.kept import Kept
from amb_ros.nodes.base import declare_schema, node_main
from amb_ros.nodes.tap import HOLD, Tap
from amb_ros.params import NODE_SCHEMAS
from amb_ros.provenance import SourceLog

_CLASSES = {CLOCK: Clock, DIAGNOSTIC_ARRAY: DiagnosticArray, JOINT_STATE: JointState}
MSG = {t.name: _CLASSES[t.type] for t in TOPICS}
# topics with more than one publisher: no sequence-number gap check (amb_ros.nodes.tap)
SHARED = tuple(t.name for t in TOPICS if t.many)


class Recorder(Node):
    def __init__(self, **kw):
        super().__init__('recorder', **kw)
        p = declare_schema(self, NODE_SCHEMAS['recorder'])
        self.fault = None
        self.tap = Tap(self, hold=HOLD)
        resolved = {}
        self.subs = {}
        marked = []
        for topic in p['topics']:
            # a stepped topic's one publisher: its messages are told from foreign ones
            owner = BY_NAME[topic].owner if BY_NAME[topic].stepped else None
            sub = self.tap.subscribe(MSG[topic], topic, self._writer(topic),
                                     sequenced=topic not in SHARED, owner=owner)
            resolved[topic] = sub.topic_name
            self.subs[topic] = sub
            if owner:
                marked.append(sub.topic_name)
        self.names = resolved
        types = {resolved[t]: TYPES[t] for t in p['topics']}
        self.bag = BagWriter(p['path'], types)
        self.sources = SourceLog(self.bag.path, marked)
        # what the run's summary reads instead of the bag (amb_ros.kept)
        self.bag.kept = Kept(types, marked)
        self.get_logger().info('recorder: %d topics into %s' % (len(resolved), p['path']))

    def _writer(self, topic):
        def on_batch(raws, times, own=None):
            bag = self.bag
            if not all(times):             # an rmw without reception times: now
                now = time.time_ns()
                times = [t or now for t in times]
            bag.write_batch(self.names[topic], raws, times, own)
            if own is not None:
                self.sources.batch(self.names[topic], raws, times, own)
                if self.sources.error is not None:
                    bag.kept.error = 'the marks: %s' % self.sources.error
            if bag.error is not None and self.fault is None:
                self.fault = 'recorder fault: %s' % bag.error
                self.get_logger().error(self.fault)
        return on_batch

    def drain(self):
        """Write what is queued and held now (the run's end waits for the tail with it)."""
        return self.tap.drain(flush=True)

    def destroy_node(self):
        self.tap.close()                   # the last drain, into the bag
        self.bag.close()
        self.sources.close()
        if self.sources.foreign:
            self.get_logger().warning('recorder: foreign messages (not the stack\'s, kept in the '
                                      'bag as received): %s' % ', '.join(
                                          '%s %d' % kv for kv in sorted(
                                              self.sources.foreign.items())))
        if self.bag.error is not None and self.fault is None:
            self.fault = 'recorder fault: %s' % self.bag.error
        if self.tap.lost or self.tap.overflows:
            self.get_logger().error('recorder: %d messages lost in DDS (sequence gaps), %d '
                                    'full queues' % (self.tap.lost, self.tap.overflows))
        return super().destroy_node()


def main(args=None):
    return node_main(Recorder, args)


if __name__ == '__main__':
    raise SystemExit(main())
