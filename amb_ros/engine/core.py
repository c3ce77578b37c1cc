"""The whole stack stepped in one deterministic schedule, without DDS: the engine of
``amb-run --engine core`` for batch work (studies, fault matrices, long runs).

It steps the very stations the nodes wrap (the registry's ``NodeSpec.station``:
``PlantStation``, ``SensorStation``, two ``ControllerStation``; a registered node's
station that listens is handed the messages of the topics it takes), in the order the
lockstep graph runs them: the plant's step k
(clock, state, coil currents), the sensors' answer (keyphasor, currents, position),
both controllers' voltages, then the plant integrates to k + 1. A trip is obeyed by
the other controller from the next step, as in the graph, where the plant waits for
both answers of a step before it publishes the next. There is no monitor: its
periodic statuses are the graph's only (the run summary does not read them).

The bag holds what the graph's bag holds, encoded the same way (the stepped topics,
``clock`` and ``amb/protection/trip`` byte for byte: ``test/test_engine.py``), with
the fault events on ``diagnostics`` (one status each, as the nodes name them). What a
graph only has on a wall clock is decided here at once: a controller that stops
answering (``fault.stop_at``) is declared silent at the step it went quiet (the graph
waits ``lockstep_timeout`` of wall time first).
"""
from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np

from amb_ros.cdr import JointStateCodec, clock_block, clock_bytes
from amb_ros.control.protection import describe
from amb_ros.engine import layout as ly
from amb_ros.interfaces import (BY_KEY, CONTROLLERS, LOOP, NAMES, NODE, STACK, TOPICS,
                                sweep_status)
from amb_ros.model.channels import COILS
from amb_ros.stack import state_joints

WRITE_BATCH = 256          # steps of messages written to the bag at once
# the messages of a step, in the order step() writes them after the clock
STEPPED = ('state', 'coil_current', 'keyphasor', 'sensor_current', 'sensor_position',
           'axial_voltage', 'radial_voltage')
COMPILING = "compiling the core engine's and the stations' steps (numba, once per machine)"


def _diag_bytes(stamp_ns: int, statuses: list) -> bytes:
    """A serialized diagnostic_msgs/DiagnosticArray of [(level, name, message, [(key,
    value)])] (rosbags' CDR: the bytes rclpy sends)."""
    from amb_ros.bag import typestore
    ts = typestore()
    Arr = ts.types['diagnostic_msgs/msg/DiagnosticArray']
    St = ts.types['diagnostic_msgs/msg/DiagnosticStatus']
    KV = ts.types['diagnostic_msgs/msg/KeyValue']
    Header = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    msg = Arr(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=''),
              status=[St(level=level, name=name, message=message, hardware_id='amb_ros',
                         values=[KV(key=k, value=v) for k, v in values])
                      for level, name, message, values in statuses])
    return bytes(ts.serialize_cdr(msg, 'diagnostic_msgs/msg/DiagnosticArray'))


ERROR, WARN = 2, 1


def trip_bytes(stamp_ns: int, trip: dict, by: str) -> bytes:
    """The ``amb/protection/trip`` message of a trip, as nodes.base.trip_message."""
    return _diag_bytes(stamp_ns, [(ERROR, 'amb_ros/%s/trip' % by, describe(dict(trip, by=by)),
                                   [(k, str(trip[k])) for k in ('rule', 'channel', 'value',
                                                                'limit', 't')])])


@runtime_checkable
class ListenerStation(Protocol):
    """The station of a registered node outside the loop (``interfaces.NodeSpec.station``):
    it names the topic keys it takes, is handed every message of them as the bytes a
    node would receive, and is closed at the end of the run."""

    topics: tuple

    def take(self, key: str, stamp_ns: int, raw: bytes) -> None:
        """One message of topic ``key`` stamped ``stamp_ns`` [ns]."""

    def close(self) -> None:
        """The run ended."""


