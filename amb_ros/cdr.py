"""sensor_msgs/JointState as CDR bytes, for the loop's hot path.

Building and taking a JointState through rclpy's Python message classes costs about
12 us per message here (object construction and conversion), more than the
physics of a step; the loop exchanges six of them per step. The nodes therefore
publish the serialized bytes (``Publisher.publish(bytes)``) and subscribe with
``raw=True``, and this module packs and unpacks them: plain XCDR1 little endian
(the ROS 2 / Fast DDS wire format: 4-byte encapsulation header, primitives aligned
to their size from the start of the payload). On the wire they are ordinary
JointState messages: ``ros2 topic echo``, ``ros2 bag record`` and rclpy's own
``deserialize_message`` read them (test_cdr.py checks both directions).
"""
import struct

_ENCAPSULATION = b'\x00\x01\x00\x00'        # CDR little endian, no options
_U32 = struct.Struct('<I')
_I32U32 = struct.Struct('<iI')


def _pad(n, a):
    return (-n) % a


def _string(s, off):
    b = s.encode() + b'\x00'
    pre = b'\x00' * _pad(off, 4)
    return pre + _U32.pack(len(b)) + b, off + len(pre) + 4 + len(b)


class JointStateCodec:
    """Pack/unpack JointState messages with fixed ``names`` and ``frame_id``."""

    def __init__(self, names, frame_id=''):
        self.names = list(names)
        body, off = b'', 8                  # after stamp (sec, nanosec)
        part, off = _string(frame_id, off)
        body += part
        pad = _pad(off, 4)
        body += b'\x00' * pad + _U32.pack(len(self.names))
        off += pad + 4
        for n in self.names:
            part, off = _string(n, off)
            body += part
        self.prefix_tail = body             # everything between the stamp and position
        self.off_arrays = off
        self._packers = {}

    def _packer(self, counts):
        """struct for (position, velocity, effort) of the given lengths, with padding."""
        if counts not in self._packers:
            fmt, off = '<', self.off_arrays
            for n in counts:
                p = _pad(off, 4)
                fmt += '%dxI' % p if p else 'I'
                off += p + 4
                if n:
                    p = _pad(off, 8)
                    fmt += ('%dx' % p if p else '') + '%dd' % n
                    off += p + 8 * n
            self._packers[counts] = struct.Struct(fmt)
        return self._packers[counts]

    def encode(self, stamp_ns, position=(), velocity=(), effort=()):
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        pk = self._packer((len(position), len(velocity), len(effort)))
        return (_ENCAPSULATION + _I32U32.pack(sec, nsec) + self.prefix_tail
                + pk.pack(len(position), *position, len(velocity), *velocity,
                          len(effort), *effort))

    def encode_block(self, stamps_ns, position=None, velocity=None, effort=None):
        """``encode`` of many messages at once: ``stamps_ns`` int (m,), each field a float
        array (m, count) or None for none. Returns uint8 (m, size), row j the bytes
        ``encode`` gives for message j."""
        import numpy as np
        stamps = np.asarray(stamps_ns, dtype=np.int64)
        m = len(stamps)
        fields = [np.zeros((m, 0)) if a is None else np.asarray(a, dtype=float)
                  for a in (position, velocity, effort)]
        counts = tuple(a.shape[1] for a in fields)
        out = _stamped(self.encode(0, *[[0.0] * n for n in counts]), stamps)
        off = self.off_arrays
        for a in fields:
            n = a.shape[1]
            off += _pad(off, 4) + 4
            if n:
                off += _pad(off, 8)
                out[:, 4 + off:4 + off + 8 * n] = np.ascontiguousarray(
                    a, dtype='<f8').view(np.uint8).reshape(m, 8 * n)
                off += 8 * n
        return out


_DOUBLES = {}


def _read_arrays(buf, off):
    """(position, velocity, effort) tuples of a JointState whose position count sits at
    payload offset ``off`` (sequences of float64, each count aligned to 4, data to 8).
    A count larger than the bytes left is malformed (ValueError), never allocated."""
    arrays = []
    size = len(buf) - 4
    for _ in range(3):
        off += (-off) % 4
        n = _U32.unpack_from(buf, 4 + off)[0]
        off += 4
        if n:
            off += (-off) % 8
            if off + 8 * n > size:
                raise ValueError('a float64[] of %d values overruns the %d-byte message'
                                 % (n, size + 4))
            st = _DOUBLES.get(n)
            if st is None:
                st = struct.Struct('<%dd' % n)
                if len(_DOUBLES) < 64:       # the loop's own sizes; forged ones not kept
                    _DOUBLES[n] = st
            arrays.append(st.unpack_from(buf, 4 + off))
            off += 8 * n
        else:
            arrays.append(())
    return arrays


