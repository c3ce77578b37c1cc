"""amb_ros.layouts: the shipped Foxglove and PlotJuggler layouts are the registry's, parse
as each tool reads them, and every message path, topic and series they name resolves
against a real run's bag: its MCAP schema records (Foxglove) and its messages as
PlotJuggler's ROS parser names them."""
import json
import re
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import pytest

from amb_ros import layouts
from amb_ros.interfaces import BY_KEY, BY_NAME

from core_runs import scenario

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / 'layouts'


def shipped(name):
    return (SHIPPED / name).read_text()


def test_the_shipped_layouts_are_generated_from_the_registry():
    for name, text in layouts.texts().items():
        assert shipped(name) == text, (
            'layouts/%s is stale: python -m amb_ros.layouts' % name)


def test_a_new_channel_order_or_name_changes_the_layouts(monkeypatch):
    """The shipped files fail the test above when the registry's channels change and they
    were not regenerated: Foxglove's indices follow the order, PlotJuggler's series
    (addressed by name, as its ROS parser names them) the names."""
    state = BY_KEY['state']
    order = ('yb', 'xb', 'ya', 'xa', 'z', 'spin')
    monkeypatch.setitem(layouts.BY_KEY, 'state', replace(state, names=order))
    new = layouts.texts()
    assert new[layouts.FOXGLOVE_FILE] != shipped(layouts.FOXGLOVE_FILE)
    assert new[layouts.PLOTJUGGLER_FILE] == shipped(layouts.PLOTJUGGLER_FILE)
    monkeypatch.setattr(layouts, 'AXES', ('z', 'x_a') + layouts.AXES[2:])
    for key, t in (('state', state), ('sensor_position', BY_KEY['sensor_position'])):
        monkeypatch.setitem(layouts.BY_KEY, key, replace(t, names=('z', 'x_a') + t.names[2:]))
    renamed = layouts.texts(injection_axis='xa')
    assert renamed[layouts.PLOTJUGGLER_FILE] != shipped(layouts.PLOTJUGGLER_FILE)
    assert '/amb/rotor/state/x_a/position' in renamed[layouts.PLOTJUGGLER_FILE]
    fox = json.loads(new[layouts.FOXGLOVE_FILE])
    orbit_a = fox['configById']['Plot!amb-run-0']['paths'][0]
    assert orbit_a['value'] == '/amb/rotor/state.position[%d]' % order.index('ya')
    assert orbit_a['xValuePath'] == '/amb/rotor/state.position[%d]' % order.index('xa')


def _tree_ids(node):
    if isinstance(node, str):
        return [node]
    assert set(node) >= {'first', 'second', 'direction'}, node
    assert node['direction'] in ('row', 'column')
    return _tree_ids(node['first']) + _tree_ids(node['second'])


def test_the_foxglove_layout_has_the_form_foxglove_imports():
    import foxglove.layouts as fl
    doc = json.loads(shipped(layouts.FOXGLOVE_FILE))
    assert set(doc) == {'configById', 'layout', 'globalVariables', 'userNodes',
                        'playbackConfig'}
    panel_types = {json.loads(cls(config=None).to_json())['panelType']
                   for cls in (fl.PlotPanel, fl.StateTransitionsPanel)}
    tab = doc['configById'][doc['layout']]
    assert doc['layout'].startswith('Tab!')
    ids = []
    for t in tab['tabs']:
        ids += _tree_ids(t['layout'])
    assert sorted(ids) == sorted(k for k in doc['configById'] if k != doc['layout'])
    for pid in ids:
        assert pid.split('!')[0] in panel_types, pid
        assert doc['configById'][pid]['foxglovePanelTitle'], pid
    assert [t['title'] for t in tab['tabs']] == ['run', 'commissioning']


