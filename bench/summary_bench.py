"""A run's whole command against its loop: ``amb-run`` of the default scenario (bag,
summary, plots) through the graph and through the core engine, each as a user types
it (a fresh process), its wall time against the loop's (summary.json ``wall_s``); and
the summary alone of that run's bag, from what the recorder kept in memory and read
back from the bag (the same summary, test/test_kept.py).

  python bench/summary_bench.py [--duration 2.5] [--repeat 3]   (./amb shell, own ROS_DOMAIN_ID)

Prints a table and ``RESULT {...}``: per engine the medians of ``--repeat`` runs of the
command's wall, the loop's wall and their ratio; the summary's time both ways.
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


def command(engine, duration, out):
    """(the command's wall [s], the loop's wall [s]) of one ``amb-run``."""
    cmd = [sys.executable, '-m', 'amb_ros.cli.run', '--duration', str(duration), '--quiet',
           '--out', out, '--engine', engine]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit('amb-run failed (%d): %s' % (r.returncode, r.stderr[-2000:]))
    run = sorted(os.path.join(out, d) for d in os.listdir(out))[-1]
    with open(os.path.join(run, 'summary.json')) as f:
        return wall, json.load(f)['wall_s']


def summary_both_ways(duration):
    """(from memory [s], from the bag [s]) of a core run's summary, without plots."""
    from amb_ros.engine.core import run_core
    from amb_ros.report import summarize
    from amb_ros.cli.run.inprocess import Progress
    from amb_ros.stack import load_stack

    class NoStop:
        signum = None
        late_fault = None
    cfg = load_stack(os.path.join(CONFIG, 'default.yaml'))
    cfg['plant']['duration'] = duration
    with tempfile.TemporaryDirectory() as d:
        bag = os.path.join(d, 'bag')
        _, _, fault, k_end, final, kept = run_core(cfg, bag, NoStop(), Progress(1e-4, True))
        t0 = time.perf_counter()
        a = summarize(cfg, bag, None, 1.0, 1.0, fault, None, k_end, final, kept)
        t1 = time.perf_counter()
        b = summarize(cfg, bag, None, 1.0, 1.0, fault, None, k_end, final)
        t2 = time.perf_counter()
    assert a['summary_from'] == 'memory' and b['summary_from'] == 'bag'
    assert a['text'] == b['text']
    return t1 - t0, t2 - t1


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=2.5)
    ap.add_argument('--repeat', type=int, default=3)
    a = ap.parse_args()
    res = {}
    with tempfile.TemporaryDirectory() as out:
        runs = {e: [] for e in ('graph', 'core')}
        for _ in range(a.repeat):                # round-robin over the engines
            for e in runs:
                runs[e].append(command(e, a.duration, out))
    print('| engine | command wall | loop wall | command / loop |')
    print('|---|---|---|---|')
    for e, rs in runs.items():
        wall = statistics.median(w for w, _ in rs)
        loop = statistics.median(s for _, s in rs)
        res[e] = {'command_s': round(wall, 2), 'loop_s': round(loop, 3),
                  'ratio': round(wall / loop, 2)}
        print('| %s | %.2f s | %.3f s | %.2f |' % (e, wall, loop, wall / loop))
    mem, bag = summary_both_ways(a.duration)
    res['summary_memory_s'], res['summary_bag_s'] = round(mem, 3), round(bag, 2)
    print('summary of the %g s run: %.3f s from memory, %.2f s reading the bag back (%.0fx)'
          % (a.duration, mem, bag, bag / mem))
    print('RESULT %s' % json.dumps(res))


if __name__ == '__main__':
    main()
