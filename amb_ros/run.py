"""amb-run: start, supervise and report the whole amb_ros stack from one YAML.

  amb-run [--config config/default.yaml] [--duration S] [--mode lockstep|realtime]
          [--processes] [--namespace NS] [--record DIR] [--plots DIR] [--seed N]
          [--out runs]

Builds plant, sensors, axial and radial controllers, monitor and a bag recorder
from one ROS params file, runs them in one process on one executor (default) or
one process per node (--processes), prints progress (sim time, steps/s, real-
time factor), then a summary, and writes into a run folder: the validated
params.yaml, the bag (MCAP), PNG plots, summary.txt and summary.json.

Discovery stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) unless
the environment says otherwise. The stack refuses to start beside another
publisher on its topics (another stack in the same namespace: give each its own
--namespace).

Exit codes: 0 the rotor levitated and stayed clear of the backup bearing (for the
linear 1991 model: the run completed) and every step was recorded; 1 it did not,
a node faulted or crashed, or the bag could not be written (a full disk: the bag is
closed readable up to its last complete message); 2 bad input (one line naming
the key, value and allowed range, before anything is created); 130/143 stopped
by SIGINT/SIGTERM (the bag is closed and readable up to the stop; further signals
are quiet).
"""
import argparse
import gc
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


from amb_ros.config import ConfigError
from amb_ros.entry import command, signals_blocked
from amb_ros.interfaces import BY_NAME, NAMES

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_TRIPPED = 0, 1, 2, 3
# the nodes of --processes, one child each (amb_ros.entry: quiet on a signal at any time)
PROCESS_NODES = ('plant', 'sensors', 'axial_controller', 'radial_controller', 'monitor')


def default_config():
    """config/default.yaml of the source tree, else of the installed share directory."""
    here = Path(__file__).resolve().parent.parent / 'config' / 'default.yaml'
    if here.is_file():
        return str(here)
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory('amb_ros'), 'config', 'default.yaml')
    except Exception:   # noqa: BLE001 - no ament index: report the source path
        return str(here)


def parse_args(argv):
    ap = argparse.ArgumentParser(prog='amb-run', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split('\n\n', 1)[1])
    ap.add_argument('--config', default=None, action='append', metavar='FILE',
                    help='ROS params file (default: the package\'s config/default.yaml); '
                    'repeated, later files override earlier ones (a scenario over a base, as '
                    'repeated --params-file)')
    ap.add_argument('--faults', metavar='DIR', help='the fault matrix: run every scenario '
                    'DIR/*.yaml over the config, print a table (fault, detected after, '
                    'action, outcome, peak orbit, peak contact force), write it as JSON '
                    'and the plots of each case into the run folder')
    ap.add_argument('--jobs', type=int, default=1, metavar='N',
                    help='with --faults: run N cases at once, each in a process and a '
                    'namespace of its own (default 1; the results do not depend on it)')
    ap.add_argument('--duration', type=float, help='simulated time [s] (default: plant.duration '
                    'of the config)')
    ap.add_argument('--mode', choices=('lockstep', 'realtime'), help='default: plant.mode')
    ap.add_argument('--processes', action='store_true', help='one process per node')
    ap.add_argument('--namespace', metavar='NS', default='/', help='ROS namespace of the '
                    'whole stack: every node and topic under it (default: /)')
    ap.add_argument('--record', metavar='DIR', help='bag directory (default: RUN/bag)')
    ap.add_argument('--plots', metavar='DIR', help='plot directory (default: RUN/plots)')
    ap.add_argument('--seed', type=int, help='sensor noise seed (default: sensors.seed)')
    ap.add_argument('--out', default='runs', help='parent of the run folder (default: runs)')
    ap.add_argument('--no-monitor', action='store_true', help='leave the monitor out '
                    '(benchmarks)')
    ap.add_argument('--no-record', action='store_true', help='no bag, no plots (benchmarks)')
    ap.add_argument('--nodes', metavar='LIST', help='run only these nodes here, e.g. '
                    'plant,sensors,recorder on one host and axial_controller,'
                    'radial_controller,monitor on another (same config and ROS_DOMAIN_ID; '
                    'the side with the plant writes the run folder); default: all')
    ap.add_argument('--quiet', action='store_true', help='no progress lines')
    ap.add_argument('--json', action='store_true', help='print the summary as one JSON object')
    return ap.parse_args(argv)


