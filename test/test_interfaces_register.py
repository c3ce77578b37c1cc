"""A node added to the registry (``interfaces.register``) is part of every table derived
from it, and both graph stacks start it: the in-process stack and ``--processes``
(``test/throwaway_node.py``: a listener of the state, so the plant waits for it)."""
import os

import pytest

from amb_ros import interfaces, params
from amb_ros.interfaces import NodeSpec
from amb_ros.stack import load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')
SPEC = NodeSpec('counter', 'throwaway_node', 'Counter', 'main', 'throwaway_node:SCHEMA',
                'counts the state messages (a test)', rank=1, listens=True)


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
