"""The recorder's batch writing: the same MCAP bytes as rosbags writing one message at a
time, chunks cut at the same place; the bag reads back whole and in order."""
import pytest

pytest.importorskip('rosbags')
from amb_ros.bag import BagWriter, read_bag, step_series  # noqa: E402
from amb_ros.nodes.cdr import JointStateCodec, clock_bytes  # noqa: E402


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
        for a in range(0, len(state), 997):          # uneven batches across chunk cuts
            w.write_batch('/amb/rotor/state', state[a:a + 997], ts[a:a + 997])
            b, e = a // 10, (a + 997) // 10
            w.write_batch('/clock', clock[b:e], tc[b:e])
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
                     'missing_steps': 0}
    assert X[12345, 0] == pytest.approx(1e-6 * 12345)
    assert [s for s, _ in data['clock']] == [k * 1_000_000 for k in range(2000)]
