"""Which messages of a bag were the stack's own: the recorder's marks, kept beside the
bag, and the judgement of the foreign ones (no ROS; numpy and the standard library).

A bag holds every message received on its topics, as received, foreign ones included
(a faithful record). The recorder knows which were the stack's: in one process, by
the bytes the stack's own publishers sent (``nodes.bus``); through DDS, by each
message's publisher GID against the graph's publishers of the topic's owner node
(``nodes.tap``). It writes, beside the bag (``SOURCES`` in the bag's folder, one JSON
line each, flushed per batch so that a killed recorder leaves what it had), the log
time (its reception [ns], as the bag holds it) and the CRC-32 of each message that was
not the stack's own: a reader finds it by those, whatever order it reads the bag in.
``read_bag`` puts those aside, so that the step series is the stack's stream alone
and a foreign message can neither fill nor hide a step. A topic that could not be
told (no GID from the rmw) is listed as not marked, and a bag without the file (one
recorded by ``ros2 bag record``) is judged by sequence as before (``bag.step_series``).

``foreign_kinds`` says what each foreign message was, as a node would have judged it
(``validity``): malformed, wrong shape, not finite, out of range, off grid, a copy of
the stack's message for its step, stale (older than the stack's step when it came),
conflicting (another value for a step a receiver remembers), future (ahead of the
next step): as a receiver that had taken the stack's last step before it would judge it.
"""
import json
import zlib
from collections import Counter

import numpy as np

from amb_ros.validity import FIELDS, HISTORY, kind, refusal

SOURCES = 'amb_ros_sources.jsonl'
FORMAT = 'amb_ros.sources/3'


class SourceLog:
    """The recorder's marks of the bag in ``folder`` for the resolved ``topics``;
    ``batch(topic, raws, times, own)`` after each write of a marked topic (``times``:
the log times written). A write error is
    kept (``error``), never raised: the bag is what matters."""

    def __init__(self, folder, topics):
        self.error = None
        self.foreign = Counter()            # topic -> foreign messages marked
        self.unmarked = set()
        try:
            self.f = open(folder / SOURCES, 'w')
            self._line({'format': FORMAT, 'marked': sorted(topics)})
        except OSError as e:
            self.f = None
            self.error = str(e)

    def _line(self, obj):
        self.f.write(json.dumps(obj, separators=(',', ':')) + '\n')

    def batch(self, topic, raws, times, own):
        if self.f is None:
            return
        try:
            if topic not in self.unmarked and None in own:
                self.unmarked.add(topic)
                self._line({'unmarked': topic})
            n = 0
            for j, o in enumerate(own):
                if o is False:
                    self._line([topic, times[j], zlib.crc32(raws[j])])
                    n += 1
            if n or topic in self.unmarked:
                self.f.flush()
            if n:
                self.foreign[topic] += n
        except OSError as e:
            self.error = str(e)
            self.close()

    def close(self):
        if self.f is not None:
            try:
                self.f.close()
            except OSError:
                pass
            self.f = None


def read_sources(folder):
    """{resolved topic: Counter of (log time, CRC-32) of its foreign messages} for the
    marked topics, or None when the bag has no marks (a line cut by a kill is ignored)."""
    try:
        with open(folder / SOURCES) as f:
            lines = f.read().splitlines()
    except OSError:
        return None
    try:
        head = json.loads(lines[0])
    except (ValueError, IndexError):
        return None
    if not isinstance(head, dict) or head.get('format') != FORMAT:
        return None
    marks = {t: Counter() for t in head.get('marked', [])}
    for line in lines[1:]:
        try:
            item = json.loads(line)
        except ValueError:
            continue                        # the last line of a killed recorder
        if isinstance(item, dict):
            marks.pop(item.get('unmarked'), None)
        elif isinstance(item, list) and len(item) == 3 and item[0] in marks:
            marks[item[0]][(item[1], item[2])] += 1
    return marks


def foreign_kinds(foreign, field, names, checked, dt, own):
    """Counter of what each foreign message was. ``foreign``: [(stamp, message or None,
    the stamp of the stack's last message before it [ns] or None)] as ``read_bag`` puts
    them aside; ``own``: {stamp: values} of the stack's stream; ``checked``: the topic's
    (field, bound) pairs (``validity.checks``)."""
    dt_ns = int(round(dt * 1e9))
    out = Counter()
    want = sorted(names)
    for stamp, m, last in foreign:
        if m is None:
            out['malformed'] += 1
            continue
        if sorted(m.name) != want:
            out['wrong shape'] += 1
            continue
        arrays = tuple(np.asarray(getattr(m, f), dtype=float) for f in FIELDS)
        why = refusal(stamp, arrays, len(names), checked, dt_ns)
        if why is not None:
            out[kind(why)] += 1
            continue
        mine = own.get(stamp)
        if mine is not None:
            order = [list(m.name).index(n) for n in names]
            same = np.array_equal(np.asarray(getattr(m, field), dtype=float)[order], mine)
        # as a receiver that had taken the stack's step ``last`` would see it
        if mine is not None and same:
            out['copy'] += 1                 # the stack's message for that step, again
        elif last is not None and stamp > last + dt_ns:
            out['future'] += 1               # ahead of the next step
        elif last is not None and stamp < last - HISTORY * dt_ns:
            out['stale'] += 1                # older than a receiver remembers
        elif mine is not None:
            out['conflicting'] += 1          # another value for a step a receiver has
        else:
            out['stale' if last is not None and stamp < last else 'future'] += 1
    return out
