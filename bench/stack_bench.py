"""Steps per second of the amb_ros node graph, next to a bare loop of the same topology.

  python bench/stack_bench.py [--duration 1.0] [--mp-duration 0.3] [--repeat 3]

Cases (lockstep, 10 kHz, the default config with its plant sub-steps):
  stack-1p      plant, sensors, axial + radial controller in one process (EventsExecutor)
  bare-1p       the same nodes, topics, messages and QoS with the physics, the probe
                model and the control laws replaced by no-ops (the floor of this machine)
  stack+mon+rec-1p / bare+mon+rec-1p   the same with the monitor and the bag recorder
  stack-np / bare-np   one process per node
  amb-run-default   the default scenario exactly as ./amb run runs it (amb-run as a
                subprocess: 2.5 s simulated, monitor and recorder on, a bag and plots
                written): its own steps/s from summary.json
  amb-run-foxglove  the same with ``--foxglove 0`` (the live Foxglove server on a free
                port, no client): its cost to the loop
  amb-run-watched   the same with a Foxglove WebSocket client subscribed to every channel
  amb-run-no-flight the default run with the monitor's flight recorder off
                (flight.max_captures 0): what its ring buffers cost the loop
Prints a table and one line ``RESULT {...}`` (medians of --repeat runs, taken round-robin
over the cases).
Run it with the project venv: ./amb shell, then python bench/stack_bench.py.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))

from amb_ros.cli.run import InProcessStack, params_file  # noqa: E402
from amb_ros.stack import load_stack  # noqa: E402

DEFAULT = os.path.join(os.path.dirname(HERE), 'config', 'default.yaml')


class NullPlant:
    """The plant's interface with no physics: the state never changes."""

    def __init__(self, real, s):
        self.n_states = real.n_states
        self.p = real.p
        # the capabilities of model.interface.Plant, as the real one has them
        self.theta_index, self.probe_planes = real.theta_index, real.probe_planes
        self.contact, self.hard_stops = None, 0
        self.v_lo, self.v_hi = real.v_lo, real.v_hi
        self._pos, self._vel = real.positions(s), real.velocities(s)
        self._cur = real.currents(s)

    def positions(self, s):
        return list(self._pos)

    def velocities(self, s):
        return list(self._vel)

    def currents(self, s):
        return list(self._cur)

    def clip(self, v):
        return v

    def step(self, s, t, v, dt, substeps=1):
        return s, (False, False, False)


class NullSensors:
    def measure(self, p, v, c, theta=0.0):
        return p, v, c


class NullLaw:
    saturated = False

    def __init__(self, n):
        self.out = [0.0] * n

    def step(self, t, pos, vel, cur):
        return self.out


def make_bare(nodes):
    # the stations' Python path without physics (their compiled step switched off: it
    # would not cover the no-ops, and asking costs a little)
    if 'plant' in nodes:
        st = nodes['plant'].st              # the station the node wraps
        st.model = NullPlant(st.model, st.s)
        st.compiled = False
    if 'sensors' in nodes:
        nodes['sensors'].st.model = NullSensors()
        nodes['sensors'].st.compiled = False
    for name, n in (('axial_controller', 2), ('radial_controller', 8)):
        if name in nodes:
            nodes[name].law = NullLaw(n)
            nodes[name].st.compiled = False


def one_process(cfg, bare, listeners, duration):
    cfg = {k: dict(v) for k, v in cfg.items()}
    cfg['plant']['duration'] = duration
    with tempfile.TemporaryDirectory() as d:
        st = InProcessStack(cfg, os.path.join(d, 'bag') if listeners else None, listeners)
        try:
            if bare:
                make_bare(st.nodes)
            return graph_steps_per_s(st)
        finally:
            st.close()


