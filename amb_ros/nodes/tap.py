"""Listening without a callback per message: the monitor's and the recorder's taps.

A listener that needs every sample but not at once (the monitor, the bag recorder)
costs the loop a take and a Python callback per message when it subscribes as usual:
about 15-17 us each with the events executor, 11 per step, which halved the loop
(DESIGN.md section 2, bench/stack_bench.py). A ``Tap`` subscribes for real (the
graph, ``ros2 node info`` and the plant's start gate see it; DDS delivers into its
queue) but keeps the subscriptions out of the executor, and drains their queues in
batches from a wall timer (``period``, 20 ms), handing each batch to the listener at
once: a take is about 3 us, and the listener's work can be vectorised over the batch.
The queues are drained often, because a publish costs more the more its reader has
queued; what is taken may be held (``hold``: ``HOLD`` = 0.1 s for the monitor and the
recorder) and handed on in one larger batch, because the listener's work has a cost
per batch (numpy's, about 1.4 ms a batch for the monitor) beside its cost per message.
A ``drain(flush=True)`` hands on everything held at once (the end of a run, ``close()``).
In an in-process stack a topic that a node of the loop takes is fed to the tap by that
node instead of a DDS reader (``amb_ros.nodes.bus``); the rest is the same.

Nothing is dropped: the queue holds ``DEPTH`` = 5,000 messages (KEEP_LAST, RELIABLE;
Fast DDS keeps no more per reader by default, test_tap.py), 0.5 s of a 10 kHz loop in
real time, 25 times the 20 ms between drains (a queue that long would also slow every
publisher: docs/benchmarks.md). Each message's DDS publication sequence number is
checked per topic (one publisher, the usual case: a gap is counted as ``lost``; a
number going back shows a second publisher, and that topic is then not judged), and a
drain that found a queue full is counted as ``overflows``. Both stay 0 in every test
and benchmark; the recorder logs them at its end, and the run summary's bag line
counts any missing step from the bag itself. ``close()`` drains a last time before
the subscriptions go.

A listener that must tell the stack's own messages from foreign ones (the recorder,
on the stepped topics) subscribes with the topic's ``owner``: its DDS reader then takes
each message with its publisher's GID (``gid_take``), and when the batch is handed on
each GID is judged against the graph's publishers of the topic (the owner node in the
tap's namespace: ``Owners``); fed by the in-process bus, the marks are the bus's.
"""
import time
import weakref

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from amb_ros.nodes import bus as local_bus
from amb_ros.nodes.gid_take import GidTake

DEPTH = 5000                 # Fast DDS holds at most 5,000 samples a reader (its default limit)
HOLD = 0.1                   # wall s the monitor and the recorder hold what they took
TAP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)


def _next_seq(st, last, seq):
    """The last publication sequence number of a single-publisher topic after ``seq``
    (None: no number, ``last`` stays): a jump counts the numbers missed as gaps in
    ``st``; a number going back shows a second publisher (its own numbering), and the
    topic is not judged from then on."""
    if seq is None:
        return last
    if last is not None:
        if seq > last + 1:
            st['gaps'] += seq - last - 1
        elif seq <= last:
            st['seq'], st['gaps'] = False, 0
            return None
    return seq


def _never(_msg):                                 # pragma: no cover - never dispatched
    raise AssertionError('a hidden subscription is taken from, never dispatched')


def hidden_subscription(node, msg_type, topic, qos):
    """A real subscription of ``node`` (raw CDR bytes) that no executor waits on: DDS
    delivers into its queue, the graph shows it, the node takes from it itself. Create
    it before the node joins an executor."""
    sub = node.create_subscription(msg_type, topic, _never, qos, raw=True)
    node._subscriptions.remove(sub)
    sub.callback_group.entities.discard(weakref.ref(sub))
    return sub


def destroy_hidden(node, sub):
    node._subscriptions.append(sub)       # back, so that rclpy destroys it whole
    node.destroy_subscription(sub)


class _Entry:
    """One subscription of a tap: its reader (None once the bus feeds it), what it hands
    on to, its sequence statistics and what is held; with an ``owner``, the marks."""

    def __init__(self, sub, msg_type, on_batch, sequenced, owners):
        self.sub = sub
        self.take = None if owners is None else GidTake(sub, msg_type)
        self.msg_type = msg_type
        self.on_batch = on_batch
        self.stats = {'last_seq': None, 'seq': sequenced, 'gaps': 0}
        self.queue = None                 # the bus's (raws, times, seqs, owns) once fed
        self.owners = owners              # Owners, or None: no marks handed on
        self.raws, self.times, self.marks = [], [], []


