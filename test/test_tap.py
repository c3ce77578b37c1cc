"""Taps and companions on the real rclpy and Fast DDS: subscriptions no executor waits
on, drained in batches (the monitor, the recorder) or taken when another message
arrives (the sensors, the controllers)."""
import time

from rclpy.node import Node
from sensor_msgs.msg import JointState

from amb_ros.cdr import JointStateCodec, JointStateDecoder
from amb_ros.nodes.base import QOS
from amb_ros.nodes.executor import make_executor
from amb_ros.nodes.tap import Companion, Tap

ENC = JointStateCodec(['z']).encode
DEC = JointStateDecoder(['z']).decode


def _wait_matched(pub, n=1, timeout=10.0):
    t_end = time.monotonic() + timeout
    while pub.get_subscription_count() < n and time.monotonic() < t_end:
        time.sleep(0.01)
    assert pub.get_subscription_count() >= n


def _tapped(ctx, topic):
    """A publisher node, a node with a tap on ``topic`` (no executor), the list the tap
    fills, and the publisher, matched."""
    a = Node('amb_tap_pub', context=ctx)
    lone = Node('amb_tap_sub', context=ctx)
    tap = Tap(lone)
    taken = []
    tap.subscribe(JointState, topic, lambda r, t: taken.extend(r))
    pub = a.create_publisher(JointState, topic, QOS)
    _wait_matched(pub)
    return a, lone, tap, taken, pub


def test_a_tap_gets_every_message_in_order_without_a_callback(ros_context):
    """5,000 messages, drained in three batches by hand and the rest by the tap's own
    timer under the executor: every one once, in order, none dispatched as a callback,
    the reception times non-decreasing, no sequence gap, no full queue; the graph sees
    the subscription."""
    talker = Node('amb_tap_talker', context=ros_context)
    listener = Node('amb_tap_listener', context=ros_context)
    got, times = [], []
    tap = Tap(listener, period=0.01)
    sub = tap.subscribe(JointState, 'amb/test/tap', lambda r, t: (got.extend(r),
                                                                 times.extend(t)))
    pub = talker.create_publisher(JointState, 'amb/test/tap', QOS)
    ex = make_executor(ros_context)
    ex.add_node(talker)
    ex.add_node(listener)
    try:
        _wait_matched(pub)
        assert talker.count_subscribers(sub.topic_name) == 1
        for k in range(3000):
            pub.publish(ENC(k * 100, [float(k)]))
            if k in (500, 1700):
                tap.drain()
        for k in range(3000, 5000):
            pub.publish(ENC(k * 100, [float(k)]))
            ex.spin_once(timeout_sec=0)
        t_end = time.monotonic() + 10.0
        while len(got) < 5000 and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.02)
    finally:
        ex.shutdown()
        tap.close()
        talker.destroy_node()
        listener.destroy_node()
    assert [DEC(r)[0] for r in got] == [k * 100 for k in range(5000)]
    assert all(b >= a for a, b in zip(times, times[1:])) and times[0] > 0
    assert tap.lost == 0 and tap.overflows == 0 and tap.taken == 5000


def test_a_full_queue_and_its_lost_messages_are_counted(ros_context):
    """More messages between two drains than the queue holds: the oldest are gone, and
    the tap says so (a full queue, and the gap in the publisher's sequence numbers)."""
    from amb_ros.nodes.tap import DEPTH
    a, lone, tap, taken, pub = _tapped(ros_context, 'amb/test/full')
    try:
        pub.publish(ENC(0, [0.0]))
        time.sleep(0.05)
        tap.drain()
        for k in range(1, DEPTH + 101):
            pub.publish(ENC(k, [0.0]))
        time.sleep(0.1)
        tap.drain()
    finally:
        tap.close()
        a.destroy_node()
        lone.destroy_node()
    assert len(taken) == 1 + DEPTH
    assert tap.overflows == 1 and tap.lost == 100
    assert DEC(taken[1])[0] == 101


