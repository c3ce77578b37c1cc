"""Live parameter changes that never stall the loop.

A ``ros2 param set`` may cost seconds: a new gain is accepted only after the sampled
closed loop's spectral radius and peak |S| are computed, an unbalance mode needs its
gain schedule over the speed range. Served on the loop's executor, that work would
hold the lockstep loop for as long, and on a slow machine the plant's
``lockstep_timeout`` ends the run. So:

- a node's parameter services (the six of ``rclpy.parameter_service``, same names,
  same replies) are hosted by a hidden helper node (``_<name>_parameters``, same
  namespace) on a ``SingleThreadedExecutor`` of its own, in one daemon thread per
  Context (``ParameterThread``): the loop never waits for a set;
- ``LiveSets`` runs rclpy's three callbacks. pre-set: types (ints for doubles,
  YAML's booleans for a string choice). on-set: the schema's check and the node's
  ``prepare(new, old)``, which computes what the new values need (acceptance,
  rebuilt schedules) without touching what the loop uses, and returns the steps
  that put it in force; a refusal is the set's answer, and one log line. post-set:
  those steps wait in ``pending`` until the node's own loop calls ``apply()`` at a
  step boundary (the old law runs until then); a set made from the loop's own
  thread (a test, a node setting its own parameter) takes effect at once.
"""
import collections
import threading

from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService

from amb_ros.config import ROS_OWN, ConfigError
from amb_ros.errors import ParameterError
from amb_ros.nodes.base import param_type, where_of

IN_FORCE = 'in force from the next control step (the old values run until then)'

_local = threading.local()              # .off_loop: this thread serves a live set
_worker = {'pool': None}
_worker_lock = threading.Lock()


def _quiet_worker():
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the node's own signal ends it


def compute(fn, *args):
    """``fn(*args)``: in this process's worker process when called while a live set is
    served off the loop (CPU-heavy acceptance holds no GIL the loop needs), else here.

    The worker (one spawned process, started at the first such call) imports only the
    core; if it dies, the next call starts another."""
    if not getattr(_local, 'off_loop', False):
        return fn(*args)
    import concurrent.futures
    import multiprocessing
    from concurrent.futures.process import BrokenProcessPool
    for _ in range(2):
        with _worker_lock:
            if _worker['pool'] is None:
                _worker['pool'] = concurrent.futures.ProcessPoolExecutor(
                    1, mp_context=multiprocessing.get_context('spawn'),
                    initializer=_quiet_worker)
            pool = _worker['pool']
        try:
            return pool.submit(fn, *args).result()
        except BrokenProcessPool:
            with _worker_lock:
                if _worker['pool'] is pool:
                    _worker['pool'] = None
    return fn(*args)


class ParameterThread:
    """The parameter services of every node of one Context, spun in one daemon thread."""

    _by_context = {}
    _lock = threading.Lock()

    def __init__(self, context):
        self.context = context
        self.ex = SingleThreadedExecutor(context=context)
        self.hosts = set()
        self.thread = None
        self.stopping = False

    @classmethod
    def of(cls, context):
        with cls._lock:
            pt = cls._by_context.get(id(context))
            if pt is None or pt.context is not context:
                pt = cls._by_context[id(context)] = cls(context)
            return pt

    def host(self, node, live):
        """A hidden node in ``node``'s namespace serving ``node``'s parameter services
        (``live``: its LiveSets, which answer a set of an unknown name)."""
        host = Node('_%s_parameters' % node.get_name(), namespace=node.get_namespace(),
                    context=node.context, use_global_arguments=False,
                    start_parameter_services=False, enable_rosout=False)
        host.served = _ServedBy(node, host, live)     # the service keeps a weak reference
        ParameterService(host.served)
        with self._lock:
            self.hosts.add(host)
            self.ex.add_node(host)
            if self.thread is None:
                self.stopping = False
                self.thread = threading.Thread(target=self._spin, daemon=True,
                                               name='amb-parameters')
                self.thread.start()
        return host

    def release(self, host):
        """Stop serving ``host`` and destroy it; the thread ends with the last host."""
        with self._lock:
            self.hosts.discard(host)
            last = not self.hosts
            if last:
                self.stopping = True
                self._by_context.pop(id(self.context), None)
        if last and self.thread is not None:
            self.ex.wake()
            self.thread.join(timeout=5.0)
            self.thread = None
        try:
            self.ex.remove_node(host)
        except Exception:  # noqa: BLE001 - a context already shut down
            pass
        host.destroy_node()
        if last:
            self.ex.shutdown(timeout_sec=0.0)

    def _spin(self):
        while not self.stopping and self.context.ok():
            try:
                self.ex.spin_once(timeout_sec=0.1)
            except (ExternalShutdownException, KeyboardInterrupt):
                return
            except Exception as e:  # noqa: BLE001 - a broken request must not end the service
                if not self.context.ok():
                    return
                import sys
                print('amb_ros: parameter service: %s: %s' % (type(e).__name__, e),
                      file=sys.stderr)


