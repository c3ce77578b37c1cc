"""amb-run --sweep FILE: a study over the config, a grid and/or Monte Carlo draws over
any node's parameters, each case a run (the core engine by default), one table.

The study file (YAML; examples in config/sweeps/)::

    seed: 1              # the draws' seed: the same seed gives the same rows
    draws: 32            # Monte Carlo draws (default 1: the grid alone)
    duration: 0.8        # simulated seconds per case (default: the config's)
    random:              # node/parameter: a factor on the config's value
      plant/radial_bearing.k: {normal: 0.05}          # relative standard deviation
      sensors/position.gain: {uniform: [0.95, 1.05]}   # factor range
    grid:                # node/parameter: the values, every combination
      radial_controller/cascade.kp: [0.8, 1.0, 1.2]

A plant parameter set this way is the machine's truth only: the controllers keep the
config's value, the model they were designed on (a magnet constant, a bias current,
the rotor's mass: the mismatch a commissioning engineer meets). A study runs what it
asks for: the controllers' ``margin.enforce`` is off, so gains the acceptance would
refuse run (and show where the margin is lost) instead of stopping the study. Each row holds the
case's values and figures: levitated, tripped and by which rule, the peak orbit per
clearance with its ISO 14839-2 zone, the peak sensitivity |S| of the loop with the
true plant and sensors and the controllers' laws with its ISO 14839-3 zone, the 1x
coil current, the saturated fraction. Written: sweep.csv, sweep.json, sweep.png
(and sweep.parquet where pyarrow is installed).
"""
import csv
import itertools
import json
import math
import shutil
import sys

import numpy as np

from amb_ros.config import ConfigError
from amb_ros.cli.run.outputs import EXIT_FAIL, EXIT_OK, EXIT_USAGE, jsonable

KEYS = ('seed', 'draws', 'duration', 'random', 'grid', 'keep_bags')
COLUMNS = ('levitated', 'tripped', 'trip_rule', 'peak_orbit_over_clearance', 'iso_14839_2',
           'peak_sensitivity', 'iso_14839_3', 'current_1x_A', 'saturated_fraction', 'ok')


def _target(where, key):
    from amb_ros.params import NODE_SCHEMAS
    node, _, name = key.partition('/')
    if node not in NODE_SCHEMAS or name not in NODE_SCHEMAS[node].entries:
        raise ConfigError('%s: %s is not a parameter: allowed <node>/<parameter> of the '
                          'nodes %s (docs/parameters.md)' % (where, key[:80],
                                                             ', '.join(NODE_SCHEMAS)))
    return node, name


def load_sweep(path):
    """The study of ``path`` as {'seed', 'draws', 'duration', 'random', 'grid'} checked;
    ConfigError naming the key and what is allowed."""
    import yaml
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as e:
        raise ConfigError('--sweep %s: cannot read it: %s' % (path, e)) from None
    if not isinstance(doc, dict) or set(doc) - set(KEYS):
        raise ConfigError('--sweep %s: unknown keys %s: allowed %s' % (
            path, sorted(set(doc) - set(KEYS)) if isinstance(doc, dict) else doc,
            ', '.join(KEYS)))
    out = {'seed': doc.get('seed', 0), 'draws': doc.get('draws', 1),
           'duration': doc.get('duration'), 'random': {}, 'grid': {},
           'keep_bags': bool(doc.get('keep_bags', False))}
    if not (isinstance(out['seed'], int) and 0 <= out['seed'] < 2 ** 31):
        raise ConfigError('--sweep %s: seed = %r: allowed an integer 0..2147483647' % (
            path, out['seed']))
    if not (isinstance(out['draws'], int) and 1 <= out['draws'] <= 100000):
        raise ConfigError('--sweep %s: draws = %r: allowed 1..100000' % (path, out['draws']))
    d = out['duration']
    if d is not None and not (isinstance(d, (int, float)) and 0 < d <= 1e4):
        raise ConfigError('--sweep %s: duration = %r: allowed (0, 1e4] s' % (path, d))
    for key, spec in (doc.get('random') or {}).items():
        _target(path, key)
        ok = isinstance(spec, dict) and len(spec) == 1 and (
            'normal' in spec and isinstance(spec['normal'], (int, float)) and
            0 <= spec['normal'] <= 1 or 'uniform' in spec and isinstance(spec['uniform'], list)
            and len(spec['uniform']) == 2 and 0 < spec['uniform'][0] <= spec['uniform'][1])
        if not ok:
            raise ConfigError('--sweep %s: random.%s = %r: allowed {normal: relative sd in '
                              '[0, 1]} or {uniform: [lo, hi]} factors, 0 < lo <= hi' % (
                                  path, key, spec))
        out['random'][key] = spec
    for key, values in (doc.get('grid') or {}).items():
        _target(path, key)
        if not (isinstance(values, list) and 1 <= len(values) <= 1000):
            raise ConfigError('--sweep %s: grid.%s = %r: allowed a list of 1..1000 values'
                              % (path, key, values))
        out['grid'][key] = values
    if not out['random'] and not out['grid']:
        raise ConfigError('--sweep %s: nothing varies: give random: and/or grid:' % path)
    return out


