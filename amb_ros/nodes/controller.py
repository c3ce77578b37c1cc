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
import math

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState

from amb_ros.control.protection import Delevitation, Protection, describe
from amb_ros.control.unbalance import CompensatedLaw
from amb_ros.errors import ParameterError
from amb_ros.model.channels import AXES, AXIAL_COILS, COILS, RADIAL_COILS
from amb_ros.nodes.cdr import JointStateCodec, JointStateDecoder
from amb_ros.nodes.common import (BOUND_CURRENT, BOUND_SPEED, BOUND_VELOCITY, QOS, TOPICS,
                                  InputHealth, declare_schema, fail, live_parameters, node_main,
                                  position_bound, publish_status, read_trip, set_stamp,
                                  trip_message, wall_timer)
from amb_ros.nodes.inbox import (CONFLICT, EFFORT, POSITION, REPEAT, RESTART, VELOCITY, Inbox,
                                 StepGate)
from amb_ros.nodes.live import compute
from amb_ros.nodes.tap import TAP_QOS, Companion
from amb_ros.params import NODE_SCHEMAS
from amb_ros.stack import (accept, acceptance, kind_of, trip_rules, axis_pair, build_compensator, build_law, injection_plan,
                           law_gains, lti_specs, params_key, radial_setpoints, voronkov_param)


