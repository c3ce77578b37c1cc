"""amb-run under forged messages from a foreign publisher that joins after the run has
begun (real rclpy, real DDS, a separate process as an attacker's would be): each class
that every node refuses (out of range, stale, future, not finite, wrong shape, a replay
of the stack's own message), once and as a burst of 300 on every stepped topic (30 per
tick of the stack's clock: what DDS delivers between two processes in a run), leaves
the verdict alone: result OK, exit 0, every step of the stack's own stream in the bag,
the foreign messages counted by kind on their own line. The recorder tells them apart
by what the stack published (one process) or by the publisher's GID (``--processes``).
"""
import json
import math
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from amb_ros.bag import Foreign, read_bag, stamp_of
from amb_ros.cdr import JointStateCodec
from amb_ros.interfaces import JUDGED, NAMES, TOPICS
from amb_ros.nodes.base import QOS
from amb_ros.nodes.tap import hidden_subscription
from amb_ros.cli.run.outputs import default_config

DT_NS = 100_000                      # the default config's step
STEPS = 6000                         # --duration 0.6
SINGLE_AT, BURST_AT, BURST = 1500, 3000, 300
CHUNK = 30                           # forgeries of a burst per tick of the stack's clock
STEPPED = {t.name: t.names for t in TOPICS if t.stepped}
LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)


def _forge(kind, names, k, real):
    """One forged message of ``kind`` for a topic of channel ``names``, the stack being
    at step ``k`` as the forger last saw it, ``real`` the topic's last real message."""
    n = len(names)
    if kind == 'copy':                               # a replay of the stack's own message
        return real
    enc = JointStateCodec(names).encode
    zero = [0.0] * n
    if kind == 'out of range':                       # finite, but no real value is
        return enc(k * DT_NS, [1e300] * n, [1e300] * n, [1e300] * n)
    if kind == 'stale':                              # plausible, 50 steps in the past
        return enc((k - 50) * DT_NS, [1e-5] * n, zero, [1.0] * n)
    if kind == 'future':                             # plausible, 10 s ahead
        return enc((k + 100_000) * DT_NS, [1e-5] * n, zero, [1.0] * n)
    if kind == 'not finite':
        return enc(k * DT_NS, [math.nan] * n, zero, [math.inf] * n)
    if kind == 'wrong shape':                        # one value more than names
        return enc(k * DT_NS, zero + [0.0], zero + [0.0], zero + [0.0])
    raise ValueError(kind)


def _stack_moved_on(run, clock):
    """Wait until the stack's sim clock (which the forger does not forge) ticks again, or
    the run ends. The burst goes out CHUNK messages per tick (every clock_every steps):
    all 2,100 at once arrive faster than the stack's process takes messages from other
    processes, and DDS repairs what it lost only at the writer's next heartbeat, after a
    run on a fast machine has ended (seen: 1 of 301 copies recorded)."""
    while run.poll() is None:
        if clock.handle.take_message(Clock, True) is not None:
            while clock.handle.take_message(Clock, True) is not None:
                pass
            return
        time.sleep(0.0005)


