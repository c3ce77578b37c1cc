"""sensors: what the probes and current sensors report of the plant's truth.

For each step it takes ``amb/rotor/state`` and ``amb/coil/current`` with the same
stamp (both validated on receipt: amb_ros.nodes.inbox), applies the configured
effects (amb_ros.model.sensors: offset, runout, bandwidth, delay, seeded noise,
resolution; probe planes apart from the bearings) and publishes
``amb/sensor/keyphasor`` (joint ``shaft``: position = the phase since the
once-per-revolution mark [rad], velocity = the speed [rad/s], from the mark's
timing: model.sensors.Keyphasor), ``amb/sensor/current``, then
``amb/sensor/position``, stamped like the truth. A step
the plant re-publishes is answered again with the same measurement; time going
back to 0 (a restarted plant) resets the probes' state; other stamps are refused.
"""
import time

from rclpy.node import Node
from sensor_msgs.msg import JointState

from amb_ros.model.channels import AXES, COILS
from amb_ros.cdr import JointStateCodec
from amb_ros.nodes.base import (QOS, TOPICS, InputHealth, declare_schema, fail,
                                  node_main)
from amb_ros.nodes.live import live_parameters
from amb_ros.nodes.inbox import CONFLICT, REPEAT, RESTART, Inbox, StepGate
from amb_ros.nodes.bus import forwarder, own_publisher, release
from amb_ros.nodes.tap import TAP_QOS, Companion
from amb_ros.params import NODE_SCHEMAS
from amb_ros.engine.sensor_station import SensorStation
from amb_ros.stack import build_sensors, state_joints


class Sensors(Node):
    def __init__(self, **kw):
        super().__init__('sensors', start_parameter_services=False, **kw)
        schema = NODE_SCHEMAS['sensors']
        self.params = p = declare_schema(self, schema)
        # the probes, current sensors, keyphasor and their faults (ROS-free)
        self.st = SensorStation(p)
        if p['kernel'] == 'compiled':
            self.st.use_compiled()      # engine.station_kernels
        self.live = live_parameters(self, schema, self.params, self._prepare)
        self.dt_ns = int(round(p['dt'] * 1e9))
        pub = {k: own_publisher(self, self.create_publisher(JointState, TOPICS[k], QOS))
               for k in ('sensor_position', 'sensor_current', 'keyphasor')}
        self.pub_pos, self.pub_cur, self.pub_key = pub.values()
        self.enc_key = JointStateCodec(['shaft']).encode
        self.out_key = None
        # the plant publishes a step's state, then its currents: the currents trigger the
        # step, the state is taken from its queue then (amb_ros.nodes.tap.Companion)
        s1 = self.state_companion = Companion(self, JointState, TOPICS['state'], TAP_QOS,
                                              self.on_state)
        s2 = self.create_subscription(JointState, TOPICS['coil_current'], self.on_current, QOS,
                                      raw=True)
        # the in-process listeners' source of the coil currents (nodes.bus), or None
        self.fwd_cur = forwarder(self, s2.topic_name)
        self.in_state = Inbox.of('state', s1.topic_name, state_joints(p), p, self.dt_ns)
        self.in_cur = Inbox.of('coil_current', s2.topic_name, COILS, p, self.dt_ns)
        self.health = InputHealth(self, (self.in_state, self.in_cur))
        self.gate = StepGate(self.dt_ns)
        self.state = self.current = None
        self.out_pos = self.out_cur = None
        self.fault = None
        self.finished = False
        self.enc_pos = JointStateCodec(AXES).encode
        self.enc_cur = JointStateCodec(COILS).encode
        self.get_logger().info('sensors: position noise %g m, delay %d samples, bandwidth %g '
                               'Hz; current noise %g A' % (
                                   p['position.noise'], p['position.delay'],
                                   p['position.bandwidth'], p['current.noise']))

    def _prepare(self, new, old):
        """A live set (on-set): the new probe and current-sensor models are built here
        (build_sensors may refuse), put in force by the loop between two steps."""
        model = build_sensors(new, truth=True) if any(new[k] != old[k] for k in new
                                          if not k.startswith('fault.')) else None

        return [lambda: self.st.rebuild(new, model)]

    def on_state(self, raw):
        kind, st = self.in_state.admit(raw, self.gate)
        if kind is None:
            return
        ns = st[0]
        if kind == CONFLICT:
            fail(self, self.in_state.conflict, self.health.pub, ns)
            return
        if kind == REPEAT:
            # the plant re-published a step (a late joiner): answer again with the same
            # measurement, without touching the probes' state
            if self.out_pos is not None:
                self.pub_key.publish(self.out_key)
                self.pub_cur.publish(self.out_cur)
                self.pub_pos.publish(self.out_pos)
            return
        if kind == RESTART:
            self.get_logger().info('the plant restarted (t went from %.6f s to 0): the probes '
                                   'start again' % (self.gate.last * 1e-9))
            self.st.restart(self.params)
            self.gate.last = None
        self.state = st
        self._try()

    def on_current(self, raw):
        if self.fwd_cur is not None:
            self.fwd_cur(raw, time.time_ns(), None)
        if self.live.pending:               # accepted live sets: in force from this step
            self.live.apply(self.gate.last)
        self.state_companion.take()         # the states sent before this message
        kind, cu = self.in_cur.admit(raw)
        if kind == CONFLICT:
            fail(self, self.in_cur.conflict, self.health.pub, cu[0])
        elif kind is not None:
            self.current = cu
            ns = cu[0]
            if self.state is None or self.state[0] < ns:
                self.state_companion.take(
                    lambda: self.state is not None and self.state[0] >= ns, ns)
            self._try()

    def destroy_node(self):
        if self.state_companion.waits:
            self.get_logger().info('%d steps whose state was still in flight when their '
                                   'currents came (polled for)' % self.state_companion.waits)
        self.state_companion.destroy()
        self.live.destroy()
        release(self)                      # another node may feed its topics to the listeners
        return super().destroy_node()

    def _try(self):
        st, cu = self.state, self.current
        if st is None or cu is None:
            return
        ns = st[0]
        if ns != cu[0]:
            return                          # wait for the pair of this step
        if self.gate.last is not None and ns <= self.gate.last:
            return
        self.gate.last = ns
        self.health.stamp_ns = ns
        pos, vel, cur, (phase, speed), events = self.st.measure(ns, st[1], st[2], cu[3])
        if events:
            self._report_faults(ns, events)
        self.out_key = self.enc_key(ns, [phase], [speed])
        self.out_cur = self.enc_cur(ns, (), (), cur)
        self.out_pos = self.enc_pos(ns, pos, vel)
        self.pub_key.publish(self.out_key)
        self.pub_cur.publish(self.out_cur)
        self.pub_pos.publish(self.out_pos)


    def _report_faults(self, ns, events):
        from diagnostic_msgs.msg import DiagnosticStatus

        from amb_ros.nodes.base import publish_status
        for ev in events:
            msg = 'fault injected at t = %.4f s: %s' % ev
            self.get_logger().warning(msg)
            publish_status(self.health.pub, ns, DiagnosticStatus.WARN, 'amb_ros/sensors/fault',
                           msg)


def main(args=None):
    return node_main(Sensors, args)


if __name__ == '__main__':
    raise SystemExit(main())
