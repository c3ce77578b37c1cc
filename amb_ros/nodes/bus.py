"""In-process delivery to the listeners: what the loop's own subscribers take, handed to
the monitor and the recorder of the same process without a DDS reader of their own.

A listener that taps a stepped topic through DDS costs the loop a delivery inside every
publish and a take (about 3.5 + 6 us a message here, 11 readers a step: about a quarter
of the bare loop's step, docs/benchmarks.md), and rclpy has no intra-process delivery.
But in one process (``run.InProcessStack``: ``./amb run``, the tests) every stepped
topic that a listener needs is already taken by a node of the loop: the state and the
coil currents by the sensors, the voltages by the plant, the probe readings and the
keyphasor by the controllers. So the first node of the process that subscribes to a
topic becomes its *source*: it hands every message it takes (before validating it,
foreign and forged ones included) to the listeners' queues, with its DDS reception time
and publication sequence number where it has them (a ``Companion`` takes them with the
message; a callback gets the bytes alone, and the time it runs is used). The listeners
(``Tap.subscribe``) offer each topic to the bus; once the nodes are built
(``settle()``), a topic that has a source is fed by it and its DDS reader is
destroyed, one that has none (``sensor_current`` when no controller reads currents,
``clock``, ``diagnostics``) keeps its reader. Every message reaches the listeners
exactly once, in the order its source took it, whoever sent it.

A source that takes its messages only when another one triggers it (a ``Companion``)
is also taken from at each of the listeners' drains (``pump()``), as a callback would
take it: a halted controller's or a forged stream's messages still reach the bag.

Which messages are the stack's own is known here without guessing: each stepped
publisher of the process is registered (``own_publisher``) and the bytes it publishes
are queued; a message the source takes is the stack's own when it is the next of them
(or one of the next ``LOOK``: DDS delivers one publisher's messages in order), and
foreign otherwise (``fwd`` marks each message True or False). A topic whose publisher
is not in the process (a stack split over hosts) is not fed: its listener keeps a DDS
reader, which tells the publisher by its GID (``nodes.tap``).

Out of one process (``ros2 run``, ``amb-run --processes``, hosts) there is no bus and
the listeners subscribe through DDS as before.
"""
from collections import deque

_BUSES = {}                      # id(rclpy Context) -> LocalBus
SENT = 4096                      # messages of an own publisher a source may not have taken yet
LOOK = 256                       # how far ahead of the next one an own message is looked for


def _is_own(sent, raw):
    """``raw`` is one of the next ``LOOK`` messages the process's own publisher sent (the
    ones before it were not taken by the source: dropped from the queue)."""
    if not sent:
        return False
    if sent[0] == raw:
        sent.popleft()
        return True
    for j in range(1, min(len(sent), LOOK)):
        if sent[j] == raw:
            for _ in range(j + 1):
                sent.popleft()
            return True
    return False


class LocalBus:
    """The sources, sinks and offers of one process's stack (one rclpy Context)."""

    def __init__(self, nodes=None):
        self.nodes = None if nodes is None else set(nodes)   # built here (None: all)
        self.sources = {}        # resolved topic -> the node name that feeds it
        self.sinks = {}          # resolved topic -> [(raws, times, seqs, owns)] of the listeners
        self.pumps = []          # companions taken from at each drain
        self.offers = {}         # resolved topic -> [(tap, entry index)] not settled yet
        self.fed = {}            # resolved topic -> number of listener entries fed
        self.sent = {}           # resolved topic -> the bytes its own publisher sent, not taken
        self.owned = set()       # resolved topics whose own publisher is in the process

    def source(self, topic, who, pump=None):
        """The hand-over function ``fwd(raw, recv_ns, seq)`` of the first subscriber of
        ``topic`` in the process, None for the others (one copy of each message)."""
        if topic in self.sources:
            return None
        self.sources[topic] = who
        if pump is not None:
            self.pumps.append(pump)
        sinks = self.sinks.setdefault(topic, [])
        sent = self.sent.setdefault(topic, deque(maxlen=SENT))

        def fwd(raw, recv_ns, seq):
            own = _is_own(sent, raw)
            for raws, times, seqs, owns in sinks:
                raws.append(raw)
                times.append(recv_ns)
                seqs.append(seq)
                owns.append(own)
        return fwd

    def own(self, topic, pub):
        """Register ``pub`` (rclpy, ``topic`` resolved) as the stack's own publisher of a
        stepped topic: what it publishes (CDR bytes) is queued for the source to match."""
        sent = self.sent.setdefault(topic, deque(maxlen=SENT))
        self.owned.add(topic)
        publish, append = pub.publish, sent.append

        def own_publish(raw):
            append(raw)
            publish(raw)
        pub.publish = own_publish
        return pub

    def release(self, who):
        """The node ``who`` is gone (a plant replaced in the run): its topics may be
        claimed by the next subscriber built; their listeners stay fed."""
        for topic in [t for t, w in self.sources.items() if w == who]:
            del self.sources[topic]

    def offer(self, topic, tap, index):
        """A listener's entry that the bus may feed (``settle`` decides)."""
        self.offers.setdefault(topic, []).append((tap, index))

    def settle(self):
        """Feed every offered entry whose topic has a source (and, for a listener that
        tells the stack's own messages, an own publisher in the process): its DDS reader
        goes. Returns {topic: entries fed} of this call (safe to call again)."""
        done = {}
        for topic in list(self.offers):
            if topic not in self.sources:
                continue
            keep = []
            for tap, index in self.offers.pop(topic):
                if tap.marks(index) and not self.owned_here(topic):
                    keep.append((tap, index))      # its publisher is elsewhere: DDS, GIDs
                    continue
                queue = ([], [], [], [])
                self.sinks[topic].append(queue)
                tap.feed(index, queue)
                done[topic] = done.get(topic, 0) + 1
                self.fed[topic] = self.fed.get(topic, 0) + 1
            if keep:
                self.offers[topic] = keep
        return done

    def owned_here(self, topic):
        """The topic's own publisher is, or will be, a node of this process."""
        if topic in self.owned or self.nodes is None:
            return True
        from amb_ros.interfaces import BY_NAME
        from amb_ros.bag import relative
        t = BY_NAME.get(relative(topic))
        return t is not None and t.owner in self.nodes

    def pump(self):
        """Take what the companion sources have queued (their nodes handle it, and
        the listeners get it)."""
        for c in self.pumps:
            c.take()


def attach(context, nodes=None):
    """A new bus for the nodes of ``context`` (before they are built; ``nodes``: the
    names of those that will be, None for the whole stack)."""
    bus = _BUSES[id(context)] = LocalBus(nodes)
    return bus


def own_publisher(node, pub):
    """``pub``, registered in an in-process stack as the stack's own publisher of its
    stepped topic (the listeners tell its messages from foreign ones)."""
    bus = of(node)
    return pub if bus is None else bus.own(pub.topic_name, pub)


def detach(context):
    _BUSES.pop(id(context), None)


def of(node):
    """The bus of ``node``'s context, or None (the node is not in an in-process stack)."""
    return _BUSES.get(id(node.context))


def release(node):
    """``node`` is destroyed: the topics it fed may get a new source."""
    bus = of(node)
    if bus is not None:
        bus.release(node.get_name())


def forwarder(node, topic, pump=None):
    """``fwd(raw, recv_ns, seq)`` if ``node`` is the source of ``topic`` (a resolved
    name) in its process, else None."""
    bus = of(node)
    if bus is None:
        return None
    return bus.source(topic, node.get_name(), pump)