def run_forged(tmp_path, ns, kinds, processes=False):
    """amb-run for 0.6 s under namespace ``ns``; once its state passes step SINGLE_AT,
    one forgery of each of ``kinds`` on every stepped topic, past BURST_AT a burst of
    BURST of the first kind. Returns (exit code, stdout, stderr, summary.json, sent per
    topic)."""
    # the forger is a declared listener: step 0 waits until its reader of the state is
    # matched, so its process is known to the stack's before the run begins, and its
    # publishers, made once the start's check is past (step 0 is out), match at once
    extra = tmp_path / 'forger_listens.yaml'
    extra.write_text('plant:\n  ros__parameters:\n    listener_nodes: [forger]\n')
    cmd = [sys.executable, '-m', 'amb_ros.cli.run', '--duration', str(STEPS * DT_NS * 1e-9),
           '--config', default_config(), '--config', str(extra),
           '--namespace', ns, '--out', str(tmp_path / 'runs'), '--record',
           str(tmp_path / 'bag'), '--quiet', '--no-plots'] + (['--processes'] if processes
                                                                else [])
    run = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    sent = dict.fromkeys(STEPPED, 0)
    seen = {}
    try:
        node = Node('forger', namespace=ns, context=ctx)
        # the latest message of each stepped topic, taken without an executor from a
        # reader of depth 1: the forger keeps up with the loop however slow it is
        subs = {t: hidden_subscription(node, JointState, t, LATEST) for t in STEPPED}
        clock = hidden_subscription(node, Clock, NAMES['clock'], LATEST)
        pubs = {}            # made once step 0 is out: the start's check would refuse them
        stage = 0
        while run.poll() is None:
            time.sleep(0.005)
            for t, sub in subs.items():
                while (got := sub.handle.take_message(JointState, True)) is not None:
                    seen[t] = got[0]
            if not pubs and 'amb/rotor/state' in seen:     # the plant's step 0 waited for it
                pubs = {t: node.create_publisher(JointState, t, QOS) for t in STEPPED}
            if 'amb/rotor/state' not in seen or not pubs:
                continue
            # every subscriber of the topic (the stack's, this node's) matched
            if len(seen) < len(STEPPED) or any(
                    p.get_subscription_count() < len(node.get_subscriptions_info_by_topic(
                        p.topic_name)) for p in pubs.values()):
                continue
            k = stamp_of(seen['amb/rotor/state']) // DT_NS
            if stage < 2 and k >= (SINGLE_AT, BURST_AT)[stage]:
                for t, names in STEPPED.items():
                    for j, kind in enumerate(kinds if stage == 0 else [kinds[0]] * BURST):
                        pubs[t].publish(_forge(kind, names, k, seen[t]))
                        sent[t] += 1
                        if j % CHUNK == CHUNK - 1:
                            _stack_moved_on(run, clock)
                stage += 1
        out, err = run.communicate(timeout=300)
    finally:
        if run.poll() is None:
            run.kill()
        rclpy.try_shutdown(context=ctx)
    assert all(n == len(kinds) + BURST for n in sent.values()), (
        'the forger did not send all: %s, saw %s' % (sent, {
            t: stamp_of(r) // DT_NS for t, r in seen.items()}), out[-2000:], err[-2000:])
    folders = sorted((tmp_path / 'runs').iterdir())
    summary = json.loads((folders[-1] / 'summary.json').read_text())
    return run.returncode, out, err, summary, sent


def _verdict_kept(tmp_path, code, out, err, summary, sent, kinds):
    assert code == 0, out + err
    assert 'result                    OK' in out and 'INCOMPLETE' not in out, out
    line = next(ln for ln in out.splitlines() if ln.startswith("not the stack's messages"))
    for t in JUDGED:
        integ = summary['bag_integrity'][t.name]
        assert integ['marked'], (t.name, integ)
        # the stack's own stream whole: every step 0..STEPS, nothing set aside from it
        assert integ['steps'] == STEPS + 1 and integ['missing_steps'] == 0, (t.name, integ)
        # the stack may send a step twice, the same values: the plant re-publishes a step
        # still unanswered after 0.25 s of wall time (a loaded machine), a node answers a
        # repeated message again (a replay); never other values
        assert integ['invalid'] == integ['out_of_sequence'] == integ['conflicting'] == 0, (
            t.name, integ)
        # every forgery counted, as what a receiver would call it
        want = {k: 1 for k in kinds}
        want[kinds[0]] += BURST
        assert integ['foreign'] == want, (t.name, integ['foreign'])
        assert '%s: ' % t.name in line, line
    # the topics the summary does not judge are marked too
    foreign = Foreign()
    own = read_bag(str(tmp_path / 'bag'), ['amb/sensor/current', 'amb/sensor/keyphasor'],
                   foreign)
    for t in ('amb/sensor/current', 'amb/sensor/keyphasor'):
        assert t in foreign.marked and len(foreign.messages[t]) == sent[t], t
        assert len({s for s, _ in own[t]}) == STEPS + 1, t     # a step sent twice is one


@pytest.mark.parametrize('kind', ['out of range', 'stale', 'future', 'not finite',
                                  'wrong shape', 'copy'])
def test_a_forgery_every_node_refuses_never_changes_the_verdict(tmp_path, kind):
    ns = 'forged_' + kind.replace(' ', '_')
    code, out, err, summary, sent = run_forged(tmp_path, ns, [kind])
    _verdict_kept(tmp_path, code, out, err, summary, sent, [kind])


def test_across_processes_the_recorder_tells_the_stack_by_its_publishers_gids(tmp_path):
    """--processes: the recorder (in amb-run) reads every topic through DDS and tells
    the stack's messages by the GID of their publisher, the topic's owner node."""
    kinds = ['out of range', 'stale', 'future', 'not finite', 'wrong shape', 'copy']
    code, out, err, summary, sent = run_forged(tmp_path, 'forged_processes', kinds,
                                               processes=True)
    _verdict_kept(tmp_path, code, out, err, summary, sent, kinds)
