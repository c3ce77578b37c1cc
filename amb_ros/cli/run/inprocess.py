"""The whole stack (or a part of it) in one process, on one executor of a private
Context: built from the registry (``interfaces.NODES``), driven in batches of
callbacks, and ended with the recorder drained and the bag closed."""
import gc
import time

from amb_ros.interfaces import (BUILD_ORDER, CLOCK_OWNER, CONTROLLERS, NAMES, NODE, STACK,
                                left_out)
from amb_ros.nodes import bus as local_bus
from amb_ros.cli.run.namespace import Refused, node_args

STATE_TOPIC = '/' + NAMES['state']           # the end of its resolved name, in any namespace


def fault_order():
    """Whose fault is reported first: the plant's (it ends the run), then the bag's, then
    the others' in the registry's order."""
    return ('plant', 'recorder') + tuple(n for n in BUILD_ORDER
                                         if n not in ('plant', 'recorder'))


class Progress:
    def __init__(self, dt, quiet):
        self.dt, self.quiet = dt, quiet
        self.t0 = time.monotonic()
        self.next = self.t0 + 1.0
        self.k0 = 0

    def __call__(self, k, total, force=False):
        now = time.monotonic()
        if self.quiet or (now < self.next and not force):
            return
        rate = (k - self.k0) / max(now - (self.next - 1.0), 1e-9)
        self.k0, self.next = k, now + 1.0
        print('  t = %8.4f / %.4f s   %7.0f steps/s   real-time factor %.3f'
              % (k * self.dt, total * self.dt, rate, rate * self.dt), flush=True)


# the quiet that ends a drain once every stepped topic holds the run's last step [s]: what
# is still in flight then (the monitor's last statuses, the plant's report) comes in ms
QUIET_COMPLETE_S = 0.05


def drain_recorder(ex, rec, quiet_s, timeout, ok=lambda: True, listeners=(), k_end=None):
    """Spin ``ex`` until the recorder ``rec`` got nothing new for ``quiet_s`` (the
    messages still in flight at the end of a run), at most ``timeout`` s; once it holds
    steps 0 .. ``k_end`` (the plant's last) of every stepped topic it records, for
    QUIET_COMPLETE_S (``k_end``: the step, or a callable that gives it once known, else
    None). The other ``listeners`` of the same process (the registry's nodes that
    ``hold``: the monitor, the Foxglove server) hand on what they hold first, each time,
    so that the monitor's last statuses are in the bag and a viewer gets the last
    messages."""
    from amb_ros.interfaces import BY_NAME
    stepped = [name for t, name in rec.names.items() if BY_NAME[t].stepped]
    last_step = k_end if callable(k_end) else lambda: k_end
    t_end = time.monotonic() + timeout
    last, t_quiet = -1, time.monotonic()
    wait = quiet_s                     # the quiet that ends the drain
    while time.monotonic() < t_end and ok():
        ex.spin_once(timeout_sec=0.02)
        for n in listeners:
            n.flush()
        rec.drain()
        count = rec.bag.count
        n = sum(count.values())
        if n != last:
            last, t_quiet = n, time.monotonic()
        elif wait > QUIET_COMPLETE_S and stepped and last_step() is not None and all(
                count.get(name, 0) > int(last_step()) for name in stepped):
            wait = QUIET_COMPLETE_S
        if time.monotonic() - t_quiet > wait:
            return


# callbacks per InProcessStack.spin_once: 16 are about 1 ms of the loop, so a signal or a
# fault is acted on within about a millisecond
SPIN_BATCH = 16


