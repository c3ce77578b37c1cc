"""The executor of every study (the fault matrix, a sweep): Dask distributed.

``--jobs N`` (N > 1) starts an embedded ``LocalCluster`` of N single-threaded worker
processes; ``--scheduler ADDRESS`` submits to a running cluster (``dask scheduler``
and ``dask worker ADDRESS`` on any machines with this project's venv); ``--jobs 1``
without a scheduler runs the cases one after the other in this process.

Each task is a batch of cases (``batches``: about eight per worker, one case each
in a small study), keyed by its first case: a worker that dies mid-batch has the
batch run again elsewhere (the scheduler reschedules the tasks of a lost worker; a
case writes its folder anew), and the rows come back one per case, whatever
happened.
A SIGINT or SIGTERM cancels what has not finished and keeps the finished rows.
"""
import shutil
import signal
import sys
import time

from amb_ros.config import ConfigError


class _NoStop:
    """The stop flags of a case in a worker: a cancelled task is ended by Dask."""
    signum = None
    late_fault = None


def run_case(cfg, case, namespace, stop, engine, plots=True, bag=True):
    """One case of a study in its folder ``case``: the run in ``engine`` (core, or graph:
    the node graph in ``namespace``), its bag (without ``bag``, on the core engine:
    recorded in memory alone, the same summary), its summary (summary.txt) and, with
    ``plots``, its plots. Returns the summary (without its text)."""
    from amb_ros.report import summarize
    from amb_ros.cli.run.inprocess import Progress, run_in_process
    case.mkdir(parents=True)
    progress = Progress(cfg['plant']['dt'], True)
    if engine == 'core':
        from amb_ros.engine.core import run_core
        steps, wall, fault, k_end, final, kept = run_core(
            cfg, case / 'bag' if bag else None, stop, progress, keep=True)
    else:
        steps, wall, fault, k_end, final, kept = run_in_process(cfg, case / 'bag', True, stop,
                                                                progress, namespace)
    sm = summarize(cfg, case / 'bag' if bag or engine != 'core' else None,
                   case / 'plots' if plots else None,
                   steps_per_s=steps / max(wall, 1e-9), wall_s=wall, fault=fault,
                   stopped=stop.signum, k_end=k_end, final=final, kept=kept)
    (case / 'summary.txt').write_text(sm.pop('text') + '\n')
    return sm


def case_task(fn, name, cfg, case, namespace, engine, extra=None):
    """One case in a worker: ``fn(name, cfg, case, namespace, stop, engine, **extra)`` in
    a fresh case folder (a case run again after a lost worker starts over)."""
    shutil.rmtree(case, ignore_errors=True)
    return fn(name, cfg, case, namespace, _NoStop(), engine, **(extra or {}))


def batch_task(fn, batch, engine):
    """The rows of a batch of cases [(name, cfg, case, namespace, extra)], one after the
    other in one worker (see ``case_task``): one task, one round trip to the
    scheduler, for a batch of short cases."""
    return [case_task(fn, name, cfg, case, ns, engine, extra)
            for name, cfg, case, ns, extra in batch]


def case_cost(cfg):
    """What a case costs to step, against the others of its study: its plant's RK4
    evaluations (steps times sub-steps; a contact model asks for more sub-steps)."""
    p = cfg['plant']
    return p['duration'] / p['dt'] * p.get('substeps', 1)


