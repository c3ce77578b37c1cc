"""Do recorded runs lose samples? N `amb-run --processes` runs to their end and N runs
stopped by SIGINT mid-run; for each bag, the steps missing between the first and the
last recorded step of every JointState topic (and, for complete runs, at the end).

    python bench/bag_loss_bench.py [--runs 10] [--duration 0.3]

Prints one line per run and a total; exit 1 if any sample was lost. (A benchmark
script, not a test: 20 runs take a few minutes on 2 cores.)
"""
import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
from amb_ros.bag import read_bag, step_series  # noqa: E402

TOPICS = {'amb/rotor/state': ('position', 6), 'amb/coil/current': ('effort', 10),
          'amb/sensor/position': ('position', 5), 'amb/sensor/current': ('effort', 10),
          'amb/axial/voltage': ('effort', 2), 'amb/radial/voltage': ('effort', 8)}


def lost(bag, dt, want_steps=None):
    data = read_bag(str(bag))
    out = {}
    for topic, (field, n) in TOPICS.items():
        _, _, _, i = step_series(data.get(topic, []), field, dt, n)
        miss = i['missing_steps'] + (max(0, want_steps - i['steps']) if want_steps else 0)
        out[topic] = miss
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--runs', type=int, default=10)
    ap.add_argument('--duration', type=float, default=0.3)
    a = ap.parse_args()
    dt = 1e-4
    total = 0
    with tempfile.TemporaryDirectory() as tmp:
        for mode in ('complete', 'sigint'):
            for i in range(a.runs):
                bag = Path(tmp) / ('%s%d' % (mode, i))
                dur = a.duration if mode == 'complete' else 60.0
                p = subprocess.Popen([sys.executable, '-m', 'amb_ros.cli.run', '--processes',
                                      '--quiet', '--duration', str(dur), '--out',
                                      str(Path(tmp) / 'runs'), '--record', str(bag)],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     text=True)
                if mode == 'sigint':
                    t_end = time.monotonic() + 60
                    mcap = bag / (bag.name + '.mcap')       # rosbags names it after the bag
                    while time.monotonic() < t_end and not (
                            mcap.exists() and mcap.stat().st_size > 1_500_000):
                        time.sleep(0.1)
                    time.sleep(0.2 * (i % 5))
                    p.send_signal(signal.SIGINT)
                _, err = p.communicate(timeout=300)
                want = int(round(dur / dt)) + 1 if mode == 'complete' else None
                miss = lost(bag, dt, want)
                n = sum(miss.values())
                total += n
                print('%-8s run %2d: exit %3d, %s' % (
                    mode, i, p.returncode, 'no sample lost' if not n else 'LOST %s' % {
                        k: v for k, v in miss.items() if v}), flush=True)
    print('total: %d samples lost in %d runs' % (total, 2 * a.runs))
    return 1 if total else 0


if __name__ == '__main__':
    sys.exit(main())