class CoreStack:
    """The stack of a validated config ``cfg`` ({node: params}); ``bag_dir``: where to
    write the bag (None: no bag); ``keep``: without a bag, what it would hold kept in
    memory all the same (``kept.MemoryBag``: a study's case, summarised as with one)."""

    def __init__(self, cfg: dict, bag_dir: str | os.PathLike | None = None, compiled: bool = True,
                 keep: bool = False) -> None:
        self.cfg = cfg
        self.compiled = compiled           # the compiled step where it covers (fused)
        self.fused = None                  # its engine.fused.FusedLoop, once run
        p = cfg['plant']
        self.notes = []
        # the registry's stations (interfaces.NodeSpec.station) of the config's nodes: the
        # loop's, stepped in its schedule, and listeners, handed the messages they take
        self.stations = {n: NODE[n].build_station(cfg[n], self.notes.append)
                         for n in STACK if NODE[n].station and n in cfg}
        missing = [n for n in LOOP if n not in self.stations]
        if missing:
            raise ValueError('the core engine needs a station for %s (interfaces.NODES)'
                             % ', '.join(missing))
        self.plant, self.sensors = self.stations[LOOP[0]], self.stations[LOOP[1]]
        self.controllers = [self.stations[n] for n in CONTROLLERS]
        self.axial, self.radial = self.controllers       # the compiled step's two (fused)
        # per controller: its coils' offset and count in the plant's ten, its topic key
        self._answers = []
        for c in self.controllers:
            t = next(t for t in TOPICS if t.stepped and t.owner == c.name)
            self._answers.append((c, COILS.index(t.names[0]), len(t.names), t.key))
        self.listeners = [(n, st) for n, st in self.stations.items() if n not in LOOP]
        self._takers = {}                  # topic key -> the listeners' take functions
        for n, st in self.listeners:
            if not isinstance(st, ListenerStation):
                raise ValueError('the station of node %s is not a listener station: it needs '
                                 '`topics` (topic keys), `take(key, stamp_ns, raw)` and '
                                 '`close()` (engine.core.ListenerStation)' % n)
            for key in st.topics:
                if key not in BY_KEY:
                    raise ValueError('the station of node %s takes topic %r: not a topic '
                                     'key (%s)' % (n, key, ', '.join(BY_KEY)))
                self._takers.setdefault(key, []).append(st.take)
        self.dt = p['dt']
        self.dt_ns = int(round(self.dt * 1e9))
        self.n_end = int(round(p['duration'] / self.dt))
        self.clock_every = p['clock_every']
        self.silent_trip = p['silent_controller'] == 'trip'
        self.lockstep_timeout = p['lockstep_timeout']
        self.trips = []
        self._pending = []                 # trips of this step, obeyed from the next
        self.fault = None
        self.finished = False
        # the stepped topics' codecs (one layout each: the state's has the flexible
        # rotor's probe planes too)
        self.codecs = {t.key: JointStateCodec(list(state_joints(p) if t.key == 'state'
                                                   else t.names))
                       for t in TOPICS if t.stepped}
        self.enc_state = self.codecs['state'].encode
        self.enc_coils = self.codecs['coil_current'].encode
        self.enc_pos = self.codecs['sensor_position'].encode
        self.enc_key = self.codecs['keyphasor'].encode
        inj = next(((c, key) for c, _, _, key in self._answers if c.injection is not None),
                   (None, None))
        # the sweep's codec, and the topic of the voltages its message comes before
        self.codec_inj, self._inj_before = None, inj[1]
        if inj[0] is not None:
            self.codec_inj = JointStateCodec([cfg[inj[0].name]['injection.axis']])
        self.enc_inj = self.codec_inj.encode if self.codec_inj is not None else None
        self.bag = None
        if bag_dir is not None or keep:
            from amb_ros.bag import BagWriter
            from amb_ros.interfaces import BY_NAME
            from amb_ros.kept import Kept, MemoryBag
            topics = cfg['recorder']['topics']
            types = {'/' + t: BY_NAME[t].type for t in topics}
            if bag_dir is None:
                self.bag = MemoryBag(types)
            else:
                self.bag = BagWriter(str(bag_dir), types)
                self.bag.kept = Kept(types)    # the summary's, without reading the bag back
            # topic key -> the recorded topic it is written to
            self._record = {k: '/' + n for k, n in NAMES.items() if n in topics}
            # per topic: the messages not yet written and their log times (the wall time
            # of the run's start plus the sim time, plus the order within a step)
            self._out = {'/' + t: ([], []) for t in topics}
            self._t0 = time.time_ns()
            self._seq = 0

    # ------------------------------------------------------------------ recording
    def _write(self, key, raw):
        for take in self._takers.get(key, ()):
            take(key, self.plant.k * self.dt_ns, raw)
        topic = self._record.get(key) if self.bag is not None else None
        if topic is not None:
            raws, times = self._out[topic]
            self._seq += 1
            raws.append(raw)
            times.append(self._t0 + self.plant.k * self.dt_ns + self._seq)
            if len(raws) >= WRITE_BATCH:
                self.bag.write_batch(topic, raws, times)
                raws.clear()
                times.clear()

    def _record_block(self, k0, rows, cols):
        """The messages of the compiled steps k0, k0 + 1, ... (``rows``: loop_kernel's OUT;
        ``cols``: each topic's (position, velocity, effort) column spans in it), written
        as ``step`` would write them one at a time (the same bytes, log times and order
        within each topic)."""
        if self.bag is None:
            return
        order = [k for k in STEPPED if k in self._record]
        m = len(rows)
        ks = k0 + np.arange(m, dtype=np.int64)
        ns = ks * self.dt_ns
        clock = (ks % self.clock_every == 0) if 'clock' in self._record else np.zeros(m, bool)
        # the sweep's messages (their steps), each just before its controller's voltages
        inj = np.zeros(m, np.int64)
        if self.codec_inj is not None and 'injection' in self._record:
            inj = (rows[:, ly.O_INJ_ON] != 0.0).astype(np.int64)
        at = STEPPED.index(self._inj_before) if self._inj_before else len(STEPPED)
        before = sum(1 for k in order if STEPPED.index(k) < at)   # topics written before it
        per = len(order) + clock.astype(np.int64) + inj        # messages per step
        base = self._seq + np.cumsum(per) - per               # the _seq before each step
        log0 = self._t0 + ns
        if clock.any():
            topic = self._record['clock']
            self._flush_topic(topic)
            self.bag.write_block(topic, clock_block(ns[clock]), log0[clock] + base[clock] + 1)
        if inj.any():
            on = inj != 0
            topic = self._record['injection']
            self._flush_topic(topic)
            o = ly.O_INJ
            fields = [rows[on, o:o + 1], rows[on, o + 1:o + 2], rows[on, o + 2:o + 3]]
            self.bag.write_values(topic, self.codec_inj, ns[on], fields,
                                  (log0 + base + clock + before + 1)[on])
        for idx, key in enumerate(order):
            topic = self._record[key]
            self._flush_topic(topic)
            fields = [None if c is None else rows[:, c[0]:c[1]] for c in cols[key]]
            # encoded into the bag, or kept as values by a MemoryBag (no bytes)
            self.bag.write_values(topic, self.codecs[key], ns, fields,
                                  log0 + base + clock + idx + 1 + (inj if idx >= before
                                                                   else 0))
        self._seq += int(per.sum())

    def _flush_topic(self, topic):
        raws, times = self._out[topic]
        if raws:
            self.bag.write_batch(topic, raws, times)
            raws.clear()
            times.clear()

    def _flush(self):
        if self.bag is not None:
            for topic, (raws, times) in self._out.items():
                if raws:
                    self.bag.write_batch(topic, raws, times)
                    raws.clear()
                    times.clear()

    def _fault_status(self, ns, name, events):
        for ev in events:
            self._write('diagnostics', _diag_bytes(ns, [(WARN, name, 'fault injected at t = '
                                                        '%.4f s: %s' % ev, [])]))

    def _trip(self, ns, trip, by):
        """A trip sent: recorded, and obeyed by the other controllers once this step's
        answers are in (``_obey``), as in the graph."""
        trip = dict(trip, by=by)
        if len(self.trips) < 8 and trip not in self.trips:
            self.trips.append(trip)
        self._write('trip', trip_bytes(ns, trip, by))
        self._pending.append(trip)

    def _obey(self):
        for trip in self._pending:
            for c in self.controllers:
                if c.name != trip['by']:
                    c.obey(trip)
        self._pending.clear()

    # ------------------------------------------------------------------ the schedule
    def step(self) -> bool:
        """Step k: publish, measure, control, integrate. False once the run ended."""
        pl = self.plant
        k = pl.k
        ns = k * self.dt_ns
        if k % self.clock_every == 0:
            self._write('clock', clock_bytes(ns))
        pos, vel, cur = pl.outputs()
        self._write('state', self.enc_state(ns, pos, vel))
        self._write('coil_current', self.enc_coils(ns, (), (), cur))
        mp, mv, mc, key, events = self.sensors.measure(ns, pos, vel, cur)
        self._fault_status(ns, 'amb_ros/sensors/fault', events)
        self._write('keyphasor', self.enc_key(ns, [key[0]], [key[1]]))
        self._write('sensor_current', self.enc_coils(ns, (), (), mc))
        self._write('sensor_position', self.enc_pos(ns, mp, mv))
        for c, off, n, topic in self._answers:
            if off in pl.dead:
                continue
            out = c.step(ns, mp, mv, mc if c.use_current else (), key)
            if out.halted:
                self._fault_status(ns, 'amb_ros/%s/fault' % c.name, [(
                    ns * 1e-9, '%s stops answering (fault.stop_at)' % c.name)])
            if out.trip is not None:
                self._trip(ns, out.trip, c.name)
            if out.injection is not None:
                self._write('injection', self.enc_inj(ns, [out.injection[0]],
                                                      [out.injection[1]], [out.injection[2]]))
            if out.injection_stopped is not None:
                self.notes.append(out.injection_stopped)
                self._write('diagnostics', _diag_bytes(ns, [(
                    ERROR, sweep_status(c.name), out.injection_stopped, [])]))
            if out.failure is not None:
                self.fault = out.failure
                return False
            if out.voltages is None:       # halted: silent from now on
                if not self.silent_trip:
                    self.fault = ('lockstep fault: %s stopped answering at step %d (t = %.6f '
                                  's)' % (c.name, k, k * self.dt))
                    return False
                pl.silence(off, n)
                self._trip(ns, {'rule': 'silent controller', 'channel': c.name,
                                'value': self.lockstep_timeout,
                                'limit': self.lockstep_timeout, 't': k * self.dt}, 'plant')
                continue
            pl.set_voltages(off, out.voltages)
            self._write(topic, self.codecs[topic].encode(ns, (), (), out.voltages))
        self._obey()
        if k >= self.n_end:                # the last step is answered, not integrated
            self.finished = True
            return False
        res = pl.advance(lambda evs: self._fault_status(ns, 'amb_ros/plant/fault', evs))
        if res.failure is not None:
            self.fault = res.failure
            return False
        if res.trip is not None:           # it reaches the controllers before step k + 1
            self._trip(pl.k * self.dt_ns, res.trip, 'plant')
            self._obey()
        return True

    def _fused(self):
        """engine.fused.FusedLoop when the compiled step may cover this stack, else None."""
        if not self.compiled or self.plant.model.theta_index is None:
            return None
        from amb_ros.engine.fused import FusedLoop, covers
        if covers(self) is not None:
            return None
        return FusedLoop(self)

    def run(self, stop: Callable[[], bool] = lambda: False,
            progress: Callable[[int, int], object] | None = None,
            say: Callable[[str], object] | None = None) -> None:
        """Step to the end (or until ``stop()``); ``progress(k, n)`` now and then. Where
        the compiled step covers the scenario (engine.fused) it takes the steps at
        which nothing is reported, the stations the others; ``say(text)`` is told when
        it must be compiled first (once per machine)."""
        user_stop = stop

        def stop():                        # a bag that cannot be written ends the run too
            return user_stop() or (self.bag is not None and self.bag.error is not None)
        fused = self.fused = self._fused()
        if fused is not None:
            from amb_ros.engine.fused import covers, fault_limit
            from amb_ros.engine.loop_kernel import cache_ready
            if say is not None and not cache_ready():
                say(COMPILING)
        while not stop():
            if fused is not None and covers(self) is None:
                lim = fault_limit(self)
                k_stop = self.n_end if lim is None else min(self.n_end, lim)
                fused.enter()
                try:
                    while not stop() and fused.block(k_stop):
                        if progress is not None:
                            progress(int(fused.CI[ly.CI_K]), self.n_end)
                finally:
                    fused.leave()
                if stop():
                    break
            if not self.step():
                break
            if progress is not None and self.plant.k % 1000 == 0:
                progress(self.plant.k, self.n_end)

    def final(self) -> dict:
        """The plant's final report, as the run summary reads it."""
        out = self.plant.final()
        out.update({'invalid_commands': 0, 'repeated_commands': 0, 'fault': self.fault,
                    'trips': list(self.trips)})
        return out

    def close(self) -> None:
        try:
            if self.bag is not None:
                self._flush()
                self.bag.close()
        finally:
            for _, st in self.listeners:
                st.close()


