"""amb-run: start, supervise and report the whole amb_ros stack from one YAML.

  amb-run [--config config/default.yaml] [--duration S] [--mode lockstep|realtime]
          [--processes] [--namespace NS] [--record DIR] [--plots DIR | --no-plots]
          [--seed N] [--out runs]

Builds plant, sensors, axial and radial controllers, monitor and a bag recorder
from one ROS params file, runs them in one process on one executor (default) or
one process per node (--processes), prints progress (sim time, steps/s, real-
time factor), then a summary, and writes into a run folder: the validated
params.yaml, the bag (MCAP), PNG plots, summary.txt and summary.json, and trips/ (the
flight recorder's window around each trip and fault: an MCAP bag and a PNG each).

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
import json
import os
import signal
import sys
import time
from pathlib import Path

from amb_ros.config import ConfigError
from amb_ros.interfaces import NODE, NODES
from amb_ros.cli.run.outputs import (BAG_START_BYTES, EXIT_FAIL, EXIT_OK, EXIT_TRIPPED,
                                EXIT_USAGE, RUN_FOLDER_BYTES, check_outputs, check_space,
                                default_config, free_bytes, jsonable, make_dirs, params_file,
                                remove_created)
from amb_ros.cli.run.namespace import (Claim, Probe, Refused, check_namespace, discovery_wait,
                               localhost_only, lock_namespace, other_publishers)
from amb_ros.cli.run.inprocess import Progress, run_in_process
from amb_ros.cli.run.matrix import run_matrix
from amb_ros.cli.run.processes import run_processes
from amb_ros.cli.run.remote import run_remote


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
                    'and each case\'s summary into the run folder')
    ap.add_argument('--sweep', metavar='FILE',
                    help='a study: a grid and/or Monte Carlo draws over any parameters '
                    '(config/sweeps/*.yaml), each case a run; writes sweep.csv, sweep.json '
                    'and sweep.png into the run folder')
    ap.add_argument('--keep-cases', action='store_true',
                    help='with --faults or --sweep: keep each case\'s bag and plots in its '
                    'folder (default: its summary.txt alone, the case recorded in memory)')
    ap.add_argument('--draws', type=int, metavar='N',
                    help='with --sweep: this many Monte Carlo draws instead of the file\'s '
                    '(1..100000)')
    ap.add_argument('--jobs', type=int, default=1, metavar='N',
                    help='with --faults: run N cases at once on an embedded Dask '
                    'LocalCluster of N worker processes (default 1: one after the other '
                    'here; the results do not depend on it)')
    ap.add_argument('--scheduler', metavar='ADDRESS',
                    help='with --faults: run the cases on a running Dask cluster, e.g. '
                    'tcp://127.0.0.1:8786 (`dask scheduler`, `dask worker ADDRESS` with '
                    'this venv on each machine)')
    ap.add_argument('--duration', type=float, help='simulated time [s] (default: plant.duration '
                    'of the config)')
    ap.add_argument('--mode', choices=('lockstep', 'realtime'), help='default: plant.mode')
    ap.add_argument('--processes', action='store_true', help='one process per node')
    ap.add_argument('--engine', choices=('graph', 'core'), default=None,
                    help='graph: the ROS 2 nodes over DDS (the default of a run); core: the '
                    'same stations stepped in one schedule without DDS, the same bag, '
                    'summary and plots (the default of --faults)')
    ap.add_argument('--namespace', metavar='NS', default='/', help='ROS namespace of the '
                    'whole stack: every node and topic under it (default: /)')
    ap.add_argument('--record', metavar='DIR', help='bag directory (default: RUN/bag)')
    ap.add_argument('--plots', metavar='DIR', help='plot directory (default: RUN/plots)')
    ap.add_argument('--seed', type=int, help='sensor noise seed (default: sensors.seed)')
    ap.add_argument('--out', default='runs', help='parent of the run folder (default: runs)')
    ap.add_argument('--no-monitor', action='store_true', help='leave the monitor out '
                    '(benchmarks)')
    ap.add_argument('--no-record', action='store_true', help='no bag, no plots (benchmarks)')
    ap.add_argument('--no-plots', action='store_true', help='a bag and a summary, no plots')
    ap.add_argument('--foxglove', metavar='[HOST:]PORT', help='serve the run live to Foxglove '
                    'on a WebSocket (the Foxglove SDK): the stepped topics at foxglove.rate '
                    '(100 Hz of sim time), diagnostics and trips; HOST defaults to 127.0.0.1 '
                    '(loopback only), 0.0.0.0 serves every interface; PORT 0 takes a free one')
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
    dt = cfg['plant']['dt']
    if a.duration is not None:
        if not (a.duration >= dt and a.duration <= 1e6):
            raise ConfigError('--duration = %r is out of range: allowed [%g, 1e6] s (at least '
                              'one step of dt = %g s)' % (a.duration, dt, dt))
        cfg['plant']['duration'] = a.duration
    if cfg['plant']['duration'] <= 0:
        raise ConfigError('%s: plant.duration = 0 runs forever; give --duration SECONDS'
                          % path)
    if cfg['plant']['duration'] < dt:
        raise ConfigError('%s: plant.duration = %g is out of range: allowed 0 (no end, with '
                          '--duration) or [%g, 1e6] s (at least one step of dt = %g s)' % (
                              path, cfg['plant']['duration'], dt, dt))
    if a.mode:
        cfg['plant']['mode'] = a.mode
    if a.seed is not None:
        if not 0 <= a.seed < 2 ** 31:
            raise ConfigError('--seed = %d is out of range: allowed 0..2147483647' % a.seed)
        cfg['sensors']['seed'] = a.seed
    a.namespace = check_namespace(a.namespace)
    if a.faults and a.sweep:
        raise ConfigError('--faults and --sweep are two studies: give one')
    if a.draws is not None:
        if not a.sweep:
            raise ConfigError('--draws sets the draws of a study: give --sweep FILE too')
        if not 1 <= a.draws <= 100000:
            raise ConfigError('--draws = %d is out of range: allowed 1..100000' % a.draws)
    if a.engine is None:
        a.engine = 'core' if a.faults or a.sweep else 'graph'
    if a.engine == 'core':
        bad = [o for o, on in (('--processes', a.processes), ('--nodes', a.nodes),
                               ('--mode realtime', cfg['plant']['mode'] == 'realtime'))
               if on]
        if bad:
            raise ConfigError('--engine core steps the stack in one lockstep schedule '
                              'without DDS: leave out %s' % ', '.join(bad))
    if not 1 <= a.jobs <= 64:
        raise ConfigError('--jobs = %d is out of range: allowed 1..64 (cases at once, with '
                          '--faults)' % a.jobs)
    if a.keep_cases and not (a.faults or a.sweep):
        raise ConfigError('--keep-cases keeps the cases of a study: give --faults DIR or '
                          '--sweep FILE too')
    if (a.jobs > 1 or a.scheduler) and not (a.faults or a.sweep):
        raise ConfigError('--jobs and --scheduler run the cases of a study: give --faults '
                          'DIR or --sweep FILE too')
    left_out = {'--no-monitor': a.no_monitor, '--no-record': a.no_record}
    joined = {'--foxglove': a.foxglove is not None}
    if a.foxglove is not None:
        if a.engine == 'core' or a.faults or a.sweep:
            raise ConfigError('--foxglove serves a run of the node graph: leave out %s' % (
                '--faults' if a.faults else '--sweep' if a.sweep else '--engine core'))
        cfg['foxglove'].update(foxglove_address(a.foxglove))
    stack_nodes = [n.name for n in NODES if not left_out.get(n.leave_out) and
                   joined.get(n.join, True)]
    a.join = [n.name for n in NODES if n.join and joined.get(n.join)]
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


def foxglove_address(text):
    """{'host', 'port'} of ``--foxglove [HOST:]PORT`` (HOST by default the schema's,
    loopback), each checked by the foxglove node's schema; one ConfigError naming the
    option otherwise."""
    from amb_ros.params import NODE_SCHEMAS
    schema = NODE_SCHEMAS['foxglove']
    host, _, port = text.rpartition(':')
    out = {'host': host.strip('[]') or schema.entries['host'][0]}
    try:
        if not port.isdigit():
            raise ConfigError(port)
        out['port'] = int(port)
        for k, v in out.items():
            schema.check_one(k, v)
    except ConfigError:
        raise ConfigError('--foxglove = %r: allowed [HOST:]PORT, PORT in 0..65535 (0: any '
                          'free port), e.g. 8765 or 0.0.0.0:8765' % text[:80]) from None
    return out


def bag_room(cfg, bag_dir):
    """A warning line when the bag this run is expected to write
    (``bag.expected_bytes``) is larger than the free space where it goes (the run then
    ends in the recorder's named fault when the disk is full, with a readable bag), or
    None."""
    from amb_ros.stack.recording import expected_bytes
    p = cfg['plant']
    if bag_dir is None or p['duration'] <= 0:
        return None
    need = expected_bytes(cfg, int(round(p['duration'] / p['dt'])))
    free = free_bytes(bag_dir)
    if free is None or free >= need:
        return None
    return ('amb-run: warning: the bag of this run is expected to take %.1f MB, %s has %.1f MB '
            'free: the run will end in a recorder fault when the disk is full (give a shorter '
            '--duration, --record elsewhere or --no-record)' % (need / 1e6, bag_dir, free / 1e6))


def main(argv=None):
    a = parse_args(argv)
    painters = []
    try:
        return _main(a, painters)
    finally:
        for p in painters:
            p.close()


def _main(a, painters):
    if (a.faults or a.sweep) and a.jobs > 1 and not a.scheduler:
        from amb_ros.cli.run.study import fork_server
        fork_server(early=True)     # the workers' modules load beside this process's start
    probe = early_probe(a)
    try:
        return _main_probed(a, painters, probe)
    finally:
        if probe is not None:
            probe.close()


def early_probe(a):
    """The look for another publisher on the stack's topics (``namespace.Probe``) when it
    goes on beside the build of a whole stack in this process, told from the command line
    alone: started before the configs are read, so that its discovery wait overlaps
    their validation too. None otherwise (the look then comes before anything starts),
    and for a command line ``configure`` refuses."""
    if a.faults or a.sweep or a.processes or a.nodes is not None or \
            a.engine not in (None, 'graph'):
        return None
    try:
        ns = check_namespace(a.namespace)
        discovery_wait()
    except ConfigError:
        return None
    localhost_only()
    return Probe(ns)


def _main_probed(a, painters, probe):
    from amb_ros.signals import Signals
    try:
        path, cfg = configure(a)
        stamp = time.strftime('%Y%m%d-%H%M%S')
        run_dir = Path(a.out) / stamp
        i = 1
        while os.path.lexists(run_dir):
            run_dir = Path(a.out) / ('%s-%d' % (stamp, i))
            i += 1
        bag_dir = None if a.no_record else Path(a.record) if a.record else run_dir / 'bag'
        if a.no_plots and a.plots:
            raise ConfigError('--plots DIR and --no-plots exclude each other: give one')
        plots_dir = None if a.no_record or a.no_plots else Path(a.plots) if a.plots else \
            run_dir / 'plots'
        check_outputs([('--out', a.out), ('--record', a.record), ('--plots', a.plots)])
        if plots_dir is not None and not (a.faults or a.sweep):
            from amb_ros.report.painter import Painters
            painters.append(Painters())      # matplotlib loads beside the run (report.painter)
        if not (a.faults or a.sweep):
            from amb_ros.bag import RESERVE_BYTES
            check_space([('--out', run_dir, RUN_FOLDER_BYTES, 'the run folder\'s files'),
                         ('--record', bag_dir, RESERVE_BYTES + BAG_START_BYTES,
                          'the bag\'s reserve and first chunk')])
            room = bag_room(cfg, bag_dir)
            if room:
                print(room, file=sys.stderr, flush=True)
        if a.engine == 'graph':
            discovery_wait()
    except ConfigError as e:
        print('amb-run: %s' % e, file=sys.stderr)
        return EXIT_USAGE
    localhost_only()
    sig = Signals()
    sig.late_fault = None
    graph_run = a.engine == 'graph' and not (a.faults or a.sweep)
    # the stack's claim on its namespace, before anything else of it exists (cli.run.namespace):
    # this machine's lock (a whole stack, not one half of a split one), and in the domain
    try:
        lock = lock_namespace(a.namespace) if graph_run and not a.split else None
    except ConfigError as e:
        sig.restore()
        print('amb-run: %s' % e, file=sys.stderr)
        return EXIT_USAGE
    claim = Claim(a.namespace, a.local) if graph_run else None
    try:
        # the look for another publisher on the stack's topics: beside the build (``probe``,
        # started in _main), or before anything starts
        others = other_publishers(a.namespace, owners=set(a.local) if a.split else None) \
            if a.engine == 'graph' and probe is None else []
        if others:
            print(already(a.namespace, others), file=sys.stderr)
            return EXIT_USAGE
        first = claim.earlier() if claim is not None else []
        if first:
            t_ns, pid, host = first[0]
            print('amb-run: another amb-run stack claimed namespace %s %.1f s before this one '
                  '(pid %d on %s); stop it, or run this stack with its own --namespace' % (
                      a.namespace, (claim.me[0] - t_ns) * 1e-9, pid, host), file=sys.stderr)
            return EXIT_USAGE
        if a.faults or a.sweep:
            try:
                run_dir.mkdir(parents=True)
            except OSError as e:
                print('amb-run: cannot create the run folder %s: %s' % (
                    run_dir, e.strerror or e), file=sys.stderr)
                return EXIT_USAGE
            from amb_ros.cli.run.sweep import run_sweep
            study = run_matrix if a.faults else run_sweep
            return study(a, a.config or [default_config()], run_dir, sig)
        if 'plant' not in a.local:
            return run_remote(a, path, cfg, sig)
        if 'recorder' not in a.local:
            bag_dir = plots_dir = None          # recorded on the other host
        created = []
        if 'monitor' in cfg and not cfg['monitor']['flight.path']:
            cfg['monitor']['flight.path'] = str(run_dir / 'trips')
        try:
            make_dirs(created, run_dir, bag_dir.parent if bag_dir else None, plots_dir)
            params_file(cfg, run_dir, cfg['plant']['mode'] == 'lockstep')
        except OSError as e:
            remove_created(created)
            print('amb-run: cannot create the run folder %s: %s' % (run_dir, e.strerror or e),
                  file=sys.stderr)
            return EXIT_USAGE
        try:
            return _run(a, path, cfg, run_dir, bag_dir, plots_dir, sig,
                        painters[0].paint if painters else None, probe)
        except Refused as e:             # before the first step: nothing of the run kept
            remove_created(created + ([bag_dir] if bag_dir is not None else []))
            print(already(a.namespace, e.args[0]), file=sys.stderr)
            return EXIT_USAGE
    finally:
        if claim is not None:
            claim.close()
        if lock is not None:
            lock.close()
        sig.restore()


def _compile_once(cfg, say):
    """The stations' compiled steps loaded, or compiled first on a new machine (told),
    before the nodes start: none of them then compiles inside its first steps."""
    if any(v.get('kernel') == 'compiled' for v in cfg.values()):     # the loop nodes' own
        from amb_ros.engine.core import compile_once
        compile_once(say)


def already(ns, others):
    """The one line of a refusal to start beside another publisher on the stack's topics
    (``others``: [(topic, node)])."""
    topics = sorted({t for t, _ in others})
    who = sorted({w for _, w in others if 'not yet named' not in w})
    return ('amb-run: another publisher is already on this stack\'s topics in namespace '
            '%s: %s%s (%s); stop it, or run this stack with its own --namespace' % (
                ns, ', '.join(topics[:3]), ' ...' if len(topics) > 3 else '',
                'nodes ' + ', '.join(who[:3]) if who else 'from another process'))


def _run(a, path, cfg, run_dir, bag_dir, plots_dir, stop, paint=None, probe=None):
    p = cfg['plant']
    print('amb-run: %s, %s, %g s simulated at dt = %g s, %s%s%s' % (
        path, p['model'], p['duration'], p['dt'], p['mode'],
        ', one process per node' if a.processes else ', core engine (no DDS)'
        if a.engine == 'core' else ', one process',
        ', namespace %s' % a.namespace if a.namespace != '/' else ''), flush=True)
    print('  run folder %s' % run_dir, flush=True)
    progress = Progress(p['dt'], a.quiet)
    say = None if a.quiet else lambda text: print('  ' + text, flush=True)
    try:
        if a.engine == 'core':
            from amb_ros.engine.core import run_core
            steps, wall, fault, k_end, final, kept = run_core(cfg, bag_dir, stop, progress, say)
        elif a.processes:
            _compile_once(cfg, say)
            steps, wall, fault, k_end, final, kept = run_processes(
                cfg, run_dir, bag_dir, not a.no_monitor, stop, progress, a.namespace,
                join=a.join)
        else:
            _compile_once(cfg, say)
            steps, wall, fault, k_end, final, kept = run_in_process(
                cfg, bag_dir, not a.no_monitor, stop, progress, a.namespace,
                only=a.local if a.split else None,
                listeners=sum(NODE[n].listens for n in a.stack_nodes) if a.split else None,
                join=a.join, probe=probe)
    except (ConfigError, ValueError) as e:
        print('amb-run: %s' % e, file=sys.stderr)
        return EXIT_USAGE
    fault = fault or stop.late_fault
    rate = steps / wall if wall > 0 else 0.0
    from amb_ros.report import summarize
    summary = summarize(cfg, bag_dir, plots_dir, steps_per_s=rate, wall_s=wall, fault=fault,
                        stopped=stop.signum, k_end=k_end, final=final, kept=kept,
                        paint=paint)
    text = summary.pop('text')
    summary = jsonable(summary)
    log = p.get('touchdown.drop_log')
    tds = (summary.get('backup_bearing') or {}).get('touchdowns')
    if log and tds:
        from amb_ros.report.droplog import append
        try:
            rec = append(log, run_dir, tds, max(e['spin_rad_s'] for e in tds))
            text += '\ndrop log                  %s: drop %d of this machine, %d touchdowns, ' \
                '%.3g J of friction in all' % (log, rec['totals']['drops'],
                                              rec['totals']['touchdowns'],
                                              rec['totals']['friction_energy_J'])
        except OSError as e:
            print('amb-run: could not append to the drop log %s: %s' % (log, e.strerror or e),
                  file=sys.stderr)
    flight = flight_captures(cfg)
    if flight:
        summary['flight_recorder'] = flight
        for j, c in enumerate(flight, 1):
            text += '\nflight recorder           capture %d at t = %.4f s (%s): %s' % (
                j, c['t_s'], c['reason'][:80], c['png'])
        if log:
            from amb_ros.report.droplog import append_events
            from amb_ros.stack.builders import spin_of
            try:
                append_events(log, run_dir, flight, lambda t: spin_of(p).at(t)[0])
                text += '\ndrop log                  %s: %d event(s) of the flight recorder' % (
                    log, len(flight))
            except OSError as e:
                print('amb-run: could not append to the drop log %s: %s' % (
                    log, e.strerror or e), file=sys.stderr)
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
            signal.Signals(stop.signum).name, (steps if k_end is None else k_end) * p['dt']),
            file=sys.stderr)
        return 128 + stop.signum
    if fault:
        print('amb-run: %s' % fault, file=sys.stderr)
        return EXIT_FAIL
    if summary.get('tripped') and summary.get('bag_complete', True):
        return EXIT_TRIPPED
    return EXIT_OK if summary['ok'] else EXIT_FAIL


def flight_captures(cfg):
    """The flight recorder's captures of this run (its monitor's ``captures.json``)."""
    path = (cfg.get('monitor') or {}).get('flight.path')
    if not path:
        return []
    try:
        with open(os.path.join(path, 'captures.json')) as f:
            caps = json.load(f)
    except (OSError, ValueError):
        return []
    return [c for c in caps if isinstance(c, dict) and {'t_s', 'reason', 'png'} <= set(c)]


if __name__ == '__main__':
    sys.exit(main())
