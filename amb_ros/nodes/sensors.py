"""sensors: what the probes and current sensors report of the plant's truth.

For each step it takes /amb/rotor/state and /amb/coil/current with the same stamp,
applies the configured effects (amb_ros.model.sensors: offset, runout, bandwidth,
delay, seeded noise, resolution; probe planes apart from the bearings) and
publishes /amb/sensor/current, then /amb/sensor/position, stamped like the truth.
"""
from rclpy.node import Node
from sensor_msgs.msg import JointState

from amb_ros.model.channels import AXES, COILS
from amb_ros.nodes.cdr import JointStateCodec, JointStateDecoder
from amb_ros.nodes.common import QOS, TOPICS, declare_schema, live_parameters, node_main
from amb_ros.stack import NODE_SCHEMAS, build_sensors


class Sensors(Node):
    def __init__(self, **kw):
        super().__init__('sensors', **kw)
        schema = NODE_SCHEMAS['sensors']
        self.params = declare_schema(self, schema)
        self.model = build_sensors(self.params)
        live_parameters(self, schema, self.params, self._apply)
        self.pub_pos = self.create_publisher(JointState, TOPICS['sensor_position'], QOS)
        self.pub_cur = self.create_publisher(JointState, TOPICS['sensor_current'], QOS)
        self.create_subscription(JointState, TOPICS['state'], self.on_state, QOS, raw=True)
        self.create_subscription(JointState, TOPICS['coil_current'], self.on_current, QOS,
                                 raw=True)
        self.state = self.current = None
        self.last = -1
        self.out_pos = self.out_cur = None
        self.dec_state = JointStateDecoder(list(AXES) + ['spin']).decode
        self.dec_cur = JointStateDecoder(COILS).decode
        self.enc_pos = JointStateCodec(AXES).encode
        self.enc_cur = JointStateCodec(COILS).encode

    def _apply(self, new):
        self.model = build_sensors(new)

    def on_state(self, raw):
        st = self.dec_state(raw)
        if st[0] == self.last:
            # the plant re-published a step (a late joiner, a lost sample): answer
            # again with the same measurement, without touching the probes' state
            self.pub_cur.publish(self.out_cur)
            self.pub_pos.publish(self.out_pos)
            return
        self.state = st
        self._try()

    def on_current(self, raw):
        self.current = self.dec_cur(raw)
        self._try()

    def _try(self):
        st, cu = self.state, self.current
        if st is None or cu is None:
            return
        ns = st[0]
        if ns != cu[0] or ns <= self.last:
            return                          # wait for the pair of this step
        self.last = ns
        p, v = st[1], st[2]
        pos, vel, cur = self.model.measure(list(p[:5]), list(v[:5]), list(cu[3]),
                                           p[5] if len(p) > 5 else 0.0)
        self.out_cur = self.enc_cur(ns, (), (), cur)
        self.out_pos = self.enc_pos(ns, pos, vel)
        self.pub_cur.publish(self.out_cur)
        self.pub_pos.publish(self.out_pos)


def main(args=None):
    return node_main(Sensors, args)


if __name__ == '__main__':
    raise SystemExit(main())
