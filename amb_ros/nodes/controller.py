"""axial_controller and radial_controller: a control law (amb_ros.control) on the
measurements; one voltage message per step, stamped like the measurement.

The law is chosen by ``law`` (cascade, pid, three_loop, voronkov, lti). Gains and
lti coefficients can be changed live with ``ros2 param set``; a change is refused,
with the reason, when a value is out of range, when the sampled closed loop with it
is not stable at the operating point or its peak sensitivity reaches
``margin.peak_limit`` (``stack.accept``: one path for every linear law), or when it
leaves Voronkov's stability region (beta0 > 0.5 radial, > 1 axial).
"""
import copy
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState

from amb_ros.control.protection import describe
from amb_ros.model.channels import AXES, AXIAL_COILS, COILS, RADIAL_COILS
from amb_ros.cdr import JointStateCodec
from amb_ros.interfaces import sweep_status
from amb_ros.nodes.base import (QOS, TOPICS, InputHealth, declare_schema, fail,
                                  node_main, publish_status, read_trip,
                                  set_stamp, trip_message, wall_timer)
from amb_ros.nodes.inbox import CONFLICT, REPEAT, RESTART, Inbox, StepGate
from amb_ros.nodes.bus import forwarder, own_publisher, release
from amb_ros.nodes.live import compute, live_parameters
from amb_ros.nodes.tap import TAP_QOS, Companion
from amb_ros.engine.controller_station import ControllerStation
from amb_ros.params import NODE_SCHEMAS
from amb_ros.stack import acceptance, kind_of, voronkov_param


