"""amb_ros.entry: every executable is quiet on a signal at any moment of its life,
its imports and start-up included (exit 0 or 130, no traceback, no hang)."""
import os
import signal
import subprocess
import sys
import time

import pytest

from amb_ros import entry
from amb_ros.executables import ALIASES, ROS_EXECUTABLES, TARGETS

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', 'config')
DELAYS = (0.05, 0.15, 0.2, 0.4, 0.5, 1.0, 3.0)
# long enough to catch a hang, never a speed budget (a slow machine only takes longer)
HANG_S = 30.0
START_GUARD_S = 600.0
NOISE = ('Traceback', 'Fatal Python error', 'KeyboardInterrupt', 'ImportError',
         'context is invalid')


def executable(name):
    """lib/amb_ros/<name> as the bootstrap installed it (what `ros2 run` starts), else
    the same program through entry.command."""
    path = os.path.join(sys.prefix, 'lib', 'amb_ros', name)
    return [path] if os.access(path, os.X_OK) else entry.command(name)


def arguments(name, out):
    """Arguments that keep each executable busy past the last signal."""
    if name == 'analyze':
        return ['modes', '--config', os.path.join(CONFIG, 'flexible.yaml'), '--json']
    ns = 'entry_' + name.replace(' --', '_')      # stacks apart: none refuses another
    if name == 'run':
        return ['--duration', '60', '--quiet', '--no-record', '--out', str(out),
                '--namespace', ns]
    if name == 'run --processes':
        return ['--duration', '60', '--quiet', '--no-record', '--processes', '--out',
                str(out), '--namespace', ns]
    return ['--ros-args', '-r', '__ns:=/' + ns]


def test_every_executable_enters_through_the_quiet_entry():
    for name, target in ROS_EXECUTABLES.items():
        assert target == 'amb_ros.entry:%s' % name
        assert callable(getattr(entry, name))
    for alias, name in ALIASES.items():
        assert name in TARGETS and callable(getattr(entry, alias.replace('-', '_')))
    text = entry.launcher('plant', '/x/python', '/src')
    assert text.startswith('#!/x/python -S\n') and "start('plant')" in text


@pytest.mark.parametrize('delay', DELAYS)
def test_a_signal_at_any_moment_of_start_up_is_quiet(tmp_path, delay):
    """SIGINT `delay` s after each executable (and amb-run, amb-run --processes) started,
    as ./amb and amb-run start a program (SIGINT/SIGTERM blocked until its launcher's
    first lines, so that one during CPython's own initialisation waits for them): each
    exits 0 or 130 with no traceback, well before the hang cap."""
    names = list(ROS_EXECUTABLES) + ['run --processes']
    procs = {}
    for name in names:
        out = tmp_path / name.replace(' ', '_')
        out.mkdir()
        cmd = executable(name.split()[0]) + arguments(name, out / 'runs')
        with entry.signals_blocked():            # as ./amb and amb-run start them
            procs[name] = subprocess.Popen(cmd, cwd=str(out), stdout=subprocess.PIPE,
                                           stderr=subprocess.STDOUT,
                                           stdin=subprocess.DEVNULL, text=True)
    t0 = time.monotonic()
    time.sleep(max(0.0, delay - (time.monotonic() - t0)))
    for p in procs.values():
        p.send_signal(signal.SIGINT)
    sent = time.monotonic()
    results = {}
    try:
        for name, p in procs.items():
            text, _ = p.communicate(timeout=max(1.0, HANG_S - (time.monotonic() - sent)))
            results[name] = (p.returncode, text, time.monotonic() - sent)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.communicate()
    for name, (rc, text, took) in results.items():
        assert rc in (0, 130), (name, delay, rc, text[-2000:])
        assert not any(w in text for w in NOISE), (name, delay, text[-2000:])
    # a --processes run leaves no child behind
    left = subprocess.run(['pgrep', '-f', str(tmp_path)], capture_output=True,
                          text=True).stdout.split()
    assert not left, left


