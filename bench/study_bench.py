"""A study's wall against its kernel's: ``amb-run --sweep config/sweeps/tolerance.yaml
--draws N --jobs J`` as a user types it (a fresh process: the Dask cluster, the rows,
sweep.csv/json/png), against the time its steps take in the core engine's compiled
step alone (one draw's scenario run in this process without a bag: steps / wall),
divided among the workers; and the fault matrix (``--faults config/faults --jobs J``)
as typed.

  python bench/study_bench.py [--draws 1000] [--jobs 2] [--repeat 1]   (./amb shell)

Prints a table and ``RESULT {...}``: the medians of ``--repeat`` runs of each command's
wall; the study's steps, the compiled steps/s and study wall / (steps / steps/s / J).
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
sys.path.insert(0, os.path.join(HERE, '..'))
CONFIG = os.path.join(HERE, '..', 'config')
SWEEP = os.path.join(CONFIG, 'sweeps', 'tolerance.yaml')
FAULTS = os.path.join(CONFIG, 'faults')


def command(args, out):
    """The wall [s] of one ``amb-run`` with ``args``."""
    cmd = [sys.executable, '-m', 'amb_ros.cli.run', '--out', out] + args
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit('amb-run %s failed (%d): %s' % (' '.join(args), r.returncode,
                                                          r.stderr[-2000:]))
    return wall


def compiled_rate():
    """(steps of one draw, compiled steps/s): the study's scenario (its duration) on
    config/default.yaml, run by the core engine without a bag, the best of three."""
    from amb_ros.engine.core import CoreStack, compile_once
    from amb_ros.stack import load_stack
    from amb_ros.cli.run.sweep import load_sweep
    compile_once()
    study = load_sweep(SWEEP)
    cfg = load_stack(os.path.join(CONFIG, 'default.yaml'))
    cfg['plant']['duration'] = study['duration']
    best = 0.0
    for _ in range(3):
        st = CoreStack(cfg)
        t0 = time.perf_counter()
        st.run()
        wall = time.perf_counter() - t0
        assert st.fused is not None and st.fused.steps > 0, 'the compiled step did not run'
        best = max(best, st.plant.k / wall)
    return st.plant.k, best


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--draws', type=int, default=1000)
    ap.add_argument('--jobs', type=int, default=2)
    ap.add_argument('--repeat', type=int, default=1)
    a = ap.parse_args()
    steps, rate = compiled_rate()
    walls = {'study': [], 'faults': []}
    with tempfile.TemporaryDirectory() as out:
        for _ in range(a.repeat):                   # round-robin over the commands
            walls['study'].append(command(['--sweep', SWEEP, '--draws', str(a.draws),
                                           '--jobs', str(a.jobs)], out))
            walls['faults'].append(command(['--faults', FAULTS, '--jobs', str(a.jobs)], out))
    study, faults = statistics.median(walls['study']), statistics.median(walls['faults'])
    ideal = a.draws * steps / rate / a.jobs
    res = {'draws': a.draws, 'jobs': a.jobs, 'study_s': round(study, 2),
           'steps': a.draws * steps, 'compiled_steps_per_s': round(rate),
           'kernel_s_per_worker': round(ideal, 2), 'study_over_kernel': round(study / ideal, 2),
           'rows_per_s': round(a.draws / study, 1), 'faults_s': round(faults, 2)}
    print('| command | wall | against its kernel |')
    print('|---|---|---|')
    print('| `--sweep tolerance.yaml --draws %d --jobs %d` | %.1f s (%.1f rows/s) | %.2f '
          '(%d steps at %d compiled steps/s on %d workers: %.1f s) |' % (
              a.draws, a.jobs, study, a.draws / study, study / ideal, a.draws * steps, rate,
              a.jobs, ideal))
    print('| `--faults config/faults --jobs %d` | %.1f s | |' % (a.jobs, faults))
    print('RESULT %s' % json.dumps(res))


if __name__ == '__main__':
    main()
