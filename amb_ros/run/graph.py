"""amb-run and the ROS graph: localhost discovery unless chosen otherwise, the
namespace, the arguments every node gets, and another stack already on the topics."""
import math
import os
import time
from pathlib import Path

from amb_ros.config import ConfigError
from amb_ros.run.common import default_config


def localhost_only(env=os.environ):
    """DDS stays on this machine unless the user chose otherwise (README: across hosts):
    localhost discovery, and Fast DDS's sockets bound to 127.0.0.1
    (config/fastdds_localhost.xml). Inherited by the --processes children."""
    chose = any(k in env for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY',
                                   'ROS_STATIC_PEERS'))
    if not chose:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    profile = Path(default_config()).parent / 'fastdds_localhost.xml'
    if not chose and profile.is_file() and not any(
            k in env for k in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')):
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)


def check_namespace(ns):
    """'/rig2' from 'rig2' or '/rig2/'; ConfigError unless a valid ROS namespace."""
    ns = '/' + ns.strip('/') if ns.strip('/') else '/'
    toks = ns.strip('/').split('/') if ns != '/' else []
    if len(ns) > 200 or not all(t and (t[0].isalpha() or t[0] == '_') and
                                t.replace('_', 'a').isalnum() for t in toks):
        raise ConfigError('--namespace = %r is not a ROS namespace: allowed /name/... with '
                          'letters, digits and _ (not starting with a digit)' % ns[:80])
    return ns


def node_args(ns):
    """The ROS arguments every node of the stack gets: its namespace, and its sim clock
    (``clock`` in that namespace) as the time source of use_sim_time."""
    return ['--ros-args', '-r', '__ns:=%s' % ns, '-r', '/clock:=clock']


def discovery_wait():
    """How long amb-run looks for another stack before starting [s]: AMB_DISCOVERY_WAIT,
    default 1.5 (DDS discovery between processes on a loaded 2-core machine)."""
    try:
        w = float(os.environ.get('AMB_DISCOVERY_WAIT', '1.5'))
    except ValueError:
        raise ConfigError('AMB_DISCOVERY_WAIT = %r is not a number of seconds'
                          % os.environ['AMB_DISCOVERY_WAIT'][:40]) from None
    if not (math.isfinite(w) and 0 <= w <= 60):
        raise ConfigError('AMB_DISCOVERY_WAIT = %r is out of range: allowed [0, 60] s' % w)
    return w


def other_publishers(ns, wait_s=None, owners=None):
    """[(topic, node)] already publishing on the stack's topics in ``ns`` (another stack,
    a hand-started node): a probe node of its own Context listens for ``wait_s``
    (default ``discovery_wait()``); ``owners``: only the topics of these nodes."""
    wait_s = discovery_wait() if wait_s is None else wait_s
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from amb_ros.nodes.graph import UNKNOWN, foreign_publishers
    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    try:
        probe = Node('amb_run_probe', namespace=ns, context=ctx,
                     start_parameter_services=False, enable_rosout=False)
        t_end = time.monotonic() + wait_s
        found = []
        while time.monotonic() < t_end and not found:
            time.sleep(0.05)
            found = foreign_publishers(probe, ours={}, owners=owners)
        t_end = time.monotonic() + 1.0      # a little longer for their node names
        while found and any(UNKNOWN in w for _, w in found) and time.monotonic() < t_end:
            time.sleep(0.05)
            found = foreign_publishers(probe, ours={}, owners=owners) or found
        probe.destroy_node()
        return found
    finally:
        rclpy.try_shutdown(context=ctx)
