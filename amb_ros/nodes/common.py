"""What every amb_ros node shares: QoS, stamps, parameter declaration from the
stack schemas (amb_ros.stack), and the standard ``main``."""
import gc
import math
import sys

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from amb_ros.config import ConfigError
from amb_ros.errors import ParameterError

# Every topic: RELIABLE, VOLATILE, KEEP_LAST 1000. Reliable so that lockstep never loses
# a step; volatile and keep-last so that ``ros2 bag record`` and ``ros2 topic echo``
# (their default QoS) match without overrides; depth 1000 (0.1 s of steps) so that a
# listener in another process (the recorder of --processes) that falls behind for a
# moment still gets every sample: with keep-last, reliable only holds within the depth.
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

TOPICS = {
    'clock': '/clock',
    'state': '/amb/rotor/state',
    'coil_current': '/amb/coil/current',
    'sensor_position': '/amb/sensor/position',
    'sensor_current': '/amb/sensor/current',
    'axial_voltage': '/amb/axial/voltage',
    'radial_voltage': '/amb/radial/voltage',
    'diagnostics': '/diagnostics',
}


def set_stamp(stamp, ns):
    stamp.sec, stamp.nanosec = divmod(ns, 1_000_000_000)


def stamp_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _descriptor(name, schema):
    default, typ, _, allowed, desc = schema.entries[name]
    meta = schema.meta.get(name, {})
    d = ParameterDescriptor(description=desc, additional_constraints='allowed: %s' % allowed,
                            read_only=meta.get('read_only', True), dynamic_typing=True)
    lo, hi = meta.get('lo'), meta.get('hi')
    if lo is not None and hi is not None and not meta.get('open_lo'):
        if typ is int:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
        elif typ is float and math.isfinite(lo) and math.isfinite(hi):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
    return d


def declare_schema(node, schema):
    """Declare every parameter of ``schema`` on ``node`` and return the validated values.

    Values come from the node's overrides (``--params-file``, ``-p`` or the entry
    script); ints are accepted for doubles. Raises ConfigError naming the parameter.
    """
    raw = {}
    for name in schema.entries:
        default = schema.entries[name][0]
        node.declare_parameter(name, default, _descriptor(name, schema))
        raw[name] = node.get_parameter(name).value
    values = schema.validate(raw, where=node.get_name())
    unknown = [k for k in getattr(node, '_parameter_overrides', {})
               if k not in schema.entries and k != 'use_sim_time']
    if unknown:
        raise ConfigError('%s: %s' % (node.get_name(), schema.unknown(unknown[0])))
    return values


def live_parameters(node, schema, values, apply):
    """Validate ``ros2 param set``: coerce and range-check with the schema, then let
    ``apply(new_values)`` accept or raise (ParameterError/ConfigError -> refused)."""
    def on_set(params):
        new = dict(values)
        try:
            for p in params:
                if p.name == 'use_sim_time':
                    continue
                new[p.name] = schema.check_one(p.name, p.value, where=node.get_name())
            apply(new)
        except (ConfigError, ParameterError) as e:
            return SetParametersResult(successful=False, reason=str(e))
        values.update(new)
        return SetParametersResult(successful=True)
    node.add_on_set_parameters_callback(on_set)


def overrides(values):
    """rclpy Parameter overrides from validated values (the entry script's path)."""
    return [Parameter(k, value=v) for k, v in values.items()]


def node_main(make_node, args=None):
    """The standard main(): init, one node, spin until done or Ctrl-C, clean up.

    Exit 0 on a normal end or Ctrl-C/SIGTERM (as the ROS demos), 2 on a parameter
    error (one line, no traceback), 1 if the node reports a fault.
    """
    from amb_ros.nodes.executor import make_executor, spin
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = make_node()
        ex = make_executor()
        ex.add_node(node)
        gc.freeze()             # start-up objects out of the GC's scans (+15 % steps/s)
        spin(ex, until=lambda: getattr(node, 'finished', False))
        code = 1 if getattr(node, 'fault', None) else 0
    except (ConfigError, ParameterError) as e:
        print('amb_ros: %s' % e, file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
