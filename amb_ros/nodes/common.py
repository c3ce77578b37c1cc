"""What every amb_ros node shares: QoS, stamps, parameter declaration from the
stack schemas (amb_ros.stack), and the standard ``main``."""
import gc
import sys

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from amb_ros.config import ROS_OWN, ConfigError, split_ros_own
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


_PTYPE = {float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER, str: Parameter.Type.STRING,
          bool: Parameter.Type.BOOL}


def _param_type(schema, name):
    default, typ = schema.entries[name][:2]
    if typ is list:
        return (Parameter.Type.STRING_ARRAY if default and isinstance(default[0], str)
                else Parameter.Type.DOUBLE_ARRAY)
    return _PTYPE[typ]


def _descriptor(name, schema):
    """Static type, description, the allowed range as text (the schema checks it, so
    that every refusal has one form), read-only where a live change makes no sense."""
    _, _, _, allowed, desc = schema.entries[name]
    meta = schema.meta.get(name, {})
    return ParameterDescriptor(description=desc, additional_constraints='allowed: %s' % allowed,
                               read_only=meta.get('read_only', True), dynamic_typing=False,
                               type=_param_type(schema, name).value)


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
        node.declare_parameter(name, values[name], _descriptor(name, schema),
                               ignore_override=True)
    return values


def live_parameters(node, schema, values, apply):
    """Validate ``ros2 param set`` with the schema (one path and one message form for
    every refusal), then let ``apply(new_values)`` accept or raise
    (ParameterError/ConfigError -> refused, the old values stay in force).

    An int given for a double is converted before rclpy's static type check; any
    other wrong type is held back from rclpy and refused here, in the same form.
    """
    where = where_of(node)
    held = {}

    def pre_set(params):
        out = []
        for p in params:
            if p.name not in schema.entries:
                out.append(p)
                continue
            want = _param_type(schema, p.name)
            if p.type_ == want:
                out.append(p)
            elif want == Parameter.Type.DOUBLE and p.type_ == Parameter.Type.INTEGER:
                out.append(Parameter(p.name, want, float(p.value)))
            elif want == Parameter.Type.DOUBLE_ARRAY and p.type_ == Parameter.Type.INTEGER_ARRAY:
                out.append(Parameter(p.name, want, [float(x) for x in p.value]))
            else:
                held[p.name] = p.value          # refused by on_set below, in our form
                out.append(Parameter(p.name, want, values[p.name]))
        return out

    def on_set(params):
        new = dict(values)
        try:
            for p in params:
                if p.name in ROS_OWN:
                    continue
                raw = held.pop(p.name, p.value)
                new[p.name] = schema.check_one(p.name, raw, where=where)
            apply(new)
        except ConfigError as e:
            held.clear()
            return SetParametersResult(successful=False, reason=str(e))
        except ParameterError as e:
            held.clear()
            return SetParametersResult(successful=False, reason=str(ConfigError(
                '%s: %s' % (where, e))))
        values.update(new)
        return SetParametersResult(successful=True)
    node.add_pre_set_parameters_callback(pre_set)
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