def configure(a):
    """Validated {node: params} with the command-line overrides applied."""
    from amb_ros.stack import load_stack
    paths = a.config or [default_config()]
    cfg = load_stack(paths if len(paths) > 1 else paths[0])
    path = ' + '.join(paths)
    if a.duration is not None:
        if not (a.duration > 0 and a.duration <= 1e6):
            raise ConfigError('--duration = %r is out of range: allowed (0, 1e6] s'
                              % a.duration)
        cfg['plant']['duration'] = a.duration
    if cfg['plant']['duration'] <= 0:
        raise ConfigError('%s: plant.duration = 0 runs forever; give --duration SECONDS'
                          % path)
    if a.mode:
        cfg['plant']['mode'] = a.mode
    if a.seed is not None:
        if not 0 <= a.seed < 2 ** 31:
            raise ConfigError('--seed = %d is out of range: allowed 0..2147483647' % a.seed)
        cfg['sensors']['seed'] = a.seed
    a.namespace = check_namespace(a.namespace)
    if not 1 <= a.jobs <= 64:
        raise ConfigError('--jobs = %d is out of range: allowed 1..64 (cases at once, with '
                          '--faults)' % a.jobs)
    if a.jobs > 1 and not a.faults:
        raise ConfigError('--jobs runs fault-matrix cases at once: give --faults DIR too')
    stack_nodes = [n for n in PROCESS_NODES if not (a.no_monitor and n == 'monitor')] + (
        [] if a.no_record else ['recorder'])
    if a.nodes is None:
        a.local = list(stack_nodes)
    else:
        names = [x.strip() for x in a.nodes.split(',') if x.strip()]
        bad = [x for x in names if x not in stack_nodes]
        if bad or not names or len(set(names)) != len(names):
            raise ConfigError('--nodes = %r: allowed distinct names of %s' % (
                a.nodes[:200], ', '.join(stack_nodes)))
        if a.processes:
            raise ConfigError('--nodes runs its nodes in one process: leave out --processes')
        if 'recorder' in names and 'plant' not in names:
            raise ConfigError('--nodes = %r: the recorder runs beside the plant (that side '
                              'writes the run folder)' % a.nodes[:200])
        a.local = names
    a.stack_nodes = stack_nodes
    a.split = set(a.local) != set(stack_nodes)
    return path, cfg


def localhost_only(env=os.environ):
    """DDS stays on this machine unless the user chose otherwise (README: across hosts):
    localhost discovery, and Fast DDS's sockets bound to 127.0.0.1
    (config/fastdds_localhost.xml). Inherited by the --processes children."""
    chose = any(k in env for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY',
                                   'ROS_STATIC_PEERS'))
    if not chose:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    profile = Path(default_config()).parent / 'fastdds_localhost.xml'
    if not chose and profile.is_file() and not any(
            k in env for k in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')):
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)


def check_namespace(ns):
    """'/rig2' from 'rig2' or '/rig2/'; ConfigError unless a valid ROS namespace."""
    ns = '/' + ns.strip('/') if ns.strip('/') else '/'
    toks = ns.strip('/').split('/') if ns != '/' else []
    if len(ns) > 200 or not all(t and (t[0].isalpha() or t[0] == '_') and
                                t.replace('_', 'a').isalnum() for t in toks):
        raise ConfigError('--namespace = %r is not a ROS namespace: allowed /name/... with '
                          'letters, digits and _ (not starting with a digit)' % ns[:80])
    return ns


def node_args(ns):
    """The ROS arguments every node of the stack gets: its namespace, and its sim clock
    (``clock`` in that namespace) as the time source of use_sim_time."""
    return ['--ros-args', '-r', '__ns:=%s' % ns, '-r', '/clock:=clock']


def params_file(cfg, run_dir, lockstep):
    """The validated stack as a ROS params file (what --processes children read); keys
    ``/**/<node>`` so that it applies under any namespace."""
    from amb_ros.stack import stack_yaml
    path = Path(run_dir) / 'params.yaml'
    path.write_text(stack_yaml(cfg, '# validated by amb-run from the config; every value '
                               'explicit\n', sim_time=lockstep))
    return path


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


def drain_recorder(ex, rec, quiet_s, timeout, ok=lambda: True):
    """Spin ``ex`` until the recorder ``rec`` got nothing new for ``quiet_s`` (the
    messages still in flight at the end of a run), at most ``timeout`` s."""
    t_end = time.monotonic() + timeout
    last, t_quiet = -1, time.monotonic()
    while time.monotonic() < t_end and ok():
        ex.spin_once(timeout_sec=0.02)
        rec.drain()
        n = sum(rec.bag.count.values())
        if n != last:
            last, t_quiet = n, time.monotonic()
        elif time.monotonic() - t_quiet > quiet_s:
            return


# ------------------------------------------------------------------ outputs

