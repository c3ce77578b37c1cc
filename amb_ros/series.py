"""A stepped topic's messages judged into its step series (numpy; no ROS, no bag).

The same judgement serves a bag read back (``bag.read_bag``: message objects) and the
messages a run's writer was handed (``kept.Kept``: the stack's own decoded in blocks):
``Rows`` holds a topic's messages in arrival order, decoded (``from_messages``, one at
a time; ``from_block``, many of the stack's layout at once), each refused or not by
the one rule (``validity``), and ``judge`` makes the series of them. ``step_series``
is both for a list of messages.
"""
import math

import numpy as np

from amb_ros.validity import FIELDS, refusal, refused

COUNTS = ('invalid', 'off_grid', 'future', 'out_of_sequence', 'duplicates', 'conflicting')


def _floats(a):
    return a.tolist() if hasattr(a, 'tolist') else list(a)


class Rows:
    """A topic's messages in arrival order: ``stamps`` int64 (m,) [ns] (-1 where the
    message could not be decoded), ``ok`` bool (m,) (decoded and not refused),
    ``vals`` float (m, n) of the judged field (zeros where not ok) and ``names`` (m,)
    each message's joint names."""

    def __init__(self, stamps, ok, vals, names):
        self.stamps, self.ok, self.vals, self.names = stamps, ok, vals, names

    def __len__(self):
        return len(self.stamps)

    @classmethod
    def from_messages(cls, messages, field, n=None, checked=None):
        """Rows of [(stamp [ns], JointState or None)] (``read_bag``'s items); ``n`` the
        channels (by default the first message's), ``checked`` the rule's (field,
        bound) pairs (by default ``field`` finite and of length n)."""
        f = FIELDS.index(field)
        checked = ((f, math.inf),) if checked is None else checked
        used = {c for c, _ in checked}
        if n is None:
            n = next((len(getattr(m, field)) for _, m in messages if m is not None), 0)
        m_ = len(messages)
        stamps = np.empty(m_, dtype=np.int64)
        ok = np.zeros(m_, dtype=bool)
        vals = np.zeros((m_, n))
        names = [()] * m_
        for j, (stamp, m) in enumerate(messages):
            stamps[j] = stamp
            if m is None:
                continue
            # as lists: the rule's sums and extremes of a few values cost less than numpy's
            arrays = [_floats(getattr(m, FIELDS[g])) if g in used else () for g in range(3)]
            v = getattr(m, field)
            if refusal(max(stamp, 0), arrays, n, checked) is None and len(v) == n:
                ok[j] = True
                vals[j] = v
                names[j] = m.name
        return cls(stamps, ok, vals, names)

    @classmethod
    def from_block(cls, stamps, fields, names, field, n, checked=None):
        """Rows of messages of one layout decoded at once (``cdr.JointStateBatch``):
        ``fields`` their (position, velocity, effort) arrays (m, count)."""
        f = FIELDS.index(field)
        checked = ((f, math.inf),) if checked is None else checked
        m = len(stamps)
        ok = ~refused(fields, n, checked) if fields[f].shape[1] == n else np.zeros(m, bool)
        vals = fields[f] if fields[f].shape[1] == n else np.zeros((m, n))
        if not ok.all():
            vals = np.where(ok[:, None], vals, 0.0)
        return cls(np.asarray(stamps, dtype=np.int64), ok, vals, [names] * m)

    @classmethod
    def concat(cls, parts, n):
        if not parts:
            return cls(np.zeros(0, np.int64), np.zeros(0, bool), np.zeros((0, n)), [])
        if len(parts) == 1:
            return parts[0]
        return cls(np.concatenate([p.stamps for p in parts]),
                   np.concatenate([p.ok for p in parts]),
                   np.concatenate([p.vals for p in parts]),
                   [x for p in parts for x in p.names])


