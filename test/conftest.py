"""Shared fixtures. ROS tests run on their own ROS_DOMAIN_ID, localhost only."""
import os

import pytest

if not os.environ.get('ROS_DOMAIN_ID', '').strip():          # unset or empty: our own
    os.environ['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 100)
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
# amb-run's look for another stack before it starts (AMB_DISCOVERY_WAIT, 1.5 s by
# default: discovery across hosts) is idle time in every graph run a test starts; on a
# test's own domain, localhost only, nothing foreign is there to find unless the test
# puts it there, and the tests that do (test_ros_citizen, test_across_hosts) set the
# wait they need (or the default) themselves
os.environ.setdefault('AMB_DISCOVERY_WAIT', '0.3')
# pytest-xdist workers (gw0, gw1, ...) each get a domain of their own next to the run's,
# so that two workers' stacks (same namespace, same topics) never meet
_worker = os.environ.get('PYTEST_XDIST_WORKER', '')
if _worker.startswith('gw') and _worker[2:].isdigit():
    os.environ['ROS_DOMAIN_ID'] = str(101 + (int(os.environ['ROS_DOMAIN_ID']) - 101 + 1 +
                                             int(_worker[2:])) % 100)


def pytest_sessionstart(session):
    """The core engine's compiled step compiled once, before xdist starts its workers
    (they then load it from numba's cache instead of both compiling it, a minute on a
    small machine, inside whichever tests come first)."""
    if hasattr(session.config, 'workerinput'):
        return                                   # a worker: the controller did it
    from amb_ros.engine.core import compile_once
    compile_once()


@pytest.fixture
def ros_context():
    """One private rclpy Context per test (as rclpy's own test_executor.py does)."""
    rclpy = pytest.importorskip('rclpy') if os.environ.get('AMB_ALLOW_NO_ROS') else \
        __import__('rclpy')
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


# What a test needs: `core` (physics, laws, analyses, config: no DDS, no process) or
# `graph` (real rclpy and Fast DDS, stacks, amb-run as a subprocess), per test: a test
# is `graph` when its own source, or that of a function of its module it calls (at any
# depth), names one of _GRAPH, or it takes the `ros_context` fixture. `./amb test` runs
# both; `./amb test -m core` only what needs no middleware.
_GRAPH = ('rclpy', 'InProcessStack', 'amb_ros.cli.run', 'subprocess', 'param_client',
          'amb_ros.nodes', 'Node(', 'run_stack')         # test_stack's graph runs
_modules = {}


def _functions(path):
    """{top-level function name: (uses a graph word itself, names it references)}."""
    if path not in _modules:
        import ast
        with open(path, encoding='utf-8') as f:
            src = f.read()
        tree = ast.parse(src)
        # a graph word imported at the top: a name bound to it is graph too
        bound = set()
        for n in tree.body:
            if isinstance(n, (ast.Import, ast.ImportFrom)) and any(
                    w in ast.get_source_segment(src, n) for w in _GRAPH):
                bound |= {(a.asname or a.name).split('.')[0] for a in n.names}
        out = {}
        for n in tree.body:
            if isinstance(n, (ast.FunctionDef, ast.ClassDef)):
                seg = ast.get_source_segment(src, n)
                names = {x.id for x in ast.walk(n) if isinstance(x, ast.Name)}
                out[n.name] = (any(w in seg for w in _GRAPH) or bool(names & bound), names)
        _modules[path] = out
    return _modules[path]


def _kind(item):
    if 'ros_context' in getattr(item, 'fixturenames', ()):
        return 'graph'
    funcs = _functions(item.module.__file__)
    todo = [getattr(item, 'originalname', None) or item.name] + list(
        getattr(item, 'fixturenames', ()))          # a fixture of the module counts too
    seen = set()
    while todo:
        name = todo.pop()
        if name in seen or name not in funcs:
            continue
        seen.add(name)
        graph, names = funcs[name]
        if graph:
            return 'graph'
        todo.extend(names & set(funcs))
    return 'core'


def pytest_collection_modifyitems(config, items):
    for item in items:
        item.add_marker(getattr(pytest.mark, _kind(item)))