def check_outputs(dirs):
    """One line (ConfigError) for an output directory that cannot be made: it exists
    (also as a dangling symlink), a path component is a file, or the place is not
    writable. Checked before anything is created."""
    for what, d in dirs:
        if d is None:
            continue
        d = Path(d)
        if os.path.lexists(d):
            kind = 'a dangling symlink' if d.is_symlink() and not d.exists() else \
                'a file' if not d.is_dir() else 'a directory'
            if what != '--out' or not d.is_dir():
                raise ConfigError('%s %s already exists (%s)%s' % (
                    what, d, kind, '; a bag is never overwritten' if what == '--record'
                    else ''))
            continue
        up = d.parent
        while not os.path.lexists(up) and up != up.parent:
            up = up.parent
        if not up.is_dir():
            raise ConfigError('%s %s: %s is not a directory' % (what, d, up))
        try:
            ro = os.statvfs(up).f_flag & os.ST_RDONLY
        except OSError:
            ro = False
        if ro or not os.access(up, os.W_OK | os.X_OK):
            raise ConfigError('%s %s: %s is not writable' % (what, d, up))


def make_dirs(created, *dirs):
    """mkdir each (parents too), remembering what was new so that a failure removes it."""
    for d in dirs:
        if d is None:
            continue
        d = Path(d)
        missing = []
        up = d
        while not up.exists():
            missing.append(up)
            up = up.parent
        d.mkdir(parents=True, exist_ok=True)
        created.extend(reversed(missing))


def remove_created(created):
    import shutil
    for d in reversed(created):
        shutil.rmtree(d, ignore_errors=True)


