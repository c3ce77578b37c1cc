"""amb-run and the ROS graph: localhost discovery unless chosen otherwise, the
namespace, the arguments every node gets, and another stack already on the topics."""
import math
import os
import time
from pathlib import Path

from amb_ros.config import ConfigError
from amb_ros.cli.run.outputs import default_config


def localhost_only(env=os.environ):
    """DDS stays on this machine unless the user chose otherwise (README: across hosts):
    localhost discovery, and Fast DDS's sockets bound to 127.0.0.1
    (config/fastdds_localhost.xml). Unless the user named a profile file, the writers'
    heartbeat is 0.1 s too (config/fastdds_writers.xml when the user chose the discovery,
    so that a node's stop waits that long at most for its last messages' acknowledgement,
    not Fast DDS's 3 s). Inherited by the --processes children."""
    chose = any(k in env for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY',
                                   'ROS_STATIC_PEERS'))
    if not chose:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    profile = Path(default_config()).parent / (
        'fastdds_writers.xml' if chose else 'fastdds_localhost.xml')
    if profile.is_file() and not any(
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


def other_publishers(ns, wait_s=None, owners=None, ours=None, stop=None):
    """[(topic, node)] already publishing on the stack's topics in ``ns`` (another stack,
    a hand-started node): a probe node of its own Context listens for ``wait_s``
    (default ``discovery_wait()``); ``owners``: only the topics of these nodes.
    ``ours``: a callable giving the GIDs of this stack's own publishers, or None while
    it is being built (``Probe``: the look then goes on until it gives them, or until
    ``stop`` is set)."""
    wait_s = discovery_wait() if wait_s is None else wait_s
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from amb_ros.nodes.graph import UNKNOWN, foreign_publishers
    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    gids = (lambda: frozenset()) if ours is None else ours
    try:
        probe = Node('amb_run_probe', namespace=ns, context=ctx,
                     start_parameter_services=False, enable_rosout=False)
        t_end = time.monotonic() + wait_s
        found = []

        def look():
            mine = gids()
            if mine == OWNERS_BY_NAME:      # no GIDs: the owners by their names
                return foreign_publishers(probe, owners=owners)
            return foreign_publishers(probe, ours={}, owners=owners, gids=mine)
        while not found and not (stop is not None and stop.is_set()):
            time.sleep(0.05)
            if gids() is None:              # the stack is being built: not yet judged
                continue
            found = look()
            if time.monotonic() >= t_end:
                break
        t_end = time.monotonic() + 1.0      # a little longer for their node names
        while found and any(UNKNOWN in w for _, w in found) and time.monotonic() < t_end:
            time.sleep(0.05)
            # (told by names, a name that arrives may be the owner's: then none is left)
            found = look() if gids() == OWNERS_BY_NAME else look() or found
        probe.destroy_node()
        return found
    finally:
        rclpy.try_shutdown(context=ctx)


OWNERS_BY_NAME = 'by name'           # Probe.own without GIDs: the owners told by their names


class Refused(Exception):
    """The look found another publisher on the stack's topics (``Probe``): the stack
    stops before its first step, and amb-run says so."""


class Probe:
    """``other_publishers`` in a thread of its own, beside the stack's build and its start
    gate, instead of before them (the look's ``discovery_wait()`` is most of what a run
    waits for before its first step). The stack's own publishers have the same names as
    another stack's: it tells them by their GIDs (``own(gids)``, once the stack is built);
    until then it judges nothing. The plant holds step 0 while the look goes on
    (``held()``, nodes.plant.StartHold's question), and for good when it found another
    publisher (``found``: [(topic, node)])."""

    def __init__(self, ns, owners=None):
        import threading
        self.found = None
        self._gids = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._look, args=(ns, owners), daemon=True,
                                        name='amb_run_probe')
        self._thread.start()

    def _look(self, ns, owners):
        try:
            self.found = other_publishers(ns, owners=owners, ours=lambda: self._gids,
                                          stop=self._stop)
        except Exception:  # noqa: BLE001 - a context that fails to start: nothing seen
            self.found = []

    def own(self, gids):
        """The GIDs of the stack's own publishers: from now on the look judges (by their
        names, as before the stack was built, when one of them could not be had)."""
        gids = list(gids)
        self._gids = OWNERS_BY_NAME if None in gids else frozenset(gids)

    def done(self):
        return not self._thread.is_alive()

    def held(self):
        """True while step 0 must wait: the look goes on, or it found another publisher."""
        return not self.done() or bool(self.found)

    def close(self):
        """End the look (a stack that stops before it was judged) and wait for it."""
        self._stop.set()
        self._thread.join(timeout=5.0)


