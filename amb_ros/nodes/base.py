"""What every amb_ros node shares: QoS, stamps, parameter declaration from the
stack schemas (amb_ros.stack), and the standard ``main``."""
import gc
import math
import sys
import time

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from amb_ros.config import ConfigError, split_ros_own
from amb_ros.errors import ParameterError
from amb_ros.signals import Signals
from amb_ros.interfaces import NAMES

# Every topic: RELIABLE, VOLATILE, KEEP_LAST 1000. Reliable so that lockstep never loses
# a step; volatile and keep-last so that ``ros2 bag record`` and ``ros2 topic echo``
# (their default QoS) match without overrides; depth 1000 (0.1 s of steps) so that a
# listener in another process (the recorder of --processes) that falls behind for a
# moment still gets every sample: with keep-last, reliable only holds within the depth.
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

# Relative names (DESIGN.md section 3): a stack started under a namespace (``__ns``,
# ``amb-run --namespace``) has every topic there, so stacks share one ROS domain.
# In the root namespace they are /clock, /amb/rotor/state, ..., /diagnostics.
TOPICS = NAMES                 # key -> relative name (amb_ros.interfaces)
# Magnitudes no real message reaches: a finite but absurd value is refused on receipt
# (the contract's, amb_ros.interfaces)
from amb_ros.interfaces import (BOUND_CURRENT, BOUND_SPEED, BOUND_VELOCITY,  # noqa: E402,F401
                                BOUND_VOLTAGE)