class InProcessStack:
    """Every node of the stack in one process, on one executor of a private Context.

    ``nodes`` maps node names to node objects; ``spin_once()`` / ``spin_until(cond,
    timeout)`` drive them; ``close()`` destroys them (the recorder closes its bag)
    and shuts the Context down. Used by amb-run and by the integration tests.
    """

    def __init__(self, cfg, bag_dir=None, monitor=True, only=None, extra=None, namespace='/',
                 listeners=None, bus=True, join=(), hold=None):
        import rclpy
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        from amb_ros.nodes.base import overrides
        from amb_ros.nodes.executor import make_executor

        lockstep = cfg[CLOCK_OWNER]['mode'] == 'lockstep'
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, signal_handler_options=SignalHandlerOptions.NO)
        # the listeners take what the loop's nodes take (nodes.bus), not through DDS
        self.bus = local_bus.attach(self.ctx) if bus else None
        self.nodes = {}
        self.ex = None
        extra = extra or {}
        wanted = set(only or STACK) | set(join)   # join: nodes only built when asked
        wanted -= left_out(no_monitor=not monitor, no_record=bag_dir is None)
        if listeners is None:
            listeners = sum(NODE[n].listens for n in wanted)
        if self.bus is not None:
            self.bus.nodes = set(wanted)    # a topic published elsewhere stays on DDS
        try:
            for name in BUILD_ORDER:        # the registry's order: the plant last
                if name not in wanted:
                    continue
                spec = NODE[name]
                cls = spec.load()
                vals = dict(cfg[name])
                if name == 'recorder':
                    vals['path'] = str(bag_dir)
                if name == 'plant':
                    subs = listeners
                    if self.bus is not None:
                        # the state's listeners fed in the process subscribe no more
                        fed = self.bus.settle()
                        subs -= sum(n for t, n in fed.items() if t.endswith(STATE_TOPIC))
                    vals['min_subscribers'] = subs
                    vals['start_settle'] = 0.3 if subs > 1 else 0.0
                vals.update(extra.get(name, {}))
                ov = overrides(vals)
                if name != CLOCK_OWNER and lockstep:
                    ov.append(Parameter('use_sim_time', value=True))
                # ``hold``: what the plant's step 0 waits for (namespace.Probe), from its
                # first look, which its construction makes
                self.nodes[name] = cls(context=self.ctx, parameter_overrides=ov,
                                       cli_args=node_args(namespace), **(
                                           {'hold': hold} if name == CLOCK_OWNER and
                                           hold is not None else {}))
            if self.bus is not None:
                self.bus.settle()           # the plant's voltages
            self.ex = make_executor(self.ctx)
            for n in self.nodes.values():
                self.ex.add_node(n)
            # everything built so far lives as long as the run: keep it out of the
            # garbage collector's scans (about +15 % steps/s, bench/stack_bench.py)
            gc.freeze()
        except BaseException:
            self.close()
            raise

    @property
    def plant(self):
        return self.nodes['plant']

    def fault(self):
        """The first fault any node reports (the plant's first), else None."""
        for n in fault_order():
            f = getattr(self.nodes.get(n), 'fault', None)
            if f:
                return f
        return None

    def spin_once(self, timeout=0.1, more=SPIN_BATCH - 1, until=None):
        """One callback (waiting up to ``timeout``), then up to ``more`` that are ready
        at once, stopping early when ``until()`` holds: the caller's checks (signals,
        faults, progress) then run once per batch of callbacks, not per callback."""
        spin = self.ex.spin_once
        spin(timeout_sec=timeout)
        for _ in range(more):
            if until is not None and until():
                return
            spin(timeout_sec=0.0)

    def spin_until(self, cond, timeout):
        t_end = time.monotonic() + timeout
        while not cond() and time.monotonic() < t_end and self.ctx.ok():
            self.spin_once(0.05, until=cond)
        return cond()

    def drain(self, quiet_s=0.2, timeout=3.0):
        """Spin until the recorder got nothing new for ``quiet_s`` (messages in flight)."""
        rec = self.nodes.get('recorder')
        if self.ex is None:
            return
        listeners = [n for name, n in self.nodes.items() if NODE[name].holds]
        if rec is not None:
            plant = self.nodes.get('plant')
            k_end = plant.k if plant is not None and plant.finished else None
            drain_recorder(self.ex, rec, quiet_s, timeout, self.ctx.ok, listeners, k_end)
        else:
            for n in listeners:
                n.flush()

    def close(self):
        import rclpy
        if getattr(self, 'closed', False):
            return
        self.closed = True
        if self.ex is not None:
            self.ex.shutdown()
            self.ex = None
        for n in self.nodes.values():
            n.destroy_node()                # the recorder closes its bag here
        local_bus.detach(self.ctx)
        rclpy.try_shutdown(context=self.ctx)


def run_in_process(cfg, bag_dir, monitor, stop, progress, namespace='/', only=None,
                   listeners=None, join=(), probe=None):
    """The whole stack (or the nodes ``only``, the plant among them, with ``listeners``
    state subscribers in the whole stack) on one executor. Returns (steps, wall_s,
    fault, k_end, final, kept): ``kept`` what the recorder's bag writer was handed
    (``kept.Kept``), None without a recorder. ``probe``: amb-run's look for another
    publisher (namespace.Probe), which goes on beside the build; the plant's step 0
    waits for it, and ``namespace.Refused`` ends the run when it found one."""
    st = InProcessStack(cfg, bag_dir, monitor, only=only, namespace=namespace,
                        listeners=listeners, join=join, hold=probe)
    try:
        plant = st.plant
        if probe is not None:
            from amb_ros.nodes.gid_take import publisher_gid
            probe.own(publisher_gid(p) for n in st.nodes.values() for p in n.publishers)
        total = plant.n_end
        t0 = None
        k_start = 0
        fault = None
        while st.ctx.ok() and not plant.finished and stop.signum is None:
            st.spin_once(0.1, until=lambda: plant.finished or t0 is None and plant.started)
            if probe is not None and probe.done() and probe.found:
                raise Refused(probe.found)
            if t0 is None and plant.started:
                t0, k_start = time.monotonic(), plant.k
            progress(plant.k, total)
            fault = st.fault()
            if fault:
                break
        wall = time.monotonic() - t0 if t0 else 0.0
        st.drain()
        fault = st.fault()
        rec = st.nodes.get('recorder')
        final = plant.final()
        for n in CONTROLLERS:              # a sweep a controller stopped: its verdict too
            station = st.nodes[n].st if n in st.nodes else None
            if station is not None and station.injection_stop and \
                    'injection_stopped' not in final:
                final['injection_stopped'] = {'t': station.injection_stop_t,
                                              'text': station.injection_stop}
        return (plant.k - k_start, wall, fault, plant.k, final,
                rec.bag.kept if rec is not None else None)
    finally:
        st.close()                      # the recorder's last drain reaches its kept too
        rec = st.nodes.get('recorder')
        if rec is not None and rec.fault:
            stop.late_fault = rec.fault
