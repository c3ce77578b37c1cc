"""The core engine (amb_ros.engine.core): the stations the nodes wrap, stepped without
DDS, write the bag the node graph writes, message for message."""
import os
import subprocess
import sys

import pytest

from amb_ros.bag import read_bag
from amb_ros.engine.core import CoreStack
from amb_ros.interfaces import BY_KEY
from amb_ros.cli.run import InProcessStack
from amb_ros.stack import load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', 'config')
STEPPED = ('clock', 'state', 'coil_current', 'sensor_position', 'sensor_current',
           'keyphasor', 'axial_voltage', 'radial_voltage', 'trip')


def raw_messages(bag):
    """{topic: [serialized bytes]} of the stepped topics and the trips."""
    from pathlib import Path

    from rosbags.rosbag2 import Reader
    out = {}
    with Reader(Path(bag)) as r:
        for c, _, raw in r.messages():
            out.setdefault(c.topic, []).append(bytes(raw))
    return {t: out.get('/' + BY_KEY[t].name, []) for t in STEPPED}


def both(cfg, tmp_path):
    core = CoreStack(cfg, tmp_path / 'core')
    try:
        core.run()
    finally:
        core.close()
    graph = InProcessStack(cfg, tmp_path / 'graph', True)
    try:
        assert graph.spin_until(lambda: graph.plant.finished, 120)
        graph.drain()
        final = graph.plant.final()
    finally:
        graph.close()
    return core, final


@pytest.mark.parametrize('files', [
    ['default.yaml'], ['default.yaml', 'faults/probe_open.yaml'],
    ['default.yaml', 'faults/blade_loss.yaml'], ['voronkov_1991.yaml'],
    ['unbalance_force_free.yaml']])
def test_the_core_engines_bag_is_the_graphs(tmp_path, files):
    """The default scenario, a probe failure (trips), a blade loss (the current ramp),
    the 1991 model and law, unbalance control on the keyphasor."""
    cfg = load_stack([os.path.join(CONFIG, f) for f in files])
    cfg['plant']['duration'] = 0.3
    scenario = len(files) > 1
    n = int(round(0.3 / cfg['plant']['dt'])) + 1
    core, final = both(cfg, tmp_path)
    a, b = raw_messages(tmp_path / 'core'), raw_messages(tmp_path / 'graph')
    for t in STEPPED:
        assert a[t] == b[t], (t, len(a[t]), len(b[t]))
    assert len(a['state']) == n and len(a['axial_voltage']) == n
    assert (len(a['trip']) > 0) == bool(scenario)
    assert core.final()['positions'] == final['positions']
    assert core.final()['last_contact_step'] == final['last_contact_step']
    # the injected faults are on diagnostics, named as the nodes name them
    diag = read_bag(str(tmp_path / 'core'), ['diagnostics']).get('diagnostics', [])
    names = [s.name for _, m in diag for s in m.status]
    if scenario:
        assert any(n.endswith('/fault') for n in names), names


def test_amb_run_with_the_core_engine_writes_the_run_folder_and_refuses_what_needs_dds(
        tmp_path):
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--engine', 'core', '--duration',
                        '0.3', '--out', str(tmp_path), '--quiet'], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert 'core engine (no DDS)' in r.stdout and 'result                    OK' in r.stdout
    run = next(tmp_path.iterdir())
    assert (run / 'bag').is_dir() and (run / 'plots' / 'orbit.png').is_file()
    for extra in (['--processes'], ['--mode', 'realtime'], ['--nodes', 'plant']):
        r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--engine', 'core',
                            '--out', str(tmp_path / 'x')] + extra, capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 2, (extra, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and '--engine core' in lines[0], lines


def test_a_commissioning_sweep_in_the_core_engine_measures_the_computed_margin(tmp_path):
    """config/commissioning.yaml (a stepped sine on xa, ISO 14839-3) through the core
    engine: amb-analyze measures the sensitivity from its bag, as from the graph's,
    and finds the computed peak |S|."""
    import json
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config',
                        os.path.join(CONFIG, 'commissioning.yaml'), '--engine', 'core',
                        '--quiet', '--no-monitor', '--out', str(tmp_path)], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    run = next(tmp_path.iterdir())
    m = subprocess.run([sys.executable, '-m', 'amb_ros.cli.analyze', 'sensitivity', '--measure',
                        str(run), '--json'], capture_output=True, text=True, timeout=300)
    assert m.returncode == 0, m.stderr
    out = json.loads(m.stdout)
    assert out['axis'] == 'xa' and abs(out['peak_difference_db']) < 0.05, out
