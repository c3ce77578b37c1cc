"""rosbag2 (MCAP) bags written and read with the ``rosbags`` library (no ROS needed).

The recorder hands over the CDR bytes exactly as DDS delivered them (rclpy
subscriptions with ``raw=True``), so nothing is re-serialized (rclpy's
``serialize_message`` mis-sizes empty float64[] fields). Every message received is
written, in arrival order, with its receive time as the log time (as rosbag2 does);
the sim-time stamps inside are checked when the bag is read (``step_series``:
duplicates, gaps and invalid messages are counted, not silently fixed).

A full disk or a write error never leaves an unreadable bag: a space reserve is
kept beside the MCAP file and freed on close, a chunk that fails to reach the disk
is cut off the file and kept in memory, and ``close()`` writes it, the summary and
``metadata.yaml`` into the freed space. The writer then reports the error
(``BagWriter.error``) and drops, counting, whatever arrives later.
"""
import functools
import os
import struct
import time
import zlib
from collections import Counter, defaultdict
from io import BytesIO
from pathlib import Path

import numpy as np
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from amb_ros.interfaces import TOPICS
from amb_ros.series import step_series  # noqa: F401 - the judgement of what is read

# the contract's topics, relative (amb_ros.interfaces); a bag names them resolved
TYPES = {t.name: t.type for t in TOPICS}
_ZERO = QosTime(0, 0)
QOS = Qos(QosHistory.KEEP_LAST, 1000, QosReliability.RELIABLE, QosDurability.VOLATILE, _ZERO,
          _ZERO, QosLiveliness.AUTOMATIC, _ZERO, False)
_STAMP = struct.Struct('<iI')
_RECORD = struct.Struct('<BQHIQQ')        # MCAP Message: opcode, length, channel, seq, times
_CHUNK_BYTES = 1 << 20     # rosbags' McapWriter cuts a chunk beyond this
RESERVE_BYTES = 4 << 20        # > one MCAP chunk (1 MiB) + the summary + metadata.yaml


@functools.lru_cache(maxsize=1)
def typestore():
    """The Jazzy message types (built once: 3.5 ms a call; nothing registers into it)."""
    return get_typestore(Stores.ROS2_JAZZY)


def stamp_of(raw):
    """Sim-time stamp [ns] of a CDR message that starts with a Time (4-byte header)."""
    sec, nsec = _STAMP.unpack_from(raw, 4)
    return sec * 1_000_000_000 + nsec


def relative(topic):
    """A resolved name, /rig2/amb/rotor/state, as the contract's relative one."""
    for t in TYPES:
        if topic == '/' + t or topic.endswith('/' + t):
            return t
    return topic


class _Parts:
    """A chunk's records kept as a list of byte strings until the chunk closes (one join
    then), where rosbags keeps a BytesIO: that copies itself whole each time it grows,
    about 20 times per 1 MiB chunk (most of the recorder's cost per message)."""

    def __init__(self):
        self.parts = []
        self.n = 0

    def write(self, b):
        if type(b) is not bytes:            # rosbags hands memoryviews of its records
            b = bytes(b)
        self.parts.append(b)
        self.n += len(b)
        return len(b)

    def tell(self):
        return self.n

    def getvalue(self):
        v = b''.join(self.parts)
        self.parts = [v]
        return v


class _At(_Parts):
    """A chunk's records assembled in memory, whose tell() is the file offset they will
    land at."""

    def __init__(self, base):
        super().__init__()
        self.base = base

    def tell(self):
        return self.base + self.n


BLOCK_MIN = 16               # write_batch packs this many messages of one length with numpy


def _index(msgs):
    """A channel's message index, (log time, offset) rows as uint64 (n, 2), from what the
    writers appended: (time, offset) tuples, or write_block's (m, 2) arrays."""
    parts, run = [], []
    for x in msgs:
        if isinstance(x, np.ndarray):
            if run:
                parts.append(np.array(run, dtype='<u8'))
                run = []
            parts.append(x)
        else:
            run.append(x)
    if run:
        parts.append(np.array(run, dtype='<u8'))
    return np.concatenate(parts).astype('<u8') if parts else np.zeros((0, 2), '<u8')


