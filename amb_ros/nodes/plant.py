"""plant: the simulated rotor. Owns sim time; publishes ``clock``, the true state and
the coil currents of step k; applies the controllers' voltages of step k.

Lockstep (default): it integrates to k+1 only when ``amb/axial/voltage`` and
``amb/radial/voltage`` stamped t_k both arrived valid (amb_ros.nodes.inbox: names,
lengths, finite values; a command stamped ahead of the plant is refused and
counted, one stamped behind is a repeat). Before step 0 it waits until its
listeners and both controllers are matched (``min_subscribers``, by name with
``listener_nodes``: a foreign reader does not count, ``start_settle``);
while waiting for an answer it re-publishes step k every 0.25 s (a late joiner);
after ``lockstep_timeout`` it reports a fault naming the missing command, and, if
invalid commands arrived on that topic, the topic and the reason (log,
``diagnostics``, exit 1) instead of hanging. A rotor state that ever becomes
non-finite is a fault too. Real time: a wall timer of period dt / realtime_factor
advances with the latest valid commands.
"""
import json
import os
import select
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from amb_ros.model.channels import AXIAL_COILS, COILS, RADIAL_COILS
from amb_ros.cdr import JointStateCodec, clock_bytes
from amb_ros.nodes.base import (BOUND_VELOCITY, QOS, TOPICS, InputHealth, declare_schema,
                                  node_main, read_trip, set_stamp,
                                  trip_message, wall_timer)
from amb_ros.nodes.bus import forwarder, own_publisher, release
from amb_ros.nodes.live import live_parameters
from amb_ros.nodes.inbox import HISTORY, Inbox
from amb_ros.params import NODE_SCHEMAS
from amb_ros.engine.plant_station import PlantStation
from amb_ros.stack import state_joints

REPUBLISH_S = 0.25
MAX_TRIPS = 8                      # trips kept for the final report
# amb-run --processes starts the plant beside the other nodes (its imports and its
# discovery overlap theirs) but holds its step 0 until amb-run's recorder has matched
# every other node's publishers: a line on the plant's stdin (StartHold)
HOLD_ENV = 'AMB_PLANT_HOLD'


class StartHold:
    """Whether step 0 waits for amb-run's word: with ``AMB_PLANT_HOLD=stdin`` in the
    environment, until a line arrives on stdin (an end of file without it holds on: the
    parent is gone, and its death ends this process too). Without it, never."""

    def __init__(self, env=os.environ):
        self.fd = 0 if env.get(HOLD_ENV) == 'stdin' else None
        self.eof = False

    def held(self):
        """True while the word has not come (a look without waiting)."""
        if self.fd is None:
            return False
        if self.eof or not select.select([self.fd], [], [], 0)[0]:
            return True
        if os.read(self.fd, 64):
            self.fd = None
            return False
        self.eof = True
        return True


