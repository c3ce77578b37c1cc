"""foxglove: a live Foxglove WebSocket server of the stack's topics (the Foxglove SDK).

With the pip wheels there is no ``foxglove_bridge``; this node is one for the contract
topics, in Python: ``amb-run --foxglove [HOST:]PORT`` adds it to a run, and
``ros2 run amb_ros foxglove`` serves any running stack (``--ros-args -p port:=8765
-r __ns:=/rig2``). Open Foxglove, "Open connection", ``ws://127.0.0.1:8765``, and
import the shipped layout (``share/amb_ros/layouts/amb_ros.foxglove.json``).

It listens as the recorder does (``nodes.tap``: subscriptions drained every 20 ms; in an
in-process stack fed by the loop's own subscribers, ``nodes.bus``) and forwards the CDR
bytes as DDS delivered them, nothing re-serialized: each topic is a channel with
``cdr`` encoding and the ``ros2msg`` schema that rosbag2 writes into a bag (rosbags'
``generate_msgdef``). A screen needs no 10 kHz: of each JointState topic one message is
forwarded at each multiple of ``1/rate`` seconds of sim time (its header stamp; 100 Hz
by default), the same messages whatever the wall rate; diagnostics and trips are all
forwarded. Each message goes with its stamp as its log time, so a client sees the run
on its sim clock. What is taken is handed on every 0.1 s (the monitor's and the
recorder's hold), and nothing is done for a channel no client subscribed to. The
server binds to loopback unless ``host`` says otherwise; a port in use is a one-line
fault of the node.
"""
import foxglove
from rclpy.node import Node

from amb_ros.bag import stamp_of, typestore
from amb_ros.interfaces import BY_NAME, JOINT_STATE
from amb_ros.nodes.base import declare_schema, node_main
from amb_ros.nodes.recorder import MSG
from amb_ros.nodes.tap import HOLD, Tap
from amb_ros.params import NODE_SCHEMAS


def schema_of(type_name):
    """The ``ros2msg`` schema of a message type as rosbag2 writes it into an MCAP file."""
    text, _ = typestore().generate_msgdef(type_name, ros_version=2)
    return foxglove.Schema(name=type_name, encoding='ros2msg', data=text.encode())


class Decimator:
    """Which messages of one topic go on: one at each multiple of ``period_ns`` of its
    stamps (the first message at or after it)."""

    def __init__(self, period_ns):
        self.period = period_ns
        self.next = None

    def keep(self, ns):
        if self.next is not None and ns < self.next:
            return False
        self.next = (ns // self.period + 1) * self.period
        return True


class FoxgloveServer(Node):
    def __init__(self, **kw):
        super().__init__('foxglove', **kw)
        p = declare_schema(self, NODE_SCHEMAS['foxglove'])
        self.sent = {}                      # topic -> messages forwarded
        self.fctx = foxglove.Context()
        period = max(int(round(1e9 / p['rate'])), 1)
        self.tap = Tap(self, hold=HOLD)     # handed on every 0.1 s: a screen's pace
        self.channels = {}
        for topic in p['topics']:
            t = BY_NAME[topic]
            ch = foxglove.Channel(self.resolve_topic_name(topic), message_encoding='cdr',
                                  schema=schema_of(t.type), context=self.fctx)
            self.channels[topic] = ch
            self.sent[topic] = 0
            dec = Decimator(period) if t.type == JOINT_STATE else None
            self.tap.subscribe(MSG[topic], topic, self._forward(topic, ch, dec),
                               sequenced=False)
        try:
            self.server = foxglove.start_server(
                name='amb_ros%s' % ('' if self.get_namespace() == '/' else
                                    ' ' + self.get_namespace()),
                host=p['host'], port=p['port'], context=self.fctx)
        except Exception as e:  # noqa: BLE001 - the SDK's error: a port in use, a bad host
            self.server = None
            self.tap.close()
            from amb_ros.config import ConfigError
            raise ConfigError('%s: cannot serve Foxglove on %s:%d: %s' % (
                self.get_fully_qualified_name(), p['host'], p['port'], e)) from None
        self.port = self.server.port
        self.get_logger().info('Foxglove WebSocket server on ws://%s:%d: %d topics, the '
                               'stepped ones at %g Hz of sim time' % (
                                   p['host'], self.port, len(self.channels), p['rate']))

    def _forward(self, topic, ch, dec):
        log = ch.log

        def on_batch(raws, _times):
            if not ch.has_sinks():          # no client subscribed: nothing to do
                return
            n = 0
            for raw in raws:
                try:
                    ns = stamp_of(raw)
                except Exception:  # noqa: BLE001 - a message too short for a stamp
                    continue
                if ns < 0 or (dec is not None and not dec.keep(ns)):
                    continue
                log(bytes(raw), log_time=ns)
                n += 1
            self.sent[topic] += n
        return on_batch

    def flush(self):
        """Forward what is queued and held now (the run's end: its last messages reach the
        clients before the server stops)."""
        return self.tap.drain(flush=True)

    def destroy_node(self):
        self.tap.close()
        if getattr(self, 'server', None) is not None:
            self.server.stop()
            self.server = None
        for ch in self.channels.values():
            ch.close()
        return super().destroy_node()


def main(args=None):
    return node_main(FoxgloveServer, args)


if __name__ == '__main__':
    raise SystemExit(main())
