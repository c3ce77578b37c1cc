"""amb-run --faults: the fault matrix, every scenario of a folder over the config, as
a table and faults.json; the cases on the study executor (run.study: Dask)."""
import json
import shutil
import sys
from pathlib import Path

from amb_ros.config import ConfigError
from amb_ros.cli.run.outputs import EXIT_FAIL, EXIT_OK, EXIT_USAGE, jsonable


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


def matrix_case(name, cfg, case, namespace, stop, engine='core', keep=False):
    """One case of the fault matrix in ``engine`` (core, or graph: the node graph in
    ``namespace``): its summary in ``case``, with ``keep`` its bag and plots too (else
    recorded in memory on the core engine, the graph's bag removed after the
    summary); the row of the table (jsonable)."""
    from amb_ros.cli.run.study import run_case
    sm = jsonable(run_case(cfg, case, namespace, stop, engine, plots=keep,
                           bag=keep or engine != 'core'))
    if not keep:
        shutil.rmtree(case / 'bag', ignore_errors=True)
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


def run_matrix(a, paths, run_dir, stop):
    """Every scenario of ``a.faults`` over ``paths``: a table, faults.json, a summary
    per case (with ``a.keep_cases`` its bag and plots too)."""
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
    from amb_ros.cli.run.study import RowRate, run_cases
    base = a.namespace.rstrip('/')
    # case i in the namespace <namespace>/matrix_<i> (the graph engine: concurrent stacks
    # never meet); lockstep makes each case's result the same wherever it runs
    cases = [(name, cfg, run_dir / name, '%s/matrix_%d' % (base, i) if a.jobs > 1 or
              a.scheduler else a.namespace, {'keep': a.keep_cases})
             for i, (name, cfg) in enumerate(cfgs)]
    rate = RowRate(len(cases))

    def on_row(row):
        rate.done += 1
        print(matrix_line(row), flush=True)
    try:
        rows = run_cases(matrix_case, cases, a, stop, on_row)
    except ConfigError as e:
        print('amb-run: %s' % e, file=sys.stderr)
        shutil.rmtree(run_dir, ignore_errors=True)         # nothing was run: no folder
        return EXIT_USAGE
    rows = [rows[name] for name, _ in cfgs if name in rows]
    (run_dir / 'faults.json').write_text(json.dumps(jsonable(rows), indent=1, allow_nan=False))
    print('amb-run: %d cases (%s); orbit = peak distance from the setpoint after the fault / '
          'clearance; faults.json and each case\'s %s in %s' % (
              len(rows), rate.text(), 'bag, plots and summary' if a.keep_cases else 'summary',
              run_dir), flush=True)
    if stop.signum is not None:
        return 128 + stop.signum
    return EXIT_FAIL if any(r['outcome'] == 'FAULT' for r in rows) else EXIT_OK