class JointStateDecoder:
    """``decode(raw)`` -> (stamp_ns, position, velocity, effort) in the order of
    ``names``, fast for messages whose frame_id and names are those given (the loop's
    own: the bytes between the stamp and the arrays are compared with the expected
    ones in one go and the arrays read at their known offset). Any other JointState
    is parsed in full and mapped by name; a message whose names are not the expected
    ones (missing, extra, repeated) raises ValueError, and so do malformed bytes
    (struct.error, UnicodeDecodeError)."""

    def __init__(self, names, frame_id=''):
        self.codec = codec = JointStateCodec(names, frame_id)
        self.names = tuple(names)
        self.index = {n: j for j, n in enumerate(self.names)}
        self.tail = codec.prefix_tail
        self.end = 12 + len(self.tail)
        self.off = codec.off_arrays          # payload offset of the position count
        self._layouts = {}                   # message length -> (struct, counts, slices)

    def decode(self, raw):
        if raw[12:self.end] != self.tail:
            return self._by_name(raw)
        sec, nsec = _I32U32.unpack_from(raw, 4)
        lay = self._layouts.get(len(raw))
        if lay is not None:
            # a length seen before: counts and values in one unpack, the counts checked
            st, counts, (a, b, c) = lay
            vals = st.unpack_from(raw, 4 + self.off)
            if (vals[0], vals[a - 1], vals[b - 1]) == counts:
                return sec * 1_000_000_000 + nsec, vals[1:a - 1], vals[a:b - 1], vals[b:c]
        p, v, e = _read_arrays(raw, self.off)
        self._learn(len(raw), (len(p), len(v), len(e)))
        return sec * 1_000_000_000 + nsec, p, v, e

    def _learn(self, size, counts):
        """Remember the one-unpack layout of a message of ``size`` bytes with ``counts``
        values (the loop's own few; forged lengths are not kept beyond 8)."""
        st = self.codec._packer(counts)
        if size != 4 + self.off + st.size or size in self._layouts or len(self._layouts) >= 8:
            return
        a = 1 + counts[0] + 1
        b = a + counts[1] + 1
        self._layouts[size] = (st, counts, (a, b, b + counts[2]))

    def _by_name(self, raw):
        ns, names, p, v, e = parse_joint_state(raw)
        if tuple(names) == self.names:
            return ns, p, v, e
        if len(names) != len(self.names) or set(names) != set(self.names):
            raise ValueError('names %s are not the contract\'s %s' % (
                _names(names), _names(self.names)))
        order = [names.index(n) for n in self.names]
        return (ns, _pick(p, order, 'position'), _pick(v, order, 'velocity'),
                _pick(e, order, 'effort'))


def _names(names):
    text = ','.join(names)
    return '[%s]' % (text if len(text) <= 60 else text[:57] + '...')


def _pick(arr, order, field):
    """``arr`` reordered by name; an empty array stays empty (the receiver checks it)."""
    if not arr:
        return arr
    if len(arr) != len(order):
        raise ValueError('%s has %d values for %d names' % (field, len(arr), len(order)))
    return tuple(arr[j] for j in order)


def parse_joint_state(raw):
    """(stamp_ns, names, position, velocity, effort) of any JointState's CDR bytes,
    bounded by the message's own length (ValueError/struct.error if malformed)."""
    mv = memoryview(raw)
    size = len(mv) - 4
    sec, nsec = _I32U32.unpack_from(mv, 4)
    off = 8                                  # payload offset (after the 4-byte header)
    n = _U32.unpack_from(mv, 4 + off)[0]     # frame_id
    if off + 4 + n > size:
        raise ValueError('frame_id overruns the message')
    off += 4 + n
    off += _pad(off, 4)
    count = _U32.unpack_from(mv, 4 + off)[0]
    off += 4
    if count * 5 > size - off:
        raise ValueError('%d names cannot fit in a %d-byte message' % (count, size + 4))
    names = []
    for _ in range(count):
        off += _pad(off, 4)
        n = _U32.unpack_from(mv, 4 + off)[0]
        if n == 0 or off + 4 + n > size:
            raise ValueError('a name overruns the message')
        names.append(bytes(mv[4 + off + 4:4 + off + 4 + n - 1]).decode('utf-8'))
        off += 4 + n
    p, v, e = _read_arrays(mv, off)
    return sec * 1_000_000_000 + nsec, names, p, v, e