def cases(study, cfg, where):
    """[(name, cfg of the case, {key: value})]: every grid point times every draw, the
    draws seeded; each value checked against its parameter's range."""
    from amb_ros.params import NODE_SCHEMAS
    rng = np.random.default_rng(study['seed'])
    keys = list(study['grid'])
    points = list(itertools.product(*[study['grid'][k] for k in keys])) or [()]
    out = []
    for gi, point in enumerate(points):
        for di in range(study['draws']):
            values = dict(zip(keys, point))
            for key, spec in study['random'].items():
                node, name = _target(where, key)
                base = cfg[node][name]
                f = (1.0 + spec['normal'] * rng.standard_normal() if 'normal' in spec
                     else rng.uniform(*spec['uniform']))
                values[key] = type(base)(base * f) if isinstance(base, float) else base * f
            c = {k: dict(v) for k, v in cfg.items()}
            for key, v in values.items():
                node, name = _target(where, key)
                c[node][name] = NODE_SCHEMAS[node].check_one(name, v, where=where)
            if study['duration'] is not None:
                c['plant']['duration'] = float(study['duration'])
            for ctl in ('axial_controller', 'radial_controller'):
                c[ctl]['margin.enforce'] = False   # a study runs what it asks for
            out.append(('case_%04d' % len(out), c, values))
    return out


def truth_margin(cfg):
    """(peak |S|, ISO 14839-3 zone) of the loops with the true plant and sensors (the
    plant's and the sensors' parameters) and the controllers' laws as configured; None
    where the law has no linear loop."""
    from amb_ros.analysis.sensitivity import loops
    from amb_ros.analysis.margins import margins, zone
    from amb_ros.stack import (axis_pair, build_law, build_sensors, kind_of, machine,
                               plant_params, setpoints_of)
    a, r, p = cfg['axial_controller'], cfg['radial_controller'], machine(cfg['plant'])
    if not (kind_of(a).linear_loop and kind_of(r).linear_loop):
        return None, '-'
    sm = build_sensors(cfg['sensors'], truth=True)
    bias = [axis_pair(p, True).bias_voltage] + [axis_pair(p, False).bias_voltage] * 4
    L = loops(plant_params(p), sm, build_law(a, True), build_law(r, False),
              setpoints_of(a, r), bias, p['dt'], 2, 0.0, sm.interp)
    ms = margins(L['axial']) + margins(L['radial'])
    if not all(m['stable'] for m in ms):
        return math.inf, 'unstable'
    peak = max(m['peak'] for m in ms)
    return peak, zone(peak)


def sweep_case(name, cfg, case, namespace, stop, engine='core', values=None,
               keep_bags=False, plots=False):
    """One case: its run, its summary (summary.txt), its row with the case's ``values``
    of the swept parameters; a bag only with ``keep_bags`` (or through the graph, removed
    after the summary), else recorded in memory alone; its plots with ``plots``."""
    from amb_ros.cli.run.study import run_case
    values = values or {}
    sm = run_case(cfg, case, namespace, stop, engine, plots=plots,
                  bag=keep_bags or engine != 'core')
    if not keep_bags:
        shutil.rmtree(case / 'bag', ignore_errors=True)
    peak, zone = truth_margin(cfg)
    sync = sm.get('synchronous_last_10pct') or {}
    row = {'case': name, **values, 'levitated': bool(sm.get('levitated')),
           'tripped': bool(sm.get('tripped')),
           'trip_rule': (sm.get('trip') or {}).get('rule', ''),
           'peak_orbit_over_clearance': sm.get('peak_over_clearance'),
           'iso_14839_2': sm.get('iso_zone', '-'), 'peak_sensitivity': peak,
           'iso_14839_3': zone,
           'current_1x_A': max((sync.get('current_1x_A') or {'-': math.nan}).values()),
           'saturated_fraction': sm.get('saturated_fraction'), 'ok': bool(sm.get('ok'))}
    return jsonable(row)


def line(row, keys, n):
    return '%-10s %s  %-5s %-7s %7s %2s  |S| %5s %-8s' % (
        row['case'], ' '.join('%s=%.4g' % (k.split('/')[-1], row[k]) for k in keys),
        'lev' if row['levitated'] else 'DOWN', 'TRIP' if row['tripped'] else '',
        '%.3f' % row['peak_orbit_over_clearance'] if row['peak_orbit_over_clearance']
        is not None else '-', row['iso_14839_2'],
        '%.2f' % row['peak_sensitivity'] if row['peak_sensitivity'] is not None else '-',
        row['iso_14839_3'])