def batches(cases, workers, most=16):
    """``cases`` cut into batches: about eight per worker, so that the workers stay
    busy to the end and the rows arrive as they go, of at most ``most`` cases (a lost
    worker costs one batch's rerun), at least one; the costliest cases first
    (``case_cost``, in their order among equals), so that the last to finish are short."""
    cases = sorted(cases, key=lambda c: -case_cost(c[1]))
    size = max(1, min(most, len(cases) // (8 * max(1, workers))))
    return [cases[i:i + size] for i in range(0, len(cases), size)]


def _listening(address):
    """OSError at once when nothing listens at a tcp:// scheduler address (a refused
    connection; Dask's own connect retries it until its timeout); other addresses and
    an unresolved host are left to Dask."""
    import socket
    from urllib.parse import urlsplit
    u = urlsplit(address)
    if u.scheme != 'tcp' or not u.hostname or u.port is None:
        return
    try:
        with socket.create_connection((u.hostname, u.port), timeout=5.0):
            pass
    except ConnectionRefusedError:
        raise OSError('nothing listens on %s:%d' % (u.hostname, u.port)) from None
    except OSError:
        return                          # unresolved, unreachable, slow: Dask says so


def client_for(a):
    """A distributed.Client: of ``a.scheduler``, or of a LocalCluster of ``a.jobs``
    workers; ConfigError (one line) when the scheduler cannot be reached."""
    import logging

    from distributed import Client, LocalCluster
    if a.scheduler:
        try:
            _listening(a.scheduler)
            return Client(a.scheduler, timeout='10s')
        except (OSError, TimeoutError, ValueError) as e:
            raise ConfigError('--scheduler = %r: cannot reach a Dask scheduler there (%s): '
                              'allowed the address of a running `dask scheduler`, e.g. '
                              'tcp://127.0.0.1:8786' % (a.scheduler[:100], e)) from None
    # the workers ignore SIGINT (fork_server): a Ctrl-C reaches the whole process group,
    # and it is this process's to decide (it cancels the cases and closes the cluster,
    # which ends the workers)
    import dask
    fork_server()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with dask.config.set(FORKSERVER):
            cluster = LocalCluster(n_workers=a.jobs, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
    finally:
        signal.signal(signal.SIGINT, old)
    return Client(cluster)


PRELOAD = ['distributed', 'amb_ros.cli.run.preload']
# the workers forked from one server (fork_server), for the cluster and the server alike
FORKSERVER = {'distributed.worker.multiprocessing-method': 'forkserver'}


def fork_server(early=False):
    """Start the server the LocalCluster's workers are forked from (multiprocessing's
    'forkserver': one process, single-threaded, so safe to fork, unlike this one with
    Dask's threads). It imports ``PRELOAD`` first: the case modules and the compiled
    kernels are loaded once, beside this process's own start, instead of once per worker
    in its first case. It ignores SIGINT, and so do the workers forked from it.
    ``early``: only when numba's cache is ready (otherwise the kernels are compiled here
    first, and the server is started after that). Does nothing when it is running."""
    import dask
    from multiprocessing import forkserver

    from distributed.utils import get_mp_context
    if early:
        from amb_ros.engine.loop_kernel import cache_ready
        if not cache_ready():
            return
    with dask.config.set(FORKSERVER):
        get_mp_context().set_forkserver_preload(PRELOAD)   # in the place of Dask's own
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, old)


class RowRate:
    """Progress of a study as its rows arrive: ``tick()`` -> '2.4 rows/s, ETA 11 s'
    (rows finished per wall second since the start, the rest at that rate)."""

    def __init__(self, total):
        self.total = total
        self.done = 0
        self.t0 = time.monotonic()

    def tick(self):
        self.done += 1
        return self.text()

    def text(self):
        wall = max(time.monotonic() - self.t0, 1e-9)
        rate = self.done / wall
        left = (self.total - self.done) / rate if rate > 0 else float('inf')
        return '%.2g rows/s, %s' % (rate, 'done in %.0f s' % wall if self.done >= self.total
                                    else 'ETA %.0f s' % left)


def run_cases(fn, cases, a, stop, on_row):
    """Run ``cases`` [(name, cfg, case folder, namespace[, extra])] with ``fn`` (a
    module-level function, see case_task; ``extra``: its keyword arguments of that
    case) on the study's executor; ``on_row(row)`` as each finishes. Returns {name:
    row} of the finished ones."""
    rows = {}
    cases = [tuple(c) + ({},) * (5 - len(c)) for c in cases]
    if a.jobs == 1 and not a.scheduler:
        for name, cfg, case, ns, extra in cases:
            if stop.signum is not None:
                break
            rows[name] = fn(name, cfg, case, ns, stop, a.engine, **extra)
            on_row(rows[name])
        return rows
    from distributed import wait
    if a.engine == 'core' and not a.scheduler:   # compiled before the workers start
        from amb_ros.engine.core import compile_once
        compile_once(lambda text: print('amb-run: ' + text, flush=True))
    client = client_for(a)
    try:
        workers = sum(client.nthreads().values()) or a.jobs
        todo = batches(cases, workers)
        futures = {client.submit(batch_task, fn, b, a.engine, pure=False, retries=1,
                                 priority=len(todo) - i,      # in the order of batches()
                                 key='cases-%s-%d' % (b[0][0], i)): [c[0] for c in b]
                   for i, b in enumerate(todo)}
        pending = set(futures)
        while pending and stop.signum is None:
            try:
                done, pending = wait(pending, timeout=0.2, return_when='FIRST_COMPLETED')
            except TimeoutError:           # nothing finished yet: look at the flags again
                continue
            for f in done:
                if f.status == 'finished':
                    for row in f.result():
                        rows[row['case']] = row
                        on_row(row)
                else:
                    print('amb-run: case%s %s failed: %s' % (
                        's' if len(futures[f]) > 1 else '', ', '.join(futures[f]),
                        f.exception()), file=sys.stderr)
        if pending:
            client.cancel(list(pending))
    finally:
        cluster = getattr(client, 'cluster', None)
        client.close(timeout=10)
        if cluster is not None:
            cluster.close(timeout=10)
        time.sleep(0.1)
    return rows
