"""amb-run: start and supervise the amb_ros stack (placeholder: the hello node).

The full stack arrives with the node-graph work; until then `./amb run` runs the
hello node for --duration seconds and reports how many messages it published.
"""
import argparse
import sys
import time

import rclpy

from amb_ros.nodes.executor import make_executor, spin
from amb_ros.nodes.hello import Hello


def main(argv=None):
    ap = argparse.ArgumentParser(prog='amb-run', description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=3.0, help='wall seconds (default 3)')
    a = ap.parse_args(argv)
    if not a.duration > 0:
        ap.error('--duration must be > 0 s, got %g' % a.duration)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = Hello(ctx, period_s=0.5)
    ex = make_executor(ctx)
    ex.add_node(node)
    t_end = time.monotonic() + a.duration
    try:
        spin(ex, ctx, until=lambda: time.monotonic() > t_end)
    except KeyboardInterrupt:
        return 130
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    print('hello published %d messages in %.1f s' % (node.count, a.duration))
    return 0


if __name__ == '__main__':
    sys.exit(main())
