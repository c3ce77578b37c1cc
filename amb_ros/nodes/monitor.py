"""monitor: listens to the loop and publishes /diagnostics (DiagnosticArray) every
``status_period`` of sim time, plus a one-line status in the log.

Statuses: levitation (levitating / on the touchdown bearing), orbit (per axis the
mean, the peak deviation (half peak-to-peak) and RMS deviation over the period,
against the backup-bearing clearance, with the ISO 14839-2 zone A-D), coils
(mean and max current), saturation (fraction of steps with a coil voltage at the
amplifier limit), lockstep (steps whose commands were missing or late),
synchronous (the 1x amplitude and phase of the orbit and of the coil currents per
axis and bearing, by a least-squares fit on the shaft angle) and margin (the ISO
14839-3 zone per axis that the controllers computed for the gains in force).

The four stepped topics (state, coil currents, both voltages) come through a tap
(amb_ros.nodes.tap): drained every 20 ms and computed on a batch at once (held up to
0.1 s, so that the batches are large enough for numpy to pay), not a
callback per message. A status window holds what arrived after the state that closed
the previous one, as it would with callbacks.
"""
import math

import numpy as np

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState

from amb_ros.analysis.iso14839 import iso_zone
from amb_ros.report.flight import FlightRecorder
from amb_ros.report.loopstats import LoopStatistics
from amb_ros.model.channels import AXES, AXIAL_COILS, COILS, RADIAL_COILS
from amb_ros.cdr import JointStateBatch
from amb_ros.interfaces import CONTROLLERS, sweep_status
from amb_ros.nodes.base import (QOS, TOPICS, InputHealth, declare_schema, fail, node_main,
                                  set_stamp, wall_timer)
from amb_ros.nodes.graph import UNKNOWN, foreign_publishers
from amb_ros.nodes.inbox import (CONFLICT, EFFORT, HISTORY, POSITION, REPEAT, RESTART, Inbox,
                                 StepGate)
from amb_ros.nodes.tap import HOLD, Tap
from amb_ros.params import NODE_SCHEMAS
from amb_ros.stack import kind_of, state_joints
from amb_ros.validity import refused

# the stepped topics the monitor taps, in the order a step publishes them (ties in the
# arrival time go to the earlier one)
STEPPED = ('state', 'coil_current', 'axial_voltage', 'radial_voltage')