class Controller(Node):
    def __init__(self, axial, **kw):
        name = 'axial_controller' if axial else 'radial_controller'
        super().__init__(name, start_parameter_services=False, **kw)
        self.axial = axial
        schema = NODE_SCHEMAS[name]
        self.params = p = declare_schema(self, schema)
        # the law, compensator, trip rules, de-levitation, injection (ROS-free)
        self.st = ControllerStation(p, axial, name, say=self.get_logger().info)
        if p['kernel'] == 'compiled':
            self.st.use_compiled()      # engine.station_kernels
        self._warn_refused(self.st.refusals)
        self.live = live_parameters(self, schema, self.params, self._prepare)
        self.use_current = self.st.use_current
        self.dt_ns = int(round(p['dt'] * 1e9))
        self.pub = own_publisher(self, self.create_publisher(
            JointState, TOPICS['axial_voltage' if axial else 'radial_voltage'], QOS))
        self.enc = JointStateCodec(AXIAL_COILS if axial else RADIAL_COILS).encode
        sub = self.create_subscription(JointState, TOPICS['sensor_position'], self.on_position,
                                       QOS, raw=True)
        self.in_pos = Inbox.of('sensor_position', sub.topic_name, AXES, p, self.dt_ns)
        # the in-process listeners' source of the positions (nodes.bus), or None
        self.fwd_pos = forwarder(self, sub.topic_name)
        inboxes = [self.in_pos]
        # the sensors publish a step's keyphasor and currents, then its position: the
        # position triggers the step, the others are taken from their queues then
        # (amb_ros.nodes.tap.Companion)
        self.cur_companion = self.key_companion = None
        if self.use_current:
            sub = self.cur_companion = Companion(self, JointState,
                                                 TOPICS['sensor_current'], TAP_QOS,
                                                 self.on_current)
            self.in_cur = Inbox.of('sensor_current', sub.topic_name, COILS, p, self.dt_ns)
            inboxes.append(self.in_cur)
        self.in_key = None
        self.key = None
        if not axial:
            # always subscribed (the unbalance mode switches live; rclpy's EventsExecutor
            # does not service a subscription created after the node joined it); read
            # only while unbalance control is on
            sub = self.key_companion = Companion(self, JointState, TOPICS['keyphasor'],
                                                 TAP_QOS, self.on_keyphasor)
            self.in_key = Inbox.of('keyphasor', sub.topic_name, ['shaft'], p, self.dt_ns)
            inboxes.append(self.in_key)
        self.companions = [c for c in (self.cur_companion, self.key_companion) if c is not None]
        self.health = InputHealth(self, inboxes)
        self.margin_reports = 0
        wall_timer(self, 1.0, self.report_margin)
        if self.st.injection is not None:
            self.pub_inj = self.create_publisher(JointState, TOPICS['injection'], QOS)
            self.enc_inj = JointStateCodec([p['injection.axis']]).encode
        self.pub_trip = self.create_publisher(DiagnosticArray, TOPICS['trip'], QOS)
        self.create_subscription(DiagnosticArray, TOPICS['trip'], self.on_trip, QOS, raw=True)
        self.gate = StepGate(self.dt_ns)
        self.out = None
        self.pos = self.cur = None
        self.fault = None
        self.finished = False
        self.get_logger().info('%s: law %s at dt %g s, sampled-loop spectral radius %s, peak '
                               '|S| %s' % (name, p['law'], p['dt'], '%.4f' % self.stability
                                           if self.stability else 'n/a',
                                           '%.2f' % self.peak if self.peak else 'n/a'))

    # the station's state, as the tests and benches read it
    law = property(lambda self: self.st.law, lambda self, law: setattr(self.st, 'law', law))
    comp = property(lambda self: self.st.comp)
    trip = property(lambda self: self.st.trip)
    protect = property(lambda self: self.st.protect)
    needs_key = property(lambda self: self.st.needs_key)
    stability = property(lambda self: self.st.stability)
    peak = property(lambda self: self.st.peak)
    margins = property(lambda self: self.st.margins)
    saturated_steps = property(lambda self: self.st.saturated_steps)

    def report_margin(self):
        """The computed ISO 14839-3 margin per axis on diagnostics (``amb_ros/<node>/margin``)
        after start and after every accepted gain change: at the first step it answers and
        once more at the wall timer (a reader in another process may have matched only
        since)."""
        if self.margin_reports >= 2 or not self.margins:
            return
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        self.margin_reports += 1
        worst = max(self.margins, key=lambda m: m.get('peak', 0.0))
        lvl = {'A': DiagnosticStatus.OK, 'B': DiagnosticStatus.OK, 'C': DiagnosticStatus.WARN}
        st = DiagnosticStatus(level=lvl.get(worst.get('zone'), DiagnosticStatus.ERROR),
                              name='amb_ros/%s/margin' % self.get_name(), hardware_id='amb_ros',
                              message='ISO 14839-3 zone %s: peak |S| %.2f on %s (computed)' % (
                                  worst.get('zone', '-'), worst.get('peak', float('nan')),
                                  worst['axis']))
        for m in self.margins:
            st.values += [KeyValue(key=m['axis'] + '.zone', value=m.get('zone', 'unstable')),
                          KeyValue(key=m['axis'] + '.peak', value='%.4f' % m.get('peak', 0.0)),
                          KeyValue(key=m['axis'] + '.f_peak_hz',
                                   value='%.1f' % m.get('f_peak_hz', 0.0))]
        arr = DiagnosticArray()
        set_stamp(arr.header.stamp, self.gate.last or 0)
        arr.status = [st]
        self.health.pub.publish(arr)

    def _warn_refused(self, refusals):
        for r in refusals:
            self.get_logger().warning('margin.enforce is false: running a law the analysis '
                                      'refuses: %s' % r)

    def on_trip(self, raw):
        """A trip from the other controller, the monitor, the plant or an operator: obeyed
        from the next step (an emergency stop: anyone on the graph may send one)."""
        if self.st.trip is not None:
            return
        trip = read_trip(raw)
        if trip is None:
            self.get_logger().warning('ignored a message on %s without a trip status' %
                                      TOPICS['trip'], throttle_duration_sec=1.0)
            return
        self.st.obey(trip)
        self.get_logger().error('obeying %s' % describe(trip))

    def on_keyphasor(self, raw):
        kind, km = self.in_key.admit(raw)
        if kind == CONFLICT:
            fail(self, self.in_key.conflict, self.health.pub, km[0])
        elif kind is not None:
            self.key = km
            self._try()

    def _prepare(self, new, old):
        """A live set (on-set, off the loop): check ``new`` and build what it needs
        without touching the running law; the steps that put it in force run in the
        loop at a step boundary (post-set). Raises to refuse: nothing has changed."""
        changed = [k for k in new if new[k] != old.get(k)]
        steps = []
        st = self.st
        if any(k.startswith('protection.') for k in changed):
            steps.append(lambda: st.protection(new))
        if 'fault.stop_at' in changed:
            steps.append(lambda: setattr(st, 'stop_at', new['fault.stop_at']))
        if kind_of(new).saturating_law:
            if 'voronkov.beta0' in changed:
                voronkov_param(copy.copy(st.law).set_beta0, new['voronkov.beta0'])
                steps.append(lambda: st.law.set_beta0(new['voronkov.beta0']))
            return steps
        law_changed = any(not k.startswith(('unbalance.', 'injection.', 'protection.',
                                            'fault.')) for k in changed)
        if law_changed:
            # the floor (spectral radius), then ISO 14839-3's peak |S|: one path for all
            # laws (an ill-posed lti controller is refused there too, by its own builder)
            stability, peak, details, refusals = compute(acceptance, new, self.axial, changed)
        if not self.axial and (law_changed or any(k.startswith('unbalance.')
                                                  for k in changed)):
            # the new loop's gain schedule (it may refuse too), before anything changes
            steps.append(st.unbalance(new))
        if law_changed:
            steps.append(lambda: self._new_law(new, stability, peak, details, refusals))
        return steps

    def _new_law(self, new, stability, peak, details, refusals):
        """The accepted gains or lti coefficients of ``new`` in force (loop thread)."""
        self._warn_refused(refusals)
        self.st.new_law(new, stability, peak, details)
        self.margin_reports = 0

    def on_current(self, raw):
        kind, cm = self.in_cur.admit(raw)
        if kind == CONFLICT:
            fail(self, self.in_cur.conflict, self.health.pub, cm[0])
        elif kind is not None:
            self.cur = cm
            self._try()

    def on_position(self, raw):
        if self.fwd_pos is not None:
            self.fwd_pos(raw, time.time_ns(), None)
        if self.live.pending:              # accepted live sets: in force from this step
            self.live.apply(self.gate.last)
        for c in self.companions:          # what the sensors sent before this message
            c.take()
        kind, pm = self.in_pos.admit(raw, self.gate)
        if kind is None:
            return
        ns = pm[0]
        if kind == CONFLICT:
            fail(self, self.in_pos.conflict, self.health.pub, ns)
            return
        if kind == REPEAT:
            if self.out is not None:
                self.pub.publish(self.out)  # a re-published step: the same answer again
            return
        if kind == RESTART:
            self.get_logger().info('the plant restarted (t went from %.6f s to 0): the law '
                                   'starts again (integrators, filters, ramp)' % (
                                       self.gate.last * 1e-9))
            self.st.restart(self.params)
            self.gate.last = None
        self.pos = pm
        ns = pm[0]
        if self.use_current and (self.cur is None or self.cur[0] < ns):
            self.cur_companion.take(lambda: self.cur is not None and self.cur[0] >= ns, ns)
        if self.st.needs_key and (self.key is None or self.key[0] < ns):
            self.key_companion.take(lambda: self.key is not None and self.key[0] >= ns, ns)
        self._try()

    def destroy_node(self):
        for c in self.companions:
            if c.waits:
                self.get_logger().info('%d steps whose %s was still in flight when their '
                                       'position came (polled for)' % (c.waits, c.topic_name))
            c.destroy()
        self.live.destroy()
        release(self)                      # another node may feed its topics to the listeners
        return super().destroy_node()

    def _try(self):
        pm = self.pos
        if pm is None:
            return
        ns = pm[0]
        if self.gate.last is not None and ns <= self.gate.last:
            return
        all_cur = ()
        if self.use_current:
            cm = self.cur
            if cm is None or cm[0] != ns:
                return
            all_cur = cm[3]
        st = self.st
        km = self.key
        key = (km[1][0], km[2][0]) if st.needs_key and km is not None and km[0] == ns \
            else None
        out = st.step(ns, pm[1], pm[2], all_cur, key)
        if out.halted:                      # the processor halted: nothing more is sent
            from diagnostic_msgs.msg import DiagnosticStatus
            msg = 'fault injected at t = %.4f s: %s stops answering (fault.stop_at)' % (
                ns * 1e-9, self.get_name())
            self.get_logger().error(msg)
            publish_status(self.health.pub, ns, DiagnosticStatus.WARN,
                           'amb_ros/%s/fault' % self.get_name(), msg)
            return
        if out.trip is not None:
            self.get_logger().error(describe(out.trip))
            self.pub_trip.publish(trip_message(ns, out.trip, self.get_name()))
        if out.injection is not None:
            self.pub_inj.publish(self.enc_inj(ns, [out.injection[0]], [out.injection[1]],
                                              [out.injection[2]]))
        if out.injection_stopped is not None:
            from diagnostic_msgs.msg import DiagnosticStatus
            self.get_logger().error(out.injection_stopped)
            publish_status(self.health.pub, ns, DiagnosticStatus.ERROR,
                           sweep_status(self.get_name()), out.injection_stopped)
        if out.failure is not None:
            fail(self, out.failure, self.health.pub, ns)
            return
        if out.voltages is not None:
            self._send(ns, out.voltages)
        if not self.margin_reports:         # at once: a short run on a fast machine ends
            self.report_margin()            # before the wall timer fires

    def _send(self, ns, v):
        self.gate.last = ns
        self.health.stamp_ns = ns
        self.out = self.enc(ns, (), (), v)
        self.pub.publish(self.out)

class AxialController(Controller):
    def __init__(self, **kw):
        super().__init__(True, **kw)


class RadialController(Controller):
    def __init__(self, **kw):
        super().__init__(False, **kw)


def main_axial(args=None):
    return node_main(AxialController, args)


def main_radial(args=None):
    return node_main(RadialController, args)