def decode_joint_state(raw):
    """(stamp_ns, position, velocity, effort) of any JointState's CDR bytes (tuples)."""
    ns, _, p, v, e = parse_joint_state(raw)
    return ns, p, v, e


def clock_bytes(stamp_ns):
    """rosgraph_msgs/Clock of a sim time [ns]."""
    return _ENCAPSULATION + _I32U32.pack(*divmod(stamp_ns, 1_000_000_000))


def _stamped(template, stamps):
    """uint8 (m, len(template)): the message ``template`` (stamped 0) once per stamp of
    the int64 array ``stamps`` [ns], each row stamped (sec, nanosec after the header)."""
    import numpy as np
    m = len(stamps)
    out = np.tile(np.frombuffer(template, dtype=np.uint8), (m, 1))
    sec, nsec = np.divmod(stamps, 1_000_000_000)
    out[:, 4:8] = sec.astype('<i4').view(np.uint8).reshape(m, 4)
    out[:, 8:12] = nsec.astype('<u4').view(np.uint8).reshape(m, 4)
    return out


def clock_block(stamps_ns):
    """``clock_bytes`` of many stamps: uint8 (m, 12)."""
    import numpy as np
    return _stamped(clock_bytes(0), np.asarray(stamps_ns, dtype=np.int64))


class JointStateBatch:
    """Many JointState messages of the loop's own layout at once (numpy): ``names`` and
    the value counts ``counts`` = (position, velocity, effort), as the stack's own
    publishers send them. ``decode(raws)`` -> (stamps_ns int64 (m,), [position,
    velocity, effort] float64 arrays (m, count)), or None when any message is not of
    that layout byte for byte outside the stamp and the values (another length, names,
    frame_id, counts or padding): the caller then takes them one at a time with a
    ``JointStateDecoder`` (which maps by name or refuses). Validation of the values is
    the caller's (finite, bounds, the step grid)."""

    def __init__(self, names, counts):
        import numpy as np
        codec = JointStateCodec(names)
        self.names = list(names)
        zeros = [[0.0] * n for n in counts]
        template = codec.encode(0, *zeros)
        self.size = len(template)
        self.counts = tuple(counts)
        fixed = np.ones(self.size, dtype=bool)
        fixed[4:12] = False                       # the stamp
        self.spans = []                           # byte span of each field's values
        off = codec.off_arrays
        for n in counts:
            off += _pad(off, 4) + 4
            if n:
                off += _pad(off, 8)
                a = 4 + off
                fixed[a:a + 8 * n] = False
                self.spans.append((a, a + 8 * n))
                off += 8 * n
            else:
                self.spans.append(None)
        self.fixed = np.flatnonzero(fixed)
        self.expected = np.frombuffer(template, dtype=np.uint8)[self.fixed]

    @classmethod
    def of(cls, raw):
        """The layout of the JointState ``raw`` (its names and value counts)."""
        _, names, p, v, e = parse_joint_state(raw)
        return cls(names, (len(p), len(v), len(e)))

    def decode(self, raws):
        import numpy as np
        size = self.size
        if set(map(len, raws)) != {size}:
            return None
        return self.decode_array(np.frombuffer(b''.join(raws), dtype=np.uint8)
                                 .reshape(len(raws), size))

    def decode_array(self, buf):
        """``decode`` of messages already in rows: uint8 (m, size)."""
        import numpy as np
        m = len(buf)
        if buf.shape[1] != self.size or not (buf[:, self.fixed] == self.expected).all():
            return None
        sec = buf[:, 4:8].copy().view('<i4')[:, 0].astype(np.int64)
        nsec = buf[:, 8:12].copy().view('<u4')[:, 0].astype(np.int64)
        fields = []
        for n, span in zip(self.counts, self.spans):
            if span is None:
                fields.append(np.zeros((m, 0)))
            else:
                fields.append(buf[:, span[0]:span[1]].copy().view('<f8'))
        return sec * 1_000_000_000 + nsec, fields