def jsonable(o):
    """NaN/inf -> None (JSON has no NaN), recursively."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    return o


# ------------------------------------------------------------------ the graph

def discovery_wait():
    """How long amb-run looks for another stack before starting [s]: AMB_DISCOVERY_WAIT,
    default 1.5 (DDS discovery between processes on a loaded 2-core machine)."""
    try:
        w = float(os.environ.get('AMB_DISCOVERY_WAIT', '1.5'))
    except ValueError:
        raise ConfigError('AMB_DISCOVERY_WAIT = %r is not a number of seconds'
                          % os.environ['AMB_DISCOVERY_WAIT'][:40]) from None
    if not (math.isfinite(w) and 0 <= w <= 60):
        raise ConfigError('AMB_DISCOVERY_WAIT = %r is out of range: allowed [0, 60] s' % w)
    return w


def other_publishers(ns, wait_s=None, owners=None):
    """[(topic, node)] already publishing on the stack's topics in ``ns`` (another stack,
    a hand-started node): a probe node of its own Context listens for ``wait_s``
    (default ``discovery_wait()``); ``owners``: only the topics of these nodes."""
    wait_s = discovery_wait() if wait_s is None else wait_s
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from amb_ros.nodes.graph import UNKNOWN, foreign_publishers
    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    try:
        probe = Node('amb_run_probe', namespace=ns, context=ctx,
                     start_parameter_services=False, enable_rosout=False)
        t_end = time.monotonic() + wait_s
        found = []
        while time.monotonic() < t_end and not found:
            time.sleep(0.05)
            found = foreign_publishers(probe, ours={}, owners=owners)
        t_end = time.monotonic() + 1.0      # a little longer for their node names
        while found and any(UNKNOWN in w for _, w in found) and time.monotonic() < t_end:
            time.sleep(0.05)
            found = foreign_publishers(probe, ours={}, owners=owners) or found
        probe.destroy_node()
        return found
    finally:
        rclpy.try_shutdown(context=ctx)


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
                 listeners=None):
        import rclpy
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        from amb_ros.nodes.common import overrides
        from amb_ros.nodes.controller import AxialController, RadialController
        from amb_ros.nodes.executor import make_executor
        from amb_ros.nodes.monitor import Monitor
        from amb_ros.nodes.plant import Plant
        from amb_ros.nodes.recorder import Recorder
        from amb_ros.nodes.sensors import Sensors

        lockstep = cfg['plant']['mode'] == 'lockstep'
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, signal_handler_options=SignalHandlerOptions.NO)
        self.nodes = {}
        self.ex = None
        extra = extra or {}
        classes = [('recorder', Recorder), ('monitor', Monitor), ('sensors', Sensors),
                   ('axial_controller', AxialController),
                   ('radial_controller', RadialController), ('plant', Plant)]
        wanted = set(only or [n for n, _ in classes])
        if bag_dir is None:
            wanted.discard('recorder')
        if not monitor:
            wanted.discard('monitor')
        if listeners is None:
            listeners = len(wanted & {'sensors', 'monitor', 'recorder'})
        try:
            for name, cls in classes:
                if name not in wanted:
                    continue
                vals = dict(cfg[name])
                if name == 'recorder':
                    vals['path'] = str(bag_dir)
                if name == 'plant':
                    vals['min_subscribers'] = listeners
                    vals['start_settle'] = 0.3 if listeners > 1 else 0.0
                vals.update(extra.get(name, {}))
                ov = overrides(vals)
                if name != 'plant' and lockstep:
                    ov.append(Parameter('use_sim_time', value=True))
                self.nodes[name] = cls(context=self.ctx, parameter_overrides=ov,
                                       cli_args=node_args(namespace))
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
        for n in ('plant', 'recorder', 'sensors', 'axial_controller', 'radial_controller',
                  'monitor'):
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
        if rec is not None and self.ex is not None:
            drain_recorder(self.ex, rec, quiet_s, timeout, self.ctx.ok)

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
        rclpy.try_shutdown(context=self.ctx)


def run_in_process(cfg, bag_dir, monitor, stop, progress, namespace='/', only=None,
                   listeners=None):
    """The whole stack (or the nodes ``only``, the plant among them, with ``listeners``
    state subscribers in the whole stack) on one executor. Returns (steps, wall_s,
    fault, k_end, final)."""
    st = InProcessStack(cfg, bag_dir, monitor, only=only, namespace=namespace,
                        listeners=listeners)
    try:
        plant = st.plant
        total = plant.n_end
        t0 = None
        k_start = 0
        fault = None
        while st.ctx.ok() and not plant.finished and stop.signum is None:
            st.spin_once(0.1, until=lambda: plant.finished or t0 is None and plant.started)
            if t0 is None and plant.started:
                t0, k_start = time.monotonic(), plant.k
            progress(plant.k, total)
            fault = st.fault()
            if fault:
                break
        wall = time.monotonic() - t0 if t0 else 0.0
        st.drain()
        fault = st.fault()
        return plant.k - k_start, wall, fault, plant.k, plant.final()
    finally:
        st.close()
        rec = st.nodes.get('recorder')
        if rec is not None and rec.fault:
            stop.late_fault = rec.fault


def run_processes(cfg, run_dir, bag_dir, monitor, stop, progress, namespace='/'):
    """One process per node; the recorder stays here so that the bag is always closed.

    A child that exits before the plant finished (crash, kill) stops the run with a
    message naming it. At the end (or on a signal) the plant stops first, the
    recorder drains what is in flight, then the others stop: no tail is lost.
    Returns (steps, wall_s, fault, k_end, final).
    """
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from amb_ros.nodes.common import overrides
    from amb_ros.nodes.executor import make_executor
    from amb_ros.nodes.recorder import Recorder

    lockstep = cfg['plant']['mode'] == 'lockstep'
    n_subs = 1 + (bag_dir is not None) + monitor
    cfg = {k: dict(v) for k, v in cfg.items()}
    cfg['plant']['min_subscribers'] = n_subs
    cfg['plant']['start_settle'] = 0.5
    path = params_file(cfg, run_dir, lockstep)
    names = [n for n in PROCESS_NODES if monitor or n != 'monitor']
    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    rec = None
    children = {}
    fault = None
    k_end = 0
    final = {}
    try:
        ex = make_executor(ctx)
        # the plant's final report (diagnostics) tells the summary how the run ended
        listener = Node('amb_run', namespace=namespace, context=ctx,
                        start_parameter_services=False)
        listen_to_plant_report(listener, final)
        ex.add_node(listener)
        if bag_dir is not None:
            vals = dict(cfg['recorder'], path=str(bag_dir))
            rec = Recorder(context=ctx, parameter_overrides=overrides(vals),
                           cli_args=node_args(namespace))
            ex.add_node(rec)
        def start(n):
            cmd = command(n, with_parent=True) + node_args(namespace) + [
                '--params-file', str(path)]
            log = open(Path(run_dir) / ('%s.log' % n), 'w')
            with signals_blocked():     # quiet even in the child's interpreter start-up
                children[n] = (subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                                stdin=subprocess.DEVNULL,
                                                start_new_session=True), log)
        for n in names:
            if n != 'plant':
                start(n)
        # the plant starts last, once the recorder has matched every other node's
        # publishers (its own start gate covers its own topics): no early step is lost
        if rec is not None:
            others = [s for t, s in rec.subs.items()
                      if BY_NAME[t].owner not in ('', 'plant')]
            t_end = time.monotonic() + cfg['plant']['startup_timeout']
            while time.monotonic() < t_end and stop.signum is None and \
                    any(s.get_publisher_count() < 1 for s in others) and \
                    all(p.poll() is None for p, _ in children.values()):
                ex.spin_once(timeout_sec=0.05)
        start('plant')
        t0 = time.monotonic()
        dt = cfg['plant']['dt']
        total = int(round(cfg['plant']['duration'] / dt))
        last_k = 0
        while stop.signum is None:
            # record for 50 ms between two looks at the children
            t_look = time.monotonic() + 0.05
            while time.monotonic() < t_look:
                ex.spin_once(timeout_sec=0.01)
            if rec is not None:
                state = rec.names.get(NAMES['state'])
                if state in rec.bag.count:
                    last_k = rec.bag.count[state] - 1
                if rec.fault:
                    fault = rec.fault
                    break
            progress(max(last_k, 0), total)
            rc = children['plant'][0].poll()
            if rc is not None:
                if rc != 0:
                    fault = 'node plant exited with code %d (see %s/plant.log)' % (rc, run_dir)
                break
            dead = [(n, p.returncode) for n, (p, _) in children.items()
                    if n != 'plant' and p.poll() is not None]
            if dead:
                n, rc = dead[0]
                fault = 'node %s %s; stopping the others (see %s/%s.log)' % (
                    n, 'was killed by signal %d' % -rc if rc < 0 else 'exited with code %d' % rc,
                    run_dir, n)
                break
        plant = children['plant'][0]
        if plant.poll() is None:            # a signal or a fault elsewhere: plant first
            plant.send_signal(signal.SIGINT)
            try:
                plant.wait(timeout=5)
            except subprocess.TimeoutExpired:
                plant.kill()
        if rec is not None:
            drain_recorder(ex, rec, 0.3, 5.0)
        else:
            t_end = time.monotonic() + 0.5  # the plant's final report
            while time.monotonic() < t_end and 'step' not in final:
                ex.spin_once(timeout_sec=0.05)
        wall = time.monotonic() - t0
        if 'step' in final:
            k_end = int(final['step'])
        else:
            k_end = total if fault is None and stop.signum is None else max(last_k, 0)
        fault = fault or plant_reported_fault(final)
        return k_end, wall, fault, k_end, _final(final)
    finally:
        for n, (p, log) in children.items():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for n, (p, log) in children.items():
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
            log.close()
        if rec is not None:
            rec.destroy_node()
            if rec.fault and not fault:
                stop.late_fault = rec.fault
        rclpy.try_shutdown(context=ctx)


def listen_to_plant_report(node, final):
    """Subscribe ``node`` to diagnostics and keep the plant's final report
    (``amb_ros/plant``: its values and message) in the dict ``final``."""
    from diagnostic_msgs.msg import DiagnosticArray

    from amb_ros.nodes.common import QOS, TOPICS

    def on_diag(msg):
        for s in msg.status:
            if s.name == 'amb_ros/plant':
                final.update({kv.key: kv.value for kv in s.values})
                final['message'] = s.message
    node.create_subscription(DiagnosticArray, TOPICS['diagnostics'], on_diag, QOS)


def plant_reported_fault(final):
    """The plant's final message if it reports a fault, else None."""
    msg = final.get('message', '')
    return msg if msg.startswith(('lockstep fault', 'plant fault', 'start-up')) else None


