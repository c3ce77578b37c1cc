"""Studies on Dask (amb_ros.cli.run.study): a real scheduler and two workers as separate
processes on localhost; a worker lost mid-run costs no case and runs none twice."""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', 'config')
DASK = os.path.join(os.path.dirname(sys.executable), 'dask')
CASES = ('probe_open', 'blade_loss', 'shock_small', 'supply_sag', 'probe_stuck',
         'amplifier_open')


def free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def faults_dir(tmp_path):
    d = tmp_path / 'faults'
    d.mkdir()
    for c in CASES:
        shutil.copy(os.path.join(CONFIG, 'faults', c + '.yaml'), d)
    return d


def matrix(args, out, timeout=600):
    return subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--quiet', '--out',
                           str(out)] + args, capture_output=True, text=True, timeout=timeout)


def rows(out):
    run = next(p for p in out.iterdir() if p.is_dir())
    return json.loads((run / 'faults.json').read_text())


def start(cmd):
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def stop(p):
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=30)


@pytest.fixture
def cluster():
    """A `dask scheduler` and two `dask worker`s (one thread each), each a process group
    of its own; yields (address, workers)."""
    port = free_port()
    addr = 'tcp://127.0.0.1:%d' % port
    procs = [start([DASK, 'scheduler', '--host', '127.0.0.1', '--port', str(port),
                    '--no-dashboard'])]
    try:
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end:
            with socket.socket() as s:
                if s.connect_ex(('127.0.0.1', port)) == 0:
                    break
            time.sleep(0.2)
        workers = [start([DASK, 'worker', addr, '--nthreads', '1', '--no-dashboard',
                          '--name', 'w%d' % i]) for i in range(2)]
        procs += workers
        yield addr, workers
    finally:
        for p in reversed(procs):
            stop(p)


def test_a_worker_lost_mid_run_costs_no_case_and_runs_none_twice(tmp_path, cluster):
    addr, workers = cluster
    faults = faults_dir(tmp_path)
    ref = matrix(['--faults', str(faults)], tmp_path / 'one')
    assert ref.returncode == 0, ref.stderr
    want = {r['case']: r['outcome'] for r in rows(tmp_path / 'one')}
    assert sorted(want) == sorted(CASES)
    run = subprocess.Popen([sys.executable, '-m', 'amb_ros.cli.run', '--faults', str(faults),
                            '--scheduler', addr, '--out', str(tmp_path / 'dask')],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        seen = []
        for line in run.stdout:               # the first finished row: the others run
            if line.split()[:1] and line.split()[0] in CASES:
                seen.append(line.split()[0])
                break
        stop(workers[0])                      # a machine lost: nanny and worker at once
        out, err = run.communicate(timeout=600)
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == 0, err
    got = rows(tmp_path / 'dask')
    names = [r['case'] for r in got]
    assert sorted(names) == sorted(CASES), names          # every case, exactly once
    assert {r['case']: r['outcome'] for r in got} == want
    assert seen


def test_a_case_keeps_its_summary_alone_unless_asked_for_its_bag_and_plots(tmp_path):
    """A study's case is recorded in memory (its summary.txt in its folder); with
    --keep-cases its bag and plots too, and the same rows either way."""
    faults = tmp_path / 'two'
    faults.mkdir()
    for c in CASES[:2]:
        shutil.copy(os.path.join(CONFIG, 'faults', c + '.yaml'), faults)
    lean = matrix(['--faults', str(faults)], tmp_path / 'lean')
    kept = matrix(['--faults', str(faults), '--keep-cases'], tmp_path / 'kept')
    assert lean.returncode == kept.returncode == 0, lean.stderr + kept.stderr
    for out, want in (('lean', {'summary.txt'}), ('kept', {'summary.txt', 'bag', 'plots'})):
        run = next(p for p in (tmp_path / out).iterdir() if p.is_dir())
        for c in CASES[:2]:
            assert {f.name for f in (run / c).iterdir()} == want, (out, c)
    drop = ('summary', )
    a = [{k: v for k, v in r.items() if k not in drop} for r in rows(tmp_path / 'lean')]
    b = [{k: v for k, v in r.items() if k not in drop} for r in rows(tmp_path / 'kept')]
    assert a == b
    sa = [r['summary'] for r in rows(tmp_path / 'lean')]
    sb = [r['summary'] for r in rows(tmp_path / 'kept')]
    for x, y in zip(sa, sb):
        assert x['summary_from'] == 'memory' and y['summary_from'] == 'memory'
        assert x['bag'] is None and y['bag'] and y['plots']
        for k in ('tripped', 'trip', 'levitated', 'peak_orbit_after_fault', 'bag_complete',
                  'steps_recorded', 'iso_zone'):
            assert x[k] == y[k], k


def _cases(n, duration=0.3, substeps=1):
    return [('c%d' % i, {'plant': {'duration': duration, 'dt': 1e-4, 'substeps': substeps}})
            for i in range(n)]


def test_batches_keep_every_case_once_in_order_and_the_workers_busy():
    from amb_ros.cli.run.study import batches
    cases = _cases(1000)
    b = batches(cases, 2)
    assert [c for x in b for c in x] == cases            # equal costs: in their order
    assert max(map(len, b)) == 16 and len(b) >= 16
    assert batches(_cases(15), 2) == [[c] for c in _cases(15)]    # one case a task
    assert batches([], 2) == []
    small = batches(_cases(40), 2)
    assert len(small) == 20 and all(len(x) == 2 for x in small)


def test_the_costliest_cases_go_first():
    """The fault matrix's two drops at speed (0.6 and 0.4 s at 8 RK4 sub-steps) take most
    of its time: they start first, one on each worker, and the short cases fill in."""
    from amb_ros.cli.run.study import batches, case_cost
    from amb_ros.stack import load_stack
    faults = os.path.join(CONFIG, 'faults')
    names = sorted(f[:-5] for f in os.listdir(faults) if f.endswith('.yaml'))
    cases = [(n, load_stack([os.path.join(CONFIG, 'default.yaml'),
                             os.path.join(faults, n + '.yaml')])) for n in names]
    order = [x[0][0] for x in batches(cases, 2)]
    assert order[:2] == ['drop_at_speed', 'drop_at_speed_no_friction'], order
    costs = [case_cost(dict(cases)[n]) for n in order]
    assert costs == sorted(costs, reverse=True) and costs[1] > 5 * costs[-1]
    rest = [n for n in names if not n.startswith('drop_at_speed')]
    assert [n for n in order if n in rest and case_cost(dict(cases)[n]) == costs[-1]] == [
        n for n in rest if case_cost(dict(cases)[n]) == costs[-1]]   # among equals, in order


def test_a_scheduler_that_is_not_there_is_one_line(tmp_path):
    r = matrix(['--faults', os.path.join(CONFIG, 'faults'), '--scheduler',
                'tcp://127.0.0.1:%d' % free_port()], tmp_path, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and '--scheduler' in lines[0] and 'allowed' in lines[0], lines
