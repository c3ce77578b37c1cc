"""The loop's hand-packed JointState bytes are real JointState messages (rclpy's
own serialization both ways), including empty arrays and odd name lengths."""
import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from amb_ros.cdr import JointStateCodec, decode_joint_state  # noqa: E402


@pytest.mark.parametrize('names, frame, pos, vel, eff', [
    (['z', 'xa', 'ya', 'xb', 'yb', 'spin'], '', [1e-6, -2.5e-4, 3.0, 4.0, 5.0, 6.0],
     [0.1] * 6, []),
    (['z+', 'z-'], '', [], [], [2.0, -1.5]),
    (['a', 'bbb', 'cc'], 'frame7', [1.0, 2.0, 3.0], [], [7.0, 8.0, 9.0]),
    ([], '', [], [], []),
])
def test_codec_matches_rclpy(names, frame, pos, vel, eff):
    stamp = 1_234_567_891_011
    raw = JointStateCodec(names, frame).encode(stamp, pos, vel, eff)
    m = deserialize_message(raw, JointState)
    assert list(m.name) == names and m.header.frame_id == frame
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == divmod(stamp, 10 ** 9)
    assert list(m.position) == pos and list(m.velocity) == vel and list(m.effort) == eff
    # and rclpy's bytes decode to the same numbers
    m2 = JointState(name=names, position=pos, velocity=vel, effort=eff)
    m2.header.frame_id = frame
    m2.header.stamp.sec, m2.header.stamp.nanosec = divmod(stamp, 10 ** 9)
    t, p, v, e = decode_joint_state(serialize_message(m2))
    assert t == stamp and list(p) == pos and list(v) == vel and list(e) == eff
    # (byte equality is not expected: padding bytes are unspecified, and rclpy's
    # serialize_message returns a buffer longer than the message for some layouts)


def test_fast_decoder_equals_general_and_falls_back():
    from amb_ros.cdr import JointStateDecoder
    enc = JointStateCodec(['z', 'xa', 'ya', 'xb', 'yb', 'spin']).encode
    dec = JointStateDecoder(['z', 'xa', 'ya', 'xb', 'yb', 'spin']).decode
    raw = enc(123, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [7.0] * 6)
    assert dec(raw) == decode_joint_state(raw)
    # another frame_id, the same names: the general parser, the same result
    framed = JointStateCodec(['z', 'xa', 'ya', 'xb', 'yb', 'spin'], 'map').encode(
        123, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [7.0] * 6)
    assert dec(framed) == dec(raw)
    # the names in another order are mapped by name
    rev = JointStateCodec(['spin', 'yb', 'xb', 'ya', 'xa', 'z']).encode(
        123, [6.0, 5.0, 4.0, 3.0, 2.0, 1.0], [7.0] * 6)
    assert dec(rev) == dec(raw)
    # other names are refused, never applied by index
    other = JointStateCodec(['a', 'b'], 'map').encode(5, [1.0, 2.0], [], [3.0])
    with pytest.raises(ValueError, match='not the contract'):
        dec(other)
    dup = JointStateCodec(['z', 'z', 'ya', 'xb', 'yb', 'spin']).encode(5, [0.0] * 6, [0.0] * 6)
    with pytest.raises(ValueError, match='not the contract'):
        dec(dup)


@pytest.mark.parametrize('cut', [5, 13, 40, 90, -9, -1])
def test_truncated_or_forged_lengths_are_malformed_never_a_crash_or_an_allocation(cut):
    import struct

    from amb_ros.cdr import JointStateDecoder
    names = ['z', 'xa', 'ya', 'xb', 'yb', 'spin']
    raw = JointStateCodec(names).encode(100, [1.0] * 6, [2.0] * 6)
    dec = JointStateDecoder(names).decode
    with pytest.raises((ValueError, struct.error)):
        dec(raw[:cut])
    # a forged count of 2**32 - 1 names or values is refused before any allocation
    huge = bytearray(raw)
    huge[24:28] = b'\xff\xff\xff\xff'            # the names' count
    with pytest.raises((ValueError, struct.error)):
        dec(bytes(huge))


def test_a_learned_layout_never_misreads_a_message_of_the_same_length():
    """The decoder unpacks a length it has seen in one go, but only when the counts
    agree: a message of the same length with other counts is read field by field."""
    from amb_ros.cdr import JointStateCodec, JointStateDecoder
    names = ['z', 'xa', 'ya', 'xb', 'yb', 'spin']
    enc, dec = JointStateCodec(names).encode, JointStateDecoder(names)
    real = enc(300, [0.5] * 6, [1.5] * 6)
    forged = enc(400, [2.0] * 7, [3.0] * 5)
    assert len(forged) == len(real)
    assert dec.decode(real) == (300, (0.5,) * 6, (1.5,) * 6, ())
    assert dec.decode(real) == (300, (0.5,) * 6, (1.5,) * 6, ())      # the learned path
    assert dec.decode(forged) == (400, (2.0,) * 7, (3.0,) * 5, ())
    assert dec.decode(real) == (300, (0.5,) * 6, (1.5,) * 6, ())
