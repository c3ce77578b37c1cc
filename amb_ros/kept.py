"""What a run's bag writer was handed, kept in memory as the summary judges it: the
run's summary then needs the bag only to check that it holds all of it (its index's
message counts, ``bag.indexed_counts``), not to decode it again (no ROS).

The stepped topics' messages are decoded as they come, the stack's own in blocks
(``cdr.JointStateBatch``: numpy, one layout per topic), anything else one at a time
as ``bag.read_bag`` decodes it (``bag.decoded``); the trips and diagnostics are kept
as bytes and decoded when asked. What ``read_bag`` would hand the summary, ``rows``
and ``messages`` hand it here: the same messages, so the same series and figures
(``test/test_kept.py`` compares the two summaries).

What is kept is bounded (``LIMIT_BYTES``: 376 bytes a step of the default run's judged
topics, about 2 minutes of simulated time at 10 kHz): a longer run drops it and says
why (``error``), and its summary reads the bag back. Only the topics the summary
judges (``interfaces.JUDGED``) are kept decoded; every topic is counted.

The recorder's marks (``own``: True, False or None per message, ``nodes.tap``) split
a marked topic's own stream from its foreign messages as ``read_bag`` splits them by
the marks beside the bag (``provenance``); a topic with a message that could not be
told (None) is judged whole, by sequence, as ``read_bag`` does.
"""
from collections import Counter

from amb_ros.bag import decoded, relative, typestore
from amb_ros.cdr import JointStateBatch
from amb_ros.interfaces import DIAGNOSTIC_ARRAY, JUDGED, JOINT_STATE
from amb_ros.series import Rows

LIMIT_BYTES = 512 << 20        # what a Kept holds at most (the judged topics' values)
KEPT = {t.name for t in JUDGED}


