"""First integration test on the real rclpy: two nodes, one Context, one executor."""
import os
import signal
import subprocess
import sys
import time

from rclpy.node import Node
from sensor_msgs.msg import JointState

from amb_ros.nodes.executor import make_executor, spin


def test_jointstate_roundtrip_in_private_context(ros_context):
    a = Node('amb_test_talker', context=ros_context)
    b = Node('amb_test_listener', context=ros_context)
    got = []
    pub = a.create_publisher(JointState, '/amb/test/js', 10)
    b.create_subscription(JointState, '/amb/test/js', got.append, 10)
    ex = make_executor(ros_context)
    ex.add_node(a)
    ex.add_node(b)
    try:
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_000
        msg.header.frame_id = 'rotor'
        msg.name = ['z', 'xa', 'ya', 'xb', 'yb']
        msg.position = [1e-6, 2e-6, -3e-6, 4e-6, -5e-6]
        msg.velocity = [0.0, 0.1, 0.2, 0.3, 0.4]
        t_end = time.monotonic() + 10.0
        while not got and time.monotonic() < t_end:
            pub.publish(msg)
            spin(ex, ros_context, until=lambda: bool(got) or time.monotonic() > t_end,
                 slice_s=0.05)
    finally:
        ex.shutdown()
        a.destroy_node()
        b.destroy_node()
    assert got, 'no JointState arrived within 10 s'
    m = got[0]
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (12, 345_000)
    assert m.header.frame_id == 'rotor'
    assert list(m.name) == ['z', 'xa', 'ya', 'xb', 'yb']
    assert list(m.position) == [1e-6, 2e-6, -3e-6, 4e-6, -5e-6]
    assert list(m.velocity) == [0.0, 0.1, 0.2, 0.3, 0.4]


def _start_hello():
    return subprocess.Popen([sys.executable, '-m', 'amb_ros.nodes.hello'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ))


def _wait_for_line(proc, text, timeout):
    t_end = time.monotonic() + timeout
    lines = []
    os.set_blocking(proc.stdout.fileno(), False)
    while time.monotonic() < t_end:
        chunk = proc.stdout.readline()
        if chunk:
            lines.append(chunk)
            if text in chunk:
                return lines
        else:
            time.sleep(0.05)
    raise AssertionError('no %r within %g s; got %r' % (text, timeout, lines))


def test_node_main_stops_on_sigint_and_sigterm():
    """The spin loop every main() uses must end on both signals, promptly, rc 0."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        p = _start_hello()
        try:
            _wait_for_line(p, 'hello 1', 20)
            p.send_signal(sig)
            rc = p.wait(timeout=60)                 # a guard against a hang, not a budget
            assert rc == 0, 'exit code %r after %s' % (rc, sig.name)
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()


READER = '''
import sys, time, rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from amb_ros.nodes.base import QOS
rclpy.init()
n = Node('amb_test_stopped_reader')
subs = [n.create_subscription(JointState, '/amb/test/flush%d' % i, lambda m: None, QOS)
        for i in range(int(sys.argv[1]))]
print('ready', flush=True)
time.sleep(120)
'''


def test_a_stop_waits_for_a_dead_reader_once_not_once_per_publisher(ros_context):
    """nodes.base.flush against a reader whose process stopped (SIGSTOP: it never
    acknowledges, as a killed node's reader until DDS sees it gone): the first
    publisher's wait takes the whole bound and fails; the others are given only what is
    left of it, so a stop costs the bound once however many publishers the node has."""
    from amb_ros.nodes.base import QOS, flush
    n = 4
    reader = subprocess.Popen([sys.executable, '-c', READER, str(n)], stdout=subprocess.PIPE,
                              text=True)
    node = Node('amb_test_flusher', context=ros_context)
    try:
        assert reader.stdout.readline().strip() == 'ready'
        pubs = [node.create_publisher(JointState, '/amb/test/flush%d' % i, QOS)
                for i in range(n)]
        t_end = time.monotonic() + 60
        while any(p.get_subscription_count() < 1 for p in pubs) and time.monotonic() < t_end:
            time.sleep(0.05)
        assert all(p.get_subscription_count() == 1 for p in pubs)
        os.kill(reader.pid, signal.SIGSTOP)
        for p in pubs:
            p.publish(JointState())
        asked = []                        # (the bound each wait was given [s], acked)

        def spy(p):
            real = p.wait_for_all_acked

            def wait(timeout):
                ok = real(timeout)
                asked.append((timeout.nanoseconds * 1e-9, ok))
                return ok
            return wait
        for p in pubs:
            p.wait_for_all_acked = spy(p)
        flush(node, timeout_s=0.5)
    finally:
        reader.kill()
        reader.wait()
        node.destroy_node()
    assert len(asked) == n
    bounds = [b for b, _ in asked]
    assert 0.0 < bounds[0] <= 0.5 and not asked[0][1]     # never acknowledged
    # each wait is given what is left of the one bound: never more than the one before
    assert all(b2 <= b1 for b1, b2 in zip(bounds, bounds[1:]))
    assert sum(bounds[1:]) < 0.5
