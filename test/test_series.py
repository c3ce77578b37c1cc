"""series: a stepped topic's stream judged into its step series. The judgement of a
block of messages decoded at once is the judgement of the same messages one at a time,
and both are what a plain walk through the messages, message by message, finds."""
import math
import random

import numpy as np
import pytest

from amb_ros.cdr import JointStateBatch, JointStateCodec
from amb_ros.series import Rows, judge, step_series
from amb_ros.validity import FIELDS, refusal, refused

DT_NS = 100_000
NAMES = ['z', 'xa', 'ya']


class _Msg:
    def __init__(self, pos, vel=(0.0, 0.0, 0.0), name=NAMES):
        self.name, self.position, self.velocity, self.effort = list(name), list(pos), \
            list(vel), []


def _walk(messages, n, checked, dt_ns, end_ns, own):
    """The judgement written as a walk through the messages in arrival order: the
    reference the vectorised ``judge`` must agree with."""
    counts = dict.fromkeys(('invalid', 'off_grid', 'future', 'out_of_sequence',
                            'duplicates', 'conflicting'), 0)
    valid = []
    for stamp, m in messages:
        arrays = [getattr(m, f) for f in FIELDS] if m is not None else None
        if m is None or refusal(max(stamp, 0), arrays, n, checked) is not None:
            counts['invalid'] += 1
        elif stamp < 0 or stamp % dt_ns:
            counts['off_grid'] += 1
        elif end_ns is not None and stamp > end_ns:
            counts['future'] += 1
        else:
            valid.append((stamp, list(m.position)))
    first, last = {}, None
    for j, (stamp, vals) in enumerate(valid):
        follows = last is not None and stamp == last + dt_ns
        followed = j + 1 < len(valid) and valid[j + 1][0] == stamp + dt_ns
        if not (own or follows or followed or (last is None and len(valid) == 1)):
            counts['out_of_sequence'] += 1
            continue
        last = stamp
        if stamp in first:
            counts['duplicates'] += 1
            counts['conflicting'] += first[stamp] != vals
            continue
        first[stamp] = vals
    st = sorted(first)
    return st, [first[s] for s in st], dict(
        counts, messages=len(messages), steps=len(st),
        missing_steps=(st[-1] - st[0]) // dt_ns + 1 - len(st) if st else 0)


def _stream(rng, n_steps):
    """The stack's stream of n_steps with what a bag can hold among it: lost steps,
    repeats, conflicting values, stale and future stamps, off-grid ones, NaN, values
    out of range, undecodable messages."""
    out = []
    for k in range(n_steps):
        if rng.random() < 0.03:
            continue                                       # lost
        out.append((k * DT_NS, _Msg([1e-6 * k, -1e-6 * k, 0.5e-6])))
        r = rng.random()
        if r < 0.03:
            out.append((k * DT_NS, _Msg([1e-6 * k, -1e-6 * k, 0.5e-6])))    # again
        elif r < 0.05:
            out.append((rng.randrange(n_steps) * DT_NS, _Msg([9e-6, 0.0, 0.0])))
        elif r < 0.06:
            out.append((k * DT_NS + 7, _Msg([0.0] * 3)))   # between two steps
        elif r < 0.07:
            out.append((k * DT_NS, _Msg([math.nan, 0.0, 0.0])))
        elif r < 0.08:
            out.append((k * DT_NS, _Msg([1.0, 0.0, 0.0])))   # beyond the bound
        elif r < 0.09:
            out.append((-1, None))                          # undecodable
        elif r < 0.10:
            out.append(((n_steps + 50) * DT_NS, _Msg([0.0] * 3)))   # future
        elif r < 0.11:
            out.append((k * DT_NS, _Msg([0.0] * 3, vel=(math.inf, 0.0, 0.0))))
    return out


CHECKED = ((0, 1e-3), (1, 10.0))       # positions within 1 mm, velocities within 10 m/s


@pytest.mark.parametrize('seed', range(6))
@pytest.mark.parametrize('own', [False, True])
def test_the_judgement_is_the_walk_through_the_messages(seed, own):
    rng = random.Random(seed)
    msgs = _stream(rng, 400)
    end_ns = 399 * DT_NS if seed % 2 else None
    t, names, vals, integ = step_series(msgs, 'position', DT_NS * 1e-9, 3,
                                        None if end_ns is None else end_ns * 1e-9,
                                        CHECKED, own)
    st, ref, want = _walk(msgs, 3, CHECKED, DT_NS, end_ns, own)
    assert integ == want
    assert np.array_equal(np.round(t * 1e9).astype(np.int64), st)
    assert vals.tolist() == ref
    assert names == NAMES
    assert sum(integ[k] for k in ('invalid', 'off_grid', 'future', 'out_of_sequence',
                                  'duplicates')) + integ['steps'] == len(msgs)


def test_a_block_is_judged_as_its_messages_one_at_a_time():
    """Rows of messages decoded at once (``cdr.JointStateBatch``) are the rows of the
    same messages taken one at a time, refusals included."""
    codec = JointStateCodec(NAMES)
    rng = np.random.default_rng(3)
    pos = rng.normal(0, 3e-4, (500, 3))
    vel = rng.normal(0, 3.0, (500, 3))
    pos[17, 1], pos[40, 0], vel[99, 2], pos[200, 2] = math.nan, 2e-3, -math.inf, -5e-3
    raws = [codec.encode(k * DT_NS, pos[k], vel[k]) for k in range(500)]
    stamps, fields = JointStateBatch(NAMES, (3, 3, 0)).decode(raws)
    block = Rows.from_block(stamps, fields, NAMES, 'position', 3, CHECKED)
    msgs = [(k * DT_NS, _Msg(pos[k].tolist(), vel[k].tolist())) for k in range(500)]
    one = Rows.from_messages(msgs, 'position', 3, CHECKED)
    assert np.array_equal(block.ok, one.ok) and not block.ok[[17, 40, 99, 200]].any()
    with np.errstate(invalid='ignore'):
        fine = np.all(np.abs(pos) <= 1e-3, axis=1) & np.all(np.abs(vel) <= 10.0, axis=1)
    assert block.ok.tolist() == fine.tolist()
    assert np.array_equal(block.vals, one.vals) and np.array_equal(block.stamps, one.stamps)
    assert judge(block, DT_NS * 1e-9)[3] == judge(one, DT_NS * 1e-9)[3]


@pytest.mark.parametrize('seed', range(4))
def test_refused_is_refusal_for_many_messages_at_once(seed):
    rng = np.random.default_rng(seed)
    arr = rng.normal(0, 1.0, (300, 4))
    for j in rng.choice(300, 60, replace=False):
        arr[j, rng.integers(4)] = rng.choice([math.nan, math.inf, -math.inf, 7.0, -7.0,
                                              1e308])
    arr[5] = 1e308                                   # the sum overflows, each value finite
    fields = (arr, np.zeros((300, 0)), arr[:, ::-1].copy())
    checked = ((0, 5.0), (2, 6.5))
    mask = refused(fields, 4, checked)
    one = [refusal(0, [f[j].tolist() for f in fields], 4, checked) is not None
           for j in range(300)]
    assert mask.tolist() == one and 0 < mask.sum() < 300
    assert refused(fields, 3, checked).all()         # a length other than the names'