def _final(report):
    """The plant's final diagnostics values as plant.final() gives them."""
    if 'positions' not in report:
        return {}
    return {'step': int(report['step']), 'positions': [float(x) for x in
                                                        report['positions'].split()],
            'contact_steps': int(report['contact_steps']),
            'last_contact_step': int(report['last_contact_step']),
            'invalid_commands': int(report.get('invalid_commands', 0)),
            'trips': _trips(report.get('trips', '[]'))}


def _trips(text):
    """The trips of the plant's final report (JSON), each as control.protection.trip_of
    gives it; [] when it holds none readable (any node may publish on diagnostics)."""
    try:
        trips = json.loads(text[:65536])
    except ValueError:
        return []
    kinds = {'rule': str, 'channel': str, 'value': float, 'limit': float, 't': float,
             'by': str}
    return [t for t in trips if isinstance(t, dict) and all(
        isinstance(t.get(k), (int, float) if typ is float else typ) and not
        isinstance(t.get(k), bool) for k, typ in kinds.items())][:8] \
        if isinstance(trips, list) else []


def main(argv=None):
    from amb_ros.nodes.common import Signals
    a = parse_args(argv)
    try:
        path, cfg = configure(a)
        stamp = time.strftime('%Y%m%d-%H%M%S')
        run_dir = Path(a.out) / stamp
        i = 1
        while os.path.lexists(run_dir):
            run_dir = Path(a.out) / ('%s-%d' % (stamp, i))
            i += 1
        bag_dir = None if a.no_record else Path(a.record) if a.record else run_dir / 'bag'
        plots_dir = None if a.no_record else Path(a.plots) if a.plots else run_dir / 'plots'
        check_outputs([('--out', a.out), ('--record', a.record), ('--plots', a.plots)])
        discovery_wait()
    except ConfigError as e:
        print('amb-run: %s' % e, file=sys.stderr)
        return EXIT_USAGE
    localhost_only()
    sig = Signals()
    sig.late_fault = None
    try:
        others = other_publishers(a.namespace, owners=set(a.local) if a.split else None)
        if others:
            topics = sorted({t for t, _ in others})
            who = sorted({w for _, w in others if 'not yet named' not in w})
            print('amb-run: another publisher is already on this stack\'s topics in namespace '
                  '%s: %s%s (%s); stop it, or run this stack with its own --namespace' % (
                      a.namespace, ', '.join(topics[:3]), ' ...' if len(topics) > 3 else '',
                      'nodes ' + ', '.join(who[:3]) if who else 'from another process'),
                  file=sys.stderr)
            return EXIT_USAGE
        if a.faults:
            try:
                run_dir.mkdir(parents=True)
            except OSError as e:
                print('amb-run: cannot create the run folder %s: %s' % (
                    run_dir, e.strerror or e), file=sys.stderr)
                return EXIT_USAGE
            return run_matrix(a, a.config or [default_config()], run_dir, sig)
        if 'plant' not in a.local:
            return run_remote(a, path, cfg, sig)
        if 'recorder' not in a.local:
            bag_dir = plots_dir = None          # recorded on the other host
        created = []
        try:
            make_dirs(created, run_dir, bag_dir.parent if bag_dir else None, plots_dir)
            params_file(cfg, run_dir, cfg['plant']['mode'] == 'lockstep')
        except OSError as e:
            remove_created(created)
            print('amb-run: cannot create the run folder %s: %s' % (run_dir, e.strerror or e),
                  file=sys.stderr)
            return EXIT_USAGE
        return _run(a, path, cfg, run_dir, bag_dir, plots_dir, sig)
    finally:
        sig.restore()


