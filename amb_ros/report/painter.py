"""The run's plots drawn beside it: worker processes that import matplotlib while the
run steps and then draw the figures of ``report.plots.jobs`` at once, one figure per
free worker, while the command waits for the last (``amb-run`` starts them before
the run: the import and the drawing leave the run's critical path).

A worker is ``python -m amb_ros.report.painter``: jobs arrive pickled on its stdin
(``report.plots`` function name, arguments), each answered on its stdout by the
file written or the error. It ignores SIGINT/SIGTERM (the command that started it
stops it: a signal to the whole process group must not lose the stopped run's plots)
and ends when its stdin closes, the parent's death included. A job whose worker is
gone or failed is drawn in this process instead: the plots never depend on the
workers."""
import os
import pickle
import queue
import subprocess
import sys
import threading

WAIT_S = 300.0          # one figure's longest wait on a worker before this process draws it


def default_workers():
    """Two painters where two cores are free, else one: the second draws half the
    figures at once on an idle core, but on a busy machine it only adds its own import
    of matplotlib to the work (the one-minute load average against the cores)."""
    cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = 0.0
    return 2 if cores >= 2 and load < cores - 0.5 else 1


class Painters:
    """``workers`` painter processes started now (default: ``default_workers``)."""

    def __init__(self, workers=None):
        n = workers if workers is not None else default_workers()
        self.procs = []
        for _ in range(max(1, n)):
            try:
                self.procs.append(subprocess.Popen(
                    [sys.executable, '-m', 'amb_ros.report.painter'], stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE, stderr=subprocess.DEVNULL))
            except OSError:
                break                                  # then the jobs are drawn here

    def paint(self, todo):
        """Each (name, args) job of ``report.plots.jobs`` drawn by the next free worker,
        in this process where none is left: the files, in the jobs' order."""
        from amb_ros.report import plots
        todo = list(enumerate(todo))
        jobs = queue.Queue()
        for item in todo:
            jobs.put(item)
        done, left = {}, []

        def serve(proc):
            while True:
                try:
                    i, job = jobs.get_nowait()
                except queue.Empty:
                    return
                try:
                    pickle.dump(job, proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
                    proc.stdin.flush()
                    ok, value = pickle.load(proc.stdout)
                except (OSError, EOFError, pickle.UnpicklingError, ValueError):
                    left.append(i)
                    return                              # this worker is gone
                if ok:
                    done[i] = value
                else:
                    left.append(i)
        threads = [threading.Thread(target=serve, args=(p,), daemon=True)
                   for p in self.procs if p.poll() is None]
        for th in threads:
            th.start()
        for th in threads:
            th.join(WAIT_S)
            if th.is_alive():                           # a stuck worker: stopped
                self.close(kill=True)
                th.join()
        while True:                                     # nobody served them
            try:
                left.append(jobs.get_nowait()[0])
            except queue.Empty:
                break
        for i in sorted(left):
            done[i] = plots.draw([todo[i][1]])[0]
        return [done[i] for i, _ in todo]

    def close(self, kill=False):
        """The workers stopped (their stdin closed; killed after 5 s or with ``kill``)."""
        for p in self.procs:
            try:
                if kill:
                    p.kill()
                p.stdin.close()
            except OSError:
                pass
        for p in self.procs:
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
            p.stdout.close()
        self.procs = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def main():
    """The worker: matplotlib loaded first, then one job after another until EOF."""
    import signal
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_IGN)
    from amb_ros.report import plots
    plots._pyplot()
    src, out = sys.stdin.buffer, sys.stdout.buffer
    while True:
        try:
            job = pickle.load(src)
        except (EOFError, OSError):
            return 0
        try:
            reply = (True, plots.draw([job])[0])
        except Exception as e:  # noqa: BLE001 - told to the parent, which draws it itself
            reply = (False, '%s: %s' % (type(e).__name__, e))
        try:
            pickle.dump(reply, out, protocol=pickle.HIGHEST_PROTOCOL)
            out.flush()
        except OSError:
            return 0


if __name__ == '__main__':
    sys.exit(main())