def judge(rows, dt, horizon=None, own=False):
    """(t [s], names, values (steps, channels), integrity) of a stepped topic's ``rows``
    on the step grid, from the stream of the stack's own publisher.

    A stack's publisher sends one message per step, in step order, so its messages
    arrive each one step after the one before (reliable, in-order DDS). A message is
    taken as the stack's when it continues that sequence: its stamp is one step after
    the last one taken, or the next valid message on the topic is one step after it
    (a new start, or the stream again after a lost message). Everything else is
    counted as what it is and not used: ``invalid`` (undecodable, or refused as a node
    refuses it: ``validity.refusal``), ``off_grid`` (a negative stamp or one between two
    steps), ``future`` (beyond ``horizon``, the run's last step [s]),
    ``out_of_sequence`` (a lone stamp in the past or ahead: a forgery, a stale
    publisher) and ``duplicates`` (a step taken already; ``conflicting`` of them with
    other values). ``missing_steps`` counts the steps between the first and the last
    taken that no message of the stream covers: only those are lost.

    With ``own`` (the messages are the stack's, as the recorder marked them) nothing is
    guessed from the sequence: a step the stack sent again (an answer to a repeat) is a
    duplicate wherever it arrived, and ``out_of_sequence`` stays 0.
    """
    dt_ns = int(round(dt * 1e9))
    end_ns = None if horizon is None else int(round(horizon / dt)) * dt_ns
    counts = dict.fromkeys(COUNTS, 0)
    st, ok = rows.stamps, rows.ok
    counts['invalid'] = int(np.count_nonzero(~ok))
    grid = ok & (st >= 0) & (st % dt_ns == 0)
    counts['off_grid'] = int(np.count_nonzero(ok & ~grid))
    valid = grid if end_ns is None else grid & (st <= end_ns)
    counts['future'] = int(np.count_nonzero(grid & ~valid))
    idx = np.flatnonzero(valid)
    taken = idx if own else idx[_in_sequence(st[idx], dt_ns)]
    counts['out_of_sequence'] = len(idx) - len(taken)
    # the first message of each step is its value; a later one is a duplicate
    u, first, inv = np.unique(st[taken], return_index=True, return_inverse=True)
    counts['duplicates'] = len(taken) - len(u)
    if counts['duplicates']:
        again = np.flatnonzero(first[inv] != np.arange(len(taken)))
        a, b = rows.vals[taken[again]], rows.vals[taken[first[inv[again]]]]
        counts['conflicting'] = int(np.count_nonzero((a != b).any(axis=1)))   # NaN too
    gaps = int((u[-1] - u[0]) // dt_ns + 1 - len(u)) if len(u) else 0
    t = u.astype(float) * 1e-9
    vals = rows.vals[taken[first]]
    names = list(rows.names[taken[0]]) if len(taken) else []
    return t, names, vals, dict(counts, messages=len(rows), steps=len(u), missing_steps=gaps)


def _in_sequence(vs, dt_ns):
    """Which of the valid stamps ``vs`` (arrival order) continue the stream's sequence
    (``judge``): one step after the last taken, or followed by the one a step on."""
    if len(vs) < 2 or bool(np.all(np.diff(vs) == dt_ns)):
        return np.ones(len(vs), dtype=bool)         # the whole stream in step order
    vs = vs.tolist()
    out = np.zeros(len(vs), dtype=bool)
    last = None
    for j, stamp in enumerate(vs):
        follows = last is not None and stamp == last + dt_ns
        followed = j + 1 < len(vs) and vs[j + 1] == stamp + dt_ns
        if follows or followed:
            out[j] = True
            last = stamp
    return out


def step_series(messages, field, dt, n=None, horizon=None, checked=None, own=False):
    """``judge`` of [(stamp [ns], JointState or None)]'s ``field`` (``Rows.from_messages``:
    ``n`` channels, ``checked`` the rule's (field, bound) pairs)."""
    return judge(Rows.from_messages(messages, field, n, checked), dt, horizon, own)