def graph_steps_per_s(st):
    """Steps per second of an InProcessStack from its first step to its end."""
    pl = st.plant
    st.spin_until(lambda: pl.started, 30)
    k0, t0 = pl.k, time.perf_counter()
    st.spin_until(lambda: pl.finished, 600)
    return (pl.k - k0) / (time.perf_counter() - t0)


CHILD = r'''
import sys, time, rclpy
sys.path.insert(0, %(root)r)
sys.path.insert(0, %(bench)r)
from amb_ros.nodes.executor import make_executor, spin
import stack_bench as sb
name, bare = sys.argv[1], sys.argv[2] == '1'
rclpy.init(args=['--ros-args', '--params-file', sys.argv[3]])
mod = {'plant': 'Plant', 'sensors': 'Sensors', 'axial_controller': 'AxialController',
       'radial_controller': 'RadialController'}[name]
import importlib
m = importlib.import_module('amb_ros.nodes.' + ('controller' if 'controller' in name else name))
node = getattr(m, mod)()
if bare:
    sb.make_bare({name: node})
ex = make_executor()
ex.add_node(node)
if name == 'plant':
    spin(ex, until=lambda: node.started or node.finished)
    k0, t0 = node.k, time.perf_counter()
    spin(ex, until=lambda: node.finished)
    print('RATE %%f' %% ((node.k - k0) / (time.perf_counter() - t0)), flush=True)
else:
    from rclpy.executors import ExternalShutdownException
    try:
        spin(ex)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
ex.shutdown()
node.destroy_node()                 # its parameter thread ends with it
rclpy.try_shutdown()
'''


def per_process(cfg, bare, duration):
    cfg = {k: dict(v) for k, v in cfg.items()}
    cfg['plant']['duration'] = duration
    cfg['plant']['min_subscribers'] = 1
    cfg['plant']['start_settle'] = 0.3
    with tempfile.TemporaryDirectory() as d:
        path = params_file(cfg, d, True)
        code = CHILD % {'root': os.path.dirname(HERE), 'bench': HERE}
        procs = {n: subprocess.Popen([sys.executable, '-c', code, n, '1' if bare else '0',
                                      str(path)], stdout=subprocess.PIPE, text=True)
                 for n in ('sensors', 'axial_controller', 'radial_controller', 'plant')}
        try:
            out, _ = procs['plant'].communicate(timeout=600)
        finally:
            for p in procs.values():
                if p.poll() is None:
                    p.send_signal(2)
            for p in procs.values():
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
        rate = [float(l.split()[1]) for l in out.splitlines() if l.startswith('RATE')]
        return rate[0] if rate else float('nan')


def amb_run_default(config, *extra):
    """steps/s of ``amb-run --config CONFIG`` (the whole default run) from its summary."""
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', config, '--quiet',
                        '--out', d, '--json'] + list(extra), capture_output=True, text=True,
                       timeout=900, cwd=os.path.dirname(HERE))
        runs = [os.path.join(d, x) for x in os.listdir(d)]
        try:
            with open(os.path.join(runs[0], 'summary.json')) as f:
                return float(json.load(f)['steps_per_s'])
        except (IndexError, OSError, ValueError, KeyError):
            return float('nan')


