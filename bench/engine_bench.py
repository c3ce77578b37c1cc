"""The core engine against the node graph: steps per second of the same scenario, with
the bag (the graph with its monitor too), in one process each (the graph: InProcessStack on its own
Context), for the rigid and the flexible rotor; and the core engine on its stations alone
(``compiled=False``: the Python reference of its compiled step, engine.fused) and
without a bag (the kernel alone: where a step goes).

  python bench/engine_bench.py [--duration 1.0] [--repeat 3]   (./amb shell, own ROS_DOMAIN_ID)

Prints a table and ``RESULT {...}``: steps/s of each engine (medians of ``--repeat``
runs, taken round-robin over the rotors and engines), the ratios core/graph and flexible/rigid per
engine, the compiled step's split
into kernel and recording, and the first call's time in the process (loading the
kernels from numba's disk cache; on a machine's first run it compiles them: ``amb-run
--engine core`` says so). The steps/s are of later runs.
"""
import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..'))
CONFIG = os.path.join(HERE, '..', 'config')


def core(cfg, bag, compiled=True):
    from amb_ros.engine.core import CoreStack
    st = CoreStack(cfg, bag, compiled=compiled)
    t0 = time.perf_counter()
    try:
        st.run()
        wall = time.perf_counter() - t0   # its stepping, as graph_steps_per_s times it
    finally:
        st.close()
    return st.plant.k / wall


def warm(cfg):
    """Seconds of a 10 ms core run: the compiled step's first call in a process, which
    loads it from numba's cache (or compiles it, once per machine)."""
    from amb_ros.engine.core import CoreStack
    short = dict(cfg, plant=dict(cfg['plant'], duration=0.01))
    t0 = time.perf_counter()
    CoreStack(short).run()
    return time.perf_counter() - t0


def graph(cfg, bag):
    from amb_ros.cli.run import InProcessStack
    from stack_bench import graph_steps_per_s       # bench/ is the script's directory
    st = InProcessStack(cfg, bag, True)
    try:
        return graph_steps_per_s(st)
    finally:
        st.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=1.0, help='simulated s per run')
    ap.add_argument('--repeat', type=int, default=3, help='runs per case (their median)')
    a = ap.parse_args()
    from amb_ros.stack import load_stack
    out, first, cfgs = {}, {}, {}
    for rotor, path in (('rigid', 'default.yaml'), ('flexible', 'flexible.yaml')):
        cfg = cfgs[rotor] = load_stack(os.path.join(CONFIG, path))
        cfg['plant']['duration'] = a.duration
        first[rotor] = warm(cfg)
        print('%-16s %8.2f s (first call in this process)' % ('load-' + rotor, first[rotor]))
    cases = (('core', core), ('core-nobag', lambda c, b: core(c, None)),
             ('python', lambda c, b: core(c, b, False)), ('graph', graph))
    # the repeats round-robin over the rotors and the engines: a machine whose speed
    # drifts during the run (a shared host) shifts every case alike, and the ratios hold
    runs = {}
    for r in range(a.repeat):
        for rotor in ('rigid', 'flexible'):
            for name, fn in cases:
                d = tempfile.mkdtemp()
                try:
                    x = fn(cfgs[rotor], os.path.join(d, 'bag'))
                finally:
                    shutil.rmtree(d, ignore_errors=True)
                runs.setdefault('%s-%s' % (name, rotor), []).append(x)
                print('  run %d/%d  %-20s %8.0f steps/s' % (r + 1, a.repeat,
                                                          '%s-%s' % (name, rotor), x),
                      flush=True)
    for key, xs in runs.items():
        out[key] = statistics.median(xs)
        print('%-20s %8.0f steps/s' % (key, out[key]))
    # where a compiled core step goes: the kernel (no bag) and the recording (the rest)
    split = {r: {'kernel_us': 1e6 / out['core-nobag-%s' % r],
                 'recording_us': 1e6 / out['core-%s' % r] - 1e6 / out['core-nobag-%s' % r]}
             for r in ('rigid', 'flexible')}
    for r, v in split.items():
        print('core step %-9s kernel %.1f us, recording %.1f us' % (r, v['kernel_us'],
                                                                  v['recording_us']))
    ratio = {'core/graph rigid': out['core-rigid'] / out['graph-rigid'],
             'core/stations rigid': out['core-rigid'] / out['python-rigid'],
             'core/stations flexible': out['core-flexible'] / out['python-flexible'],
             'core/graph flexible': out['core-flexible'] / out['graph-flexible'],
             'flexible/rigid core': out['core-flexible'] / out['core-rigid'],
             'flexible/rigid graph': out['graph-flexible'] / out['graph-rigid']}
    for k, v in ratio.items():
        print('%-22s %6.2f' % (k, v))
    print('RESULT ' + json.dumps({'steps_s': out, 'ratio': ratio, 'first_call_s': first,
                                  'core_step': split}))


if __name__ == '__main__':
    main()