def run_remote(a, path, cfg, stop):
    """The part of a split stack without the plant (``--nodes`` on another host): its
    nodes run until the plant reports that it finished (its final diagnostics), and a
    plant that never appears within its startup timeout, or whose state stops
    arriving for its lockstep timeout, is a named fault (exit 1). No run folder: the
    plant's side writes it."""
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from amb_ros.nodes.common import QOS, TOPICS
    p = cfg['plant']
    here = ', '.join(a.local)
    there = ', '.join(n for n in a.stack_nodes if n not in a.local)
    print('amb-run: %s, nodes %s here (the plant and %s on another host), namespace %s' % (
        path, here, there.replace('plant, ', '') or 'nothing else', a.namespace), flush=True)
    try:
        st = InProcessStack(cfg, None, 'monitor' in a.local, only=a.local,
                            namespace=a.namespace)
    except (ConfigError, ValueError) as e:
        print('amb-run: %s' % e, file=sys.stderr)
        return EXIT_USAGE
    final = {}
    seen = {'t': None, 'k': -1}
    fault = None
    t_start = time.monotonic()
    try:
        watch = Node('amb_run_%s' % '_'.join(sorted(a.local))[:40], namespace=a.namespace,
                     context=st.ctx, start_parameter_services=False)

        def on_state(raw):
            seen['t'] = time.monotonic()
            seen['k'] += 1
        watch.create_subscription(JointState, TOPICS['state'], on_state, QOS, raw=True)
        listen_to_plant_report(watch, final)
        st.ex.add_node(watch)
        # the plant waits startup_timeout for its listeners: wait that and a margin
        first = p['startup_timeout'] + 2.0 * discovery_wait() + 5.0
        while stop.signum is None and st.ctx.ok():
            st.spin_once(0.05)
            fault = st.fault()
            if fault or 'step' in final:
                break
            now = time.monotonic()
            if seen['t'] is None and now - t_start > first:
                fault = ('no plant: nothing on %s for %.0f s (the nodes %s were expected on '
                         'another host with the same ROS_DOMAIN_ID and namespace)' % (
                             watch.resolve_topic_name(TOPICS['state']), first, there))
                break
            if seen['t'] is not None and now - seen['t'] > p['lockstep_timeout'] + 1.0:
                fault = ('the plant stopped publishing %s %.1f s ago after %d messages (its '
                         'host left or the link is down): stopping %s' % (
                             watch.resolve_topic_name(TOPICS['state']), now - seen['t'],
                             seen['k'] + 1, here))
                break
        if 'step' in final and fault is None:
            # the plant's final report can overtake its last measurement: answer it too
            last_ns = int(final['step']) * int(round(p['dt'] * 1e9))
            ctls = [st.nodes[n] for n in ('axial_controller', 'radial_controller')
                    if n in st.nodes]
            t_end = time.monotonic() + 2.0
            while time.monotonic() < t_end and any((c.gate.last or -1) < last_ns
                                                   for c in ctls):
                st.spin_once(0.02)
    finally:
        st.close()
    msg = final.get('message', '')
    if fault is None and plant_reported_fault(final):
        fault = 'the plant reported: ' + msg
    if stop.signum is not None:
        print('amb-run: stopped by %s' % signal.Signals(stop.signum).name, file=sys.stderr)
        return 128 + stop.signum
    if fault:
        print('amb-run: %s' % fault, file=sys.stderr)
        return EXIT_FAIL
    print('amb-run: %s done: the plant finished at step %s (%s); its host has the run '
          'folder' % (here, final.get('step', '?'), msg or 'finished'), flush=True)
    return EXIT_OK