class Controller(Node):
    def __init__(self, axial, **kw):
        name = 'axial_controller' if axial else 'radial_controller'
        super().__init__(name, start_parameter_services=False, **kw)
        self.axial = axial
        schema = NODE_SCHEMAS[name]
        self.params = p = declare_schema(self, schema)
        self.law = build_law(p, axial)
        self.margins = []
        refusals = []
        try:
            self.stability, self.peak = accept(p, axial, details=self.margins,
                                               refusals=refusals)
        except ParameterError as e:
            raise ParameterError('%s %s law' % (name, p['law']), p['law'], e.allowed)
        self._warn_refused(refusals)
        self.live = live_parameters(self, schema, self.params, self._prepare)
        self.sel = slice(0, 1) if axial else slice(1, 5)
        self.csel = slice(0, 2) if axial else slice(2, 10)
        self.needs_current = kind_of(p).saturating_law
        # the ramp after a trip reads every coil's measured current
        self.use_current = self.needs_current or (self._protected(p) and
                                                  p['protection.action'] == 'ramp')
        self.dt_ns = int(round(p['dt'] * 1e9))
        self.pub = self.create_publisher(
            JointState, TOPICS['axial_voltage' if axial else 'radial_voltage'], QOS)
        self.enc = JointStateCodec(AXIAL_COILS if axial else RADIAL_COILS).encode
        sub = self.create_subscription(JointState, TOPICS['sensor_position'], self.on_position,
                                       QOS, raw=True)
        self.in_pos = Inbox(sub.topic_name, JointStateDecoder(AXES), (POSITION, VELOCITY),
                            (position_bound(p), BOUND_VELOCITY), self.dt_ns)
        inboxes = [self.in_pos]
        # the sensors publish a step's keyphasor and currents, then its position: the
        # position triggers the step, the others are taken from their queues then
        # (amb_ros.nodes.tap.Companion)
        self.cur_companion = self.key_companion = None
        if self.use_current:
            sub = self.cur_companion = Companion(self, JointState,
                                                 TOPICS['sensor_current'], TAP_QOS,
                                                 self.on_current)
            self.in_cur = Inbox(sub.topic_name, JointStateDecoder(COILS), (EFFORT,),
                                BOUND_CURRENT, self.dt_ns)
            inboxes.append(self.in_cur)
        self.comp = None
        self._schedules = {}
        self.needs_key = False
        self.in_key = None
        self.key = None
        if not axial:
            # always subscribed (the unbalance mode switches live; rclpy's EventsExecutor
            # does not service a subscription created after the node joined it); read
            # only while unbalance control is on
            sub = self.key_companion = Companion(self, JointState, TOPICS['keyphasor'],
                                                 TAP_QOS, self.on_keyphasor)
            self.in_key = Inbox(sub.topic_name, JointStateDecoder(['shaft']),
                                (POSITION, VELOCITY), (7.0, BOUND_SPEED), self.dt_ns)
            inboxes.append(self.in_key)
        self.companions = [c for c in (self.cur_companion, self.key_companion) if c is not None]
        self.health = InputHealth(self, inboxes)
        if not axial:
            self.base_law = self.law
            if p['unbalance.mode'] != 'off':
                self._unbalance(p)()
        self.margin_sent = False
        wall_timer(self, 1.0, self.report_margin)
        self.injection = injection_plan(p, axial)
        if self.injection is not None:
            self.pub_inj = self.create_publisher(JointState, TOPICS['injection'], QOS)
            self.enc_inj = JointStateCodec([p['injection.axis']]).encode
        self.pub_trip = self.create_publisher(DiagnosticArray, TOPICS['trip'], QOS)
        self.create_subscription(DiagnosticArray, TOPICS['trip'], self.on_trip, QOS, raw=True)
        self.trip = None
        self.stopped = False
        self._protection(p)
        self.gate = StepGate(self.dt_ns)
        self.out = None
        self.pos = self.cur = None
        self.saturated_steps = 0
        self.fault = None
        self.finished = False
        self.get_logger().info('%s: law %s at dt %g s, sampled-loop spectral radius %s, peak '
                               '|S| %s' % (name, p['law'], p['dt'], '%.4f' % self.stability
                                           if self.stability else 'n/a',
                                           '%.2f' % self.peak if self.peak else 'n/a'))

    def report_margin(self):
        """The computed ISO 14839-3 margin per axis on diagnostics (``amb_ros/<node>/margin``),
        once after start and after every accepted gain change."""
        if self.margin_sent or not self.margins:
            return
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        self.margin_sent = True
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

    def _unbalance(self, p):
        """Unbalance control as ``unbalance.*`` says (radial controller): the
        compensator in front of or behind the law, its gain schedule from the loop at
        each speed (stack.build_compensator; built once per mode and gain set, and it
        may refuse). Builds what is needed and returns the step that switches to it."""
        mode = p['unbalance.mode']
        if mode == 'off':
            def off():
                self.needs_key = False
                if self.comp is not None:
                    self.comp.set_mode('off')
            return off
        key = params_key(p, ('injection.', 'margin.', 'unbalance.below',
                             'unbalance.max_voltage'))
        comp = self._schedules.get(key)
        if comp is None:
            comp, sched = build_compensator(p)
            if len(self._schedules) >= 4:
                self._schedules.pop(next(iter(self._schedules)))
            self._schedules[key] = comp
            worst = min(sched['checks'], key=lambda c: c['mu_max'] / max(c['mu'], 1e-30))
            self.get_logger().info(
                'unbalance control %s from %.0f rad/s: gain mu = dt/time_constant = %.3g, '
                'scheduled to at most half the exact stability bound (%.3g at %.0f rad/s, '
                'the tightest); compensated loop spectral radius <= %.4f' % (
                    mode, p['unbalance.min_speed'], sched['mu'], worst['mu_max'],
                    worst['speed'], max(c['radius'] for c in sched['checks'])))

        def switch():
            comp.set_mode(mode)                 # a cached one may have been switched off
            comp.below, comp.max_voltage = p['unbalance.below'], p['unbalance.max_voltage']
            comp.set_time_constant(p['unbalance.time_constant'])
            if comp is not self.comp:
                self.comp = comp
                mp = axis_pair(p, False)
                self.law = CompensatedLaw(self.base_law, comp, mp.v_min, mp.v_max)
            self.needs_key = True               # only once the compensator is in place
        return switch

    def _warn_refused(self, refusals):
        for r in refusals:
            self.get_logger().warning('margin.enforce is false: running a law the analysis '
                                      'refuses: %s' % r)

    def _protection(self, p):
        """The trip rules and the de-levitation of ``p`` (control.protection)."""
        sp = [p['setpoint'], None, None, None, None] if self.axial else \
            [None] + radial_setpoints(p)
        self.protect = Protection(trip_rules(p), sp, p['dt']) if self._protected(p) else None
        mp = axis_pair(p, self.axial)
        n = 2 if self.axial else 8
        L0 = mp.L_leak + 2.0 * mp.k / mp.gap
        self.delev = Delevitation(p['protection.action'], p['protection.ramp_time'],
                                  [mp.v_min] * n, [mp.v_max] * n, [mp.R] * n, [L0] * n, p['dt'])

    @staticmethod
    def _protected(p):
        """Trip rules on the physical machine (the 1991 model is dimensionless, without a
        backup bearing)."""
        return p['protection.enabled'] and not kind_of(p).linear_model

    def on_trip(self, raw):
        """A trip from the other controller, the monitor, the plant or an operator: obeyed
        from the next step (an emergency stop: anyone on the graph may send one)."""
        if self.trip is not None:
            return
        trip = read_trip(raw)
        if trip is None:
            self.get_logger().warning('ignored a message on %s without a trip status' %
                                      TOPICS['trip'], throttle_duration_sec=1.0)
            return
        self.trip = trip
        self.get_logger().error('obeying %s' % describe(trip))

    def _trip(self, trip, ns):
        trip['by'] = self.get_name()
        self.trip = trip
        self.get_logger().error(describe(trip))
        self.pub_trip.publish(trip_message(ns, trip, self.get_name()))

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
        if any(k.startswith('protection.') for k in changed):
            steps.append(lambda: self._protection(new))
        if kind_of(new).saturating_law:
            if 'voronkov.beta0' in changed:
                voronkov_param(copy.copy(self.law).set_beta0, new['voronkov.beta0'])
                steps.append(lambda: self.law.set_beta0(new['voronkov.beta0']))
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
            steps.append(self._unbalance(new))
        if law_changed:
            steps.append(lambda: self._new_law(new, stability, peak, details, refusals))
        return steps

    def _new_law(self, new, stability, peak, details, refusals):
        """The accepted gains or lti coefficients of ``new`` in force (loop thread)."""
        self._warn_refused(refusals)
        self.stability, self.peak, self.margins = stability, peak, details
        self.margin_sent = False
        if kind_of(new).lti_law:
            self.law.set_specs(lti_specs(new, self.axial))
        else:
            self.law.set_gains(law_gains(new))
        if self.axial:
            self.law.set_targets([new['setpoint']])

    def on_current(self, raw):
        kind, cm = self.in_cur.admit(raw)
        if kind == CONFLICT:
            fail(self, self.in_cur.conflict, self.health.pub, cm[0])
        elif kind is not None:
            self.cur = cm
            self._try()

    def on_position(self, raw):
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
            self.law.reset()
            self.gate.last = None
            self.trip = None                # a new run: the trip rules arm again
            self.stopped = False
            self._protection(self.params)
        self.pos = pm
        ns = pm[0]
        if self.use_current and (self.cur is None or self.cur[0] < ns):
            self.cur_companion.take(lambda: self.cur is not None and self.cur[0] >= ns, ns)
        if self.needs_key and (self.key is None or self.key[0] < ns):
            self.key_companion.take(lambda: self.key is not None and self.key[0] >= ns, ns)
        self._try()

    def destroy_node(self):
        for c in self.companions:
            if c.waits:
                self.get_logger().info('%d steps whose %s was still in flight when their '
                                       'position came (polled for)' % (c.waits, c.topic_name))
            c.destroy()
        self.live.destroy()
        return super().destroy_node()

    def _try(self):
        pm = self.pos
        if pm is None:
            return
        ns = pm[0]
        if self.gate.last is not None and ns <= self.gate.last:
            return
        cur = all_cur = ()
        if self.use_current:
            cm = self.cur
            if cm is None or cm[0] != ns:
                return
            all_cur = cm[3]
            if self.needs_current:
                cur = all_cur[self.csel]
        stop = self.params['fault.stop_at']
        if 0.0 <= stop <= ns * 1e-9:
            if not self.stopped:              # the processor halted: nothing more is sent
                self.stopped = True
                msg = 'fault injected at t = %.4f s: %s stops answering (fault.stop_at)' % (
                    ns * 1e-9, self.get_name())
                self.get_logger().error(msg)
                from diagnostic_msgs.msg import DiagnosticStatus
                publish_status(self.health.pub, ns, DiagnosticStatus.WARN,
                               'amb_ros/%s/fault' % self.get_name(), msg)
            return
        if self.trip is None and self.protect is not None:
            trip = self.protect.check(ns * 1e-9, pm[1][:5])
            if trip is not None:
                self._trip(trip, ns)
        if self.trip is not None:
            self._send(ns, self.delev.step(ns * 1e-9, list(all_cur[self.csel]) if all_cur
                                           else None))
            return
        if self.needs_key:
            km = self.key
            if km is None or km[0] != ns:
                return
            self.law.sync(km[1][0], km[2][0])
        pos = pm[1][self.sel]
        if self.injection is not None:
            pos = self._inject(ns, list(pos))
        v = self.law.step(ns * 1e-9, pos, pm[2][self.sel], cur)
        x = sum(v)
        if x - x != 0.0:                    # never send a NaN to the amplifier
            fail(self, '%s fault: the law gave non-finite voltages %s at t = %.6f s' % (
                self.get_name(), list(v), ns * 1e-9), self.health.pub, ns)
            return
        if self.law.saturated:
            self.saturated_steps += 1
        self._send(ns, v)

    def _send(self, ns, v):
        self.gate.last = ns
        self.health.stamp_ns = ns
        self.out = self.enc(ns, (), (), v)
        self.pub.publish(self.out)

    def _inject(self, ns, pos):
        """The stepped sine added at the controller input (ISO 14839-3), published on
        ``amb/injection``: position d [m], velocity the frequency [Hz], effort e = the
        measured position + d [m], the law's input."""
        j, amp, freqs, dwell, start = self.injection
        t = ns * 1e-9 - start
        if 0.0 <= t < len(freqs) * dwell:
            i = int(t // dwell)
            f = freqs[i]
            d = amp * math.sin(2.0 * math.pi * f * (t - i * dwell))
            pos[j] += d
            self.pub_inj.publish(self.enc_inj(ns, [d], [f], [pos[j]]))
        return pos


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
