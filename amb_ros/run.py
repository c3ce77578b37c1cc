"""amb-run: start, supervise and report the whole amb_ros stack from one YAML.

  amb-run [--config config/default.yaml] [--duration S] [--mode lockstep|realtime]
          [--processes] [--record DIR] [--plots DIR] [--seed N] [--out runs]

Builds plant, sensors, axial and radial controllers, monitor and a bag recorder
from one ROS params file, runs them in one process on one executor (default) or
one process per node (--processes), prints progress (sim time, steps/s, real-
time factor), then a summary, and writes into a run folder: the validated
params.yaml, the bag (MCAP), PNG plots, summary.txt and summary.json.

Exit codes: 0 the rotor levitated and stayed clear of the backup bearing (for the
linear 1991 model: the run completed); 1 it did not, or a node faulted/crashed;
2 bad input (one line naming the key, value and allowed range); 130/143 stopped by
SIGINT/SIGTERM (the bag is closed and readable up to the stop).
"""
import argparse
import gc
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from amb_ros.config import ConfigError

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
NODE_MODULES = {'plant': 'amb_ros.nodes.plant', 'sensors': 'amb_ros.nodes.sensors',
                'axial_controller': 'amb_ros.nodes.axial_controller',
                'radial_controller': 'amb_ros.nodes.radial_controller',
                'monitor': 'amb_ros.nodes.monitor'}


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
    ap.add_argument('--config', default=None, help='ROS params file (default: the '
                    "package's config/default.yaml)")
    ap.add_argument('--duration', type=float, help='simulated time [s] (default: plant.duration '
                    'of the config)')
    ap.add_argument('--mode', choices=('lockstep', 'realtime'), help='default: plant.mode')
    ap.add_argument('--processes', action='store_true', help='one process per node')
    ap.add_argument('--record', metavar='DIR', help='bag directory (default: RUN/bag)')
    ap.add_argument('--plots', metavar='DIR', help='plot directory (default: RUN/plots)')
    ap.add_argument('--seed', type=int, help='sensor noise seed (default: sensors.seed)')
    ap.add_argument('--out', default='runs', help='parent of the run folder (default: runs)')
    ap.add_argument('--no-monitor', action='store_true', help='leave the monitor out '
                    '(benchmarks)')
    ap.add_argument('--no-record', action='store_true', help='no bag, no plots (benchmarks)')
    ap.add_argument('--quiet', action='store_true', help='no progress lines')
    ap.add_argument('--json', action='store_true', help='print the summary as one JSON object')
    return ap.parse_args(argv)


