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

from amb_ros.cdr import JointStateDecoder
from amb_ros.stack.recording import inbox_checks
from amb_ros.validity import EFFORT, FIELDS, HISTORY, POSITION, VELOCITY, refusal  # noqa: F401


class Inbox:
    """One subscribed contract topic: ``names`` in contract order and ``checked``, the
    (field, bound) pairs that must hold (``amb_ros.validity.checks`` of its topic:
    one finite value per name, each at most its bound in magnitude)."""

    def __init__(self, topic, decoder, checked, dt_ns=None):
        self.topic = topic
        self.decode = decoder.decode
        self.n = len(decoder.names)
        self.checks = tuple(checked)
        self.dt_ns = dt_ns
        self.invalid = 0
        self.reasons = {}
        self.last_reason = None
        self.seen = {}                    # stamp -> payload of the last HISTORY steps taken
        self.order = deque()
        self.conflict = None

    @classmethod
    def of(cls, key, topic, names, p, dt_ns):
        """The inbox of the stepped topic ``key`` (resolved as ``topic``) with its
        channel ``names``, judged as every reader of it judges (``validity``)."""
        return cls(topic, JointStateDecoder(names), inbox_checks(key, p), dt_ns)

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
        why = refusal(msg[0], msg[1:], self.n, self.checks, self.dt_ns)
        return msg if why is None else self.refuse(why)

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
