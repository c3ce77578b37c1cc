"""Validation of every message a node takes from the network: one mechanism for all
nodes (DESIGN.md section 3: "every message is validated on receipt").

``Inbox.take(raw)`` returns the decoded (stamp_ns, position, velocity, effort), in
the contract's channel order (mapped by name), or None for a message that is
malformed, has other names, arrays of the wrong length, a NaN/inf or an absurd
value, or a stamp off the step grid; it never raises. Each refusal is counted per
reason and the last one kept, for ``/diagnostics`` and for the fault that a stream
of them ends in. ``StepGate`` says what a stamp means in lockstep: the next step,
a repeat (the plant re-published), a restart (time back to 0), or stale / future
(counted and ignored). A message for any of the last ``HISTORY`` steps taken that
differs from the one taken is a conflict, whichever of the two arrived first.
"""
import struct
from collections import deque

FIELDS = ('position', 'velocity', 'effort')
HISTORY = 8                  # steps an inbox remembers to tell a repeat from a conflict
POSITION, VELOCITY, EFFORT = 0, 1, 2


class Inbox:
    """One subscribed contract topic: ``names`` in contract order, the ``fields`` that
    must hold one finite value per name, each at most its bound in magnitude
    (``bounds``: one number per field, in the field's unit)."""

    def __init__(self, topic, decoder, fields, bounds, dt_ns=None):
        self.topic = topic
        self.decode = decoder.decode
        self.n = len(decoder.names)
        self.fields = tuple(fields)
        bounds = tuple(bounds) if isinstance(bounds, (tuple, list)) else (bounds,)
        if len(bounds) != len(self.fields):
            raise ValueError('one bound per field: %d fields, %d bounds' % (
                len(self.fields), len(bounds)))
        self.checks = tuple(zip(self.fields, bounds))
        self.dt_ns = dt_ns
        self.invalid = 0
        self.reasons = {}
        self.last_reason = None
        self.seen = {}                    # stamp -> payload of the last HISTORY steps taken
        self.order = deque()
        self.conflict = None

    def refuse(self, reason):
        """Count a refused message (also used by the node for stamp refusals)."""
        self.invalid += 1
        key = reason.split(':', 1)[0]
        self.reasons[key] = self.reasons.get(key, 0) + 1
        self.last_reason = reason
        return None

    def take(self, raw):
        try:
            msg = self.decode(raw)
        except (ValueError, struct.error, UnicodeDecodeError, IndexError, TypeError) as e:
            return self.refuse('malformed: %s' % (str(e)[:80] or type(e).__name__))
        ns = msg[0]
        if ns < 0 or (self.dt_ns and ns % self.dt_ns):
            return self.refuse('stamp off the step grid: %d ns' % ns)
        for f, bound in self.checks:
            arr = msg[1 + f]
            if len(arr) != self.n:
                return self.refuse('%s length: %d values for %d names' % (
                    FIELDS[f], len(arr), self.n))
            s = sum(arr)
            if s - s != 0.0:                     # NaN, inf, or an overflow to inf
                j = next((j for j, x in enumerate(arr) if x - x != 0.0), 0)
                return self.refuse('not finite: %s[%d] = %r' % (FIELDS[f], j, arr[j]))
            if max(arr) > bound or -min(arr) > bound:
                j = max(range(len(arr)), key=lambda i: abs(arr[i]))
                return self.refuse('out of range: |%s[%d]| = %g > %g' % (
                    FIELDS[f], j, abs(arr[j]), bound))
        return msg

    def agree(self, msg):
        """Remember what was taken for this stamp; False (and ``conflict`` set) when a
        different message for the same step was taken before: two publishers disagree,
        and which is real cannot be told, so the node faults instead of being steered."""
        ns = msg[0]
        payload = msg[1:]
        old = self.seen.get(ns)
        if old is None:
            self.seen[ns] = payload
            self.order.append(ns)
            if len(self.order) > HISTORY:
                self.seen.pop(self.order.popleft(), None)
            return True
        if old == payload:
            return True
        if self.conflict is None:
            self.conflict = ('conflicting messages on %s for t = %.6f s: two publishers send '
                             'different values for one step (a foreign publisher?)' % (
                                 self.topic, ns * 1e-9))
        return False

    def admit(self, raw, gate=None):
        """(kind, msg) of a lockstep stream: the message taken, its ``StepGate`` kind
        (with ``gate``, for the stream that paces the node: stale and future stamps
        refused, a restart forgetting the old steps; without, a paired stream such as
        the currents: NEXT, stamp 0 starting again); (CONFLICT, msg) when two different
        messages came for one step (``conflict`` names it); (None, None) when refused."""
        msg = self.take(raw)
        if msg is None:
            return None, None
        if gate is None:
            if msg[0] == 0:
                self.forget()               # step 0 again: a restarted plant
            return (NEXT if self.agree(msg) else CONFLICT), msg
        kind = gate.classify(msg[0])
        if kind == STALE and msg[0] in self.seen and not self.agree(msg):
            # a late message for a step already taken, unlike what was taken: which of
            # the two came first depends only on the network, so the order must not
            # decide whether the forgery is seen (the real one may be the late one)
            return CONFLICT, msg
        if kind in (STALE, FUTURE):
            self.refuse(StepGate.reason(kind, msg[0], gate.last))
            return None, None
        if kind == RESTART:
            self.forget()
        if not self.agree(msg):
            return CONFLICT, msg
        return kind, msg

    def forget(self):
        """A restart: the stamps start again."""
        self.seen.clear()
        self.order.clear()

    def summary(self):
        """'12 invalid (not finite 10, malformed 2); last: ...' or '' if none."""
        if not self.invalid:
            return ''
        parts = ', '.join('%s %d' % kv for kv in sorted(self.reasons.items()))
        return '%d invalid (%s); last: %s' % (self.invalid, parts, self.last_reason)


NEXT, REPEAT, RESTART, FIRST, STALE, FUTURE, CONFLICT = range(7)


class StepGate:
    """Lockstep stamps as a receiver sees them: after step k only k+1 is new."""

    def __init__(self, dt_ns):
        self.dt_ns = dt_ns
        self.last = None

    def classify(self, ns):
        last = self.last
        if last is None:
            return FIRST
        if ns == last + self.dt_ns:
            return NEXT
        if ns == last:
            return REPEAT
        if ns == 0:
            return RESTART
        return STALE if ns < last else FUTURE

    @staticmethod
    def reason(kind, ns, last):
        return '%s stamp: %.6f s after step %.6f s' % (
            'stale' if kind == STALE else 'future', ns * 1e-9, last * 1e-9)
