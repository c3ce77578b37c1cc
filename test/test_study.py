"""Studies on Dask (amb_ros.run.study): a real scheduler and two workers as separate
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
    return subprocess.run([sys.executable, '-m', 'amb_ros.run', '--quiet', '--out',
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
    run = subprocess.Popen([sys.executable, '-m', 'amb_ros.run', '--faults', str(faults),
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


def test_a_scheduler_that_is_not_there_is_one_line(tmp_path):
    r = matrix(['--faults', os.path.join(CONFIG, 'faults'), '--scheduler',
                'tcp://127.0.0.1:%d' % free_port()], tmp_path, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and '--scheduler' in lines[0] and 'allowed' in lines[0], lines
