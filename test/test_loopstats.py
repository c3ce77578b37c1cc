"""The loop's statistics without ROS (amb_ros.report.loopstats): a batch at once is a
sequence of messages one at a time, and each window's figures are those of its steps."""
import math

import numpy as np
import pytest

from amb_ros.report.loopstats import LoopStatistics

DT, PERIOD = 1e-3, 0.01
C_A, C_R = 250e-6, 250e-6
V_LIM = ((-48.0, 48.0), (-48.0, 48.0))


def stream(n=95, seed=3, saturate=(), drop_radial=()):
    """n steps of a turning, slightly whirling rotor: states (z, xa, ya, xb, yb, angle),
    ten coil currents, two axial and eight radial voltages; commands at ``saturate``
    steps at the limit, radial commands of ``drop_radial`` steps never sent."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    theta = np.mod(2 * math.pi * 50.0 * k * DT, 2 * math.pi)
    X = np.column_stack([1e-6 * rng.standard_normal(n)] + [
        5e-6 * np.cos(theta + ph) + 1e-7 * rng.standard_normal(n)
        for ph in (0.0, -math.pi / 2, 0.1, 0.1 - math.pi / 2)] + [theta])
    I = 2.0 + 0.5 * np.cos(theta[:, None] + np.arange(10)) + 0.01 * rng.standard_normal((n, 10))
    Va = rng.uniform(-10, 10, (n, 2))
    Vr = rng.uniform(-10, 10, (n, 8))
    for j in saturate:
        Vr[j, 3] = V_LIM[1][1]
    keep_r = np.array([j not in drop_radial for j in k])
    return k * int(DT * 1e9), X, I, Va, Vr, keep_r


def reports_of(feed):
    """The figures of every window, as on_report sees them."""
    out = []

    def on_report(ns):
        s = stats
        out.append({'ns': ns, 'count': s.pos.count, 'mean': [s.pos.mean(j) for j in range(5)],
                    'peak': [s.pos.peak_dev(j) for j in range(5)],
                    'rms': [s.pos.rms_dev(j) for j in range(5)],
                    'cur_mean': [s.cur.mean(j) for j in range(10)] if s.cur.count else None,
                    'steps': s.steps, 'sat': s.sat_steps, 'missing': s.missing,
                    'sync_pos': s.sync_pos.result(), 'sync_cur': s.sync_cur.result(),
                    'levitating': s.levitating, 'lift_off': s.lift_off_time})
    stats = LoopStatistics(DT, PERIOD, C_A, C_R, 0.9, V_LIM, False, on_report)
    feed(stats)
    return out, stats


def one_at_a_time(data):
    ns, X, I, Va, Vr, keep_r = data

    def feed(stats):
        for i in range(len(ns)):       # as a step publishes: state, current, commands
            stats.add_one('state', ns[i], X[i])
            stats.add_one('current', ns[i], I[i])
            stats.add_one('axial', ns[i], Va[i])
            if keep_r[i]:
                stats.add_one('radial', ns[i], Vr[i])
    return feed


def batched(data, size):
    ns, X, I, Va, Vr, keep_r = data

    def feed(stats):
        for a in range(0, len(ns), size):
            sl = slice(a, a + size)
            # arrival: each step's state, current, commands one after the other
            t = 4 * np.arange(len(ns))[sl]
            r = keep_r[sl]
            stats.add((ns[sl], X[sl], t), (ns[sl], I[sl], t + 1), (ns[sl], Va[sl], t + 2),
                      (ns[sl][r], Vr[sl][r], (t + 3)[r]))
    return feed


def same(a, b):
    """The same figures, bit for bit: no sum depends on how the batches fell."""
    assert len(a) == len(b)
    for ra, rb in zip(a, b):
        assert ra == rb, [k for k in ra if ra[k] != rb[k]]


@pytest.mark.parametrize('size', [1, 7, 40, 1000])
def test_a_batch_is_the_messages_one_at_a_time(size):
    data = stream(saturate=(12, 13, 40), drop_radial=(30, 31, 77))
    slow, _ = reports_of(one_at_a_time(data))
    fast, _ = reports_of(batched(data, size))
    assert len(slow) == 9
    same(slow, fast)


def test_each_window_holds_its_steps_and_counts_what_went_wrong():
    data = stream(saturate=(12, 13, 40), drop_radial=(30, 31, 77))
    ns, X, I, *_ = data
    reps, stats = reports_of(batched(data, 25))
    per = int(round(PERIOD / DT))
    # the state at k = per closes the first window (0..per), each next one per states
    assert [r['ns'] for r in reps] == [int(ns[per * (w + 1)]) for w in range(len(reps))]
    first, second = reps[0], reps[1]
    assert first['count'] == first['steps'] == per + 1 and second['count'] == per
    seg = X[:per + 1, :5]
    assert first['mean'] == pytest.approx(seg.mean(axis=0).tolist(), rel=1e-12, abs=1e-20)
    assert first['peak'] == pytest.approx((0.5 * np.ptp(seg, axis=0)).tolist(), rel=1e-12)
    assert first['rms'] == pytest.approx(seg.std(axis=0).tolist(), rel=1e-6, abs=1e-15)
    # a current arrives after its state: the first window holds steps 0 .. per-1
    assert first['cur_mean'] == pytest.approx(I[:per].mean(axis=0).tolist(), rel=1e-12)
    # saturated commands of steps 12, 13 count at states 13, 14 (window 2)
    assert [r['sat'] for r in reps[:5]] == [0, 2, 0, 0, 1]
    # radial commands of 30, 31 missing: states 31, 32 went on without them (run total)
    assert [r['missing'] for r in reps] == [0, 0, 0, 2, 2, 2, 2, 3, 3]
    # the 1x of xa: 5 um, as generated
    assert first['sync_pos'][0][0] == pytest.approx(5e-6, rel=0.05)
    assert first['levitating'] and first['lift_off'] == 0.0
    stats.reset()
    assert stats.missing == 0 and stats.pos.count == 0 and stats.lift_off_time is None


def test_touchdown_and_lift_off_are_judged_by_the_margin():
    ns, X, I, Va, Vr, keep_r = stream(n=30)
    X = X.copy()
    X[:5, 1] = 0.95 * C_R                     # on the backup bearing for 5 steps
    reps, stats = reports_of(batched((ns, X, I, Va, Vr, keep_r), 8))
    assert stats.lift_off_time == pytest.approx(5 * DT)
    assert stats.touchdown_steps == 5 and stats.levitating
