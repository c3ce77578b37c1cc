"""kept: the run's summary from what the bag writer was handed, the bag checked by its
index: the same summary, to every printed digit and every JSON value, as the one that
reads the bag back (the default run with its spin-up, a fault with its trips, a graph
run with the recorder's marks), and the bag read back whenever it does not hold what
was kept."""
import json
import os
import struct

import numpy as np
import pytest

from amb_ros.bag import BagWriter, Foreign, indexed_counts, read_bag
from amb_ros.cdr import JointStateCodec, clock_bytes
from amb_ros.kept import Kept
from amb_ros.provenance import SourceLog
from amb_ros.report import summarize
from amb_ros.series import Rows, judge
from core_runs import scenario

STATE = '/amb/rotor/state'
TYPES = {STATE: 'sensor_msgs/msg/JointState', '/clock': 'rosgraph_msgs/msg/Clock'}
DT_NS = 100_000


class _NoStop:
    signum = None
    late_fault = None


def _both(cfg, bag, k_end, final, kept, fault=None):
    """The summary from memory and the summary read from the bag, and where each came
    from."""
    a = summarize(cfg, bag, None, 1.0, 1.0, fault, None, k_end, final, kept)
    b = summarize(cfg, bag, None, 1.0, 1.0, fault, None, k_end, final)
    return a, b, a.pop('summary_from', None), b.pop('summary_from', None)


def _same(a, b):
    assert a['text'] == b['text']
    assert json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True,
                                                                     default=str)


def _core(tmp_path, cfg):
    from amb_ros.engine.core import run_core
    from amb_ros.cli.run.inprocess import Progress
    steps, wall, fault, k_end, final, kept = run_core(cfg, tmp_path / 'bag', _NoStop(),
                                                      Progress(cfg['plant']['dt'], True))
    return k_end, final, kept, fault


def test_the_default_run_s_summary_from_memory_is_the_bag_s(tmp_path):
    """The default scenario (lift-off, spin-up to 250 Hz, the 1x at speed) on the core
    engine: every figure the same as from the bag read back."""
    cfg = scenario(['default.yaml'], 2.5)
    k_end, final, kept, fault = _core(tmp_path, cfg)
    a, b, came_a, came_b = _both(cfg, tmp_path / 'bag', k_end, final, kept, fault)
    assert (came_a, came_b) == ('memory', 'bag')
    assert a['ok'] and a['synchronous_last_10pct']['speed_hz'] == pytest.approx(250, rel=1e-3)
    _same(a, b)


def test_a_fault_s_summary_from_memory_is_the_bag_s(tmp_path):
    """A controller that stops: the plant's trip, the silent controller's short stream,
    the diagnostics of the fault; the same summary either way."""
    cfg = scenario(['default.yaml', 'faults/controller_stops.yaml'], 0.35)
    k_end, final, kept, fault = _core(tmp_path, cfg)
    a, b, came_a, came_b = _both(cfg, tmp_path / 'bag', k_end, final, kept, fault)
    assert (came_a, came_b) == ('memory', 'bag')
    assert a['tripped'] and a['faults_injected'], a['text']
    _same(a, b)


def test_a_graph_run_s_summary_from_memory_is_the_bag_s(tmp_path):
    """The node graph: the recorder's kept messages, marked as the stack's by the bus."""
    from amb_ros.cli.run.inprocess import Progress, run_in_process
    cfg = scenario(['default.yaml'], 0.3)
    steps, wall, fault, k_end, final, kept = run_in_process(
        cfg, tmp_path / 'bag', True, _NoStop(), Progress(1e-4, True), namespace='/kept')
    a, b, came_a, came_b = _both(cfg, tmp_path / 'bag', k_end, final, kept, fault)
    assert (came_a, came_b) == ('memory', 'bag')
    assert all(i['marked'] for i in a['bag_integrity'].values())
    _same(a, b)