class Plant(Node):
    def __init__(self, hold=None, **kw):
        """``hold``: what step 0 waits for (an object whose ``held()`` says so: amb-run's
        look for another stack, cli.run.namespace.Probe); default ``StartHold()``."""
        super().__init__('plant', start_parameter_services=False, **kw)
        schema = NODE_SCHEMAS['plant']
        self.params = p = declare_schema(self, schema)
        self.live = live_parameters(self, schema, self.params, self._prepare)
        # the model, its state, faults, over-current trip and contacts (ROS-free)
        self.st = PlantStation(p, BOUND_VELOCITY)
        if p['kernel'] == 'compiled':
            self.st.use_compiled()      # engine.station_kernels
        self.dt = p['dt']
        self.dt_ns = int(round(self.dt * 1e9))
        self.n_end = int(round(p['duration'] / self.dt)) if p['duration'] > 0 else None
        self.clock_every = p['clock_every']
        self.got_axial = self.got_radial = -1
        self.finished = False
        self.fault = None
        self.late = 0                      # realtime: steps taken without a fresh command
        self.repeats = 0                   # answers to a step already taken
        self.overdue = None                # the step found overdue at the last look
        self.pub_clock = self.create_publisher(Clock, TOPICS['clock'], QOS)
        self.pub_state = own_publisher(self, self.create_publisher(JointState,
                                                                   TOPICS['state'], QOS))
        self.pub_cur = own_publisher(self, self.create_publisher(JointState,
                                                                 TOPICS['coil_current'], QOS))
        self.pub_diag = self.create_publisher(DiagnosticArray, TOPICS['diagnostics'], QOS)
        self.pub_trip = self.create_publisher(DiagnosticArray, TOPICS['trip'], QOS)
        # every trip of the run (its own included) for the final report: the summary
        # names the trip without a bag (a trip is rare: no cost per step)
        self.trips = []
        self.create_subscription(DiagnosticArray, TOPICS['trip'], self.on_trip, QOS, raw=True)
        self.sub_axial = self.create_subscription(JointState, TOPICS['axial_voltage'],
                                                  self.on_axial, QOS, raw=True)
        self.sub_radial = self.create_subscription(JointState, TOPICS['radial_voltage'],
                                                   self.on_radial, QOS, raw=True)
        # the in-process listeners' source of the voltages (nodes.bus), or None
        self.fwd = {0: forwarder(self, self.sub_axial.topic_name),
                    2: forwarder(self, self.sub_radial.topic_name)}
        self.in_axial = Inbox.of('axial_voltage', self.sub_axial.topic_name, AXIAL_COILS, p,
                                 self.dt_ns)
        self.in_radial = Inbox.of('radial_voltage', self.sub_radial.topic_name, RADIAL_COILS,
                                  p, self.dt_ns)
        self.health = InputHealth(self, (self.in_axial, self.in_radial), self.pub_diag)
        self.enc_state = JointStateCodec(list(state_joints(p))).encode
        self.enc_cur = JointStateCodec(COILS).encode
        self.mode = p['mode']
        self.t_progress = time.monotonic()
        self.t_pub = None                  # nothing published before the start gate opens
        self.started = False
        self.min_subs = p['min_subscribers']
        self.listener_nodes = {x for x in p['listener_nodes'] if x}
        self.settle = p['start_settle']
        self.gate_since = None
        self.hold = StartHold() if hold is None else hold
        if self.mode == 'realtime':
            wall_timer(self, self.dt / p['realtime_factor'], self.on_tick)
        wall_timer(self, 0.05, self.on_watchdog)
        self.get_logger().info(
            'plant: %s model, dt %g s, %d RK4 sub-steps, %s, %s; waiting for %d listeners and '
            'both controllers' % (p['model'], self.dt, self.st.substeps, self.mode,
                                  'duration %g s' % p['duration'] if self.n_end else
                                  'no end (duration 0)', self.min_subs))
        self.on_watchdog()

    def _prepare(self, new, old):
        """A live set (on-set): the schema has checked every value, and what it changes
        is cheap to build, so the step that puts it in force builds it, in the loop."""
        return [lambda: self.st.rebuild(new)]

    # the station's step and state, as the stacks, benches and tests read them
    @property
    def k(self):
        return self.st.k

    @property
    def s(self):
        return self.st.s

    @property
    def model(self):
        return self.st.model

    @property
    def theta_index(self):
        return self.st.theta_index

    # ---------------------------------------------------------------- publish
    def publish(self):
        ns = self.k * self.dt_ns
        if self.k % self.clock_every == 0:
            self.pub_clock.publish(clock_bytes(ns))
        pos, vel, cur = self.st.outputs()
        self.pub_state.publish(self.enc_state(ns, pos, vel))
        self.pub_cur.publish(self.enc_cur(ns, (), (), cur))
        self.t_pub = time.monotonic()

    def _fault_events(self, events):
        for ev in events:
            self.get_logger().warning('fault injected at t = %.4f s: %s' % ev)
            self.report(DiagnosticStatus.WARN, 'fault injected at t = %.4f s: %s' % ev,
                        name='amb_ros/plant/fault')

    def advance(self):
        out = self.st.advance(self._fault_events)
        if out.failure is not None:
            self.fail(out.failure)
            return
        self.t_progress = time.monotonic()
        trip = out.trip
        if trip is not None:
            self.get_logger().error('amplifier over-current trip at t = %.4f s: %s %.4g A '
                                    '> %.4g A for %g s' % (
                                        trip['t'], trip['channel'], trip['value'],
                                        trip['limit'], self.params['amplifier.current_time']))
            self.pub_trip.publish(trip_message(self.k * self.dt_ns, trip, 'plant'))
        self.publish()
        if self.n_end is not None and self.k >= self.n_end:
            self.finish()

    # ---------------------------------------------------------------- commands
    def on_trip(self, raw):
        trip = read_trip(raw)
        if trip is not None and len(self.trips) < MAX_TRIPS and trip not in self.trips:
            self.trips.append(trip)

    def on_axial(self, raw):
        self._command(self.in_axial, raw, 0, 2)

    def on_radial(self, raw):
        self._command(self.in_radial, raw, 2, 8)

    def _command(self, inbox, raw, offset, n):
        """Valid voltages for coils offset..offset+n of the step they are stamped with."""
        fwd = self.fwd[offset]
        if fwd is not None:
            fwd(raw, time.time_ns(), None)
        if self.finished:
            return
        if self.live.pending:              # accepted live sets: in force from this step
            self.live.apply(self.k * self.dt_ns)
        msg = inbox.take(raw)
        if msg is None:
            return
        k = msg[0] // self.dt_ns
        got = self.got_axial if offset == 0 else self.got_radial
        if k > self.k:
            inbox.refuse('future stamp: step %d while the plant is at step %d' % (k, self.k))
            return
        if k < self.k - HISTORY:
            self.repeats += 1              # too old to compare: an answer to an old step
            return
        if not inbox.agree(msg):
            self.fail(inbox.conflict)
            return
        if k <= got or (self.mode != 'realtime' and k < self.k):
            self.repeats += 1              # an answer to a re-published or earlier step
            return
        self.st.set_voltages(offset, msg[3][:n])
        if offset == 0:
            self.got_axial = k
        else:
            self.got_radial = k
        if self.mode != 'realtime' and self._both(k):
            if self.started or self.gate_open():
                self.started = True
                self.advance()

    def _both(self, k):
        """Both commands of step k in (a controller declared silent counts as in)."""
        dead = self.st.dead
        return (self.got_axial == k or 0 in dead) and (self.got_radial == k or 2 in dead)

    def listeners(self):
        """The state's matched subscriptions that step 0 may go out to. With
        ``listener_nodes``, none until each of those nodes (in this namespace) has a
        subscription on the topic and every subscription the graph lists is matched: a
        foreign reader there first (a ``ros2 topic echo``, a forger's) never stands in
        for the recorder, whose first steps would then be lost."""
        n = self.pub_state.get_subscription_count()
        want = self.listener_nodes
        if not want:
            return n
        infos = self.get_subscriptions_info_by_topic(self.pub_state.topic_name)
        ns = self.get_namespace()
        have = {i.node_name for i in infos if i.node_namespace == ns}
        return n if want <= have and n >= len(infos) else 0

    def gate_open(self):
        """Before step 0: amb-run's word if it holds the plant (its start-up time counts
        from that word), enough listeners and both controllers matched, then a settle."""
        if self.hold.held():
            self.t_progress = time.monotonic()
            return False
        if self.listeners() < self.min_subs or \
                self.count_publishers(self.sub_axial.topic_name) < 1 or \
                self.count_publishers(self.sub_radial.topic_name) < 1:
            self.gate_since = None
            return False
        now = time.monotonic()
        if self.gate_since is None:
            self.gate_since = now
        return now - self.gate_since >= self.settle

    # ---------------------------------------------------------------- timers
    def on_tick(self):
        if self.finished or self.t_pub is None:
            return
        if self.got_axial < self.k - 1 or self.got_radial < self.k - 1:
            self.late += 1
        self.started = self.started or (self.got_axial >= 0 and self.got_radial >= 0)
        self.advance()

    def on_watchdog(self):
        if self.finished:
            return
        if self.live.pending:              # a set while no command comes (start-up, a stall)
            self.live.apply(self.k * self.dt_ns)
        self.health.stamp_ns = self.k * self.dt_ns
        now = time.monotonic()
        if self.t_pub is None:             # step 0 goes out once the listeners are there
            if self.gate_open():
                self.t_progress = now
                self.publish()
            elif now - self.t_progress > self.params['startup_timeout']:
                n = self.listeners()
                missing = ['%d of %d listeners on %s' % (n, self.min_subs,
                                                         self.pub_state.topic_name)
                           ] if n < self.min_subs else []
                missing += ['a publisher on %s (%s)' % (t.topic_name, who) for t, who in (
                    (self.sub_axial, 'axial_controller'), (self.sub_radial, 'radial_controller'))
                    if self.count_publishers(t.topic_name) < 1]
                self.fail('start-up fault: within %.3g s, still missing %s' % (
                    self.params['startup_timeout'], '; '.join(missing) or 'the settle time'))
            return
        if self.mode == 'realtime':
            return
        idle = now - self.t_progress
        # from the live parameters: lockstep_timeout can be changed with ros2 param set
        limit = self.params['lockstep_timeout' if self.started else 'startup_timeout']
        if idle > limit and self.overdue != self.k:
            # judged at the next look: when this process itself was held up (a slow or
            # loaded machine), what arrived meanwhile is taken first, and a peer that did
            # answer is never called silent
            self.overdue = self.k
            return
        if idle > limit and self.started and self.params['silent_controller'] == 'trip':
            self.silent(limit)
        elif idle > limit:
            missing = []
            for ib, who, got in ((self.in_axial, 'axial_controller', self.got_axial),
                                 (self.in_radial, 'radial_controller', self.got_radial)):
                if got != self.k:
                    missing.append('%s (%s)%s' % (
                        ib.topic, who, ': its messages were refused, %s' % ib.summary()
                        if ib.invalid else ''))
            self.fail('lockstep fault: no valid %s for step %d (t = %.6f s) within %.3g s' % (
                ' and no '.join(missing) or 'progress', self.k, self.k * self.dt, limit))
        elif self.started and self._both(self.k):
            pass                           # both answers in: advance() runs on the second
        elif not self.started and self.got_axial == self.k == self.got_radial \
                and self.gate_open():
            self.started = True
            self.advance()
        elif now - self.t_pub > REPUBLISH_S:
            self.publish()                 # a late joiner, a restarted node

    def silent(self, limit):
        """A controller silent for ``limit``: the amplifiers of its coils switch off (their
        command watchdog), a trip goes out, and lockstep goes on without it."""
        for off, got, who, n in ((0, self.got_axial, 'axial_controller', 2),
                                 (2, self.got_radial, 'radial_controller', 8)):
            if got != self.k and off not in self.st.dead:
                self.st.silence(off, n)
                trip = {'rule': 'silent controller', 'channel': who, 'value': limit,
                        'limit': limit, 't': self.k * self.dt}
                self.get_logger().error('%s silent for %.3g s at t = %.4f s: its amplifiers '
                                        'switch off (silent_controller: trip)' % (
                                            who, limit, self.k * self.dt))
                self.pub_trip.publish(trip_message(self.k * self.dt_ns, trip, 'plant'))
        self.t_progress = time.monotonic()
        if self._both(self.k):
            self.advance()

    def fail(self, message):
        self.fault = message
        self.get_logger().error(message)
        self.report(DiagnosticStatus.ERROR, message)
        self.finished = True

    def destroy_node(self):
        self.live.destroy()
        release(self)                      # another node may feed its topics to the listeners
        return super().destroy_node()

    def finish(self):
        self.finished = True
        msg = 'finished at t = %.6f s after %d steps' % (self.k * self.dt, self.k)
        self.report(DiagnosticStatus.OK, msg)
        self.get_logger().info(msg + (', %s' % self.health.text() if self.health.invalid
                                      else ''))

    def final(self):
        """What the run summary needs without a bag: end state, contacts, inputs."""
        out = self.st.final()
        out.update({'invalid_commands': self.health.invalid,
                    'repeated_commands': self.repeats, 'fault': self.fault,
                    'trips': list(self.trips)})
        return out

    def report(self, level, message, name='amb_ros/plant'):
        arr = DiagnosticArray()
        set_stamp(arr.header.stamp, self.k * self.dt_ns)
        st = DiagnosticStatus(level=level, name=name, message=message,
                              hardware_id='amb_ros')
        fin = self.final()
        st.values = [KeyValue(key='step', value=str(self.k)),
                     KeyValue(key='late_commands', value=str(self.late)),
                     KeyValue(key='contact_steps', value=str(self.st.contacts)),
                     KeyValue(key='last_contact_step', value=str(self.st.last_contact)),
                     KeyValue(key='invalid_commands', value=str(self.health.invalid)),
                     KeyValue(key='positions', value=' '.join('%.9e' % x
                                                              for x in fin['positions'])),
                     KeyValue(key='trips', value=json.dumps(fin['trips']))]
        if 'backup_bearing' in fin:
            for k, v in fin['backup_bearing'].items():
                st.values.append(KeyValue(key='backup_bearing.' + k, value=json.dumps(
                    v)[:65536] if k == 'touchdowns' else ' '.join('%.6g' % x for x in v)
                    if isinstance(v, list) else str(v)))
        arr.status = [st]
        self.pub_diag.publish(arr)


def main(args=None):
    return node_main(Plant, args)


if __name__ == '__main__':
    raise SystemExit(main())
