"""The entry of every executable: quiet on SIGINT/SIGTERM from its first instruction.

A node or amb-run spends its first second importing rclpy, numpy and scipy. A
signal then would print a KeyboardInterrupt traceback, or surface as rclpy's
misleading "The C extension ... isn't present" ImportError. So each executable
enters here: ``start(name)`` installs a handler that ends the process at once
(one line, exit 130) while nothing can be lost, completes ``site`` when the
launcher ran Python with ``-S`` (the bootstrap's launchers do, so that even the
site-packages scan is covered), imports the target, and from then on turns
SIGINT/SIGTERM into KeyboardInterrupt, which the target's own handling replaces
(the nodes and amb-run set a flag and close their bags) and ``start`` reports as
one line and exit 130 where the target does not catch it.

This module imports only the standard library: it must run before site-packages.
"""
import os
import signal
import sys

from amb_ros.executables import ALIASES, TARGETS
from amb_ros.signals import TAKEN

EXIT_SIGNAL = 130


def _say_stopped(name, signum):
    try:
        os.write(2, ('%s: stopped by %s\n' % (name, signal.Signals(signum).name)).encode())
    except OSError:
        pass


def _early_handler(name):
    def handler(signum, frame):
        _say_stopped(name, signum)
        os._exit(EXIT_SIGNAL)          # nothing open yet: no file, no bag, no node
    return handler


_signalled = TAKEN                     # signals taken by _raise_interrupt (signals.TAKEN)


def _raise_interrupt(signum, frame):
    _signalled.append(signum)
    raise KeyboardInterrupt


def _unraisable(u):
    """sys.unraisablehook while the target runs: a KeyboardInterrupt that ``_raise_interrupt``
    raised inside a finaliser or a weakref callback (an import's module lock, at any
    moment of a start-up that imports in two threads) cannot propagate; Python would print
    it as a traceback and go on as if no signal had come. It is kept
    (``signals.signal_taken``), silently; anything else is Python's to print."""
    if issubclass(u.exc_type, KeyboardInterrupt) and _signalled:
        return
    sys.__unraisablehook__(u)


def quiet_start(name):
    """From now until the target runs, a signal ends the process: one line, exit 130."""
    h = _early_handler(name)
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, h)


def start(name, argv=None):
    """Run executable ``name`` of executables.TARGETS (or a ``module:function`` target:
    a node registered from elsewhere); its exit code."""
    quiet_start(name)
    if sys.flags.no_site:               # the bootstrap's launchers: python -S
        import site
        site.main()
    target = name if ':' in name else TARGETS[ALIASES.get(name, name)]
    from amb_ros.interfaces import resolve
    main = resolve(target)
    sys.unraisablehook = _unraisable
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, _raise_interrupt)
    try:
        code = main() if argv is None else main(argv)
    except KeyboardInterrupt:
        _say_stopped(name, _signalled[0] if _signalled else signal.SIGINT)
        code = EXIT_SIGNAL
    except Exception:
        # the interrupt surfaced as another error: a lazy import of rclpy turns it into
        # "The C extension ... isn't present" (ImportError)
        if not _signalled:
            raise
        _say_stopped(name, _signalled[0])
        code = EXIT_SIGNAL
    # the work is done and its exit code stands: a signal while Python shuts down
    # ends the process at once with that code, silently
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda signum, frame: os._exit(code if isinstance(code, int) else 1))
    freeze_for_exit()
    return code


def freeze_for_exit():
    """Before the interpreter's exit, once the work is done: every object so far out of
    the cyclic garbage collector's passes (``gc.freeze``). Python's shutdown would
    otherwise search them all for cycles, the compiled kernels' numba and LLVM objects
    among them: 0.3 to 0.4 s of every amb-run. Reference counts still free what they free,
    and the atexit handlers and the flush of stdout and stderr still run; the memory
    goes back with the process."""
    import gc
    gc.freeze()


# a child that must not outlive its parent (amb-run's --processes nodes): Linux sends
# it SIGTERM when the parent dies, even by SIGKILL, and it stops as on any SIGTERM
_WITH_PARENT = '''try:
    import ctypes
    ctypes.CDLL(None).prctl(1, _signal.SIGTERM)      # PR_SET_PDEATHSIG
except (OSError, AttributeError):
    pass
if posix.getppid() != {parent}:                      # it died already
    posix._exit({code})'''


def _program(name, root, with_parent=False):
    """The launcher's Python: its first statements make a signal quiet, before even this
    module is imported (``_signal`` and ``posix`` are built in: nothing to load)."""
    lines = ['import _signal, posix',
             'def _stop(n, f):',
             "    posix.write(2, %r + (b'SIGINT' if n == 2 else b'SIGTERM') + b'\\n')" % (
                 ('%s: stopped by ' % name).encode(),),
             '    posix._exit(%d)' % EXIT_SIGNAL,
             '_signal.signal(_signal.SIGINT, _stop)',
             '_signal.signal(_signal.SIGTERM, _stop)',
             # a parent that started us with both blocked (signals_blocked) kept a signal
             # of Python's own start-up pending: it lands here, on _stop
             '_signal.pthread_sigmask(_signal.SIG_UNBLOCK, (_signal.SIGINT, _signal.SIGTERM))']
    if with_parent:
        lines.append(_WITH_PARENT.format(parent=os.getpid(), code=EXIT_SIGNAL))
    lines.append('import sys')
    if root:
        lines.append('sys.path.append(%r)' % root)
    lines += ['from amb_ros.entry import start', "if __name__ == '__main__':",
              '    sys.exit(start(%r))' % name, '']
    return '\n'.join(lines)


class signals_blocked:
    """``with signals_blocked(): subprocess.Popen(...)``: the child starts with SIGINT and
    SIGTERM blocked (the mask survives fork and exec), so that one arriving while
    CPython itself initialises, before any line of Python can run, waits until the
    launcher's first lines unblock it (``command``/``launcher``), and ends the child
    quietly there. In the parent they are blocked only for the fork: one sent meanwhile
    is delivered when the block ends."""

    def __enter__(self):
        self.old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        return self

    def __exit__(self, *exc):
        signal.pthread_sigmask(signal.SIG_SETMASK, self.old)
        return False


def package_root():
    """The directory that holds the amb_ros package (a source tree or site-packages)."""
    return os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def launcher(name, python, root=None):
    """The text of lib/amb_ros/<name> for the ./amb bootstrap: Python with -S, so that a
    signal during the site-packages scan is quiet too; ``root`` (the source tree of an
    editable install) goes on sys.path so that this module imports before site."""
    return '#!%s -S\n' % python + _program(name, root)


def command(name, python=None, root=None, with_parent=False):
    """The argv that runs executable ``name`` the same way (amb-run's --processes
    children, ./amb run): ``python -S -c <launcher>``; append the arguments.
    ``with_parent``: it ends (SIGTERM, quietly) when the process that started it dies."""
    return [python or sys.executable, '-S', '-c', _program(name, root or package_root(),
                                                          with_parent)]


def _entry_function(name):
    def entry():
        return start(name)
    entry.__name__ = entry.__qualname__ = name.replace('-', '_')
    entry.__doc__ = 'The %s executable (%s).' % (name, TARGETS[ALIASES.get(name, name)])
    return entry


# the console_scripts' functions: amb_ros.entry:plant, amb_ros.entry:amb_run, ...
for _name in list(TARGETS) + list(ALIASES):
    globals()[_name.replace('-', '_')] = _entry_function(_name)
del _name