def amb_run_watched(config):
    """steps/s of ``amb-run --foxglove PORT`` with a Foxglove WebSocket client subscribed to
    every channel for the whole run."""
    import socket
    import threading
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    got = [0]

    def watch():
        from websockets.sync.client import connect
        t_end = time.monotonic() + 120
        while time.monotonic() < t_end:
            try:
                with connect('ws://127.0.0.1:%d' % port, subprotocols=['foxglove.sdk.v1'],
                             open_timeout=5, max_size=None) as ws:
                    for frame in ws:
                        if isinstance(frame, str):
                            op = json.loads(frame)
                            if op['op'] == 'advertise':
                                ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                                    {'id': c['id'], 'channelId': c['id']}
                                    for c in op['channels']]}))
                        else:
                            got[0] += 1
                return
            except OSError:
                time.sleep(0.2)
            except Exception:  # noqa: BLE001 - the server went away: the run ended
                return
    th = threading.Thread(target=watch, daemon=True)
    th.start()
    rate = amb_run_default(config, '--foxglove', str(port))
    th.join(timeout=10)
    return rate if got[0] else float('nan')


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--config', default=DEFAULT)
    ap.add_argument('--duration', type=float, default=1.0, help='sim s per one-process run')
    ap.add_argument('--mp-duration', type=float, default=0.3, help='sim s per multi-process run')
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--cases', default='all', help='comma-separated case names (default all)')
    a = ap.parse_args()
    cfg = load_stack(a.config)
    # the default run without the monitor's flight recorder (what its ring buffers cost)
    no_flight = os.path.join(tempfile.mkdtemp(), 'no_flight.yaml')
    with open(no_flight, 'w') as f:
        f.write('monitor:\n  ros__parameters:\n    flight.max_captures: 0\n')
    cases = [('stack-1p', lambda: one_process(cfg, False, False, a.duration)),
             ('bare-1p', lambda: one_process(cfg, True, False, a.duration)),
             ('stack+mon+rec-1p', lambda: one_process(cfg, False, True, a.duration)),
             ('bare+mon+rec-1p', lambda: one_process(cfg, True, True, a.duration)),
             ('stack-np', lambda: per_process(cfg, False, a.mp_duration)),
             ('bare-np', lambda: per_process(cfg, True, a.mp_duration)),
             ('amb-run-default', lambda: amb_run_default(a.config)),
             ('amb-run-foxglove', lambda: amb_run_default(a.config, '--foxglove', '0')),
             ('amb-run-no-flight', lambda: amb_run_default(a.config, '--config', no_flight)),
             ('amb-run-watched', lambda: amb_run_watched(a.config))]
    if a.cases != 'all':
        want = a.cases.split(',')
        cases = [c for c in cases if c[0] in want]
    # the repeats round-robin over the cases: a machine whose speed drifts during the
    # run (a shared host) then shifts every case alike, and the ratios hold
    runs = {name: [] for name, _ in cases}
    for r in range(a.repeat):
        for name, f in cases:
            runs[name].append(f())
            print('  run %d/%d  %-18s %8.0f steps/s' % (r + 1, a.repeat, name, runs[name][-1]),
                  flush=True)
    res = {}
    for name, _ in cases:
        res[name] = statistics.median(runs[name])
        print('%-18s %8.0f steps/s  (runs: %s)' % (name, res[name],
                                                   ', '.join('%.0f' % x for x in runs[name])),
              flush=True)
    ratios = {k: res['stack' + s] / res['bare' + s]
              for k, s in (('1p', '-1p'), ('mon+rec-1p', '+mon+rec-1p'), ('np', '-np'))
              if 'stack' + s in res and 'bare' + s in res}
    if 'amb-run-default' in res and 'bare-1p' in res:
        ratios['amb-run-default/bare-1p'] = res['amb-run-default'] / res['bare-1p']
        # each round's own ratio (its two runs minutes apart at most), their median
        ratios['amb-run-default/bare-1p, rounds'] = statistics.median(
            a / b for a, b in zip(runs['amb-run-default'], runs['bare-1p']))
    for case in ('amb-run-foxglove', 'amb-run-watched'):
        if 'amb-run-default' in res and case in res:
            ratios['%s/amb-run-default, rounds' % case] = statistics.median(
                a / b for a, b in zip(runs[case], runs['amb-run-default']))
    for k, v in ratios.items():
        print('ratio %-28s %.2f' % (k if '/' in k else 'stack/bare ' + k, v))
    print('RESULT ' + json.dumps({'steps_s': res, 'ratio': ratios,
                                  'dt': cfg['plant']['dt'],
                                  'substeps': cfg['plant']['substeps']}))


if __name__ == '__main__':
    main()