def _stream(codec, ks, value=0.0):
    return [codec.encode(k * DT_NS, [1e-6 * k + value, 0.0], [0.0, 0.0]) for k in ks]


def _write(tmp_path, batches, marked=True):
    """A bag written as the recorder writes it (with its kept and its marks) from
    ``batches`` [(raws, own)]."""
    bag = tmp_path / 'bag'
    w = BagWriter(bag, TYPES)
    w.kept = Kept(TYPES, [STATE] if marked else [])
    log = SourceLog(w.path, [STATE] if marked else [])
    t = 1_700_000_000_000_000_000
    for raws, own in batches:
        times = list(range(t, t + len(raws)))
        t += len(raws)
        w.write_batch(STATE, raws, times, own if marked else None)
        if marked:
            log.batch(STATE, raws, times, own)
    w.write_batch('/clock', [clock_bytes(k * 1_000_000) for k in range(3)], [t, t + 1, t + 2])
    w.close()
    log.close()
    return bag, w.kept


@pytest.mark.parametrize('unknown', [False, True])
def test_kept_splits_the_stack_s_stream_from_foreign_messages_as_the_bag_reader(
        tmp_path, unknown):
    """The recorder's marks: the stack's own messages (some in blocks, some one at a
    time), foreign ones among them (forged values, other layouts, undecodable bytes);
    and a topic with a message that could not be told (``unknown``), judged whole.
    Kept gives the rows and foreign messages that read_bag gives."""
    codec = JointStateCodec(['z', 'spin'])
    other = JointStateCodec(['spin', 'z'])
    own = _stream(codec, range(0, 40))
    forged = _stream(codec, [12, 50], value=3.0) + _stream(other, [13]) + [b'\x00\x01\x00\x00']
    batches = [(own[:20], [True] * 20),
               (own[20:25] + forged[:2] + own[25:30], [True] * 5 + [False] * 2 + [True] * 5),
               (forged[2:] + own[30:], [False] * 2 + [None if unknown else True] + [True] * 9)]
    bag, kept = _write(tmp_path, batches)
    foreign = Foreign()
    data = read_bag(str(bag), None, foreign)
    checked = ((0, 1.0),)
    rows, aside = kept.rows('amb/rotor/state', 'position', 2, checked)
    ref = Rows.from_messages(data['amb/rotor/state'], 'position', 2, checked)
    assert kept.is_marked('amb/rotor/state') == ('amb/rotor/state' in foreign.marked) \
        == (not unknown)
    assert np.array_equal(rows.stamps, ref.stamps) and np.array_equal(rows.ok, ref.ok)
    assert np.array_equal(rows.vals, ref.vals)
    got = [(s, last, m is None) for s, m, last in aside]
    want = [(s, last, m is None) for s, m, last in foreign.messages.get('amb/rotor/state', [])]
    assert got == want and len(got) == (0 if unknown else 4)
    own_flag = not unknown
    assert judge(rows, 1e-4, own=own_flag)[3] == judge(ref, 1e-4, own=own_flag)[3]
    assert kept.counts() == indexed_counts(str(bag)) == {'amb/rotor/state': 44, 'clock': 3}


