"""A node added to the registry (``interfaces.register``) is part of every table derived
from it, both graph stacks start it (the in-process stack and ``--processes``) and the
core engine steps its station (``test/throwaway_node.py``: a listener of the state, so
the plant waits for it)."""
import os

import pytest

from amb_ros import interfaces, params
from amb_ros.interfaces import NodeSpec
from amb_ros.stack import load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')
SPEC = NodeSpec('counter', 'throwaway_node', 'Counter', 'main', 'throwaway_node:SCHEMA',
                'counts the state messages (a test)', rank=1, listens=True,
                station='throwaway_node:CounterStation')


def _config(marker, duration=0.05):
    cfg = load_stack(DEFAULT)
    cfg['plant']['duration'] = duration
    cfg['counter']['marker'] = str(marker)
    return cfg


def test_a_registered_node_enters_every_derived_table_and_leaves_again():
    from amb_ros.cli.run import processes
    with interfaces.register(SPEC):
        assert 'counter' in interfaces.NODE and 'counter' in interfaces.STACK
        assert interfaces.BUILD_ORDER[-1] == 'plant'
        assert 'counter' in processes.PROCESS_NODES
        assert 'counter' in params.NODES and 'marker' in params.NODE_SCHEMAS['counter'].entries
        assert 'dt' in params.NODE_SCHEMAS['counter'].entries        # the shared ones too
        cfg = load_stack(DEFAULT)
        assert cfg['counter']['marker'] == ''
    assert 'counter' not in interfaces.NODE and 'counter' not in params.NODES
    assert 'counter' not in processes.PROCESS_NODES
    with pytest.raises(ValueError, match='the name is taken'):
        interfaces.register(NodeSpec('plant', 'x', 'X', 'main', 'PLANT', '', rank=1))


def test_the_in_process_stack_starts_a_registered_node(tmp_path):
    from amb_ros.cli.run import InProcessStack
    marker = tmp_path / 'count'
    with interfaces.register(SPEC):
        cfg = _config(marker)
        st = InProcessStack(cfg, None, monitor=False)
        try:
            assert 'counter' in st.nodes
            assert st.spin_until(lambda: st.plant.finished, 60)
            st.drain()
            steps = st.plant.k
        finally:
            st.close()
    # a listener the plant waited for: it saw every step from the first (the state of
    # the last step, published as the plant finishes, may come after the stop)
    assert steps <= int(marker.read_text()) <= steps + 1


def test_processes_start_a_registered_node_as_a_child(tmp_path, monkeypatch):
    from amb_ros.cli.run.processes import run_processes

    class Stop:
        signum = None
        late_fault = None
    monkeypatch.setenv('PYTHONPATH', HERE + os.pathsep + os.environ.get('PYTHONPATH', ''))
    marker = tmp_path / 'count'
    with interfaces.register(SPEC):
        cfg = _config(marker)
        steps, _, fault, k_end, _, _ = run_processes(cfg, tmp_path, None, False, Stop(),
                                                     lambda k, n: None)
    assert fault is None, fault
    assert (tmp_path / 'counter.log').exists()
    assert k_end <= int(marker.read_text()) <= k_end + 1


@pytest.mark.parametrize('compiled', [True, False])
def test_the_core_engine_steps_a_registered_node_s_station(tmp_path, monkeypatch, compiled):
    """The station of the registered node is handed every state message, the compiled
    step then leaves the steps to the stations (it does not hand messages out), and the
    run is the one without the node: the same final state."""
    from amb_ros.engine.core import CoreStack
    from amb_ros.engine.fused import covers
    monkeypatch.syspath_prepend(HERE)
    marker = tmp_path / 'count'
    with interfaces.register(SPEC):
        cfg = _config(marker, duration=0.02)
        st = CoreStack(cfg, compiled=compiled)
        assert [n for n, _ in st.listeners] == ['counter']
        assert 'counter' in covers(st)
        try:
            st.run()
        finally:
            st.close()
    alone = CoreStack({k: v for k, v in cfg.items() if k != 'counter'})
    alone.run()
    alone.close()
    assert st.fault is None and st.plant.k == round(0.02 / cfg['plant']['dt'])
    assert int(marker.read_text()) == st.plant.k + 1          # steps 0 .. k_end
    assert st.final()['positions'] == alone.final()['positions']


class _Bad:
    topics = ('rotor',)

    def __init__(self, params, name, say):
        pass

    def take(self, key, stamp_ns, raw):
        pass

    def close(self):
        pass


class _NoListener:
    def __init__(self, params, name, say):
        pass


@pytest.mark.parametrize('station, message', [
    ('_Bad', r"the station of node counter takes topic 'rotor': not a topic key "
             r"\(clock, state,"),
    ('_NoListener', r'the station of node counter is not a listener station: it needs '
                    r'`topics`')])
def test_a_station_that_is_no_listener_or_takes_no_topic_is_named(monkeypatch, station,
                                                                     message):
    """A registered station without ``topics``, ``take`` and ``close``, or naming a topic
    key that does not exist: one line naming the node and what is allowed."""
    from amb_ros.engine.core import CoreStack
    monkeypatch.syspath_prepend(HERE)
    bad = NodeSpec('counter', 'throwaway_node', 'Counter', 'main', 'throwaway_node:SCHEMA',
                   'a test', rank=1, station='test_interfaces_register:' + station)
    with interfaces.register(bad):
        with pytest.raises(ValueError, match=message):
            CoreStack(_config('', duration=0.01))