def test_the_plotjuggler_layout_has_the_form_plotjuggler_reads():
    root = ET.fromstring(shipped(layouts.PLOTJUGGLER_FILE))
    assert root.tag == 'root'
    tw = root.find('tabbed_widget')
    assert tw is not None and tw.get('parent') == 'main_window'
    tabs = tw.findall('Tab')
    assert [t.get('tab_name') for t in tabs] == ['run', 'commissioning']
    for split in root.iter('DockSplitter'):
        kids = [k for k in split if k.tag in ('DockSplitter', 'DockArea')]
        assert int(split.get('count')) == len(kids) == len(split.get('sizes').split(';'))
        assert split.get('orientation') in ('-', '|')
        assert abs(sum(map(float, split.get('sizes').split(';'))) - 1.0) < 1e-5
    for area in root.iter('DockArea'):
        plot = area.find('plot')
        assert area.get('name') and plot is not None
        assert plot.get('mode') in ('TimeSeries', 'XYPlot')
        curves = plot.findall('curve')
        assert curves
        for c in curves:
            assert c.get('name') and re.fullmatch('#[0-9a-f]{6}', c.get('color'))
            assert (c.get('curve_x') is not None) == (plot.get('mode') == 'XYPlot')


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    """A real run's bag: the core engine (the same bag as the graph's, message for
    message: test_engine) on the commissioning scenario with the sweep from t = 0, so
    that the injection topic is in it too."""
    from amb_ros.engine.core import CoreStack
    cfg = scenario(['commissioning.yaml'], 0.03,
                   radial_controller={'injection.start': 0.0})
    path = tmp_path_factory.mktemp('layouts') / 'bag'
    st = CoreStack(cfg, path)
    try:
        st.run()
    finally:
        st.close()
    return path


def _schemas(path):
    """{topic: (type, {type: [(field type, name)]})} from the bag's schema records."""
    from rosbags.rosbag2 import Reader
    out = {}
    with Reader(path) as r:
        for c in r.connections:
            out[c.topic] = (c.msgtype, _parse_ros2msg(c.msgtype, c.msgdef.data))
    return out


def _parse_ros2msg(main, text):
    """The fields of every type in a ros2msg schema (rosbag2's concatenated form)."""
    defs, name = {}, main.replace('/msg/', '/')
    for block in re.split(r'^=+\s*$', text, flags=re.M):
        lines = [ln.split('#')[0].strip() for ln in block.splitlines()]
        lines = [ln for ln in lines if ln]
        if lines and lines[0].startswith('MSG: '):
            name, lines = lines[0][5:].strip(), lines[1:]
        defs[name] = [tuple(ln.split()[:2]) for ln in lines if '=' not in ln]
    return defs


def _resolve(defs, typ, chain):
    """The type reached through ``chain`` of (field, index or filter) from ``typ``."""
    for field, sub in chain:
        fields = dict((n, t) for t, n in defs[typ])
        assert field in fields, (typ, field)
        t = fields[field]
        if sub is not None:
            assert t.endswith('[]'), (typ, field)
            t = t[:-2]
        typ = t
    return typ


_STEP = re.compile(r'\.([a-z_]+)(\[(\d+|:)\])?(\{([a-z_]+)=="([^"]*)"\})?')


def _paths(doc):
    for pid, cfg in doc['configById'].items():
        for p in cfg.get('paths', ()):
            yield pid, p.get('label', ''), p['value']
            if 'xValuePath' in p:
                yield pid, p.get('label', ''), p['xValuePath']
        if 'xAxisPath' in cfg:
            yield pid, '', cfg['xAxisPath']['value']


def test_every_foxglove_path_resolves_against_the_bags_schemas(bag):
    schemas = _schemas(bag)
    doc = json.loads(shipped(layouts.FOXGLOVE_FILE))
    seen = set()
    for pid, label, path in _paths(doc):
        topic, rest = path.split('.', 1)
        assert topic in schemas, (pid, path)
        typ, defs = schemas[topic]
        chain, filters = [], []
        for m in _STEP.finditer('.' + rest):
            chain.append((m.group(1), m.group(3)))
            if m.group(5):
                filters.append((m.group(5), m.group(6)))
        assert ''.join(m.group(0) for m in _STEP.finditer('.' + rest)) == '.' + rest, path
        leaf = _resolve(defs, typ.replace('/msg/', '/'), chain)
        t = BY_NAME[topic.lstrip('/')]
        if t.type.endswith('JointState'):
            assert leaf == 'float64' and len(chain) == 1, path
            idx = int(chain[0][1])
            names = t.names or ('xa',)                # the injection: the swept axis
            assert idx < len(names), path
            title = doc['configById'][pid]['foxglovePanelTitle']
            if t.names:                               # the channel named where it is shown
                assert names[idx] in label or names[idx] in title, (path, label, title)
        else:
            assert leaf == 'string', path
            assert filters and filters[0][0] == 'name', path
        seen.add(topic)
    assert seen == {'/' + BY_KEY[k].name for k in (
        'state', 'sensor_position', 'coil_current', 'axial_voltage', 'radial_voltage',
        'keyphasor', 'diagnostics', 'injection')}