class Kept:
    """The messages handed to a bag writer of ``topics`` ({resolved topic: type}),
    ``marked`` the resolved topics whose messages come with the recorder's marks.
    ``count`` {relative topic: messages}; ``error``: a reason not to trust what is kept
    (then the summary reads the bag)."""

    def __init__(self, topics, marked=(), limit=None):
        self.types = {relative(t): ty for t, ty in topics.items()}
        self.marked = {relative(t) for t in marked}
        self.unmarked = set()
        self.count = Counter()
        # JointState topics: [('b', stamps, fields, names) | ('m', items, owns)]
        self.segments = {}
        self.raws = {}            # DiagnosticArray topics: their bytes
        self.layouts = {}         # JointState topic -> its layout (JointStateBatch)
        self.error = None
        self.limit = LIMIT_BYTES if limit is None else limit
        self.bytes = 0

    def _layout(self, t, raw):
        lay = self.layouts.get(t)
        if lay is None:
            try:
                lay = self.layouts[t] = JointStateBatch.of(bytes(raw))
            except Exception:  # noqa: BLE001 - a malformed first message: taken one at a time
                return None
        return lay

    def add(self, topic, raws, times=None, own=None):
        """A batch of one topic's messages as the writer was handed them (arrival order);
        ``own`` the recorder's marks of a marked topic."""
        t = relative(topic)
        self.count[t] += len(raws)
        ty = self.types.get(t)
        if ty == DIAGNOSTIC_ARRAY:
            self.raws.setdefault(t, []).extend(bytes(r) for r in raws)
            return
        if ty != JOINT_STATE or t not in KEPT or not len(raws) or self._full():
            return
        segs = self.segments.setdefault(t, [])
        if own is not None and None in own:
            self.unmarked.add(t)
        if own is None or all(o is True for o in own):
            self._own(t, segs, raws)
            return
        j, n = 0, len(raws)
        while j < n:                 # runs of the stack's own (blocks) and of the others
            k = j
            mine = own[j] is True
            while k < n and (own[k] is True) == mine:
                k += 1
            if mine:
                self._own(t, segs, raws[j:k])
            else:
                self._each(t, segs, raws[j:k], own[j:k])
            j = k

    def add_block(self, topic, payloads, times=None):
        """``add`` of messages in rows, uint8 (m, size) (``BagWriter.write_block``)."""
        t = relative(topic)
        m = len(payloads)
        self.count[t] += m
        if self.types.get(t) != JOINT_STATE or t not in KEPT or not m or self._full():
            return
        lay = self._layout(t, payloads[0].tobytes())
        got = lay.decode_array(payloads) if lay is not None else None
        segs = self.segments.setdefault(t, [])
        if got is None:
            self._each(t, segs, [r.tobytes() for r in payloads], None)
        else:
            self._block(segs, got, lay.names)

    def add_arrays(self, topic, stamps, fields, names):
        """``add_block`` of a JointState topic's messages given by their values
        (``stamps`` int ns (m,), ``fields`` (position, velocity, effort) float (m, count)
        or None, ``names`` the joints): what encoding them and decoding them again gives
        (CDR's doubles are the values), without either (``MemoryBag``)."""
        import numpy as np
        t = relative(topic)
        m = len(stamps)
        self.count[t] += m
        if self.types.get(t) != JOINT_STATE or t not in KEPT or not m or self._full():
            return
        self._block(self.segments.setdefault(t, []), (
            np.array(stamps, dtype=np.int64), [np.zeros((m, 0)) if f is None else
                                               np.array(f, dtype=float) for f in fields]),
            list(names))

    def _own(self, t, segs, raws):
        lay = self._layout(t, raws[0])
        got = lay.decode([bytes(r) for r in raws]) if lay is not None else None
        if got is None:
            self._each(t, segs, raws, None)
        else:
            self._block(segs, got, lay.names)

    def _block(self, segs, got, names):
        segs.append(('b', got[0], got[1], names))
        self.bytes += got[0].nbytes + sum(f.nbytes for f in got[1])

    def _each(self, t, segs, raws, own):
        ts = typestore()
        items = [decoded(bytes(r), self.types[t], ts) for r in raws]
        segs.append(('m', items, list(own) if own is not None else [None] * len(items)))
        self.bytes += sum(len(r) for r in raws) * 4       # message objects, roughly

    def _full(self):
        """Beyond the limit, what is kept is dropped: the summary reads the bag back."""
        if self.error is None and self.bytes > self.limit:
            self.error = 'the run\'s messages exceed %d MB in memory' % (self.limit >> 20)
            self.segments.clear()
        return self.error is not None and self.bytes > self.limit

    def is_marked(self, topic):
        """Whether ``topic``'s own stream is told from foreign messages (``read_bag``'s
        ``Foreign.marked``)."""
        return topic in self.marked and topic not in self.unmarked

    def rows(self, topic, field, n, checked):
        """(the stream's ``series.Rows``, foreign [(stamp, message or None, the stack's
        last stamp before it or None)]) of the relative ``topic``, as ``read_bag`` and
        ``Rows.from_messages`` would give them."""
        marked = self.is_marked(topic)
        parts, aside, last = [], [], None
        for seg in self.segments.get(topic, []):
            if seg[0] == 'b':
                _, stamps, fields, names = seg
                parts.append(Rows.from_block(stamps, fields, names, field, n, checked))
                last = int(stamps[-1])
                continue
            _, items, owns = seg
            keep = []
            for item, o in zip(items, owns):
                if marked and o is False:
                    aside.append(item + (last,))
                    continue
                if marked and item[1] is not None:
                    last = item[0]
                keep.append(item)
            if keep:
                parts.append(Rows.from_messages(keep, field, n, checked))
        return Rows.concat(parts, n), aside

    def messages(self, topic):
        """[(stamp [ns], message or None)] of a kept DiagnosticArray topic."""
        ts = typestore()
        return [decoded(r, self.types[topic], ts) for r in self.raws.get(topic, [])]

    def counts(self):
        """{relative topic: messages} handed over, as the bag's index must count them."""
        return {t: c for t, c in self.count.items() if c}


class MemoryBag:
    """A bag writer that writes nothing: what it is handed goes to its ``kept`` alone (a
    study's case without a bag: the summary and the row are the same as with one)."""

    def __init__(self, topics):
        self.kept = Kept(topics)
        self.count = {t: 0 for t in topics}
        self.error = None
        self.path = None

    def write(self, topic, raw):
        self.write_batch(topic, [raw], None)

    def write_batch(self, topic, raws, times, own=None):
        self.count[topic] += len(raws)
        self.kept.add(topic, raws, times, own)

    def write_block(self, topic, payloads, times):
        self.count[topic] += len(payloads)
        self.kept.add_block(topic, payloads, times)

    def write_values(self, topic, codec, stamps, fields, times):
        """``BagWriter.write_values``: the values kept as they are (``Kept.add_arrays``),
        never encoded."""
        self.count[topic] += len(stamps)
        self.kept.add_arrays(topic, stamps, fields, codec.names)

    def close(self):
        pass