CLAIM_STATUS = 'amb_ros/claim'


def lock_path(ns):
    """The file of this machine's lock on (ROS domain, namespace): ``lock_namespace``."""
    import tempfile
    domain = os.environ.get('ROS_DOMAIN_ID', '0') or '0'
    d = os.path.join(tempfile.gettempdir(), 'amb_ros-%d' % os.getuid())
    return os.path.join(d, 'domain-%s%s.lock' % (domain[:8], ns.replace('/', '~')))


def lock_namespace(ns):
    """This machine's lock on (ROS domain, namespace) for the whole run: the open file
    holding it (closing it, or the process's end, even by SIGKILL, releases it). Two
    amb-run stacks on one machine meet here at once, whatever DDS discovery takes on a
    loaded machine; ConfigError naming the holder when another has it."""
    import fcntl
    domain = os.environ.get('ROS_DOMAIN_ID', '0') or '0'
    path = lock_path(ns)
    try:
        os.makedirs(os.path.dirname(path), mode=0o700, exist_ok=True)
        f = open(path, 'a+')
    except OSError:
        return None                     # no lock to be had here: the DDS checks remain
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.seek(0)
        holder = f.read(32).strip() or '?'
        f.close()
        raise ConfigError('another amb-run stack (pid %s) runs in namespace %s on ROS domain '
                          '%s on this machine; stop it, or run this stack with its own '
                          '--namespace' % (holder, ns, domain[:8])) from None
    f.seek(0)
    f.truncate()
    f.write('%d\n' % os.getpid())
    f.flush()
    return f


class Claim:
    """This amb-run stack's hold on its namespace in the ROS domain, from its first
    second: one TRANSIENT_LOCAL message on ``amb/stack/claim`` (when it started, its pid
    and host, the nodes it runs), kept published until the run ends, so that a stack
    started later reads it even before any node of this one is up (``--processes`` takes
    seconds to start its children). ``earlier()`` (after a discovery wait) lists the
    claims on any of the same nodes made before this one: of two stacks started close
    together the later one then refuses to start. Claims that do not parse (anyone may
    publish) are ignored."""

    def __init__(self, ns, nodes):
        import socket

        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions

        from amb_ros.interfaces import NAMES
        self.nodes = set(nodes)
        self.me = (time.time_ns(), os.getpid(), socket.gethostname())
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node('amb_run_claim', namespace=ns, context=self.ctx,
                         start_parameter_services=False, enable_rosout=False)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.claims = []
        self.node.create_subscription(DiagnosticArray, NAMES['claim'], self._on, qos)
        self.pub = self.node.create_publisher(DiagnosticArray, NAMES['claim'], qos)
        msg = DiagnosticArray()
        msg.status = [DiagnosticStatus(name=CLAIM_STATUS, hardware_id='amb_ros',
                                       message='amb-run stack', values=[
            KeyValue(key='t_ns', value=str(self.me[0])),
            KeyValue(key='pid', value=str(self.me[1])),
            KeyValue(key='host', value=self.me[2]),
            KeyValue(key='nodes', value=','.join(sorted(self.nodes)))])]
        self.pub.publish(msg)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)

    def _on(self, msg):
        for s in msg.status[:8]:
            if s.name != CLAIM_STATUS:
                continue
            v = {kv.key: kv.value for kv in s.values[:16]}
            try:
                who = (int(v['t_ns']), int(v['pid']), v['host'][:255])
                nodes = set(v['nodes'].split(','))
            except (KeyError, ValueError):
                continue
            if who != self.me:
                self.claims.append((who, nodes))

    def earlier(self, wait_s=1.0):
        """[(t_ns, pid, host)] of the claims on any of this stack's nodes made before it:
        what every claimant discovered so far sent (each one's claim waited for up to
        ``wait_s`` in all: a publisher that sends none is not waited for longer)."""
        topic = self.pub.topic_name
        t_end = time.monotonic() + wait_s
        while True:
            self.ex.spin_once(timeout_sec=0.02)
            others = self.node.count_publishers(topic) - 1
            if len({w for w, _ in self.claims}) >= others or time.monotonic() > t_end:
                break
        return sorted(w for w, nodes in self.claims if w < self.me and nodes & self.nodes)

    def close(self):
        import rclpy
        self.ex.shutdown(timeout_sec=0.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