def _close_chunk(st):
    """rosbags' ``McapStorageWriter.close_chunk``, byte for byte (test_bag.py), with each
    channel's message index packed at once instead of two calls per message (those
    were most of the core engine's recording time)."""
    from rosbags.rosbag2.storage_mcap import PendingChunk
    ch = st.chunk
    size = ch.bio.tell()
    compressed = st.compressor(ch.bio.getvalue())
    comp = st.compression.encode()
    head = struct.pack('<QQQII', ch.message_start_time, ch.message_end_time, size, 0,
                       len(comp)) + comp + struct.pack('<Q', len(compressed))
    chunk_start = st.bio.tell()
    # the record in pieces, not joined (the chunk is 1 MiB: each copy of it counts)
    st.bio.write(b'\x06' + struct.pack('<Q', len(head) + len(compressed)) + head)
    st.bio.write(compressed)
    chunk_end = st.bio.tell()
    offsets = []
    for cid, msgs in ch.msgs.items():
        offsets.append((cid, st.bio.tell()))
        index = _index(msgs)
        body = struct.pack('<HI', cid, len(index) * 16) + index.tobytes()
        st.bio.write(b'\x07' + struct.pack('<Q', len(body)) + body)
    out = BytesIO()
    out.write(struct.pack('<QQQQI', ch.message_start_time, ch.message_end_time, chunk_start,
                          chunk_end - chunk_start, len(offsets) * 10))
    for cid, offset in offsets:
        out.write(struct.pack('<HQ', cid, offset))
    out.write(struct.pack('<QI', st.bio.tell() - chunk_end, len(comp)) + comp
              + struct.pack('<QQ', len(compressed), size))
    st.chunks.append(out)
    st.chunk = PendingChunk(2**63 - 1, 0, _Parts(), defaultdict(list))


