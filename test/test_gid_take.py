"""nodes.gid_take: raw takes with the publisher's GID from rcl (real rclpy, Fast DDS)."""
import time

from rclpy.node import Node
from sensor_msgs.msg import JointState

from amb_ros.nodes.base import QOS
from amb_ros.nodes.gid_take import GidTake
from amb_ros.nodes.tap import TAP_QOS, destroy_hidden, hidden_subscription


def _taken(g, n, timeout=30.0):
    got, t_end = [], time.monotonic() + timeout
    while len(got) < n and time.monotonic() < t_end:
        x = g.take()
        if x is None:
            time.sleep(0.01)
        else:
            got.append(x)
    return got


def test_each_message_comes_with_its_publishers_gid_as_the_graph_names_it(ros_context):
    """Two publishers on one topic: each message's GID is its publisher's endpoint GID in
    the graph; a message larger than the buffer grows it; the bytes are rclpy's; once
    closed, the take is rclpy's own and gives no GID."""
    a = Node('gid_a', context=ros_context)
    b = Node('gid_b', context=ros_context)
    r = Node('gid_reader', context=ros_context)
    try:
        pa = a.create_publisher(JointState, 'gid_topic', QOS)
        pb = b.create_publisher(JointState, 'gid_topic', QOS)
        sub = hidden_subscription(r, JointState, 'gid_topic', TAP_QOS)
        g = GidTake(sub, JointState)
        assert g.gids
        t_end = time.monotonic() + 30
        while sub.get_publisher_count() < 2 and time.monotonic() < t_end:
            time.sleep(0.05)
        big = ['joint_%05d' % j for j in range(8000)]          # about 120 kB: beyond 64 kB
        pa.publish(JointState(name=['a']))
        pb.publish(JointState(name=big))
        pa.publish(JointState(name=['a2']))
        got = _taken(g, 3)
        assert len(got) == 3
        gid = {bytes(i.endpoint_gid): i.node_name
               for i in r.get_publishers_info_by_topic('/gid_topic')}
        assert [gid[x[3]] for x in got] == ['gid_a', 'gid_b', 'gid_a']
        assert len(got[1][0]) > GidTake.CAPACITY                 # the buffer grew for it
        from rclpy.serialization import deserialize_message
        assert [deserialize_message(x[0], JointState).name[-1] for x in got] == [
            'a', big[-1], 'a2']
        assert [x[2] for x in got] == [1, 1, 2]                  # per publisher's numbering
        g.close()
        pa.publish(JointState(name=['a3']))
        (late,) = _taken(g, 1)
        assert late[3] is None and late[2] == 3
        destroy_hidden(r, sub)
    finally:
        for n in (a, b, r):
            n.destroy_node()


def test_a_publishers_own_gid_is_the_one_the_graph_names(ros_context):
    """publisher_gid: what amb-run's look for another stack tells its own publishers by
    (cli.run.namespace.Probe), for publishers of two nodes of one context, each its own."""
    from amb_ros.nodes.gid_take import publisher_gid
    a = Node('own_a', context=ros_context)
    b = Node('own_b', context=ros_context)
    try:
        pubs = {'own_a': a.create_publisher(JointState, 'own_topic', QOS),
                'own_b': b.create_publisher(JointState, 'own_topic', QOS)}
        mine = {n: publisher_gid(p) for n, p in pubs.items()}
        assert all(g is not None and len(g) == 16 for g in mine.values())
        assert mine['own_a'] != mine['own_b']
        t_end = time.monotonic() + 30
        graph = {}
        while len(graph) < 2 and time.monotonic() < t_end:
            graph = {i.node_name: bytes(i.endpoint_gid)
                     for i in a.get_publishers_info_by_topic('/own_topic')}
            time.sleep(0.05)
        assert graph == mine
    finally:
        a.destroy_node()
        b.destroy_node()
