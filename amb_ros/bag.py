"""rosbag2 (MCAP) bags written and read with the ``rosbags`` library (no ROS needed).

The recorder hands over the CDR bytes exactly as DDS delivered them (rclpy
subscriptions with ``raw=True``), so nothing is re-serialized (rclpy's
``serialize_message`` mis-sizes empty float64[] fields). The log time of a message
is its sim-time stamp: every message type of the contract starts with a
builtin_interfaces/Time (header.stamp, or clock for /clock), read from the bytes.
"""
import struct
from pathlib import Path

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

TYPES = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/amb/rotor/state': 'sensor_msgs/msg/JointState',
    '/amb/coil/current': 'sensor_msgs/msg/JointState',
    '/amb/sensor/position': 'sensor_msgs/msg/JointState',
    '/amb/sensor/current': 'sensor_msgs/msg/JointState',
    '/amb/axial/voltage': 'sensor_msgs/msg/JointState',
    '/amb/radial/voltage': 'sensor_msgs/msg/JointState',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}
_ZERO = QosTime(0, 0)
QOS = Qos(QosHistory.KEEP_LAST, 1000, QosReliability.RELIABLE, QosDurability.VOLATILE, _ZERO,
          _ZERO, QosLiveliness.AUTOMATIC, _ZERO, False)
_STAMP = struct.Struct('<iI')


def typestore():
    return get_typestore(Stores.ROS2_JAZZY)


def stamp_of(raw):
    """Sim-time stamp [ns] of a CDR message that starts with a Time (4-byte header)."""
    sec, nsec = _STAMP.unpack_from(raw, 4)
    return sec * 1_000_000_000 + nsec


class BagWriter:
    """An MCAP bag of the given topics; ``write(topic, raw)``; ``close()`` always safe."""

    def __init__(self, path, topics):
        self.path = Path(path)
        unknown = [t for t in topics if t not in TYPES]
        if unknown:
            raise ValueError('topics %s are not in the contract: %s' % (unknown, sorted(TYPES)))
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        ts = typestore()
        self.conn = {t: self.writer.add_connection(t, TYPES[t], typestore=ts,
                                                   offered_qos_profiles=[QOS]) for t in topics}
        self.count = {t: 0 for t in topics}
        self.closed = False

    def write(self, topic, raw):
        if self.closed:
            return
        raw = bytes(raw)
        self.writer.write(self.conn[topic], stamp_of(raw), raw)
        self.count[topic] += 1

    def close(self):
        if not self.closed:
            self.closed = True
            self.writer.close()


def read_bag(path, topics=None):
    """{topic: [(stamp_ns, message), ...]} of a rosbag2 bag, with the rosbags typestore."""
    ts = typestore()
    out = {}
    with Reader(path) as r:
        conns = [c for c in r.connections if topics is None or c.topic in topics]
        for c, t, raw in r.messages(connections=conns):
            out.setdefault(c.topic, []).append((t, ts.deserialize_cdr(raw, c.msgtype)))
    return out


def joint_arrays(messages, field):
    """(t [s], names, values (n, channels)) of JointState messages' ``field``."""
    if not messages:
        return np.zeros(0), [], np.zeros((0, 0))
    t = np.array([stamp for stamp, _ in messages]) * 1e-9
    names = list(messages[0][1].name)
    vals = np.array([np.asarray(getattr(m, field), dtype=float) for _, m in messages])
    return t, names, vals