class BagWriter:
    """An MCAP bag of ``topics`` ({resolved name: type}); ``write(topic, raw)``;
    ``close()`` always safe; ``error`` names a write failure (then ``dropped``
    counts what came after)."""

    def __init__(self, path, topics):
        self.path = Path(path)
        unknown = [t for t in topics if relative(t) not in TYPES]
        if unknown:
            raise ValueError('topics %s are not in the contract: %s' % (unknown, sorted(TYPES)))
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.writer.storage.chunk.bio = _Parts()     # empty yet: the records come next
        self.reserve = self.path / '.space-reserve'
        with open(self.reserve, 'wb') as f:
            try:
                os.posix_fallocate(f.fileno(), 0, RESERVE_BYTES)
            except OSError:
                f.write(b'\0' * RESERVE_BYTES)
        self._guard(self.writer.storage)
        ts = typestore()
        self.conn = {t: self.writer.add_connection(t, topics[t], typestore=ts,
                                                   offered_qos_profiles=[QOS]) for t in topics}
        self.count = {t: 0 for t in topics}
        self.closed = False
        self.error = None
        self.dropped = 0
        self.kept = None                   # a kept.Kept handed every message written

    def _guard(self, st):
        """Chunks reach the file whole or not at all (see the module docstring)."""
        st.bio.flush()
        raw = open(st.path, 'r+b', buffering=0)
        raw.seek(0, 2)
        st.bio.close()
        st.bio = raw
        orig = functools.partial(_close_chunk, st)

        def close_chunk():
            start = raw.seek(0, 1)
            pending = st.chunk
            st.bio = buf = _At(start)
            try:
                orig()
            finally:
                st.bio = raw
            mv = memoryview(buf.getvalue())
            try:
                while mv:
                    n = raw.write(mv)
                    if not n:
                        raise OSError(28, 'No space left on device')
                    mv = mv[n:]
            except OSError:
                st.chunks.pop()            # not in the file: keep it for close()
                st.chunk = pending
                os.ftruncate(raw.fileno(), start)
                raw.seek(start)
                raise
        st.close_chunk = close_chunk

    def write(self, topic, raw):
        if self.closed:
            return
        if self.error is not None:
            self.dropped += 1
            return
        raw = bytes(raw)
        t = time.time_ns()
        if self.kept is not None:
            self.kept.add(topic, [raw])
        try:
            self.writer.write(self.conn[topic], t, raw)
        except OSError as e:
            # the message is in the chunk kept in memory: count it as written
            w = self.writer
            w.counts[self.conn[topic].id] += 1
            w.min_timestamp, w.max_timestamp = min(t, w.min_timestamp), max(t, w.max_timestamp)
            self.count[topic] += 1
            self.error = 'writing the bag %s failed after %d messages: %s' % (
                self.path, sum(self.count.values()), e.strerror or e)
            return
        self.count[topic] += 1

    def _appended(self, topic, cid, chunk, lo, hi, n):
        """The counts and time bounds of n messages of ``topic`` appended to ``chunk``
        with log times in [lo, hi], as rosbags' writer keeps them."""
        w = self.writer
        st = w.storage
        chunk.message_start_time = min(lo, chunk.message_start_time)
        chunk.message_end_time = max(hi, chunk.message_end_time)
        st.message_start_time = min(lo, st.message_start_time)
        st.message_end_time = max(hi, st.message_end_time)
        st.channel_stats[cid] += n
        w.counts[cid] += n
        w.min_timestamp, w.max_timestamp = min(lo, w.min_timestamp), max(hi, w.max_timestamp)
        self.count[topic] += n

    def _cut(self, left):
        """Close the full chunk; False (the error named, ``left`` messages dropped) when it
        cannot reach the disk (it stays in memory, written by close())."""
        try:
            self.writer.storage.close_chunk()
        except OSError as e:
            self.error = 'writing the bag %s failed after %d messages: %s' % (
                self.path, sum(self.count.values()), e.strerror or e)
            self.dropped += left
            return False
        return True

    def write_batch(self, topic, raws, times, own=None):
        """``write`` for many messages of one topic at once (the recorder's tap): the same
        bytes as one ``write`` per message (rosbags' McapWriter record layout, chunk cut
        after 1 MiB), with ``times`` [ns] the log times (the DDS reception times),
        packed in one join instead of a dozen calls per message (test_bag.py compares
        the files byte for byte). ``own``: the recorder's marks, for ``kept``."""
        if self.closed:
            return
        if self.error is not None:
            self.dropped += len(raws)
            return
        if self.kept is not None:
            self.kept.add(topic, raws, times, own)
        n = len(raws)
        if n >= BLOCK_MIN:
            size = len(raws[0])
            if len(set(map(len, raws))) == 1:         # one layout (a stepped topic): numpy
                return self._block(topic, np.frombuffer(b''.join(raws), np.uint8)
                                   .reshape(n, size), times)
        self._write_each(topic, raws, times)

    def _write_each(self, topic, raws, times):
        """``write_batch``'s records packed one by one (messages of any lengths)."""
        w = self.writer
        st, cid = w.storage, self.conn[topic].id
        i, n = 0, len(raws)
        while i < n:
            chunk = st.chunk
            offsets = chunk.msgs[cid]
            pos = chunk.bio.tell()
            parts = []
            j = i
            while j < n:
                raw, t = raws[j], times[j]
                offsets.append((t, pos))
                size = 22 + len(raw)
                parts.append(_RECORD.pack(0x05, size, cid, 0, t, t))
                parts.append(raw)
                pos += 9 + size
                j += 1
                if pos > _CHUNK_BYTES:
                    break
            chunk.bio.write(b''.join(parts))
            lo, hi = min(times[i:j]), max(times[i:j])
            self._appended(topic, cid, chunk, lo, hi, j - i)
            i = j
            if pos > _CHUNK_BYTES and not self._cut(n - i):
                return

    def write_values(self, topic, codec, stamps, fields, times):
        """JointState messages given by their values, ``codec`` (``cdr.JointStateCodec``)
        encoding them: ``write_block`` of ``codec.encode_block(stamps, *fields)``
        (``kept.MemoryBag`` keeps the values without the bytes)."""
        self.write_block(topic, codec.encode_block(stamps, *fields), times)

    def write_block(self, topic, payloads, times):
        """``write_batch`` of messages of one length at once: ``payloads`` uint8 (m, size),
        ``times`` int (m,) the log times [ns]. The same records and chunk cuts as
        ``write_batch`` of the same messages (test_bag.py), packed with numpy."""
        if self.closed:
            return
        payloads = np.ascontiguousarray(payloads, dtype=np.uint8)
        if self.error is not None:
            self.dropped += len(payloads)
            return
        if self.kept is not None:
            self.kept.add_block(topic, payloads, times)
        self._block(topic, payloads, times)

    def _block(self, topic, payloads, times):
        times = np.asarray(times, dtype=np.int64)
        m, size = payloads.shape
        w = self.writer
        st, cid = w.storage, self.conn[topic].id
        rec = 31 + size
        block = np.empty((m, rec), dtype=np.uint8)
        block[:, 0] = 0x05
        block[:, 1:9] = np.frombuffer(struct.pack('<Q', 22 + size), dtype=np.uint8)
        block[:, 9:11] = np.frombuffer(struct.pack('<H', cid), dtype=np.uint8)
        block[:, 11:15] = 0
        tb = times.astype('<u8').view(np.uint8).reshape(m, 8)
        block[:, 15:23] = tb
        block[:, 23:31] = tb
        block[:, 31:] = payloads
        i = 0
        while i < m:
            chunk = st.chunk
            pos = chunk.bio.tell()
            # write_batch's cut: the first record that ends beyond the chunk size closes it
            j = min(m, i + max(1, (_CHUNK_BYTES - pos) // rec + 1))
            starts = pos + rec * np.arange(j - i, dtype=np.int64)
            chunk.msgs[cid].append(np.stack([times[i:j], starts], axis=1).astype('<u8'))
            chunk.bio.write(block[i:j].tobytes())
            lo, hi = int(times[i:j].min()), int(times[i:j].max())
            self._appended(topic, cid, chunk, lo, hi, j - i)
            i = j
            if chunk.bio.tell() > _CHUNK_BYTES and not self._cut(m - i):
                return

    def close(self):
        if self.closed:
            return
        self.closed = True
        try:
            self.reserve.unlink()
        except OSError:
            pass
        try:
            self.writer.close()
        except OSError as e:
            self.error = self.error or 'closing the bag %s failed: %s' % (self.path,
                                                                          e.strerror or e)
            return
        meta = self.path / 'metadata.yaml'
        try:                               # marked as rosbag2 marks its bags
            text = meta.read_text()
            meta.write_text(text.replace('ros_distro: rosbags', 'ros_distro: jazzy'))
        except OSError:
            pass


_MAGIC = b'\x89MCAP0\r\n'


def _mcap_counts(f, size):
    """{topic: messages} of one MCAP file (open binary, ``size`` bytes) from its summary
    section's channels and chunk indexes and the message index records they point to:
    what a reader seeks by, read without decoding a message (ValueError when a part is
    missing or out of place)."""
    f.seek(size - 37)
    foot = f.read(37)
    if len(foot) != 37 or foot[-8:] != _MAGIC or foot[0] != 0x02:
        raise ValueError('no MCAP footer: the file is cut short')
    start, = struct.unpack_from('<Q', foot, 9)
    if not 8 < start < size - 37:
        raise ValueError('no MCAP summary section')
    f.seek(start)
    summary = f.read(size - 37 - start)
    topics, counts, stats, chunks = {}, Counter(), None, []
    off = 0
    while off + 9 <= len(summary):
        op, n = struct.unpack_from('<BQ', summary, off)
        body = summary[off + 9:off + 9 + n]
        off += 9 + n
        if op == 0x04:                      # Channel: id, schema id, topic
            cid, _, tlen = struct.unpack_from('<HHI', body)
            topics[cid] = body[8:8 + tlen].decode()
        elif op == 0x08:                    # ChunkIndex
            _, _, c_start, c_len, mlen = struct.unpack_from('<QQQQI', body)
            idx_len, = struct.unpack_from('<Q', body, 36 + mlen)
            chunks.append((c_start + c_len, idx_len))
        elif op == 0x0B:                    # Statistics: the per-channel message counts
            mlen, = struct.unpack_from('<I', body, 42)
            stats = dict(struct.iter_unpack('<HQ', body[46:46 + mlen]))
    for at, length in chunks:               # each chunk's message index records
        if at + length > start:
            raise ValueError('a chunk index points beyond the data section')
        f.seek(at)
        idx = f.read(length)
        if len(idx) != length:
            raise ValueError('a message index is cut short')
        j = 0
        while j + 15 <= length:
            op, n, cid, rlen = struct.unpack_from('<BQHI', idx, j)
            if op != 0x07 or cid not in topics:
                raise ValueError('a message index record is not where its chunk index says')
            counts[cid] += rlen // 16
            j += 9 + n
    if stats is not None and {c: k for c, k in stats.items() if k} != dict(counts):
        raise ValueError('the statistics record and the message indexes disagree')
    return Counter({topics[c]: k for c, k in counts.items()})


def indexed_counts(path):
    """{relative topic: messages} of a bag's MCAP files as their indexes count them (the
    summary section's chunk indexes and the message indexes they point to: nothing is
    decoded); raises (OSError, ValueError) when a file cannot be read or its index is
    not whole: a bag cut short, or not closed."""
    files = sorted(Path(path).glob('*.mcap'))
    if not files:
        raise ValueError('no MCAP file in %s' % path)
    counts = Counter()
    for p in files:
        with open(p, 'rb') as f:
            for topic, n in _mcap_counts(f, os.fstat(f.fileno()).st_size).items():
                counts[relative(topic)] += n
    return {t: c for t, c in counts.items() if c}


class Foreign:
    """What ``read_bag`` put aside: ``messages`` {relative topic: [(stamp [ns], message or
    None, the stamp of the stack's last message before it or None)]} of the messages the
    recorder marked as not the stack's own, and ``marked``, the relative topics whose
    messages it told apart (``provenance``)."""

    def __init__(self):
        self.messages = {}
        self.marked = set()


def decoded(raw, msgtype, ts=None):
    """(stamp [ns], message) of a recorded message's CDR bytes, or (-1, None) when it
    cannot be deserialized (a forged one is recorded as received): never raised."""
    from rosbags.serde import SerdeError
    try:
        return stamp_of(raw), (ts or typestore()).deserialize_cdr(raw, msgtype)
    except (SerdeError, struct.error, ValueError):
        return -1, None


def read_bag(path, topics=None, foreign=None, own_only=True):
    """{relative topic: [(stamp_ns, message), ...]} of a rosbag2 bag in the order the
    messages were recorded (their arrival), the stamp being the message's own. A
    message that cannot be deserialized (a forged one was recorded as received) is
    (-1, None): counted as invalid by ``step_series``, never raised.

    Where the recorder marked a topic's foreign messages (``provenance``: beside a bag
    that amb_ros recorded), those are not in the lists: they go to ``foreign`` (a
    ``Foreign``) if given, so that what is read is the stack's own stream (``own_only``
    False: every message, as recorded)."""
    from amb_ros.provenance import read_sources
    ts = typestore()
    marks = read_sources(Path(path)) if own_only else None
    marks = {} if marks is None else {relative(t): c for t, c in marks.items()}
    out, aside, last = {}, {}, {}
    with Reader(path) as r:
        conns = [c for c in r.connections if topics is None or relative(c.topic) in topics]
        # per connection: its relative topic, its list, its foreign marks (or None)
        into = {c.id: (relative(c.topic), out.setdefault(relative(c.topic), []),
                       marks.get(relative(c.topic)) or None) for c in conns}
        for c, log_ns, raw in r.messages(connections=conns):
            topic, lst, left = into[c.id]
            item = decoded(raw, c.msgtype, ts)
            if left is not None:
                key = (log_ns, zlib.crc32(raw))
                if left[key] > 0:                # a message the recorder marked foreign
                    left[key] -= 1
                    aside.setdefault(topic, []).append(item + (last.get(topic),))
                    continue
                if item[1] is not None:
                    last[topic] = item[0]
            lst.append(item)
    out = {t: v for t, v in out.items() if v}
    if foreign is not None:
        foreign.marked |= set(marks)
        foreign.messages.update(aside)
    return out


FOREIGN = ('off_grid', 'future', 'out_of_sequence', 'conflicting')


def foreign_text(integrity):
    """One line part per topic naming the messages that were not the stack's stream: ''
    when there were none. On a topic the recorder marked, the foreign messages by kind
    (``provenance.foreign_kinds``); on another, what the sequence check set aside
    (``step_series``' counts)."""
    parts = []
    for topic, i in integrity.items():
        if i.get('marked'):
            what = ['%d %s' % (c, k) for k, c in sorted(i.get('foreign', {}).items()) if c]
        else:
            what = ['%d %s' % (i[k], k.replace('_', ' ')) for k in ('invalid',) + FOREIGN
                    if i.get(k)]
        if what:
            parts.append('%s: %s' % (topic, ', '.join(what)))
    return '; '.join(parts)


def joint_arrays(messages, field):
    """(t [s], names, values (n, channels)) of JointState messages' ``field``."""
    if not messages:
        return np.zeros(0), [], np.zeros((0, 0))
    t = np.array([stamp for stamp, _ in messages]) * 1e-9
    names = list(messages[0][1].name)
    vals = np.array([np.asarray(getattr(m, field), dtype=float) for _, m in messages])
    return t, names, vals