def wall_timer(node, period, callback):
    """A timer on the steady clock (with use_sim_time a plain timer follows /clock)."""
    from rclpy.clock import Clock, ClockType
    return node.create_timer(period, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


class InputHealth:
    """Publishes, at most once a wall second, what a node's inboxes refused: one
    DiagnosticStatus ``amb_ros/<node>/inputs`` (WARN) naming each topic, the count per
    reason and the last reason; nothing while all is well."""

    def __init__(self, node, inboxes, publisher=None, period=1.0):
        from diagnostic_msgs.msg import DiagnosticArray
        self.node = node
        self.inboxes = list(inboxes)
        self.pub = publisher or node.create_publisher(DiagnosticArray, TOPICS['diagnostics'],
                                                      QOS)
        self.sent = 0
        self.stamp_ns = 0
        wall_timer(node, period, self.report)

    @property
    def invalid(self):
        return sum(ib.invalid for ib in self.inboxes)

    def text(self):
        return '; '.join('%s: %s' % (ib.topic, ib.summary()) for ib in self.inboxes
                         if ib.invalid)

    def report(self):
        n = self.invalid
        if n == self.sent:
            return
        self.sent = n
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        arr = DiagnosticArray()
        set_stamp(arr.header.stamp, self.stamp_ns)
        st = DiagnosticStatus(level=DiagnosticStatus.WARN, hardware_id='amb_ros',
                              name='amb_ros/%s/inputs' % self.node.get_name(),
                              message='%d invalid messages ignored' % n)
        st.values = [KeyValue(key=ib.topic, value=ib.summary()) for ib in self.inboxes
                     if ib.invalid]
        arr.status = [st]
        self.pub.publish(arr)
        self.node.get_logger().warning('ignored invalid input: %s' % self.text(),
                                       throttle_duration_sec=5.0)


def fail(node, message, publisher=None, stamp_ns=0):
    """A node's fault: named in its log and on diagnostics (ERROR); the node stops
    (``finished``), and amb-run ends the run with it (exit 1)."""
    if getattr(node, 'fault', None):
        return
    from diagnostic_msgs.msg import DiagnosticStatus
    node.fault = message
    node.finished = True
    node.get_logger().error(message)
    if publisher is not None:
        publish_status(publisher, stamp_ns, DiagnosticStatus.ERROR,
                       'amb_ros/%s' % node.get_name(), message)


def publish_status(publisher, stamp_ns, level, name, message):
    """One DiagnosticStatus (``amb_ros`` hardware) in a DiagnosticArray stamped with the
    step, on ``publisher``."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    arr = DiagnosticArray()
    set_stamp(arr.header.stamp, stamp_ns)
    arr.status = [DiagnosticStatus(level=level, hardware_id='amb_ros', name=name,
                                   message=message)]
    publisher.publish(arr)


def set_stamp(stamp, ns):
    stamp.sec, stamp.nanosec = divmod(ns, 1_000_000_000)


def stamp_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


_PTYPE = {float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER, str: Parameter.Type.STRING,
          bool: Parameter.Type.BOOL}


def param_type(schema, name):
    default, typ = schema.entries[name][:2]
    if typ is list:
        return (Parameter.Type.STRING_ARRAY if default and isinstance(default[0], str)
                else Parameter.Type.DOUBLE_ARRAY)
    return _PTYPE[typ]


INT_MAX = 2 ** 63 - 1                     # an int64 parameter's bounds


def ros_range(schema, name):
    """The schema's interval of a number parameter as the ROS descriptor's range, for the
    ROS tools (``ros2 param describe``, rqt_reconfigure's sliders): ``('floating_point',
    FloatingPointRange)``, ``('integer', IntegerRange)`` or None (choices, lists, a
    check of its own). Both ends inclusive, as ROS defines them (an open lower end is
    given as its bound: the schema, the one check, refuses the bound itself); a missing
    end is +-inf (doubles) or the int64 limit. step 0 for doubles (any value), 1 for
    integers."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange
    meta = schema.meta.get(name, {})
    lo, hi = meta.get('lo'), meta.get('hi')
    if lo is None and hi is None:
        return None
    ptype = param_type(schema, name)
    if ptype == Parameter.Type.DOUBLE:
        return 'floating_point', FloatingPointRange(
            from_value=float(lo) if lo is not None else -math.inf,
            to_value=float(hi) if hi is not None else math.inf, step=0.0)
    if ptype == Parameter.Type.INTEGER:
        return 'integer', IntegerRange(
            from_value=math.ceil(lo) if lo is not None else -INT_MAX - 1,
            to_value=math.floor(hi) if hi is not None else INT_MAX, step=1)
    return None


def _descriptor(name, schema):
    """Static type, description, the allowed range as text and, for an interval, as the
    descriptor's range (``ros_range``; the schema still checks every value, so that every
    refusal has one form: ``LiveSets.pre_set`` holds back what it refuses before rclpy's
    own range check), read-only where a live change makes no sense."""
    _, _, _, allowed, desc = schema.entries[name]
    meta = schema.meta.get(name, {})
    d = ParameterDescriptor(description=desc, additional_constraints='allowed: %s' % allowed,
                            read_only=meta.get('read_only', True), dynamic_typing=False,
                            type=param_type(schema, name).value)
    rng = ros_range(schema, name)
    if rng is not None:
        setattr(d, rng[0] + '_range', [rng[1]])
    return d


def where_of(node):
    """How refusals name a node: its fully qualified name (``/amb2/plant``)."""
    return node.get_fully_qualified_name()


def declare_schema(node, schema):
    """Declare every parameter of ``schema`` on ``node`` (static types) and return the
    validated values.

    Values come from the node's overrides (``--params-file``, ``-p`` or the entry
    script), validated by the schema before anything is declared: an int given for
    a double is converted, NaN/inf and out-of-range values are refused; ROS's own
    parameters (``use_sim_time``, ``start_type_description_service``) pass. Raises
    ConfigError naming the node and the parameter.
    """
    where = where_of(node)
    given = {k: p.value for k, p in getattr(node, '_parameter_overrides', {}).items()}
    given, _ = split_ros_own(given, where)
    unknown = sorted(k for k in given if k not in schema.entries)
    if unknown:
        raise ConfigError('%s: %s' % (where, schema.unknown(unknown[0])))
    values = schema.validate(given, where=where)
    for name in schema.entries:
        v = values[name]
        if isinstance(v, list) and not v:
            # an empty list has no type of its own in rclpy (it would become a byte
            # array): declare the static type writable, set the value, then make it
            # read-only where the schema says so (a read-only parameter declared
            # without a value would stay uninitialised: get_parameters fails on it)
            desc = _descriptor(name, schema)
            final_read_only, desc.read_only = desc.read_only, False
            node.declare_parameter(name, param_type(schema, name), desc, ignore_override=True)
            node.set_parameters([Parameter(name, param_type(schema, name), [])])
            if final_read_only:                 # a fresh descriptor: rclpy keeps the first
                node.set_descriptor(name, _descriptor(name, schema))
        else:
            node.declare_parameter(name, v, _descriptor(name, schema), ignore_override=True)
    return values


def overrides(values):
    """rclpy Parameter overrides from validated values (the entry script's path)."""
    return [Parameter(k, value=v) for k, v in values.items()]


def flush(node, timeout_s=1.0):
    """Wait (bounded: ``timeout_s`` in all) until every subscriber acknowledged what
    ``node`` published, so that stopping a node never loses its last messages. A live
    reader acknowledges every publisher within the same heartbeats; a dead one (its
    process killed, not yet seen gone by DDS) never does, and costs the stop
    ``timeout_s`` once, not once per publisher."""
    from rclpy.duration import Duration
    t_end = time.monotonic() + timeout_s
    for pub in list(node.publishers):
        try:
            pub.wait_for_all_acked(Duration(seconds=max(0.0, t_end - time.monotonic())))
        except Exception:   # noqa: BLE001 - a context already shut down has nothing to flush
            return


def node_main(make_node, args=None):
    """The standard main(): init, one node, spin until done or a signal, clean up.

    Exit 0 on a normal end or SIGINT/SIGTERM (as the ROS demos), 2 on a parameter
    error (one line, no traceback), 1 if the node reports a fault.
    """
    from rclpy.signals import SignalHandlerOptions

    from amb_ros.nodes.executor import make_executor
    sig = Signals()
    node = None
    code = 0
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = make_node()
        ex = make_executor()
        ex.add_node(node)
        gc.freeze()             # start-up objects out of the GC's scans (+15 % steps/s)
        while rclpy.ok() and sig.signum is None and not getattr(node, 'finished', False):
            ex.spin_once(timeout_sec=0.1)
        fault = getattr(node, 'fault', None)
        code = 1 if fault else 0
        if sig.signum is not None:
            node.get_logger().info('stopped by signal %d' % sig.signum)
        elif not fault:
            node.get_logger().info('finished')
    except (ConfigError, ParameterError) as e:
        print('amb_ros: %s' % e, file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            flush(node)
            node.destroy_node()
        rclpy.try_shutdown()
        sig.restore()
    return code


# ------------------------------------------------------------------ trips

def trip_message(stamp, trip, by):
    """The ``amb/protection/trip`` message of a trip (control.protection): a
    DiagnosticArray stamped with the step, one ERROR status named ``amb_ros/<by>/trip``
    whose values are the rule, channel, value, limit and t."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from amb_ros.control.protection import describe
    arr = DiagnosticArray()
    set_stamp(arr.header.stamp, stamp)
    st = DiagnosticStatus(level=DiagnosticStatus.ERROR, name='amb_ros/%s/trip' % by,
                          hardware_id='amb_ros', message=describe(dict(trip, by=by)))
    st.values = [KeyValue(key=k, value=str(trip[k])) for k in ('rule', 'channel', 'value',
                                                               'limit', 't')]
    arr.status = [st]
    return arr


def read_trip(raw):
    """The trip of a serialized ``amb/protection/trip`` message, or None when it is not
    one (bounded: any peer may publish here; a trip from anyone is obeyed, like an
    emergency stop)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    if len(raw) > 65536:
        return None
    try:
        msg = deserialize_message(raw, DiagnosticArray)
    except Exception:  # noqa: BLE001 - a malformed message is not a trip
        return None
    from amb_ros.control.protection import trip_of
    return trip_of(msg, stamp_ns(msg.header.stamp))
