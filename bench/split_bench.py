"""The lockstep rate of the stack split over two hosts (amb-run --nodes), against one
process: two network namespaces joined by a veth (made here, root needed), DDS over
UDP on the veth; and the same split as two processes on one host (localhost).

  python bench/split_bench.py [--duration 1.0]      (in ./amb shell, as root)

Prints a table and ``RESULT {...}``: steps/s of the plant's side (the summary's rate,
sim steps per wall second from the first step) and the per-step time 1/rate.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', 'config', 'default.yaml')
A = ['--nodes', 'plant,sensors,recorder']
B = ['--nodes', 'axial_controller,radial_controller,monitor']


def rate(out):
    m = re.search(r'wall: (\d+) steps/s', out)
    return float(m.group(1)) if m else float('nan')


def run(prefix_a, prefix_b, args, env_a, env_b, out_dir):
    cmd = [sys.executable, '-m', 'amb_ros.cli.run', '--config', CONFIG, '--quiet'] + args
    if prefix_b is None:
        r = subprocess.run(prefix_a + cmd + ['--out', out_dir], capture_output=True, text=True,
                           env=env_a, timeout=600)
        return rate(r.stdout)
    b = subprocess.Popen(prefix_b + cmd + B, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env_b)
    r = subprocess.run(prefix_a + cmd + A + ['--out', out_dir], capture_output=True, text=True,
                       env=env_a, timeout=600)
    b.communicate(timeout=60)
    return rate(r.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--duration', type=float, default=1.0)
    a = ap.parse_args()
    if os.geteuid() != 0:
        sys.exit('split_bench: network namespaces need root')
    tag = str(os.getpid() % 10000)
    na, nb = 'bena' + tag, 'benb' + tag
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 50), AMB_DISCOVERY_WAIT='1.0')
    out_dir = '/tmp/split_bench_runs'
    args = ['--duration', str(a.duration)]
    res = {}
    try:
        for ns in (na, nb):
            subprocess.run(['ip', 'netns', 'add', ns], check=True)
        subprocess.run(['ip', 'link', 'add', 'xa' + tag, 'type', 'veth', 'peer', 'name',
                        'xb' + tag], check=True)
        for ns, dev, ip in ((na, 'xa' + tag, '10.99.7.1'), (nb, 'xb' + tag, '10.99.7.2')):
            subprocess.run(['ip', 'link', 'set', dev, 'netns', ns], check=True)
            subprocess.run(['ip', '-n', ns, 'addr', 'add', ip + '/24', 'dev', dev], check=True)
            for d in (dev, 'lo'):
                subprocess.run(['ip', '-n', ns, 'link', 'set', d, 'up'], check=True)
        res['one process'] = run([], None, args, env, env, out_dir)
        res['split, one host'] = run([], [], args, env, env, out_dir)
        net = dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
        net.pop('ROS_LOCALHOST_ONLY', None)
        res['split over veth (UDP)'] = run(['ip', 'netns', 'exec', na],
                                           ['ip', 'netns', 'exec', nb], args,
                                           dict(net, ROS_STATIC_PEERS='10.99.7.2'),
                                           dict(net, ROS_STATIC_PEERS='10.99.7.1'), out_dir)
    finally:
        for ns in (na, nb):
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True)
    for k, v in res.items():
        print('%-24s %7.0f steps/s   %6.1f us per step' % (k, v, 1e6 / v if v else float('nan')))
    print('RESULT ' + json.dumps({'steps_s': res, 'duration': a.duration,
                                  'time': time.strftime('%Y-%m-%d %H:%M')}))


if __name__ == '__main__':
    main()
