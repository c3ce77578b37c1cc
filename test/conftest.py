"""Shared fixtures. ROS tests run on their own ROS_DOMAIN_ID, localhost only."""
import os

import pytest

os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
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
# `graph` (real rclpy and Fast DDS, stacks, amb-run as a subprocess). `./amb test` runs
# both; `./amb test -m core` only what needs no middleware, in seconds.
_GRAPH = ('rclpy', 'InProcessStack', 'amb_ros.run', 'subprocess', 'param_client')
_kind_of_module = {}


def _kind(module):
    path = getattr(module, '__file__', None)
    if path not in _kind_of_module:
        with open(path, encoding='utf-8') as f:
            src = f.read()
        _kind_of_module[path] = 'graph' if any(w in src for w in _GRAPH) else 'core'
    return _kind_of_module[path]


def pytest_collection_modifyitems(config, items):
    for item in items:
        item.add_marker(getattr(pytest.mark, _kind(item.module)))