def test_a_bag_that_does_not_hold_what_was_kept_is_read_back(tmp_path):
    """The summary trusts memory only when the bag's index counts what was kept: one
    message more in memory or a kept with an error makes the summary read the bag back
    (the same summary); a bag whose index is damaged is read back too, and found
    damaged."""
    cfg = scenario(['default.yaml'], 0.05)
    k_end, final, kept, fault = _core(tmp_path, cfg)
    base, _, came, _ = _both(cfg, tmp_path / 'bag', k_end, final, kept, fault)
    assert came == 'memory'
    kept.count['amb/rotor/state'] += 1
    a, b, came_a, _ = _both(cfg, tmp_path / 'bag', k_end, final, kept, fault)
    assert came_a == 'bag'
    _same(a, base)
    kept.count['amb/rotor/state'] -= 1
    kept.error = 'the marks: disk full'
    assert _both(cfg, tmp_path / 'bag', k_end, final, kept, fault)[2] == 'bag'
    kept.error = None
    mcap = next((tmp_path / 'bag').glob('*.mcap'))
    data = mcap.read_bytes()
    start, = struct.unpack_from('<Q', data, len(data) - 37 + 9)
    with open(mcap, 'r+b') as f:              # a chunk index that points past the data
        f.seek(start)
        body = bytearray(f.read(len(data) - 37 - start))
        off = 0
        while off < len(body):
            op, n = struct.unpack_from('<BQ', body, off)
            if op == 0x08:
                struct.pack_into('<Q', body, off + 9 + 16, len(data))
                break
            off += 9 + n
        f.seek(start)
        f.write(body)
    with pytest.raises(ValueError, match='beyond the data'):
        indexed_counts(str(tmp_path / 'bag'))
    # read back instead, where rosbags finds the same damage: the verdict says so
    a = summarize(cfg, tmp_path / 'bag', None, 1.0, 1.0, fault, None, k_end, final, kept)
    assert not a['ok'] and 'cannot be read' in a['text'], a['text']
    os.truncate(mcap, len(data) - 100)        # the footer gone: no index at all
    with pytest.raises(ValueError, match='footer'):
        indexed_counts(str(tmp_path / 'bag'))


def test_a_case_without_a_bag_is_summarised_as_with_one(tmp_path):
    """A study's case on the core engine records in memory alone (``kept.MemoryBag``):
    its summary is the one of the same run with a bag, but for the bag's own lines."""
    from amb_ros.engine.core import run_core
    from amb_ros.cli.run.inprocess import Progress
    cfg = scenario(['default.yaml'], 0.4)
    got = []
    for bag in (tmp_path / 'bag', None):
        steps, wall, fault, k_end, final, kept = run_core(cfg, bag, _NoStop(),
                                                          Progress(1e-4, True), keep=True)
        got.append(summarize(cfg, bag, None, 1.0, 1.0, fault, None, k_end, final, kept))
    with_bag, without = got
    assert without['summary_from'] == 'memory' and without['bag'] is None
    assert without['bag_bytes'] is None
    lines = [ln for ln in without['text'].splitlines() if ln.startswith('recorded (no bag)')]
    assert lines == ['recorded (no bag)         4001 steps of each topic, none missing']
    for s in got:
        for k in ('bag', 'bag_bytes', 'text'):
            s.pop(k)
    assert json.dumps(with_bag, sort_keys=True, default=str) == json.dumps(
        without, sort_keys=True, default=str)


def test_what_is_kept_is_bounded(tmp_path, monkeypatch):
    """Beyond its limit a Kept drops what it holds and says so: the summary then reads
    the bag back (the same summary); a case recorded in memory alone says it was not
    kept instead of summarising a part of it."""
    import amb_ros.kept as kept_mod
    from amb_ros.engine.core import run_core
    from amb_ros.cli.run.inprocess import Progress
    cfg = scenario(['default.yaml'], 0.1)
    monkeypatch.setattr(kept_mod, 'LIMIT_BYTES', 100_000)     # about 270 steps
    _, _, fault, k_end, final, kept = run_core(cfg, tmp_path / 'bag', _NoStop(),
                                               Progress(1e-4, True))
    assert 'exceed' in kept.error and not kept.segments
    assert kept.counts() == indexed_counts(str(tmp_path / 'bag'))     # still counted
    a, b, came_a, came_b = _both(cfg, tmp_path / 'bag', k_end, final, kept, fault)
    assert (came_a, came_b) == ('bag', 'bag') and a['ok']
    _same(a, b)
    _, _, fault, k_end, final, kept = run_core(cfg, None, _NoStop(), Progress(1e-4, True),
                                               keep=True)
    s = summarize(cfg, None, None, 1.0, 1.0, fault, None, k_end, final, kept)
    assert not s['ok'] and 'recorded in memory alone and not kept' in s['text'], s['text']