def outcome(summary):
    """rode through / recovered / tripped safely / touchdown / FAULT of one fault-matrix
    case: 'recovered' touched the backup bearing and levitates again without a trip;
    'touchdown' is on the backup bearing at the end without a trip (missed)."""
    if summary.get('fault') or not summary.get('bag_complete', False):
        return 'FAULT'
    if summary.get('tripped'):
        return 'tripped safely'
    if summary.get('levitated'):
        return 'rode through' if (summary.get('peak_orbit_after_fault') or 0.0) < 1.0 \
            else 'recovered'
    return 'touchdown'


def matrix_case(name, cfg, case, namespace, stop):
    """One case of the fault matrix through the node graph: its bag, plots and summary
    in ``case``; the row of the table (jsonable)."""
    from amb_ros.report import summarize
    case.mkdir(parents=True)
    progress = Progress(cfg['plant']['dt'], True)
    steps, wall, fault, k_end, final = run_in_process(cfg, case / 'bag', True, stop, progress,
                                                      namespace)
    sm = summarize(cfg, case / 'bag', case / 'plots', steps_per_s=steps / max(wall, 1e-9),
                   wall_s=wall, fault=fault, stopped=stop.signum, k_end=k_end, final=final)
    (case / 'summary.txt').write_text(sm.pop('text') + '\n')
    sm = jsonable(sm)
    faults, trip, bb = sm.get('faults_injected') or [], sm.get('trip'), sm.get('backup_bearing')
    return {'case': name, 'fault': faults[0]['text'].split(': ', 1)[-1] if faults else '-',
            'fault_t': faults[0]['t'] if faults else None,
            'detected_after_s': round(trip['t'] - faults[0]['t'], 9) + 0.0 if trip and faults
            else None,
            'trip': trip, 'action': cfg['radial_controller']['protection.action']
            if trip else '-', 'outcome': outcome(sm),
            'peak_orbit_over_clearance': sm.get('peak_orbit_after_fault'),
            'peak_contact_force_N': max(bb['peak_contact_force_N']) if bb else None,
            'whirl_hz': bb['whirl_hz'] if bb else None, 'summary': sm}


def matrix_line(row):
    det, bb = row['detected_after_s'], row['peak_contact_force_N']
    return '%-26s %-44s %9s %-10s %-15s %7s %9s' % (
        row['case'][:26], row['fault'][:44], '%.1f ms' % (1e3 * det) if det is not None
        else '-', row['action'], row['outcome'], '%.2f' % row['peak_orbit_over_clearance']
        if row['peak_orbit_over_clearance'] is not None else '-',
        '%.0f N' % bb if bb is not None else '-')


_STOP_ALL = None                      # a worker's view of the parent's stop (an Event)


def _matrix_init(event):
    """A fault-matrix worker: SIGINT is the parent's to decide between cases."""
    global _STOP_ALL
    _STOP_ALL = event
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class _WorkerStop:
    """The stop flags of a case in a worker: its own SIGINT/SIGTERM (a Ctrl-C reaches the
    whole process group) or the parent's stop, whichever comes first."""

    def __init__(self):
        from amb_ros.nodes.common import Signals
        self.sig = Signals()
        self.late_fault = None

    @property
    def signum(self):
        if self.sig.signum is None and _STOP_ALL is not None and _STOP_ALL.is_set():
            return signal.SIGINT
        return self.sig.signum

    def restore(self):
        self.sig.restore()
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _matrix_worker(name, cfg, case, namespace):
    """A case in a worker process, ended early with its bag closed on a stop."""
    if _STOP_ALL is not None and _STOP_ALL.is_set():
        return None, signal.SIGINT
    stop = _WorkerStop()
    try:
        return matrix_case(name, cfg, case, namespace, stop), stop.signum
    finally:
        stop.restore()


def _matrix_parallel(cfgs, run_dir, a, stop):
    """The cases on ``a.jobs`` worker processes (spawned: a fresh rclpy each), case i in
    the namespace <namespace>/matrix_<i> so that concurrent stacks never meet; lockstep
    makes each case's result the same as in one process. Rows as they finish; on a
    signal the running cases end (their bags closed) and no other starts."""
    import concurrent.futures as cf
    import multiprocessing
    mp = multiprocessing.get_context('spawn')
    event = mp.Event()
    rows = {}
    base = a.namespace.rstrip('/')
    with cf.ProcessPoolExecutor(max_workers=a.jobs, mp_context=mp, initializer=_matrix_init,
                                initargs=(event,)) as pool:
        pending = {pool.submit(_matrix_worker, name, cfg, run_dir / name,
                               '%s/matrix_%d' % (base, i))
                   for i, (name, cfg) in enumerate(cfgs)}
        try:
            while pending:
                done, pending = cf.wait(pending, timeout=0.1, return_when=cf.FIRST_COMPLETED)
                for f in done:
                    if f.cancelled():
                        continue
                    row, signum = f.result()
                    if row is not None:
                        rows[row['case']] = row
                        print(matrix_line(row), flush=True)
                    if signum is not None and stop.signum is None:
                        stop.signum = signum
                if stop.signum is not None and not event.is_set():
                    event.set()
                    for f in pending:
                        f.cancel()
        except cf.process.BrokenProcessPool as e:
            print('amb-run: a fault-matrix worker died: %s' % e, file=sys.stderr)
    return rows