def test_a_second_publisher_turns_the_gap_check_off(ros_context):
    """With one publisher a skipped sequence number is a lost message; a second
    publisher's own numbering is not taken for gaps."""
    a, lone, tap, taken, pub = _tapped(ros_context, 'amb/test/gap')
    try:
        for k in range(10):
            pub.publish(ENC(k, [0.0]))
        time.sleep(0.1)
        tap.drain()
        assert len(taken) == 10 and tap.lost == 0
        # a message of a second publisher: its numbering starts again
        b = Node('amb_tap_b', context=ros_context)
        pub_b = b.create_publisher(JointState, 'amb/test/gap', QOS)
        _wait_matched(pub_b)
        pub_b.publish(ENC(99, [0.0]))
        for k in range(10, 20):
            pub.publish(ENC(k, [0.0]))
        time.sleep(0.1)
        tap.drain()
        assert len(taken) == 21 and tap.lost == 0
    finally:
        tap.close()
        a.destroy_node()
        lone.destroy_node()


def test_a_companion_polls_once_per_step_for_a_message_in_flight(ros_context):
    """The trigger came first and its partner is still in flight (published only once
    the companion found it missing): the companion polls for it (here for up to 1 s)
    and gets it. Asked again for the same step with nothing coming, it does not poll
    twice."""
    talker = Node('amb_comp_talker', context=ros_context)
    node = Node('amb_comp_node', context=ros_context)
    seen = []
    comp = Companion(node, JointState, 'amb/test/partner', QOS,
                     lambda r: seen.append(DEC(r)[0]), wait_s=1.0)
    pub = talker.create_publisher(JointState, 'amb/test/partner', QOS)
    try:
        _wait_matched(pub)
        pub.publish(ENC(100, [1.0]))
        time.sleep(0.05)
        assert comp.take(lambda: seen and seen[-1] >= 100, 100) and comp.waits == 0
        sent = []

        def partner_ready():
            if not sent:                  # missing at the first look: sent only now
                sent.append(True)
                pub.publish(ENC(200, [2.0]))
                return False
            return bool(seen) and seen[-1] >= 200
        assert comp.take(partner_ready, 200)
        assert seen == [100, 200] and comp.waits == 1
        t0 = time.monotonic()
        assert not comp.take(lambda: seen[-1] >= 300, 300)       # polls, in vain
        assert time.monotonic() - t0 >= 1.0
        assert not comp.take(lambda: seen[-1] >= 300, 300)       # not again for step 300
        assert comp.waits == 2
    finally:
        comp.destroy()
        talker.destroy_node()
        node.destroy_node()


def test_a_holding_tap_hands_on_after_its_hold_a_flush_or_its_close(ros_context):
    """A tap with a hold (the monitor's and the recorder's) takes every drain but hands
    on, in one batch per topic and one ``after()``, only once the oldest message taken
    has waited the hold, or at a flush, or at its close: nothing is lost or repeated."""
    a = Node('amb_hold_pub', context=ros_context)
    lone = Node('amb_hold_sub', context=ros_context)
    batches, afters = [], []
    tap = Tap(lone, hold=0.3, after=lambda: afters.append(len(batches)))
    tap.subscribe(JointState, 'amb/test/hold', lambda r, t: batches.append(list(r)))
    pub = a.create_publisher(JointState, 'amb/test/hold', QOS)
    try:
        _wait_matched(pub)
        for k in range(10):
            pub.publish(ENC(k * 100, [float(k)]))
        assert tap.drain() == 10 and batches == [] and afters == []      # held
        assert tap.drain(flush=True) == 0
        assert [len(b) for b in batches] == [10] and afters == [1]
        for k in range(10, 15):
            pub.publish(ENC(k * 100, [float(k)]))
        assert tap.drain() == 5 and len(batches) == 1
        t0 = time.monotonic()                             # after the take: the hold runs
        while time.monotonic() - t0 < 0.35:
            time.sleep(0.05)
        assert tap.drain() == 0                           # nothing new, but held long enough
        assert [len(b) for b in batches] == [10, 5] and afters == [1, 2]
        for k in range(15, 18):
            pub.publish(ENC(k * 100, [float(k)]))
        assert tap.drain() == 3 and len(batches) == 2
    finally:
        tap.close()                                       # hands on what it held
        a.destroy_node()
        lone.destroy_node()
    assert [DEC(r)[0] for b in batches for r in b] == [k * 100 for k in range(18)]
    assert afters == [1, 2, 3] and tap.taken == 18 and tap.lost == 0
