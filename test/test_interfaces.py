"""The registry (amb_ros.interfaces) against what is real: the graph a stack built
from it makes, the executables, the params sections."""
import os
import time

from amb_ros.interfaces import (BUILD_ORDER, NODE, NODES, STACK, SUBSCRIBERS, TOPICS, TOOLS,
                                graph_mermaid)
from amb_ros.cli.run import InProcessStack
from amb_ros.stack import load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')


def test_every_node_and_topic_derives_from_the_registry():
    from amb_ros import executables, params
    assert params.NODES == [n.name for n in NODES]
    assert set(params.NODE_SCHEMAS) == set(NODE)
    assert {k: v for k, v in executables.TARGETS.items() if k in NODE} == {
        n.name: n.target for n in NODES}
    assert set(executables.TARGETS) == set(NODE) | set(TOOLS)
    assert BUILD_ORDER[-1] == 'plant'           # every listener exists before the first step
    for t in TOPICS:
        assert not t.owner or t.owner in NODE, t
    for key, subs in SUBSCRIBERS.items():
        assert set(subs) <= set(NODE), key
    text = graph_mermaid()
    for n in NODES:
        assert n.name == 'recorder' or n.join or '%s([%s])' % (n.name, n.name) in text
    # a node that holds what it takes hands it on when the run's end asks (its flush())
    holders = [n.name for n in NODES if n.holds]
    assert 'monitor' in holders and 'foxglove' in holders and 'recorder' not in holders
    for n in NODES:
        assert callable(getattr(n.load(), 'flush', None)) == n.holds, n.name


def test_the_graph_of_a_stack_is_the_registry(tmp_path):
    """Built from the registry, the in-process stack listening through DDS (as its nodes
    do under ``ros2 run``) has exactly the publishers and the subscribers the registry
    names on every stepped topic (and the docs' picture). (With its in-process bus the
    listeners leave the topics a loop node takes: test_bus.py.)"""
    cfg = load_stack(DEFAULT)
    st = InProcessStack(cfg, tmp_path / 'bag', monitor=True, bus=False)
    try:
        assert set(st.nodes) == set(STACK)
        node = st.nodes['monitor']
        want = {t.key: set(SUBSCRIBERS[t.key]) for t in TOPICS if t.key in SUBSCRIBERS}
        got = {}
        t_end = time.monotonic() + 20.0
        while time.monotonic() < t_end:
            time.sleep(0.05)           # the graph needs no spinning: nothing runs
            got = {}
            for t in TOPICS:
                if t.key not in want:
                    continue
                fqn = '/' + t.name
                subs = {i.node_name for i in node.get_subscriptions_info_by_topic(fqn)}
                pubs = {i.node_name for i in node.get_publishers_info_by_topic(fqn)}
                got[t.key] = ({s for s in subs if not s.startswith('_')}, pubs)
            if all(got[k][0] == want[k] for k in want):
                break
        for t in TOPICS:
            if t.key in want:
                subs, pubs = got[t.key]
                assert subs == want[t.key], (t.name, subs, want[t.key])
                assert pubs == {t.owner}, (t.name, pubs)
    finally:
        st.close()
