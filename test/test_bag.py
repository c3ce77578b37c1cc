"""The recorder's batch writing: the same MCAP bytes as rosbags writing one message at a
time, chunks cut at the same place; the bag reads back whole and in order."""
import numpy as np
import pytest

pytest.importorskip('rosbags')
from amb_ros.bag import BagWriter, read_bag, step_series  # noqa: E402
from amb_ros.cdr import JointStateCodec, clock_bytes  # noqa: E402


def _messages(n):
    enc = JointStateCodec(['z', 'xa', 'ya', 'xb', 'yb', 'spin']).encode
    state = [enc(k * 100_000, [1e-6 * k + j for j in range(6)], [0.5] * 6) for k in range(n)]
    clock = [clock_bytes(k * 1_000_000) for k in range(n // 10)]
    return state, clock


def _write(path, batched, state, clock):
    w = BagWriter(path, {'/amb/rotor/state': 'sensor_msgs/msg/JointState',
                         '/clock': 'rosgraph_msgs/msg/Clock'})
    t0 = 1_700_000_000_000_000_000
    ts = [t0 + 1000 * k for k in range(len(state))]
    tc = [t0 + 10_000 * k + 7 for k in range(len(clock))]
    if batched:
        # write_batch (numpy for messages of one length), or its records one by one
        write = w._write_each if batched == 'each' else w.write_batch
        for a in range(0, len(state), 997):          # uneven batches across chunk cuts
            write('/amb/rotor/state', state[a:a + 997], ts[a:a + 997])
            b, e = a // 10, (a + 997) // 10
            write('/clock', clock[b:e], tc[b:e])
    else:
        for a in range(0, len(state), 997):
            for raw, t in zip(state[a:a + 997], ts[a:a + 997]):
                w.writer.write(w.conn['/amb/rotor/state'], t, raw)
                w.count['/amb/rotor/state'] += 1
            b, e = a // 10, (a + 997) // 10
            for raw, t in zip(clock[b:e], tc[b:e]):
                w.writer.write(w.conn['/clock'], t, raw)
                w.count['/clock'] += 1
    w.close()
    return w


def test_batches_write_the_same_bytes_as_one_message_at_a_time(tmp_path):
    state, clock = _messages(20000)                  # about 4 MB: several 1 MiB chunks
    one = _write(tmp_path / 'one' / 'bag', False, state, clock)
    many = _write(tmp_path / 'many' / 'bag', True, state, clock)
    assert one.count == many.count == {'/amb/rotor/state': 20000, '/clock': 2000}
    a = (tmp_path / 'one' / 'bag' / 'bag.mcap').read_bytes()
    b = (tmp_path / 'many' / 'bag' / 'bag.mcap').read_bytes()
    assert len(a) > 3 * 2 ** 20
    assert a == b
    data = read_bag(str(tmp_path / 'many' / 'bag'))
    _, _, X, integ = step_series(data['amb/rotor/state'], 'position', 1e-4, 6)
    assert integ == {'messages': 20000, 'steps': 20000, 'duplicates': 0, 'invalid': 0,
                     'missing_steps': 0, 'off_grid': 0, 'future': 0, 'out_of_sequence': 0,
                     'conflicting': 0}
    assert X[12345, 0] == pytest.approx(1e-6 * 12345)
    assert [s for s, _ in data['clock']] == [k * 1_000_000 for k in range(2000)]


class _Msg:
    def __init__(self, k):
        self.name, self.position = ['z'], [1e-6 * k]


def test_forged_stamps_are_told_from_lost_steps():
    """The stack's stream (steps 0..99, one lost at 50), with a far-future, a past, a
    duplicated-but-different and an off-grid message among them: only step 50 is
    missing, each forgery is counted as what it is, the values are the stream's."""
    dt_ns = 100_000
    stream = [(k * dt_ns, _Msg(k)) for k in range(100) if k != 50]
    forged = _Msg(-7)
    stream.insert(30, (10 ** 9 * dt_ns, forged))          # far future
    stream.insert(60, (12 * dt_ns, forged))               # in the past, different
    stream.insert(70, (65 * dt_ns, forged))               # a step already sent, different
    stream.insert(80, (77 * dt_ns + 3, forged))           # between two steps
    stream.append((10 * dt_ns, _Msg(10)))                 # a stale copy of step 10, late
    t, _, X, integ = step_series(stream, 'position', 1e-4, 1, horizon=99e-4)
    assert integ['missing_steps'] == 1 and integ['steps'] == 99
    assert integ['future'] == 1 and integ['off_grid'] == 1
    assert integ['out_of_sequence'] == 3 and integ['conflicting'] == 0
    assert np.allclose(X[:, 0], 1e-6 * np.round(t / 1e-4))
    # without the run's horizon the far-future one is a lone stamp ahead
    integ = step_series(stream, 'position', 1e-4, 1)[3]
    assert integ['out_of_sequence'] == 4 and integ['missing_steps'] == 1
    # a stream that starts again after a lost stretch is followed, not dropped
    integ = step_series([(k * dt_ns, _Msg(k)) for k in list(range(10)) + list(range(20, 30))],
                        'position', 1e-4, 1)[3]
    assert integ['steps'] == 20 and integ['missing_steps'] == 10


def test_the_stack_s_own_stream_is_not_judged_by_sequence():
    """A stream the recorder marked as the stack's (``own``): a step it sent again later
    (its answer to a repeated message) is a duplicate wherever it came, never out of
    sequence; a step sent again with other values is conflicting."""
    dt_ns = 100_000
    stream = [(k * dt_ns, _Msg(k)) for k in range(40)]
    stream.insert(30, (12 * dt_ns, _Msg(12)))              # step 12 again, late
    stream.append((20 * dt_ns, _Msg(21)))                  # step 20 again, other values
    integ = step_series(stream, 'position', 1e-4, 1, own=True)[3]
    assert integ['steps'] == 40 and integ['missing_steps'] == 0
    assert integ['out_of_sequence'] == 0
    assert integ['duplicates'] == 2 and integ['conflicting'] == 1
    guessed = step_series(stream, 'position', 1e-4, 1)[3]  # the same, by sequence
    assert guessed['out_of_sequence'] == 2 and guessed['duplicates'] == 0


def test_chunks_close_as_rosbags_closes_them(tmp_path):
    """bag._close_chunk (the message index packed at once) writes what rosbags' own
    McapWriter.close_chunk writes: the same file, byte for byte."""
    from rosbags.rosbag2.storage_mcap import McapWriter
    import amb_ros.bag as bag
    state, clock = _messages(12000)                  # three 1 MiB chunks
    # rosbags' close_chunk takes the (time, offset) pairs that records packed one by one
    # leave (write_block's arrays meet rosbags' writer in the test above)
    ours = _write(tmp_path / 'ours' / 'bag', 'each', state, clock)
    saved = bag._close_chunk
    bag._close_chunk = lambda st: McapWriter.close_chunk(st)
    try:
        theirs = _write(tmp_path / 'theirs' / 'bag', 'each', state, clock)
    finally:
        bag._close_chunk = saved
    assert ours.count == theirs.count
    a = (tmp_path / 'ours' / 'bag' / 'bag.mcap').read_bytes()
    b = (tmp_path / 'theirs' / 'bag' / 'bag.mcap').read_bytes()
    assert len(a) > 2 * 2 ** 20 and a == b


def test_blocks_write_the_same_bytes_as_batches(tmp_path):
    """write_block (numpy records: the core engine's compiled path, and write_batch's for
    messages of one length) against the records packed one by one of the same messages
    in the same calls: one file, chunks cut alike; and encode_block's rows are encode's
    bytes."""
    n = 9000
    enc = JointStateCodec(['z', 'xa', 'ya', 'xb', 'yb', 'spin'])
    rng = np.random.default_rng(3)
    pos, vel = rng.normal(size=(n, 6)), rng.normal(size=(n, 6))
    pos[5, 2] = -0.0
    stamps = np.arange(n, dtype=np.int64) * 100_000 + 3 * 10 ** 9
    block = enc.encode_block(stamps, pos, vel)
    raws = [enc.encode(int(s), p.tolist(), v.tolist()) for s, p, v in zip(stamps, pos, vel)]
    assert [bytes(r) for r in block] == raws
    cb = JointStateCodec(['z', 'zz'])
    eff = rng.normal(size=(4, 2))
    assert [bytes(r) for r in cb.encode_block(stamps[:4], effort=eff)] == [
        cb.encode(int(s), (), (), e.tolist()) for s, e in zip(stamps[:4], eff)]
    from amb_ros.cdr import clock_block
    assert [bytes(r) for r in clock_block(stamps[:5])] == [clock_bytes(int(s))
                                                           for s in stamps[:5]]
    times = 1_700_000_000_000_000_000 + 977 * np.arange(n, dtype=np.int64)
    out = {}
    for mode in ('batch', 'block'):
        w = BagWriter(tmp_path / mode / 'bag', {'/amb/rotor/state': 'sensor_msgs/msg/JointState'})
        for a in range(0, n, 1234):
            if mode == 'batch':
                w._write_each('/amb/rotor/state', raws[a:a + 1234], times[a:a + 1234].tolist())
            else:
                w.write_block('/amb/rotor/state', block[a:a + 1234], times[a:a + 1234])
        w.close()
        out[mode] = (tmp_path / mode / 'bag' / 'bag.mcap').read_bytes()
    assert len(out['block']) > 2 ** 20 and out['block'] == out['batch']
