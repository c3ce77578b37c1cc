"""plant: the simulated rotor. Owns sim time; publishes /clock, the true state and
the coil currents of step k; applies the controllers' voltages of step k.

Lockstep (default): it integrates to k+1 only when /amb/axial/voltage and
/amb/radial/voltage stamped t_k both arrived. Until then it re-publishes step k
every 0.25 s (late joiners, lost samples); after ``lockstep_timeout`` it reports a
fault naming the missing command (log, /diagnostics, exit 1) instead of hanging.
Real time: a wall timer of period dt advances with the latest commands.
"""
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from amb_ros.model.channels import AXES, AXIAL_COILS, COILS, RADIAL_COILS
from amb_ros.nodes.cdr import JointStateCodec, JointStateDecoder, clock_bytes
from amb_ros.nodes.common import (QOS, TOPICS, declare_schema, live_parameters, node_main,
                                  set_stamp)
from amb_ros.stack import NODE_SCHEMAS, build_plant

REPUBLISH_S = 0.25


class Plant(Node):
    def __init__(self, **kw):
        super().__init__('plant', **kw)
        schema = NODE_SCHEMAS['plant']
        self.params = p = declare_schema(self, schema)
        live_parameters(self, schema, self.params, lambda new: None)
        self.model, self.s = build_plant(p)
        self.theta_index = 20 if self.model.n_states == 21 else None
        self.dt = p['dt']
        self.dt_ns = int(round(self.dt * 1e9))
        self.substeps = p['substeps']
        self.k = 0
        self.n_end = int(round(p['duration'] / self.dt)) if p['duration'] > 0 else None
        self.clock_every = p['clock_every']
        self.v = self.model.clip([0.0] * 10)
        self.got_axial = self.got_radial = -1
        self.finished = False
        self.fault = None
        self.late = 0                      # realtime: steps taken without a fresh command
        self.contacts = 0
        self.pub_clock = self.create_publisher(Clock, TOPICS['clock'], QOS)
        self.pub_state = self.create_publisher(JointState, TOPICS['state'], QOS)
        self.pub_cur = self.create_publisher(JointState, TOPICS['coil_current'], QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, TOPICS['diagnostics'], QOS)
        self.create_subscription(JointState, TOPICS['axial_voltage'], self.on_axial, QOS,
                                 raw=True)
        self.create_subscription(JointState, TOPICS['radial_voltage'], self.on_radial, QOS,
                                 raw=True)
        self.dec_axial = JointStateDecoder(AXIAL_COILS).decode
        self.dec_radial = JointStateDecoder(RADIAL_COILS).decode
        self.enc_state = JointStateCodec(list(AXES) + ['spin']).encode
        self.enc_cur = JointStateCodec(COILS).encode
        self.mode = p['mode']
        self.t_progress = time.monotonic()
        self.started = False
        self.min_subs = p['min_subscribers']
        self.settle = p['start_settle']
        self.gate_since = None
        if self.mode == 'realtime':
            self.create_timer(self.dt / p['realtime_factor'], self.on_tick)
        self.create_timer(0.05, self.on_watchdog)
        self.publish()

    # ---------------------------------------------------------------- publish
    def publish(self):
        ns = self.k * self.dt_ns
        s, model = self.s, self.model
        if self.k % self.clock_every == 0:
            self.pub_clock.publish(clock_bytes(ns))
        if self.theta_index is not None:
            th, om = s[self.theta_index], model.p.spin.at(self.k * self.dt)[0]
        else:
            th = om = 0.0
        self.pub_state.publish(self.enc_state(ns, model.positions(s) + [th],
                                              model.velocities(s) + [om]))
        self.pub_cur.publish(self.enc_cur(ns, (), (), model.currents(s)))
        self.t_pub = time.monotonic()

    def advance(self):
        self.s, contact = self.model.step(self.s, self.k * self.dt, self.v, self.dt,
                                          self.substeps)
        if contact[0] or contact[1] or contact[2]:
            self.contacts += 1
        self.k += 1
        self.t_progress = time.monotonic()
        self.publish()
        if self.n_end is not None and self.k >= self.n_end:
            self.finish()

    # ---------------------------------------------------------------- commands
    def _take(self, d, offset, n):
        for j in range(n):
            self.v[offset + j] = d[j]

    def on_axial(self, raw):
        self._command(self.dec_axial(raw), 0, 2)

    def on_radial(self, raw):
        self._command(self.dec_radial(raw), 2, 8)

    def _command(self, msg, offset, n):
        """Voltages for coils offset..offset+n of the step they are stamped with."""
        if self.finished:
            return
        k = msg[0] // self.dt_ns
        if self.mode != 'realtime' and k != self.k:
            return                         # a duplicate answer to a re-published step
        self._take(msg[3], offset, n)
        if offset == 0:
            self.got_axial = k
        else:
            self.got_radial = k
        if self.mode != 'realtime' and self.got_axial == k == self.got_radial:
            self._both()

    def _both(self):
        if not self.started and not self.gate_open():
            return                         # the watchdog re-publishes step 0 meanwhile
        self.started = True
        self.advance()

    def gate_open(self):
        """Before the first step: enough listeners matched, then a settle time."""
        if self.pub_state.get_subscription_count() < self.min_subs:
            return False
        now = time.monotonic()
        if self.gate_since is None:
            self.gate_since = now
        return now - self.gate_since >= self.settle

    # ---------------------------------------------------------------- timers
    def on_tick(self):
        if self.finished:
            return
        if self.got_axial < self.k - 1 or self.got_radial < self.k - 1:
            self.late += 1
        self.started = self.started or (self.got_axial >= 0 and self.got_radial >= 0)
        self.advance()

    def on_watchdog(self):
        if self.finished or self.mode == 'realtime':
            return
        now = time.monotonic()
        idle = now - self.t_progress
        # from the live parameters: lockstep_timeout can be changed with ros2 param set
        limit = self.params['lockstep_timeout' if self.started else 'startup_timeout']
        if idle > limit:
            missing = [n for n, got in (('/amb/axial/voltage (axial_controller)', self.got_axial),
                                        ('/amb/radial/voltage (radial_controller)',
                                         self.got_radial)) if got != self.k]
            self.fault = ('lockstep fault: no %s for step %d (t = %.6f s) within %.3g s' % (
                ' and no '.join(missing) or 'progress', self.k, self.k * self.dt, limit))
            self.get_logger().error(self.fault)
            self.report(DiagnosticStatus.ERROR, self.fault)
            self.finished = True
        elif not self.started and self.got_axial == self.k == self.got_radial \
                and self.gate_open():
            self._both()
        elif now - self.t_pub > (REPUBLISH_S if self.started else 0.05):
            self.publish()                 # late joiners and lost samples

    def finish(self):
        self.finished = True
        self.report(DiagnosticStatus.OK, 'finished at t = %.6f s after %d steps' % (
            self.k * self.dt, self.k))

    def report(self, level, message):
        arr = DiagnosticArray()
        set_stamp(arr.header.stamp, self.k * self.dt_ns)
        st = DiagnosticStatus(level=level, name='amb_ros/plant', message=message,
                              hardware_id='amb_ros')
        st.values = [KeyValue(key='step', value=str(self.k)),
                     KeyValue(key='late_commands', value=str(self.late)),
                     KeyValue(key='contact_steps', value=str(self.contacts))]
        arr.status = [st]
        self.pub_diag.publish(arr)


def main(args=None):
    return node_main(Plant, args)


if __name__ == '__main__':
    raise SystemExit(main())
