#!/usr/bin/env python
"""Where one lockstep step of the default run goes: cProfile of the in-process stack
(monitor and recorder on), its own time grouped by what it is.

  python bench/profile_step.py [--duration 0.6] [--config config/default.yaml]

cProfile adds its own cost to every Python call (the profiled run is about 1.3x
slower), so read the shares, not the absolute microseconds. Run it in ./amb shell,
on its own ROS_DOMAIN_ID.
"""
import argparse
import cProfile
import os
import pstats
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))

from amb_ros.cli.run import InProcessStack  # noqa: E402
from amb_ros.stack import load_stack  # noqa: E402


def group(fn):
    if 'rosbags' in fn:
        return 'recorder: rosbags MCAP writer'
    if 'rclpy' in fn or fn == '~':
        return 'rclpy and DDS (publish, take, executor, C calls)'
    for key, name in (('cdr.py', 'CDR pack/unpack (cdr.py)'),
                      ('inbox.py', 'input validation (nodes/inbox.py)'),
                      ('monitor.py', 'monitor statistics'),
                      ('bag.py', 'recorder: amb_ros/bag.py')):
        if fn.endswith(key):
            return name
    if '/model/' in fn:
        return 'physics and probes (model/)'
    if '/control/' in fn or '/analysis/' in fn:
        return 'laws and trip rules (control/)'
    if '/nodes/' in fn:
        return 'node glue (nodes/*.py)'
    return 'other (builtins, struct, math)'


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--config', default=os.path.join(os.path.dirname(HERE), 'config',
                                                     'default.yaml'))
    ap.add_argument('--duration', type=float, default=0.6)
    ap.add_argument('--top', type=int, default=0, help='also list the N functions of most '
                    'own time')
    a = ap.parse_args()
    cfg = load_stack(a.config)
    cfg['plant']['duration'] = a.duration
    with tempfile.TemporaryDirectory() as d:
        st = InProcessStack(cfg, os.path.join(d, 'bag'), monitor=True)
        try:
            assert st.spin_until(lambda: st.plant.started, 60), 'no start'
            pr = cProfile.Profile()
            k0 = st.plant.k
            pr.enable()
            st.spin_until(lambda: st.plant.finished, 600)
            pr.disable()
            steps = st.plant.k - k0
        finally:
            st.close()
    groups = {}
    for (fn, _, _), (_, _, tt, _, _) in pstats.Stats(pr).stats.items():
        g = group(fn)
        groups[g] = groups.get(g, 0.0) + tt
    tot = sum(groups.values())
    print('%d steps profiled, %.0f us a step under cProfile' % (steps, 1e6 * tot / steps))
    for g, t in sorted(groups.items(), key=lambda x: -x[1]):
        print('  %-52s %6.1f us  %5.1f %%' % (g, 1e6 * t / steps, 100 * t / tot))
    if a.top:
        rows = sorted(pstats.Stats(pr).stats.items(), key=lambda kv: -kv[1][2])[:a.top]
        for (fn, line, name), (_, nc, tt, _, _) in rows:
            print('  %7.1f us  %5.2f calls  %s:%d %s' % (1e6 * tt / steps, nc / steps,
                                                       os.path.basename(fn), line, name))


if __name__ == '__main__':
    main()