class Owners:
    """Which publishers of ``topic`` are the stack's: those of the node named ``owner``
    in the tap node's namespace, by their GID in the ROS graph (looked up when a GID is
    first seen, once per hand-over at most; a GID the graph does not know, a publisher
    that has left, is foreign)."""

    def __init__(self, node, topic, owner):
        self.node = node
        self.topic = topic
        self.owner = owner
        self.known = {}                   # gid -> the stack's own

    def refresh(self):
        """Read the graph; False when it cannot be read (the context is shut down)."""
        ns = self.node.get_namespace()
        try:
            infos = self.node.get_publishers_info_by_topic(self.topic)
        except Exception:  # noqa: BLE001 - rclpy raises its own errors after a shutdown
            return False
        for info in infos:
            self.known[bytes(info.endpoint_gid)] = (info.node_name == self.owner
                                                    and info.node_namespace == ns)
        return True

    def own(self, marks):
        """True/False per mark: a GID (bytes) judged here, True/False (the bus) kept,
        None (no GID from the take, or a graph that cannot be read) as unknown."""
        known = self.known
        unknown = False if not any(type(m) is bytes and m not in known for m in marks) \
            or self.refresh() else None
        return [known.get(m, unknown) if type(m) is bytes else m for m in marks]


class Tap:
    """Subscriptions of ``node`` drained every ``period`` wall seconds.

    ``subscribe(msg_type, topic, on_batch)`` -> the (rclpy) subscription;
    ``on_batch(raws, recv_ns)`` gets the CDR bytes of the messages taken (in their
    arrival order) and their DDS reception times [ns, system clock]; with ``owner`` (the
    node that publishes the topic), ``on_batch(raws, recv_ns, own)``, where ``own`` says
    of each message whether it is the stack's own (True), foreign (False) or cannot be
    told (None: no GID from the rmw). Create a tap before the node joins an executor.
    ``after()``, if given, runs after each drain that took something (a listener that
    joins the topics' batches).
    """

    def __init__(self, node, period=0.02, after=None, hold=0.0):
        from amb_ros.nodes.base import wall_timer
        self.node = node
        self.entries = []                        # _Entry per subscription
        self.overflows = 0
        self.taken = 0
        self.closed = False
        self.after = after                       # called after a hand-over of something
        self.hold = hold
        self.held_since = None                   # monotonic time of the oldest held message
        self.timer = wall_timer(node, period, self.drain)

    def subscribe(self, msg_type, topic, on_batch, sequenced=True, owner=None):
        """``sequenced``: the topic has one publisher (the loop's stepped topics), so a gap
        in the publication sequence numbers is a lost message. In an in-process stack
        the topic is offered to its bus (``nodes.bus``), which may feed it instead."""
        sub = hidden_subscription(self.node, msg_type, topic, TAP_QOS)
        owners = None if owner is None else Owners(self.node, sub.topic_name, owner)
        self.entries.append(_Entry(sub, msg_type, on_batch, sequenced, owners))
        b = local_bus.of(self.node)
        if b is not None:
            b.offer(sub.topic_name, self, len(self.entries) - 1)
        return sub

    def marks(self, index):
        """Entry ``index`` tells the stack's own messages from foreign ones."""
        return self.entries[index].owners is not None

    def feed(self, index, queue):
        """Entry ``index`` is fed by the in-process bus from now on (``queue``: the lists
        of bytes, reception times, sequence numbers and own marks its source appends
        to); its DDS reader goes. Before the node joins an executor."""
        e = self.entries[index]
        if e.take is not None:
            e.take.close()
            e.take = None
        destroy_hidden(self.node, e.sub)
        e.sub, e.queue = None, queue
        self.fed = True

    fed = False                                  # some entry is fed by the in-process bus

    def drain(self, flush=False):
        """Take everything queued on every subscription (and what the in-process bus
        handed over). Hand it on (one ``on_batch`` per topic that had messages, then
        ``after()``) at once, or, with ``hold``, once the oldest message taken has waited
        ``hold`` wall seconds (or ``flush``). Returns the number of messages taken now."""
        if self.closed:
            return 0
        if self.fed:
            local_bus.of(self.node).pump()
        n = 0
        for e in self.entries:
            st = e.stats
            last = st['last_seq']
            got_here = 0
            if e.queue is not None:              # fed in the process: no take
                qr, qt, qs, qo = e.queue
                if qr:
                    got_here = len(qr)
                    e.raws += qr
                    e.times += qt
                    if e.owners is not None:
                        e.marks += qo
                    if st['seq']:
                        for seq in qs:           # None: a callback's message, no number
                            last = _next_seq(st, last, seq)
                    del qr[:], qt[:], qs[:], qo[:]
            elif e.take is not None:             # DDS, with the publishers' GIDs
                take, raws, times, marks = e.take.take, e.raws, e.times, e.marks
                while True:
                    got = take()
                    if got is None:
                        break
                    if st['seq']:
                        last = _next_seq(st, last, got[2])
                    raws.append(got[0])
                    times.append(got[1])
                    marks.append(got[3])
                    got_here += 1
            else:
                take, msg_type, raws, times = e.sub.handle.take_message, e.msg_type, e.raws, \
                    e.times
                while True:
                    got = take(msg_type, True)
                    if got is None:
                        break
                    raw, info = got
                    if st['seq']:
                        last = _next_seq(st, last, info['publication_sequence_number'])
                    raws.append(raw)
                    times.append(info['received_timestamp'])
                    got_here += 1
            if got_here >= DEPTH:
                self.overflows += 1            # the queue was full: samples may be gone
            st['last_seq'] = last
            n += got_here
        self.taken += n
        now = time.monotonic()
        if n and self.held_since is None:
            self.held_since = now
        if self.held_since is not None and (flush or now - self.held_since >= self.hold):
            self._hand_on()
        return n

    def _hand_on(self):
        self.held_since = None
        handed = False
        for e in self.entries:
            if e.raws:
                raws, times, marks = e.raws, e.times, e.marks
                e.raws, e.times, e.marks = [], [], []
                if e.owners is None:
                    e.on_batch(raws, times)
                else:                            # GIDs judged now: the graph has caught up
                    e.on_batch(raws, times, e.owners.own(marks))
                handed = True
        if handed and self.after is not None:
            self.after()

    @property
    def lost(self):
        """Gaps in the publication sequence numbers of the single-publisher topics."""
        return sum(e.stats['gaps'] for e in self.entries)

    def close(self):
        """A last drain (while the context is up: after a shutdown nothing can be taken
        or published), then the subscriptions go (safe twice)."""
        if self.closed:
            return
        if self.node.context.ok():
            self.drain(flush=True)
        else:
            self._hand_on()                      # what was held is not lost
        self.closed = True
        for e in self.entries:
            if e.take is not None:
                e.take.close()
            if e.sub is not None:
                destroy_hidden(self.node, e.sub)