def _plotjuggler_series(path):
    """The numeric series PlotJuggler's ROS parser makes of a bag's messages: a
    JointState's /topic/<name>/<position|velocity|effort> per named channel, a
    DiagnosticArray's /topic/<hardware_id>/<status>/level (ParserROS)."""
    from rosbags.rosbag2 import Reader

    from amb_ros.bag import typestore
    ts = typestore()
    out = set()
    with Reader(path) as r:
        for c, _, raw in r.messages():
            msg = ts.deserialize_cdr(raw, c.msgtype)
            if c.msgtype.endswith('JointState'):
                for field in ('position', 'velocity', 'effort'):
                    vals = getattr(msg, field)
                    for name in msg.name[:len(vals)]:
                        out.add('%s/%s/%s' % (c.topic, name, field))
            elif c.msgtype.endswith('DiagnosticArray'):
                for s in msg.status:
                    out.add('%s/%s/%s/level' % (c.topic, s.hardware_id, s.name))
    return out


def test_every_plotjuggler_curve_is_a_series_of_the_bag(bag):
    series = _plotjuggler_series(bag)
    root = ET.fromstring(shipped(layouts.PLOTJUGGLER_FILE))
    for c in root.iter('curve'):
        if c.get('curve_x'):
            names = (c.get('curve_x'), c.get('curve_y'))
        else:
            names = (c.get('name'),)
        for n in names:
            if n.startswith('/diagnostics/'):
                continue                 # the monitor's: test_viewers, on the graph's bag
            assert n in series, n


def test_a_namespace_moves_every_topic_of_both_layouts(tmp_path):
    assert layouts.main(['--namespace', 'rig2', '--out', str(tmp_path)]) == 0
    doc = json.loads((tmp_path / layouts.FOXGLOVE_FILE).read_text())
    paths = [p for _, _, p in _paths(doc)]
    assert paths and all(p.startswith('/rig2/') for p in paths)
    root = ET.parse(tmp_path / layouts.PLOTJUGGLER_FILE).getroot()
    names = [c.get(k) for c in root.iter('curve') for k in ('name', 'curve_x', 'curve_y')
             if c.get(k, '').startswith('/')]
    assert names and all(n.startswith('/rig2/') for n in names)


def test_the_voltage_plots_show_the_configs_limits(tmp_path):
    cfg = tmp_path / 'limits.yaml'
    cfg.write_text('/**:\n  ros__parameters:\n    radial_bearing: {v_max: 48.0, v_min: 0.0}\n')
    assert layouts.main(['--config', str(cfg), '--out', str(tmp_path)]) == 0
    doc = json.loads((tmp_path / layouts.FOXGLOVE_FILE).read_text())
    radial = [c for c in doc['configById'].values()
              if c.get('foxglovePanelTitle', '').startswith('radial voltages')]
    assert len(radial) == 1 and (radial[0]['minYValue'], radial[0]['maxYValue']) == (0.0, 48.0)
    root = ET.parse(tmp_path / layouts.PLOTJUGGLER_FILE).getroot()
    lim = [a.find('plot/limitY') for a in root.iter('DockArea')
           if a.get('name').startswith('radial voltages')]
    assert [(float(x.get('min')), float(x.get('max'))) for x in lim] == [(0.0, 48.0)]


@pytest.mark.parametrize('args, words', [
    (['--namespace', '9bad'], 'is not a ROS namespace'),
    (['--config', '/nonexistent/x.yaml'], 'no such config file')])
def test_bad_input_is_one_line(args, words, capsys, tmp_path):
    assert layouts.main(args + ['--out', str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1, err