def configure(a):
    """Validated {node: params} with the command-line overrides applied."""
    from amb_ros.stack import load_stack
    path = a.config or default_config()
    cfg = load_stack(path)
    if a.duration is not None:
        if not (a.duration > 0 and a.duration < 1e6):
            raise ConfigError('--duration = %r is out of range: allowed (0, 1e6) s'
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
    return path, cfg


def params_file(cfg, run_dir, lockstep):
    """The validated stack as a ROS params file (what --processes children read)."""
    from amb_ros.params import SHARED, node_section
    shared = {k: v for k, v in cfg['plant'].items() if k in SHARED.entries}
    doc = {'/**': {'ros__parameters': _nest(shared)}}
    for name in ('plant', 'sensors', 'axial_controller', 'radial_controller', 'monitor',
                 'recorder'):
        own = node_section(name, cfg[name])
        if name != 'plant' and lockstep:
            own['use_sim_time'] = True
        doc['/**/' + name] = {'ros__parameters': _nest(own)}
    path = Path(run_dir) / 'params.yaml'
    path.write_text('# validated by amb-run from the config; every value explicit\n'
                    + yaml.safe_dump(doc, sort_keys=False))
    return path


def _nest(flat):
    out = {}
    for k, v in flat.items():
        d = out
        parts = k.split('.')
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = v
    return out


class Stop:
    """SIGINT/SIGTERM set a flag; the spin loop sees it and winds everything down."""

    def __init__(self):
        self.signum = None
        self.old = {s: signal.signal(s, self.handler) for s in (signal.SIGINT, signal.SIGTERM)}

    def handler(self, signum, frame):
        if self.signum is not None:
            raise KeyboardInterrupt        # a second Ctrl-C: stop now
        self.signum = signum

    def restore(self):
        for s, h in self.old.items():
            signal.signal(s, h)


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
        n = sum(rec.bag.count.values())
        if n != last:
            last, t_quiet = n, time.monotonic()
        elif time.monotonic() - t_quiet > quiet_s:
            return


class InProcessStack:
    """Every node of the stack in one process, on one executor of a private Context.

    ``nodes`` maps node names to node objects; ``spin_once()`` / ``spin_until(cond,
    timeout)`` drive them; ``close()`` destroys them (the recorder closes its bag)
    and shuts the Context down. Used by amb-run and by the integration tests.
    """

    def __init__(self, cfg, bag_dir=None, monitor=True, only=None, extra=None):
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
                self.nodes[name] = cls(context=self.ctx, parameter_overrides=ov)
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

    def spin_once(self, timeout=0.1):
        self.ex.spin_once(timeout_sec=timeout)

    def spin_until(self, cond, timeout):
        t_end = time.monotonic() + timeout
        while not cond() and time.monotonic() < t_end and self.ctx.ok():
            self.ex.spin_once(timeout_sec=0.05)
        return cond()

    def drain(self, quiet_s=0.2, timeout=3.0):
        """Spin until the recorder got nothing new for ``quiet_s`` (messages in flight)."""
        rec = self.nodes.get('recorder')
        if rec is not None and self.ex is not None:
            drain_recorder(self.ex, rec, quiet_s, timeout, self.ctx.ok)

    def close(self):
        import rclpy
        if self.ex is not None:
            self.ex.shutdown()
            self.ex = None
        for n in self.nodes.values():
            n.destroy_node()                # the recorder closes its bag here
        self.nodes = {}
        rclpy.try_shutdown(context=self.ctx)


def run_in_process(cfg, bag_dir, monitor, stop, progress):
    """The whole stack on one executor. Returns (steps, wall_s, fault, k_end)."""
    st = InProcessStack(cfg, bag_dir, monitor)
    try:
        plant = st.plant
        total = plant.n_end
        t0 = None
        k_start = 0
        while st.ctx.ok() and not plant.finished and stop.signum is None:
            st.spin_once(0.1)
            if t0 is None and plant.started:
                t0, k_start = time.monotonic(), plant.k
            progress(plant.k, total)
        wall = time.monotonic() - t0 if t0 else 0.0
        st.drain()
        return plant.k - k_start, wall, plant.fault, plant.k
    finally:
        st.close()


def run_processes(cfg, run_dir, bag_dir, monitor, stop, progress):
    """One process per node; the recorder stays here so that the bag is always closed.

    A child that exits before the plant finished (crash, kill) stops the run with a
    message naming it. Returns (steps, wall_s, fault, k_end).
    """
    import rclpy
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
    names = [n for n in NODE_MODULES if monitor or n != 'monitor']
    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    rec = ex = None
    children = {}
    fault = None
    k_end = 0
    try:
        if bag_dir is not None:
            vals = dict(cfg['recorder'], path=str(bag_dir))
            rec = Recorder(context=ctx, parameter_overrides=overrides(vals))
            ex = make_executor(ctx)
            ex.add_node(rec)
        for n in names:
            cmd = [sys.executable, '-m', NODE_MODULES[n], '--ros-args', '--params-file',
                   str(path)]
            log = open(Path(run_dir) / ('%s.log' % n), 'w')
            children[n] = (subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                            start_new_session=True), log)
        t0 = time.monotonic()
        dt = cfg['plant']['dt']
        total = int(round(cfg['plant']['duration'] / dt))
        last_k = 0
        while stop.signum is None:
            # record for 50 ms between two looks at the children
            t_look = time.monotonic() + 0.05
            while time.monotonic() < t_look:
                if ex is not None:
                    ex.spin_once(timeout_sec=0.01)
                else:
                    time.sleep(0.01)
            if rec is not None and '/amb/rotor/state' in rec.bag.count:
                last_k = rec.bag.count['/amb/rotor/state'] - 1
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
        if ex is not None:
            drain_recorder(ex, rec, 0.3, 5.0)
        wall = time.monotonic() - t0
        k_end = total if fault is None and stop.signum is None else max(last_k, 0)
        return k_end, wall, fault, k_end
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
        if ex is not None:
            ex.shutdown()
        if rec is not None:
            rec.destroy_node()
        rclpy.try_shutdown(context=ctx)