class Companion:
    """A subscription read from inside the callback of another one, instead of by a
    callback of its own: for a message that each step publishes to a node *before*
    the message that triggers the node's work (the plant sends the state, then the
    coil currents; the sensors send the keyphasor and the currents, then the
    position). Such a message is already queued when the trigger arrives (in one
    process always; across processes one participant's messages are received in
    order), so the loop saves a take and a dispatch by the executor (about 15 us) per
    step. ``take(ready, step)`` hands every queued message to ``on_raw`` in order and,
    if ``ready()`` is still false, polls for up to ``wait_s`` (a message still in
    flight from another process), once per ``step``: a forged trigger cannot make the
    node wait twice for one step. After that the node waits for the step to be sent
    again, as it would for any lost pair (the plant re-publishes an unanswered step).
    Its messages are validated when taken, as a callback would; with ``TAP_QOS`` a
    flood of up to 5,000 forgeries between two triggers cannot push a real message out
    of the queue. (A limit: messages on it that no trigger follows are counted only
    when the next trigger comes.)"""

    def __init__(self, node, msg_type, topic, qos, on_raw, wait_s=0.002):
        self.node = node
        self.sub = hidden_subscription(node, msg_type, topic, qos)
        self.msg_type = msg_type
        self.on_raw = on_raw
        self.wait_s = wait_s
        self.waits = 0                    # takes that had to poll (a pair in flight)
        self.waited = None                # the step polled for last
        # the in-process listeners' source of this topic (nodes.bus), or None
        self.forward = local_bus.forwarder(node, self.sub.topic_name, pump=self)

    @property
    def topic_name(self):
        return self.sub.topic_name

    def _drain(self):
        take, n, fwd = self.sub.handle.take_message, 0, self.forward
        while True:
            got = take(self.msg_type, True)
            if got is None:
                return n
            if fwd is not None:
                info = got[1]
                fwd(got[0], info['received_timestamp'], info['publication_sequence_number'])
            self.on_raw(got[0])
            n += 1

    def take(self, ready=None, step=None):
        self._drain()
        if ready is None or ready():
            return True
        if step == self.waited:
            return False
        self.waited = step
        self.waits += 1
        t_end = time.monotonic() + self.wait_s
        while time.monotonic() < t_end:
            if self._drain() and ready():
                return True
            time.sleep(0)
        return ready()

    def destroy(self):
        b = local_bus.of(self.node)
        if b is not None and self in b.pumps:
            b.pumps.remove(self)
        self.forward = None
        destroy_hidden(self.node, self.sub)
