"""amb-run --faults: the fault matrix, every scenario of a folder over the config,
case by case or on worker processes, as a table and faults.json."""
import json
import signal
import sys
from pathlib import Path

from amb_ros.config import ConfigError
from amb_ros.run.common import EXIT_FAIL, EXIT_OK, EXIT_USAGE, jsonable
from amb_ros.run.inprocess import Progress, run_in_process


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


def matrix_case(name, cfg, case, namespace, stop, engine='graph'):
    """One case of the fault matrix through the node graph: its bag, plots and summary
    in ``case``; the row of the table (jsonable)."""
    from amb_ros.report import summarize
    case.mkdir(parents=True)
    progress = Progress(cfg['plant']['dt'], True)
    if engine == 'core':
        from amb_ros.engine.core import run_core
        steps, wall, fault, k_end, final = run_core(cfg, case / 'bag', True, stop, progress)
    else:
        steps, wall, fault, k_end, final = run_in_process(cfg, case / 'bag', True, stop,
                                                          progress, namespace)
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


def _matrix_worker(name, cfg, case, namespace, engine='graph'):
    """A case in a worker process, ended early with its bag closed on a stop."""
    if _STOP_ALL is not None and _STOP_ALL.is_set():
        return None, signal.SIGINT
    stop = _WorkerStop()
    try:
        return matrix_case(name, cfg, case, namespace, stop, engine), stop.signum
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
                               '%s/matrix_%d' % (base, i), a.engine)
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
            rows[name] = matrix_case(name, cfg, run_dir / name, a.namespace, stop, a.engine)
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