def run_core(cfg: dict, bag_dir: str | os.PathLike | None, stop: object,
             progress: Callable[[int, int], object] | None,
             say: Callable[[str], object] | None = None, keep: bool = False) -> tuple:
    """amb-run --engine core: (steps, wall_s, fault, k_end, final, kept), as the graph's
    runs give them (``kept``: what the bag writer was handed, ``kept.Kept``, or None);
    ``say``: see CoreStack.run; ``keep``: see CoreStack."""
    st = CoreStack(cfg, bag_dir, keep=keep)
    t0 = time.monotonic()
    try:
        st.run(lambda: stop.signum is not None, progress, say)
    finally:
        st.close()
    wall = time.monotonic() - t0
    fault = st.fault or (st.bag.error if st.bag is not None else None)
    return st.plant.k, wall, fault, st.plant.k, st.final(), st.bag and st.bag.kept


def warm() -> bool:
    """Compile the core engine's compiled step and the stations' (what the loop nodes
    step through; numba, once per machine; later calls load them from the disk cache)
    by a 10 ms run of the default stack without a bag. Returns True when the compiled
    step ran (False: numba is not installed, or the default stack is not one it
    covers)."""
    from amb_ros.stack import load_stack
    cfg = load_stack([])
    cfg['plant'] = dict(cfg['plant'], duration=0.01, kernel='compiled')
    st = CoreStack(cfg)
    for s in [st.plant, st.sensors] + st.controllers:
        s.use_compiled()                   # loads (or compiles) the stations' kernels
    st.run()
    return st.fused is not None and st.fused.steps > 0


def compile_once(say: Callable[[str], object] | None = None) -> None:
    """``warm()`` when numba's disk cache has no entry for the compiled step yet, after
    ``say(COMPILING)``: what a study's parent, a graph run and the test session run
    before their worker processes or nodes start, so that they load it instead of each
    compiling it (a node compiling would stall its first steps)."""
    from amb_ros.engine.loop_kernel import cache_ready
    if cache_ready():
        return
    if say is not None:
        say(COMPILING)
    warm()