def main(argv=None):
    a = parse_args(argv)
    try:
        path, cfg = configure(a)
    except ConfigError as e:
        print('amb-run: %s' % e, file=sys.stderr)
        return EXIT_USAGE
    stamp = time.strftime('%Y%m%d-%H%M%S')
    run_dir = Path(a.out) / stamp
    i = 1
    while run_dir.exists():
        run_dir = Path(a.out) / ('%s-%d' % (stamp, i))
        i += 1
    bag_dir = None if a.no_record else Path(a.record) if a.record else run_dir / 'bag'
    if bag_dir is not None and bag_dir.exists():
        print('amb-run: --record %s already exists; a bag is never overwritten' % bag_dir,
              file=sys.stderr)
        return EXIT_USAGE
    run_dir.mkdir(parents=True)
    plots_dir = None if a.no_record else Path(a.plots) if a.plots else run_dir / 'plots'
    p = cfg['plant']
    print('amb-run: %s, %s, %g s simulated at dt = %g s, %s%s' % (
        path, p['model'], p['duration'], p['dt'], p['mode'],
        ', one process per node' if a.processes else ', one process'), flush=True)
    print('  run folder %s' % run_dir, flush=True)
    stop = Stop()
    progress = Progress(p['dt'], a.quiet)
    try:
        if a.processes:
            steps, wall, fault, k_end = run_processes(cfg, run_dir, bag_dir, not a.no_monitor,
                                                      stop, progress)
        else:
            params_file(cfg, run_dir, p['mode'] == 'lockstep')
            steps, wall, fault, k_end = run_in_process(cfg, bag_dir, not a.no_monitor, stop,
                                                       progress)
    except KeyboardInterrupt:
        steps, wall, fault, k_end = 0, 0.0, 'interrupted twice', 0
        stop.signum = stop.signum or signal.SIGINT
    except (ConfigError, ValueError) as e:
        print('amb-run: %s' % e, file=sys.stderr)
        return EXIT_USAGE
    finally:
        stop.restore()
    rate = steps / wall if wall > 0 else 0.0
    from amb_ros.report import summarize
    summary = summarize(cfg, bag_dir, plots_dir, steps_per_s=rate, wall_s=wall, fault=fault,
                        stopped=stop.signum)
    text = summary.pop('text')
    (run_dir / 'summary.json').write_text(json.dumps(summary, indent=1))
    (run_dir / 'summary.txt').write_text(text + '\n')
    if a.json:
        print(json.dumps(summary))
    else:
        print(text)
    if stop.signum is not None:
        print('amb-run: stopped by %s at t = %.4f s; the bag is closed' % (
            signal.Signals(stop.signum).name, k_end * p['dt']), file=sys.stderr)
        return 128 + stop.signum
    if fault:
        print('amb-run: %s' % fault, file=sys.stderr)
        return EXIT_FAIL
    return EXIT_OK if summary['ok'] else EXIT_FAIL


if __name__ == '__main__':
    sys.exit(main())