def run_matrix(a, paths, run_dir, stop):
    """Every scenario of ``a.faults`` over ``paths``: a table, faults.json, plots per case."""
    from amb_ros.stack import load_stack
    scen = sorted(Path(a.faults).glob('*.yaml'))
    if not scen:
        print('amb-run: --faults %s holds no *.yaml scenario' % a.faults, file=sys.stderr)
        return EXIT_USAGE
    try:
        cfgs = [(f.stem, load_stack(list(paths) + [str(f)])) for f in scen]
    except ConfigError as e:
        print('amb-run: %s' % e, file=sys.stderr)
        return EXIT_USAGE
    head = '%-26s %-44s %9s %-10s %-15s %7s %9s' % (
        'case', 'fault', 'detected', 'action', 'outcome', 'orbit', 'contact')
    print(head + '\n' + '-' * len(head), flush=True)
    rows = {}
    if a.jobs == 1:
        for name, cfg in cfgs:
            if stop.signum is not None:
                break
            rows[name] = matrix_case(name, cfg, run_dir / name, a.namespace, stop)
            print(matrix_line(rows[name]), flush=True)
    else:
        rows = _matrix_parallel(cfgs, run_dir, a, stop)
    rows = [rows[name] for name, _ in cfgs if name in rows]
    (run_dir / 'faults.json').write_text(json.dumps(jsonable(rows), indent=1, allow_nan=False))
    print('amb-run: %d cases; orbit = peak distance from the setpoint after the fault / '
          'clearance; faults.json and each case\'s bag, plots and summary in %s' % (
              len(rows), run_dir), flush=True)
    if stop.signum is not None:
        return 128 + stop.signum
    return EXIT_FAIL if any(r['outcome'] == 'FAULT' for r in rows) else EXIT_OK


def _run(a, path, cfg, run_dir, bag_dir, plots_dir, stop):
    p = cfg['plant']
    print('amb-run: %s, %s, %g s simulated at dt = %g s, %s%s%s' % (
        path, p['model'], p['duration'], p['dt'], p['mode'],
        ', one process per node' if a.processes else ', one process',
        ', namespace %s' % a.namespace if a.namespace != '/' else ''), flush=True)
    print('  run folder %s' % run_dir, flush=True)
    progress = Progress(p['dt'], a.quiet)
    try:
        if a.processes:
            steps, wall, fault, k_end, final = run_processes(
                cfg, run_dir, bag_dir, not a.no_monitor, stop, progress, a.namespace)
        else:
            steps, wall, fault, k_end, final = run_in_process(
                cfg, bag_dir, not a.no_monitor, stop, progress, a.namespace,
                only=a.local if a.split else None,
                listeners=len(set(a.stack_nodes) & {'sensors', 'monitor', 'recorder'})
                if a.split else None)
    except (ConfigError, ValueError) as e:
        print('amb-run: %s' % e, file=sys.stderr)
        return EXIT_USAGE
    fault = fault or stop.late_fault
    rate = steps / wall if wall > 0 else 0.0
    from amb_ros.report import summarize
    summary = summarize(cfg, bag_dir, plots_dir, steps_per_s=rate, wall_s=wall, fault=fault,
                        stopped=stop.signum, k_end=k_end, final=final)
    text = summary.pop('text')
    summary = jsonable(summary)
    try:
        (run_dir / 'summary.json').write_text(json.dumps(summary, indent=1, allow_nan=False))
        (run_dir / 'summary.txt').write_text(text + '\n')
    except OSError as e:
        print('amb-run: could not write the summary into %s: %s' % (run_dir, e.strerror or e),
              file=sys.stderr)
    if a.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print(text)
    if stop.signum is not None:
        print('amb-run: stopped by %s at t = %.4f s; the bag is closed' % (
            signal.Signals(stop.signum).name, k_end * p['dt']), file=sys.stderr)
        return 128 + stop.signum
    if fault:
        print('amb-run: %s' % fault, file=sys.stderr)
        return EXIT_FAIL
    if summary.get('tripped') and summary.get('bag_complete', True):
        return EXIT_TRIPPED
    return EXIT_OK if summary['ok'] else EXIT_FAIL


if __name__ == '__main__':
    sys.exit(main())