class Monitor(Node):
    def __init__(self, **kw):
        super().__init__('monitor', **kw)
        self.p = p = declare_schema(self, NODE_SCHEMAS['monitor'])
        self.dt_ns = int(round(p['dt'] * 1e9))
        self.c_r, self.c_a = p['touchdown.radial_clearance'], p['touchdown.axial_clearance']
        self.linear = kind_of(p).linear_model
        self.margin = p['levitation_margin']
        self.limits = p['iso_zone_limits']
        lim = []
        for b in ('axial_bearing', 'radial_bearing'):
            lim.append((p[b + '.v_min'], p[b + '.v_max']))
        self.v_lim = lim
        # the loop's statistics (ROS-free): a batch of messages at once, or one at a time
        self.stats = LoopStatistics(p['dt'], p['status_period'], self.c_a, self.c_r,
                                    self.margin, self.v_lim, self.linear, self.report)
        # the flight recorder: the last flight.window s of the same batches, captured
        # around a trip or an injected fault (amb_ros.report.flight)
        self.flight = FlightRecorder(p['dt'], p['flight.window'], p['flight.post'],
                                     p['flight.max_captures'])
        self.sweep_statuses = {sweep_status(n) for n in CONTROLLERS}
        if p['flight.max_captures'] > 0:
            self.stats.also = self.flight.add
        self.synchronous = None                    # the last 1x report (dict)
        self.last_line = ''
        self.pub = self.create_publisher(DiagnosticArray, TOPICS['diagnostics'], QOS)
        # the four stepped topics through a tap: drained in batches, not a callback each
        self.tap = Tap(self, after=self.process, hold=HOLD)
        self.pending = {}
        subs = {}
        for topic in STEPPED:
            self.pending[topic] = ([], [])
            subs[topic] = self.tap.subscribe(JointState, TOPICS[topic],
                                             self._pend(self.pending[topic])).topic_name
        n_state = len(state_joints(p))
        self.batch = {'state': JointStateBatch(state_joints(p), (n_state, n_state, 0)),
                      'coil_current': JointStateBatch(COILS, (0, 0, len(COILS))),
                      'axial_voltage': JointStateBatch(AXIAL_COILS, (0, 0, len(AXIAL_COILS))),
                      'radial_voltage': JointStateBatch(RADIAL_COILS,
                                                        (0, 0, len(RADIAL_COILS)))}
        self.fast_batches = self.slow_batches = 0
        # what the sensors measured, for the flight recorder alone (what the controllers
        # saw): {flight key: (topic, channels, field, pending, inbox)}
        self.measured = {}
        if p['flight.max_captures'] > 0:
            for key, topic, names, fld in (('measured', 'sensor_position', AXES, POSITION),
                                           ('measured_current', 'sensor_current', COILS,
                                            EFFORT)):
                pend = ([], [])
                name = self.tap.subscribe(JointState, TOPICS[topic],
                                          self._pend(pend)).topic_name
                self.measured[key] = (topic, names, fld, pend,
                                      Inbox.of(topic, name, names, p, self.dt_ns))
                n = len(names)
                self.batch[topic] = JointStateBatch(names, (n, 0, 0) if fld == POSITION
                                                    else (0, 0, n))
        self.in_state = Inbox.of('state', subs['state'], state_joints(p), p, self.dt_ns)
        self.in_cur = Inbox.of('coil_current', subs['coil_current'], COILS, p, self.dt_ns)
        self.in_ax = Inbox.of('axial_voltage', subs['axial_voltage'], AXIAL_COILS, p,
                              self.dt_ns)
        self.in_rad = Inbox.of('radial_voltage', subs['radial_voltage'], RADIAL_COILS, p,
                               self.dt_ns)
        self.inbox = {'state': self.in_state, 'coil_current': self.in_cur,
                      'axial_voltage': self.in_ax, 'radial_voltage': self.in_rad}
        self.handler = {'state': self.on_state, 'coil_current': self.on_current,
                        'axial_voltage': self.on_axial, 'radial_voltage': self.on_radial}
        self.health = InputHealth(self, (self.in_state, self.in_cur, self.in_ax, self.in_rad),
                                  self.pub)
        # the controllers' computed ISO 14839-3 margins, gathered from diagnostics
        self.margins = {}                          # axis -> (zone, peak, f_peak, controller)
        self.bad_margin_msgs = 0
        self.create_subscription(DiagnosticArray, TOPICS['diagnostics'], self.on_diagnostics,
                                 QOS, raw=True)
        # trips (amb/protection/trip) and injected faults (diagnostics */fault), in order
        self.trips = []
        self.fault_events = []
        self.create_subscription(DiagnosticArray, TOPICS['trip'], self.on_trip, QOS, raw=True)
        self.gate = StepGate(self.dt_ns)
        self.foreign = []                   # [(topic, node)] seen publishing on our topics
        self.fault = None
        self.finished = False
        wall_timer(self, 1.0, self.check_graph)
        self.get_logger().info('monitor: diagnostics every %g s of sim time, ISO 14839-2 '
                               'zone limits %s of the clearance' % (p['status_period'],
                                                                    self.limits))

    # ------------------------------------------------------------ the tapped batches
    @staticmethod
    def _pend(pending):
        raws, times = pending

        def on_batch(r, t):
            raws.extend(r)
            times.extend(t)
        return on_batch

    def process(self):
        """What the tap drained of the stepped topics: at once (numpy) when every message
        is of the loop's own layout and valid and the states follow on step by step (the
        normal stream); else one message at a time in arrival order through the same
        handlers a callback would run (refusals counted, repeats, restarts and
        conflicts judged). Both give the same statistics (test_monitor.py)."""
        got = {t: self.pending[t] for t in STEPPED}
        try:
            self._record_measured()         # first: the states' batch may cut a capture
            fast = self._decode_fast(got)
            if fast is not None:
                self.fast_batches += 1
                self._process_fast(fast)
            else:
                self.slow_batches += 1
                self._process_slow(got)
        finally:
            for raws, times in list(got.values()) + [m[3] for m in self.measured.values()]:
                raws.clear()
                times.clear()

    def _record_measured(self):
        """What the sensors measured into the flight recorder: a batch at once when every
        message is valid, else each message the inbox admits (a foreign or refused one
        is not the loop's)."""
        for key, (topic, names, fld, (raws, _), inbox) in self.measured.items():
            if not raws:
                continue
            n = len(names)
            d = self.batch[topic].decode(raws)
            if d is not None:
                ns, fields = d
                ok = self._valid(ns, fields, n, inbox.checks)
                ns, vals = ns[ok], fields[fld][ok]
            else:
                rows = [(m[0], m[1 + fld]) for m in map(inbox.take, raws) if m is not None]
                ns = np.array([r[0] for r in rows], dtype=np.int64)
                vals = np.array([r[1] for r in rows], dtype=float).reshape(len(rows), n)
            if len(ns):
                order = np.argsort(ns, kind='stable')
                self.flight.add(**{key: (ns[order], vals[order], None)})

    def _valid(self, ns, fields, n, checks):
        """Per message of a decoded batch: stamped on the step grid and not refused."""
        return (ns >= 0) & (ns % self.dt_ns == 0) & ~refused(fields, n, checks)

    def _decode_fast(self, got):
        """{topic: (stamps_ns, values, recv_ns)} or None (then one at a time)."""
        out = {}
        for topic in STEPPED:
            raws, times = got[topic]
            if not raws:
                out[topic] = None
                continue
            d = self.batch[topic].decode(raws)
            if d is None:
                return None
            ns, fields = d
            ib = self.inbox[topic]
            if not self._valid(ns, fields, len(self.batch[topic].names), ib.checks).all():
                return None                 # a message a node refuses: one at a time
            t = np.maximum.accumulate(np.asarray(times, dtype=np.int64))
            out[topic] = (ns, fields[EFFORT] if topic != 'state' else fields[POSITION], t)
        st = out['state']
        if st is not None:
            k = st[0] // self.dt_ns
            if (np.diff(k) != 1).any() or (self.gate.last is not None and
                                           k[0] != self.gate.last // self.dt_ns + 1):
                return None                 # a repeat, a restart or a gap: one at a time
        return out

    def _process_slow(self, got):
        events = []
        for rank, topic in enumerate(STEPPED):
            raws, times = got[topic]
            events += [(t, rank, i) for i, t in enumerate(times)]
        events.sort()
        for _, rank, i in events:
            topic = STEPPED[rank]
            self.handler[topic](got[topic][0][i])

    def _process_fast(self, d):
        """The batch through the statistics at once; the gate, the health stamp and the
        inbox's memory of the last steps as the one-at-a-time path leaves them."""
        self.stats.add(*(d[t] for t in STEPPED))
        st = d['state']
        if st is not None and len(st[0]):
            last = int(st[0][-1])
            self.gate.last = last
            self.health.stamp_ns = last
            for raw in self.pending['state'][0][-HISTORY:]:
                msg = self.in_state.take(raw)
                if msg is not None:
                    self.in_state.agree(msg)

    def on_trip(self, raw):
        from amb_ros.nodes.base import read_trip
        trip = read_trip(raw)
        if trip is not None and len(self.trips) < 64:
            self.trips.append(trip)
            from amb_ros.control.protection import describe
            self.flight.trigger(int(round(trip['t'] * 1e9)), describe(trip), trip['rule'])

    def _protection_status(self):
        """``amb_ros/protection``: the trips so far (the first one decides) and the faults
        injected."""
        from amb_ros.control.protection import describe
        st = DiagnosticStatus(name='amb_ros/protection', hardware_id='amb_ros')
        if self.trips:
            st.level, st.message = DiagnosticStatus.ERROR, describe(self.trips[0])
        else:
            st.level, st.message = DiagnosticStatus.OK, 'no trip'
        st.values = [KeyValue(key='trips', value=str(len(self.trips)))] + [
            KeyValue(key='trip.%d' % j, value=describe(tr)) for j, tr in enumerate(self.trips[:8])
        ] + [KeyValue(key='fault.%d' % j, value=ev) for j, ev in enumerate(self.fault_events[:8])]
        return st

    def check_graph(self):
        """A publisher on the stack's topics that is not the stack's: a named warning."""
        found = [f for f in foreign_publishers(self) if UNKNOWN not in f[1]]  # named next time
        new = [f for f in found if f not in self.foreign]
        if new:
            self.foreign = sorted(set(self.foreign) | set(new))
            self.get_logger().warning('foreign publisher on the stack\'s topics: %s' % ', '.join(
                '%s on %s' % (who, t) for t, who in new))

    def on_state(self, raw):
        kind, msg = self.in_state.admit(raw, self.gate)
        if kind is None:
            return
        ns, x = msg[0], msg[1]
        if kind == CONFLICT:
            fail(self, self.in_state.conflict, self.pub, ns)
            return
        if kind == REPEAT:
            return                          # re-published step
        if kind == RESTART:
            self.get_logger().info('the plant restarted (t went from %.6f s to 0): statistics '
                                   'start again' % (self.gate.last * 1e-9))
            self.stats.reset()
        self.gate.last = ns
        self.health.stamp_ns = ns
        self.stats.add_one('state', ns, x)

    def on_diagnostics(self, raw):
        """Keep the latest ``amb_ros/<controller>/margin`` per axis. The message is
        bounded (64 KiB) and every field checked: a forged one is counted, not used."""
        if len(raw) > 65536:
            self.bad_margin_msgs += 1
            return
        try:
            from rclpy.serialization import deserialize_message
            arr = deserialize_message(raw, DiagnosticArray)
        except Exception:  # noqa: BLE001 - a malformed message is counted and dropped
            self.bad_margin_msgs += 1
            return
        for st in arr.status[:16]:
            name = st.name
            if name.endswith('/fault') and len(self.fault_events) < 64:
                self.fault_events.append(st.message[:200])
                t_ns = arr.header.stamp.sec * 1_000_000_000 + arr.header.stamp.nanosec
                self.flight.trigger(t_ns, 'fault: ' + st.message[:200], 'fault')
                continue
            if name in self.sweep_statuses and st.level == DiagnosticStatus.ERROR:
                # a sweep that stopped itself: its window too (the controller's status)
                t_ns = arr.header.stamp.sec * 1_000_000_000 + arr.header.stamp.nanosec
                self.flight.trigger(t_ns, 'sweep stopped: ' + st.message[:200], 'sweep')
                continue
            if not (name.startswith('amb_ros/') and name.endswith('_controller/margin')):
                continue
            ctl = name.split('/')[1]
            vals = {kv.key: kv.value for kv in st.values[:64]}
            for a in AXES:
                z, pk = vals.get(a + '.zone'), vals.get(a + '.peak')
                if z is None:
                    continue
                try:
                    peak = float(pk)
                    f_pk = float(vals.get(a + '.f_peak_hz', 'nan'))
                except (TypeError, ValueError):
                    self.bad_margin_msgs += 1
                    continue
                if z not in ('A', 'B', 'C', 'D', 'unstable') or not 0.0 <= peak < 1e6:
                    self.bad_margin_msgs += 1
                    continue
                self.margins[a] = (z, peak, f_pk, ctl)

    def on_current(self, raw):
        msg = self.in_cur.take(raw)
        if msg is not None:
            self.stats.add_one('current', msg[0], msg[3])

    def on_axial(self, raw):
        msg = self.in_ax.take(raw)
        if msg is not None:
            self.stats.add_one('axial', msg[0], msg[3])

    def on_radial(self, raw):
        msg = self.in_rad.take(raw)
        if msg is not None:
            self.stats.add_one('radial', msg[0], msg[3])

    def report(self, ns):
        """The statuses of the window that the state at ``ns`` closed."""
        stats = self.stats
        if stats.pos.count == 0:
            return
        arr = DiagnosticArray()
        set_stamp(arr.header.stamp, ns)
        lev = DiagnosticStatus(name='amb_ros/levitation', hardware_id='amb_ros')
        if self.linear:
            lev.level, lev.message = DiagnosticStatus.OK, 'linear model (no backup bearing)'
        elif stats.levitating:
            lev.level, lev.message = DiagnosticStatus.OK, 'levitating'
        else:
            lev.level, lev.message = DiagnosticStatus.WARN, 'on the touchdown bearing'
        lev.values = [KeyValue(key='lift_off_time', value='%.6f' % stats.lift_off_time
                               if stats.lift_off_time is not None else 'none'),
                      KeyValue(key='touchdown_steps', value=str(stats.touchdown_steps))]
        orbit = DiagnosticStatus(name='amb_ros/orbit', hardware_id='amb_ros')
        worst = 0.0
        for j, a in enumerate(AXES):
            c = self.c_a if j == 0 else self.c_r
            pk = stats.pos.peak_dev(j)
            worst = max(worst, pk / c)
            orbit.values += [KeyValue(key=a + '.mean_m', value='%.6e' % stats.pos.mean(j)),
                             KeyValue(key=a + '.peak_m', value='%.6e' % pk),
                             KeyValue(key=a + '.rms_m', value='%.6e' % stats.pos.rms_dev(j))]
        zone = iso_zone(worst, self.limits)
        orbit.level = (DiagnosticStatus.OK if zone in 'AB' else
                       DiagnosticStatus.WARN if zone == 'C' else DiagnosticStatus.ERROR)
        orbit.message = 'ISO 14839-2 zone %s (peak %.1f %% of clearance)' % (zone, 100 * worst)
        orbit.values.append(KeyValue(key='zone', value=zone))
        coils = DiagnosticStatus(name='amb_ros/coils', hardware_id='amb_ros',
                                 level=DiagnosticStatus.OK, message='coil currents')
        if stats.cur.count:
            coils.values = [KeyValue(key=c + '.mean_A', value='%.4f' % stats.cur.mean(j))
                            for j, c in enumerate(COILS)] + [
                KeyValue(key=c + '.max_A', value='%.4f' % stats.cur.hi[j])
                for j, c in enumerate(COILS)]
        frac = stats.sat_steps / stats.steps if stats.steps else 0.0
        sat = DiagnosticStatus(name='amb_ros/saturation', hardware_id='amb_ros',
                               level=DiagnosticStatus.OK if frac < 0.5 else DiagnosticStatus.WARN,
                               message='%.1f %% of steps with a voltage at its limit' % (
                                   100 * frac))
        sat.values = [KeyValue(key='fraction', value='%.6f' % frac)]
        lock = DiagnosticStatus(name='amb_ros/lockstep', hardware_id='amb_ros',
                                level=DiagnosticStatus.OK if stats.missing == 0 else
                                DiagnosticStatus.WARN,
                                message='%d steps, %d with missing or late commands' % (
                                    stats.steps, stats.missing))
        lock.values = [KeyValue(key='steps', value=str(stats.steps)),
                       KeyValue(key='missing', value=str(stats.missing))]
        graph = DiagnosticStatus(name='amb_ros/graph', hardware_id='amb_ros',
                                 level=DiagnosticStatus.WARN if self.foreign else
                                 DiagnosticStatus.OK,
                                 message='foreign publishers: %s' % ', '.join(
                                     '%s on %s' % (w, t) for t, w in self.foreign)
                                 if self.foreign else 'only the stack publishes on its topics')
        graph.values = [KeyValue(key=t, value=w) for t, w in self.foreign]
        arr.status = [lev, orbit, coils, sat, lock, graph, self._synchronous(ns),
                      self._margin_status(), self._protection_status()]
        self.pub.publish(arr)
        self.last_line = 't=%.3f s %s zone %s peak %.1f um sat %.1f %%' % (
            ns * 1e-9, lev.message, zone, 1e6 * worst * self.c_r, 100 * frac)
        self.get_logger().info(self.last_line, throttle_duration_sec=1.0)

    def _margin_status(self):
        """``amb_ros/margin``: the ISO 14839-3 zone and peak |S| per axis as the
        controllers computed them for the gains in force (they own the gains; every
        accepted live change is reported again)."""
        st = DiagnosticStatus(name='amb_ros/margin', hardware_id='amb_ros',
                              level=DiagnosticStatus.OK)
        if not self.margins:
            st.message = 'no computed margin reported (yet)'
            return st
        worst = max(self.margins.items(), key=lambda kv: (kv[1][0] == 'unstable', kv[1][1]))
        zone = worst[1][0]
        st.level = (DiagnosticStatus.OK if zone in ('A', 'B') else
                    DiagnosticStatus.WARN if zone == 'C' else DiagnosticStatus.ERROR)
        st.message = 'ISO 14839-3 zone %s: peak |S| %.2f on %s (computed by %s)' % (
            zone, worst[1][1], worst[0], worst[1][3])
        for a, (z, pk, f, _) in sorted(self.margins.items(), key=lambda kv: AXES.index(kv[0])):
            st.values += [KeyValue(key=a + '.zone', value=z),
                          KeyValue(key=a + '.peak', value='%.4f' % pk),
                          KeyValue(key=a + '.f_peak_hz', value='%.1f' % f)]
        return st

    def _synchronous(self, ns):
        """``amb_ros/synchronous``: the 1x amplitude and phase (x = mean + |X| cos(theta +
        arg X), theta the shaft angle) of the orbit per radial axis and of every radial
        coil current over the status period, and per bearing the larger of its two axes
        and the largest of its four coils (analysis.synchronous.SynchronousFit)."""
        st = DiagnosticStatus(name='amb_ros/synchronous', hardware_id='amb_ros',
                              level=DiagnosticStatus.OK)
        sp = self.stats.sync_pos
        po, cu = sp.result(), self.stats.sync_cur.result()
        turned = sp.turned
        if po is None or cu is None:
            st.message = 'no rotation in this period: no 1x'
            self.synchronous = None
            return st
        f = abs(turned) / (2 * math.pi * sp.k * self.p['dt'])
        rep = {'speed_hz': f}
        for j, a in enumerate(AXES[1:]):
            rep[a + '.orbit_1x_m'], rep[a + '.orbit_1x_phase_rad'] = po[j]
        for j, c in enumerate(RADIAL_COILS):
            rep[c + '.current_1x_A'], rep[c + '.current_1x_phase_rad'] = cu[j]
        for b, axes, coils in (('A', (0, 1), range(0, 4)), ('B', (2, 3), range(4, 8))):
            rep[b + '.orbit_1x_m'] = max(po[j][0] for j in axes)
            rep[b + '.current_1x_A'] = max(cu[j][0] for j in coils)
        self.synchronous = rep
        st.message = ('1x at %.1f Hz: orbit A %.3g um, B %.3g um; coil current A %.3g A, '
                      'B %.3g A') % (
            f, 1e6 * rep['A.orbit_1x_m'], 1e6 * rep['B.orbit_1x_m'], rep['A.current_1x_A'],
            rep['B.current_1x_A'])
        st.values = [KeyValue(key=k, value='%.6g' % v) for k, v in rep.items()]
        return st

    def flush(self):
        """Process what is queued and held now (the run's end, before the recorder's
        last drain: the last statuses are published into the bag)."""
        return self.tap.drain(flush=True)

    def destroy_node(self):
        self.tap.close()                    # the last drain, processed
        self.write_flight()
        return super().destroy_node()

    def write_flight(self):
        """The flight recorder's captures into ``flight.path``: each a small MCAP bag
        ``<t>_<rule>`` of the monitor's stepped topics and its figure, listed in
        ``captures.json``; a folder that cannot be written is logged, never fatal (the
        run's verdict does not depend on it)."""
        caps = self.flight.finish()
        path = self.p['flight.path']
        if not caps or not path or getattr(self, '_flight_written', False):
            return
        self._flight_written = True
        import json
        import os
        import re

        from amb_ros.report.flight import plot_capture, write_capture
        names = {'state': state_joints(self.p), 'current': COILS, 'axial': AXIAL_COILS,
                 'radial': RADIAL_COILS}
        topics = {'state': (self.resolve_topic_name(TOPICS['state']), names['state'],
                            'position'),
                  'measured': (self.resolve_topic_name(TOPICS['sensor_position']),
                               list(AXES), 'position'),
                  'measured_current': (self.resolve_topic_name(TOPICS['sensor_current']),
                                       list(COILS), 'effort')}
        for key, topic in (('current', 'coil_current'), ('axial', 'axial_voltage'),
                           ('radial', 'radial_voltage')):
            topics[key] = (self.resolve_topic_name(TOPICS[topic]), names[key], 'effort')
        try:
            os.makedirs(path, exist_ok=True)
            index = []
            for j, cap in enumerate(caps, 1):
                what = re.sub(r'[^a-z0-9]+', '_', cap.rule.lower()).strip('_')[:40]
                base = os.path.join(path, '%.4f_%s' % (cap.t_ns * 1e-9, what or 'event'))
                if os.path.exists(base):        # two events of one kind at one step
                    base += '_%d' % j
                write_capture(cap, base, topics)
                plot_capture(cap, base + '.png', names)
                index.append(dict(cap.to_dict(), bag=base, png=base + '.png'))
            with open(os.path.join(path, 'captures.json'), 'w') as f:
                json.dump(index, f, indent=1)
        except OSError as e:
            self.get_logger().error('flight recorder: cannot write %s: %s' % (path, e))
            return
        self.get_logger().info('flight recorder: %d capture(s) in %s' % (len(caps), path))


def main(args=None):
    return node_main(Monitor, args)


if __name__ == '__main__':
    raise SystemExit(main())