SWALLOWED = """
import gc, os, signal, sys, weakref


class Lock:
    pass


def main():
    # a signal that arrives while a weakref callback runs (as an import's module lock's
    # does, in a start-up that imports in two threads): its KeyboardInterrupt cannot
    # propagate from there
    lock = Lock()
    ref = weakref.ref(lock, lambda r: os.kill(os.getpid(), signal.SIG))
    del lock
    gc.collect()
    from amb_ros.signals import Signals
    sig = Signals()                      # amb-run's and the nodes' own, installed later
    print('adopted', sig.signum, flush=True)
    sig.restore()
    return 3 if sig.signum is None else 0
"""


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_swallowed_where_it_cannot_propagate_still_stops_the_run(tmp_path, sig):
    """A signal whose KeyboardInterrupt is raised inside a weakref callback (Python can
    only print it there and go on): no traceback, and the stop flag the run installs
    next (signals.Signals) has it, so the run stops as on any signal."""
    (tmp_path / 'swallowed.py').write_text(SWALLOWED.replace('signal.SIG)', 'signal.%s)' %
                                                             signal.Signals(sig).name))
    code = ('import sys; sys.path[:0] = [%r, %r]; from amb_ros import entry; '
            'sys.exit(entry.start("swallowed:main"))' % (str(tmp_path), entry.package_root()))
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       timeout=HANG_S)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.strip() == 'adopted %d' % int(sig), r.stdout + r.stderr
    assert not any(w in r.stdout + r.stderr for w in NOISE), r.stderr


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_the_imports_is_one_line_and_exit_130(sig):
    """The window the entry exists for: a signal while the target's imports run ends
    the process at once with one line, in the same form for SIGINT and SIGTERM."""
    code = ('import sys, os, signal; sys.path.append(%r); from amb_ros import entry; '
            'entry.quiet_start("plant"); os.kill(os.getpid(), %d); import time; '
            'time.sleep(30)' % (entry.package_root(), int(sig)))
    r = subprocess.run([sys.executable, '-S', '-c', code], capture_output=True, text=True,
                       timeout=HANG_S)
    assert r.returncode == 130
    assert r.stderr == 'plant: stopped by %s\n' % signal.Signals(sig).name


def test_a_signal_once_started_is_quiet(tmp_path):
    """SIGINT right after each executable's first line of output (its node is built, or
    amb-run has begun): each stops through its own handling, quietly."""
    names = [n for n in ROS_EXECUTABLES if n != 'analyze'] + ['run --processes']
    procs = {}
    for name in names:
        out = tmp_path / name.replace(' ', '_')
        out.mkdir()
        log = open(out / 'out.log', 'w')
        args = arguments(name, out / 'runs')
        if name.startswith('run'):
            args.remove('--quiet')
        procs[name] = (subprocess.Popen(executable(name.split()[0]) + args, cwd=str(out),
                                        stdout=log, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL), out / 'out.log')
        log.close()
    try:
        waiting = dict(procs)
        # eight executables start at once on two cores: a guard against a hang, not a
        # budget (each one's start-up is its imports and its discovery waits)
        t_end = time.monotonic() + START_GUARD_S
        while waiting and time.monotonic() < t_end:
            for name, (p, log) in list(waiting.items()):
                if p.poll() is not None or log.stat().st_size > 0:
                    p.send_signal(signal.SIGINT)
                    del waiting[name]
            time.sleep(0.02)
        assert not waiting, 'no output within %g s: %s' % (START_GUARD_S, sorted(waiting))
        for name, (p, log) in procs.items():
            p.wait(timeout=HANG_S)
    finally:
        for p, _ in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    for name, (p, log) in procs.items():
        text = log.read_text()
        assert p.returncode in (0, 130), (name, p.returncode, text[-2000:])
        assert not any(w in text for w in NOISE), (name, text[-2000:])