def plot(rows, study, path):
    """sweep.png: over a 2-parameter grid, the zone map of peak |S| (x: not levitated);
    else histograms of the peak orbit and of peak |S| over the draws."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    grid = list(study['grid'])
    if len(grid) == 2 and study['draws'] == 1:
        xs, ys = study['grid'][grid[0]], study['grid'][grid[1]]
        S = np.full((len(ys), len(xs)), np.nan)
        fig, ax = plt.subplots(figsize=(7, 5.5))
        for r in rows:
            i, j = ys.index(r[grid[1]]), xs.index(r[grid[0]])
            S[i, j] = r['peak_sensitivity'] if r['peak_sensitivity'] is not None and \
                math.isfinite(r['peak_sensitivity'] or math.inf) else np.nan
            if not r['levitated'] or r['tripped']:
                ax.plot(j, i, 'kx', ms=10)
        im = ax.imshow(S, origin='lower', cmap='RdYlGn_r', vmin=1.0, vmax=5.0, aspect='auto')
        fig.colorbar(im, label='peak |S| (ISO 14839-3: A < 3 < B < 4 < C < 5 < D)')
        ax.set_xticks(range(len(xs)), ['%.3g' % x for x in xs])
        ax.set_yticks(range(len(ys)), ['%.3g' % y for y in ys])
        ax.set_xlabel(grid[0])
        ax.set_ylabel(grid[1])
        ax.set_title('x: not levitating or tripped; blank: unstable')
    else:
        fig, axs = plt.subplots(1, 2, figsize=(10, 4))
        orb = [r['peak_orbit_over_clearance'] for r in rows
               if r['peak_orbit_over_clearance'] is not None]
        sen = [r['peak_sensitivity'] for r in rows if r['peak_sensitivity'] is not None and
               math.isfinite(r['peak_sensitivity'])]
        axs[0].hist(orb, bins=max(5, len(orb) // 3))
        axs[0].set_xlabel('peak orbit / clearance')
        axs[1].hist(sen, bins=max(5, len(sen) // 3), color='tab:orange')
        axs[1].axvline(3.0, color='k', ls='--', lw=0.8)
        axs[1].set_xlabel('peak |S| with the true plant (ISO 14839-3 A/B at 3)')
        for a in axs:
            a.set_ylabel('cases')
            a.grid(alpha=0.3)
        fig.suptitle('%d draws (seed %d)' % (len(rows), study['seed']))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_sweep(a, paths, run_dir, stop):
    """The study of ``a.sweep`` over ``paths``: sweep.csv, sweep.json, sweep.png."""
    from amb_ros.cli.run.study import RowRate, run_cases
    from amb_ros.stack import load_stack
    try:
        study = load_sweep(a.sweep)
        if getattr(a, 'draws', None) is not None:
            study['draws'] = a.draws           # the command line's, over the file's
        cfg = load_stack(list(paths) if len(paths) > 1 else paths[0])
        todo = cases(study, cfg, '--sweep %s' % a.sweep)
    except ConfigError as e:
        print('amb-run: %s' % e, file=sys.stderr)
        shutil.rmtree(run_dir, ignore_errors=True)
        return EXIT_USAGE
    keys = list(study['grid']) + list(study['random'])
    base = a.namespace.rstrip('/')
    work = []
    for i, (name, c, values) in enumerate(todo):
        work.append((name, c, run_dir / name, '%s/sweep_%d' % (base, i),
                     {'values': values, 'keep_bags': study['keep_bags'] or a.keep_cases,
                      'plots': a.keep_cases}))
    print('amb-run: %d cases of %s on %s' % (len(todo), a.sweep, a.scheduler or
                                            '%d worker(s)' % a.jobs), flush=True)
    done = []

    rate = RowRate(len(todo))

    def on_row(row):
        done.append(row)
        print('[%*d/%d] %s  (%s)' % (len(str(len(todo))), len(done), len(todo),
                                     line(row, keys, len(todo)), rate.tick()), flush=True)
    try:
        rows = run_cases(sweep_case, work, a, stop, on_row)
    except ConfigError as e:
        print('amb-run: %s' % e, file=sys.stderr)
        shutil.rmtree(run_dir, ignore_errors=True)
        return EXIT_USAGE
    rows = [rows[name] for name, _, _ in todo if name in rows]
    (run_dir / 'sweep.json').write_text(json.dumps({'study': jsonable(study), 'rows': rows},
                                                   indent=1, allow_nan=False))
    with open(run_dir / 'sweep.csv', 'w', newline='') as f:
        w = csv.DictWriter(f, ['case'] + keys + list(COLUMNS))
        w.writeheader()
        w.writerows(rows)
    try:                                   # Parquet too, where pyarrow is installed
        import pyarrow
        import pyarrow.parquet
        cols = ['case'] + keys + list(COLUMNS)
        pyarrow.parquet.write_table(pyarrow.table({c: [r.get(c) for r in rows] for c in cols}),
                                    run_dir / 'sweep.parquet')
    except ImportError:
        pass
    if rows:
        plot(rows, study, run_dir / 'sweep.png')
    print('amb-run: %d of %d cases; sweep.csv, sweep.json, sweep.png in %s' % (
        len(rows), len(todo), run_dir), flush=True)
    if stop.signum is not None:
        return 128 + stop.signum
    return EXIT_OK if len(rows) == len(todo) else EXIT_FAIL