class _ServedBy:
    """``node`` for rclpy's ParameterService, whose services are created on ``host``; a
    set of an undeclared name is answered in the schema's form (the known names), not
    with rclpy's bare "Invalid access to undeclared parameter(s)"."""

    def __init__(self, node, host, live):
        self._node, self._host, self._live = node, host, live

    def create_service(self, *args, **kw):
        return self._host.create_service(*args, **kw)

    def set_parameters_atomically(self, params):
        unknown = [p.name for p in params if not self._node.has_parameter(p.name)]
        if unknown:
            return self._live.refuse('%s: %s' % (self._live.where,
                                                  self._live.schema.unknown(unknown[0])))
        result = self._node.set_parameters_atomically(params)
        if result.successful and not result.reason:
            result.reason = self._live.answer      # rclpy keeps the last callback's reason
        return result

    def __getattr__(self, name):
        return getattr(self._node, name)


class LiveSets:
    """Live sets of one node, validated in on-set and put in force by the node's loop.

    ``schema`` checks each value (one message form for every refusal); ``values`` is the
    dict the node reads (updated only in ``apply``); ``prepare(new, old)`` raises
    ParameterError/ConfigError to refuse, else returns a list of no-argument steps.
    """

    def __init__(self, node, schema, values, prepare, where):
        self.node, self.schema, self.values, self.prepare = node, schema, values, prepare
        self.where = where
        self.staged = dict(values)         # the values after every accepted set
        self.pending = collections.deque()
        self.loop_thread = threading.get_ident()
        self.held = {}
        self._prepared = None
        self.answer = ''
        node.add_pre_set_parameters_callback(self.pre_set)
        node.add_on_set_parameters_callback(self.on_set)
        node.add_post_set_parameters_callback(self.post_set)
        self._thread = ParameterThread.of(node.context)
        self.host = self._thread.host(node, self)

    # ------------------------------------------------------------ rclpy's callbacks
    def pre_set(self, params):
        """Types and ranges before rclpy's own checks: a value the schema converts to the
        declared type (an int for a double, a list of ints for doubles, YAML's false for
        the choice 'off') is passed on converted; a value the schema refuses (any other
        type, or out of the range the descriptor also declares) is held back, and on_set
        refuses it in the schema's form (never rclpy's "out of range" line)."""
        out = []
        for p in params:
            if p.name not in self.schema.entries:
                out.append(p)
                continue
            want = param_type(self.schema, p.name)
            if p.type_ == want:
                try:
                    self.schema.check_one(p.name, p.value, where=self.where)
                except (ConfigError, TypeError, ValueError):
                    self.held[p.name] = p.value
                    p = Parameter(p.name, want, self.staged[p.name])
                out.append(p)
                continue
            try:
                v = self.schema.check_one(p.name, p.value, where=self.where)
                out.append(Parameter(p.name, want, v))
            except (ConfigError, TypeError, ValueError):
                self.held[p.name] = p.value
                out.append(Parameter(p.name, want, self.staged[p.name]))
        return out

    def on_set(self, params):
        old = self.staged
        new = dict(old)
        self._prepared = None
        _local.off_loop = threading.get_ident() != self.loop_thread
        try:
            for p in params:
                if p.name in ROS_OWN:
                    continue
                raw = self.held.pop(p.name, p.value)
                new[p.name] = self.schema.check_one(p.name, raw, where=self.where)
            steps = self.prepare(new, old)
        except ConfigError as e:
            return self.refuse(str(e))
        except ParameterError as e:
            return self.refuse(str(ConfigError('%s: %s' % (self.where, e))))
        finally:
            self.held.clear()
            _local.off_loop = False
        changed = [k for k in new if new[k] != old.get(k)]
        self._prepared = (new, steps or [], changed)
        self.answer = IN_FORCE if changed else ''
        return SetParametersResult(successful=True, reason=self.answer)

    def post_set(self, params):
        if self._prepared is None:
            return
        new, steps, changed = self._prepared
        self._prepared = None
        self.staged = new
        self.pending.append((new, steps, changed))
        if threading.get_ident() == self.loop_thread:
            self.apply()

    def refuse(self, reason):
        self.node.get_logger().warning('live set refused: %s' % reason)
        return SetParametersResult(successful=False, reason=reason)

    # ------------------------------------------------------------ the node's loop
    def apply(self, stamp_ns=None):
        """Put every accepted set in force, in order (the node's loop, between steps)."""
        while self.pending:
            new, steps, changed = self.pending.popleft()
            for step in steps:
                step()
            self.values.update(new)
            if changed:
                when = ' after t = %.6f s' % (stamp_ns * 1e-9) if stamp_ns is not None else ''
                self.node.get_logger().info('live set in force%s: %s' % (when, ', '.join(
                    '%s = %s' % (k, new[k]) for k in changed)))

    def destroy(self):
        if self.host is not None:
            self._thread.release(self.host)
            self.host = None


def live_parameters(node, schema, values, prepare):
    """Live ``ros2 param set`` of ``node`` (amb_ros.nodes.live): the schema validates,
    ``prepare(new, old)`` accepts (returns the steps that put the set in force) or
    raises ParameterError/ConfigError to refuse, off the loop's executor; the node
    calls ``.apply()`` of the returned LiveSets at its step boundaries and
    ``.destroy()`` when it is destroyed. The node is created with
    ``start_parameter_services=False``: the LiveSets serve them."""
    return LiveSets(node, schema, values, prepare, where_of(node))
