"""The run's plots drawn beside it: a painter process that imports matplotlib while
the run steps, then draws the figures of ``report.plots.jobs`` at once on up to two
cores (it forks after its import: the second core's figures cost no second import),
while the command waits for the last (``amb-run`` starts it before the run: the
import and the drawing leave the run's critical path).

The painter is ``python -m amb_ros.report.painter``: a list of jobs arrives pickled
on its stdin (``report.plots`` function name, arguments) with the cores to use, and
is answered on its stdout by each job's file or error, in order. It ignores
SIGINT/SIGTERM (the command that started it stops it: a signal to the whole process
group must not lose the stopped run's plots) and ends when its stdin closes, the
parent's death included. A job that failed or whose painter is gone is drawn in this
process instead: the plots never depend on the painter."""
import os
import pickle
import select
import subprocess
import sys
import time

WAIT_S = 300.0          # the longest wait for the painter before this process draws
COST = {'orbits': 5.0, 'plot_whirl': 3.0, 'channels': 2.0, 'positions': 1.0}  # measured


def default_workers():
    """Two cores where there are two: the second draws half the figures at once, and
    on a busy machine costs no more than one (it is forked after the import: the same
    work, shared)."""
    return min(2, os.cpu_count() or 1)


def split(todo, n):
    """The jobs' indices in ``n`` groups of about equal cost (``COST``), the dearest
    first (the longest-processing-time rule)."""
    groups = [[] for _ in range(max(1, n))]
    load = [0.0] * len(groups)
    for i in sorted(range(len(todo)), key=lambda i: -COST.get(todo[i][0], 1.0)):
        g = load.index(min(load))
        groups[g].append(i)
        load[g] += COST.get(todo[i][0], 1.0)
    return [g for g in groups if g]


class Painters:
    """A painter process started now, drawing on ``workers`` cores (default:
    ``default_workers``)."""

    def __init__(self, workers=None):
        self.workers = workers if workers is not None else default_workers()
        try:
            self.proc = subprocess.Popen(
                [sys.executable, '-m', 'amb_ros.report.painter'], stdin=subprocess.PIPE,
                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        except OSError:
            self.proc = None                           # then the jobs are drawn here

    def paint(self, todo):
        """Each (name, args) job of ``report.plots.jobs`` drawn by the painter, here where
        it failed or the painter is gone: the files, in the jobs' order."""
        from amb_ros.report import plots
        todo = list(todo)
        got = self._ask(todo) if todo else []
        out = []
        for job, reply in zip(todo, got + [None] * (len(todo) - len(got))):
            ok, value = reply if reply is not None else (False, None)
            out.append(value if ok else plots.draw([job])[0])
        return out

    def _ask(self, todo):
        p = self.proc
        if p is None or p.poll() is not None:
            return []
        try:
            pickle.dump((todo, self.workers), p.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            p.stdin.flush()
            t_end = time.monotonic() + WAIT_S
            while not select.select([p.stdout], [], [], 1.0)[0]:
                if p.poll() is not None or time.monotonic() > t_end:
                    self.close()                       # dead or stuck: drawn here
                    return []
            return pickle.load(p.stdout)
        except (OSError, EOFError, pickle.UnpicklingError, ValueError):
            self.close()
            return []

    def close(self):
        """The painter stopped: it has nothing left to draw once ``paint`` returned (its
        interpreter's own exit would cost a quarter of a second)."""
        p, self.proc = self.proc, None
        if p is None:
            return
        for f in (p.stdin, p.stdout):
            try:
                f.close()
            except OSError:
                pass
        p.kill()
        p.wait()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _draw(todo, idx):
    """[(ok, file or error)] of the jobs ``idx`` of ``todo``."""
    from amb_ros.report import plots
    out = []
    for i in idx:
        try:
            out.append((True, plots.draw([todo[i]])[0]))
        except Exception as e:  # noqa: BLE001 - told to the parent, which draws it itself
            out.append((False, '%s: %s' % (type(e).__name__, e)))
    return out


def draw_on(todo, workers):
    """[(ok, file or error)] of every job, the groups of ``split`` drawn at once in
    forked children of this process (matplotlib imported once, before the fork)."""
    groups = split(todo, workers)
    kids = []
    for g in groups[1:]:
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:                                   # the child: its group, then out
            os.close(r)
            try:
                with os.fdopen(w, 'wb') as f:
                    pickle.dump(_draw(todo, g), f, protocol=pickle.HIGHEST_PROTOCOL)
            finally:
                os._exit(0)
        os.close(w)
        kids.append((pid, r, g))
    out = dict(zip(groups[0], _draw(todo, groups[0])))
    for pid, r, g in kids:
        try:
            with os.fdopen(r, 'rb') as f:
                out.update(zip(g, pickle.load(f)))
        except (OSError, EOFError, pickle.UnpicklingError):
            pass                                       # left to the parent to draw
        os.waitpid(pid, 0)
    return [out.get(i, (False, 'not drawn')) for i in range(len(todo))]


def warm():
    """matplotlib imported and a small figure drawn once (fonts loaded, the first costs
    of text and of the PNG writer paid) while the run steps: the forked children
    inherit it. No more than that: the painter must be ready when the run ends."""
    import io

    import numpy as np

    from amb_ros.report import plots
    plt = plots._pyplot()
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot(np.arange(3.0), label='x [um]')
    ax.fill_between(np.arange(3.0), 0.0, 1.0)
    ax.set_xlabel('t [s]')
    ax.set_title('warm')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(io.BytesIO(), format='png', dpi=50)
    plt.close(fig)


def main():
    """The painter: matplotlib loaded first, then one list of jobs after another."""
    import signal
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)
    warm()
    src, out = sys.stdin.buffer, sys.stdout.buffer
    while True:
        try:
            todo, workers = pickle.load(src)
        except (EOFError, OSError):
            return 0
        reply = draw_on(todo, workers)
        try:
            pickle.dump(reply, out, protocol=pickle.HIGHEST_PROTOCOL)
            out.flush()
        except OSError:
            return 0


if __name__ == '__main__':
    sys.exit(main())
