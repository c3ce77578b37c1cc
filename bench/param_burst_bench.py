"""A burst of live parameter sets against a running stack: are all answered, how long
does each take, and what does it do to the loop's rate?

    python bench/param_burst_bench.py [--sets 300] [--param cascade.Kp] [--rate 10]

Starts `amb-run` (one process, 30 s simulated), then from its own node sends
``--sets`` SetParameters requests to /radial_controller as fast as they are answered
(one in flight; ``--rate``: at most that many a second), each a new accepted value (``--repeat``:
two alternating), and reads the plant's sim time
from /clock before, during and after. Prints answers, latencies and steps/s.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--sets', type=int, default=300)
    ap.add_argument('--param', default='cascade.Kp')
    ap.add_argument('--repeat', action='store_true', help='alternate two values')
    ap.add_argument('--rate', type=float, default=0.0,
                    help='sets per second at most (default: as fast as answered)')
    a = ap.parse_args()
    import rclpy
    from rcl_interfaces.msg import Parameter as PMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from amb_ros.nodes.executor import make_executor
    tmp = tempfile.mkdtemp()
    run = subprocess.Popen([sys.executable, '-m', 'amb_ros.cli.run', '--duration', '30', '--quiet',
                            '--no-record', '--out', tmp], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    rclpy.init()
    node = Node('burst')
    ex = make_executor()
    ex.add_node(node)
    sim = [0.0]
    node.create_subscription(Clock, '/clock', lambda m: sim.__setitem__(
        0, m.clock.sec + 1e-9 * m.clock.nanosec), 10)
    cli = node.create_client(SetParameters, '/radial_controller/set_parameters')
    try:
        while not cli.service_is_ready():
            ex.spin_once(timeout_sec=0.1)

        def rate(seconds):
            t0, s0 = time.monotonic(), sim[0]
            while time.monotonic() - t0 < seconds:
                ex.spin_once(timeout_sec=0.05)
            return (sim[0] - s0) / 1e-4 / (time.monotonic() - t0)
        while sim[0] < 0.3:
            ex.spin_once(timeout_sec=0.05)
        before = rate(2.0)
        lat, ok, refused = [], 0, 0
        t_start, s_start = time.monotonic(), sim[0]
        for i in range(a.sets):
            # distinct values (no cache hit), or two alternating ones (--repeat)
            v = 7.0258e5 * (1.0 + (0.01 * (i % 2) if a.repeat else 1e-4 * i))
            req = SetParameters.Request(parameters=[PMsg(name=a.param, value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=v))])
            if a.rate > 0:
                while time.monotonic() < t_start + i / a.rate:
                    ex.spin_once(timeout_sec=0.01)
            t0 = time.monotonic()
            fut = cli.call_async(req)
            while not fut.done() and time.monotonic() - t0 < 10:
                ex.spin_once(timeout_sec=0.01)
            lat.append(time.monotonic() - t0)
            if fut.done() and fut.result().results[0].successful:
                ok += 1
            elif fut.done():
                refused += 1
        during = (sim[0] - s_start) / 1e-4 / (time.monotonic() - t_start)
        after = rate(2.0)
        lat.sort()
        print('%d sets: %d accepted, %d refused, %d unanswered' % (
            a.sets, ok, refused, a.sets - ok - refused))
        print('latency per set: median %.1f ms, p95 %.1f ms, max %.1f ms' % (
            1e3 * lat[len(lat) // 2], 1e3 * lat[int(0.95 * len(lat))], 1e3 * lat[-1]))
        print('loop: %.0f steps/s before, %.0f during the burst, %.0f after; '
              'during / before = %.2f' % (before, during, after, during / before))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        run.terminate()
        run.wait(timeout=30)


if __name__ == '__main__':
    main()
