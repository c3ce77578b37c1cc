"""The Foxglove and PlotJuggler layouts of a run, generated from the registry.

``layouts/amb_ros.foxglove.json`` (Foxglove's layout file: ``configById``, ``layout``,
``globalVariables``, ``userNodes``, ``playbackConfig``; each panel's config built
with the Foxglove SDK's typed configs, ``foxglove.layouts``) and
``layouts/amb_ros.plotjuggler.xml`` (PlotJuggler's: ``tabbed_widget``, ``Tab``,
``DockSplitter``, ``DockArea``, ``plot``, ``curve``) show the same panels, for a run's
bag and for the live graph alike (the same topics): the orbit of each bearing (x
against y, truth and measured), the axial position, the coil currents, the voltages
with the amplifiers' limits as the plot's y range, the shaft speed (keyphasor and
truth), the monitor's levitation and orbit zone, and on a second tab the ISO 14839-3
injection of a commissioning run.

A channel is addressed as each tool addresses a ``JointState``: Foxglove by index
(``/amb/rotor/state.position[1]``, the channel's name in the series label and the
panel title), PlotJuggler by name (its ROS parser makes one series per channel,
``/amb/rotor/state/xa/position``). The indices and names come from
``interfaces.TOPICS``, so a new channel order regenerates both (a test compares
the shipped files with this module's output).

The shipped files are for the root namespace. A stack under ``--namespace rig2``
(or ``__ns:=/rig2``) has its topics under ``/rig2``; Foxglove's variables can slice and
filter a message path but cannot name its topic, so the namespace is this
generator's variable: ``python -m amb_ros.layouts --namespace rig2 --out DIR``.

No rclpy: the registry, the schema's defaults (the amplifiers' limits) and the SDK's
layout types.
"""
import argparse
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from amb_ros.interfaces import BY_KEY
from amb_ros.model.channels import AXES

FOXGLOVE_FILE = 'amb_ros.foxglove.json'
PLOTJUGGLER_FILE = 'amb_ros.plotjuggler.xml'
LAYOUT_DIR = Path(__file__).resolve().parent.parent / 'layouts'
COLORS = ('#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2',
          '#7f7f7f', '#bcbd22', '#17becf')
# the monitor's statuses drawn as state transitions: (status name, what, key or '')
STATUSES = (('amb_ros/levitation', 'levitation', ''), ('amb_ros/orbit', 'orbit zone', 'zone'),
            ('amb_ros/margin', 'computed margin', ''), ('amb_ros/protection', 'protection', ''))
HARDWARE_ID = 'amb_ros'
SPIN = 'spin'                  # the state's shaft channel: angle, speed


def _limits(config):
    """(v_min, v_max) of the axial and of the radial amplifiers [V]: the schema's
    defaults, or the ``/**`` values of the params file ``config``."""
    from amb_ros.params import SHARED
    vals = {k: e[0] for k, e in SHARED.entries.items()}
    if config:
        from amb_ros.stack import load_stack
        vals.update(load_stack(config)['plant'])
    return {b: (vals[b + '_bearing.v_min'], vals[b + '_bearing.v_max'])
            for b in ('axial', 'radial')}


class Channel:
    """One channel of a stepped topic: ``topic`` (resolved), ``field`` of the JointState,
    ``index`` into it and ``name`` (the registry's)."""

    def __init__(self, key, field, name, namespace):
        t = BY_KEY[key]
        self.field, self.name = field, name
        self.index = t.names.index(name) if t.names else 0
        self.topic = resolve(t.name, namespace)

    @property
    def foxglove(self):
        return '%s.%s[%d]' % (self.topic, self.field, self.index)

    @property
    def plotjuggler(self):
        return '%s/%s/%s' % (self.topic, self.name, self.field)


def resolve(name, namespace='/'):
    """The absolute topic of relative ``name`` under ``namespace``."""
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    return '%s/%s' % (ns, name)


def panels(namespace='/', config=None, injection_axis='xa'):
    """The layout as data, for both tools: [(tab, [panel])], each panel a dict with
    ``title``, ``kind`` ('time' or 'xy'), ``series`` [(label, Channel[, x Channel])],
    ``y`` (fixed y range or None), or ``kind`` 'states' with ``statuses``. The injection's
    one channel is named by the swept axis (``injection.axis``; config/commissioning.yaml
    sweeps xa)."""
    lim = _limits(config)
    C = lambda key, field, name: Channel(key, field, name, namespace)   # noqa: E731
    run = []
    # the rotor's axes by name (model.channels): the axial one, then x, y of bearing A
    # and of bearing B; where each sits on a topic is the registry's
    z, xa, ya, xb, yb = AXES
    spin = SPIN
    for b, x, y in (('A', xa, ya), ('B', xb, yb)):
        run.append(dict(title='orbit %s: %s against %s [m]' % (b, y, x), kind='xy',
                        series=[('truth', C('state', 'position', y),
                                 C('state', 'position', x)),
                                ('measured', C('sensor_position', 'position', y),
                                 C('sensor_position', 'position', x))], y=None))
    run.append(dict(title='axial position %s [m]' % z, kind='time', y=None, series=[
        ('%s truth' % z, C('state', 'position', z)),
        ('%s measured' % z, C('sensor_position', 'position', z))]))
    run.append(dict(title='coil currents [A]', kind='time', y=None, series=[
        (c, C('coil_current', 'effort', c)) for c in BY_KEY['coil_current'].names]))
    for b in ('axial', 'radial'):
        key = b + '_voltage'
        run.append(dict(title='%s voltages [V], limits %g .. %g V' % ((b,) + lim[b]),
                        kind='time', y=lim[b], series=[
                            (c, C(key, 'effort', c)) for c in BY_KEY[key].names]))
    run.append(dict(title='shaft speed [rad/s]: keyphasor and truth', kind='time', y=None,
                    series=[('keyphasor (shaft)', C('keyphasor', 'velocity', 'shaft')),
                            ('truth (%s)' % spin, C('state', 'velocity', spin))]))
    run.append(dict(title='diagnostics: levitation, orbit zone (ISO 14839-2), margin, '
                    'protection', kind='states', statuses=STATUSES,
                    topic=resolve(BY_KEY['diagnostics'].name, namespace)))
    sweep = [dict(title='injection d [m] and e = measured + d [m]', kind='time', y=None,
                  series=[('d', C('injection', 'position', injection_axis)),
                          ('e', C('injection', 'effort', injection_axis))]),
             dict(title='injection frequency [Hz]', kind='time', y=None,
                  series=[('f', C('injection', 'velocity', injection_axis))])]
    return [('run', run), ('commissioning', sweep)]


# ------------------------------------------------------------------ Foxglove

def _status_path(topic, status, key):
    base = '%s.status[:]{name=="%s"}' % (topic, status)
    return base + ('.values[:]{key=="%s"}.value' % key if key else '.message')


def _fox_config(p):
    """The panel's (type, config dict), with the Foxglove SDK's typed configs."""
    import foxglove.layouts as fl
    if p['kind'] == 'states':
        cfg = fl.StateTransitionsConfig(paths=[
            fl.StateTransitionsSeries(value=_status_path(p['topic'], s, k), label=what,
                                      timestamp_method='headerStamp')
            for s, what, k in p['statuses']], is_synced=True)
        kind = fl.StateTransitionsPanel(config=cfg)
    elif p['kind'] == 'xy':
        cfg = fl.PlotConfig(paths=[
            fl.PlotSeries(value=y.foxglove, x_value_path=x.foxglove, enabled=True,
                          label='%s (%s, %s)' % (label, x.name, y.name), color=COLORS[i])
            for i, (label, y, x) in enumerate(p['series'])],
            x_axis_val='custom', x_axis_path=fl.PlotXAxisPath(
                value=p['series'][0][2].foxglove, enabled=True),
            axis_scales_mode='lockedScales', show_legend=True, time_range='all')
        kind = fl.PlotPanel(config=cfg)
    else:
        lo_hi = p['y'] or (None, None)
        cfg = fl.PlotConfig(paths=[
            fl.PlotSeries(value=ch.foxglove, enabled=True, label=label, color=COLORS[i % 10],
                          timestamp_method='headerStamp')
            for i, (label, ch) in enumerate(p['series'])],
            x_axis_val='timestamp', show_legend=True, is_synced=True,
            min_y_value=lo_hi[0], max_y_value=lo_hi[1])
        kind = fl.PlotPanel(config=cfg)
    d = json.loads(kind.to_json())
    out = dict(d['config'], foxglovePanelTitle=p['title'])
    return d['panelType'], out


def _mosaic(ids):
    """A balanced split tree of panel ids (Foxglove's ``layout``), rows then columns."""
    if len(ids) == 1:
        return ids[0]
    half = (len(ids) + 1) // 2
    direction = 'row' if len(ids) <= 2 else 'column'
    return {'first': _mosaic(ids[:half]), 'second': _mosaic(ids[half:]),
            'direction': direction, 'splitPercentage': 100.0 * half / len(ids)}


def foxglove_layout(namespace='/', config=None, injection_axis='xa'):
    """The Foxglove layout (a dict; ``json.dumps`` it)."""
    by_id = {}
    tabs = []
    for tab, ps in panels(namespace, config, injection_axis):
        ids = []
        for j, p in enumerate(ps):
            kind, cfg = _fox_config(p)
            pid = '%s!amb-%s-%d' % (kind, tab, j)
            by_id[pid] = cfg
            ids.append(pid)
        tabs.append({'title': tab, 'layout': _mosaic(ids)})
    by_id['Tab!amb'] = {'activeTabIdx': 0, 'tabs': tabs}
    return {'configById': by_id, 'globalVariables': {}, 'userNodes': {},
            'playbackConfig': {'speed': 1.0}, 'layout': 'Tab!amb'}


# ------------------------------------------------------------------ PlotJuggler

def _pj_level_series(topic, status):
    """PlotJuggler's series of a diagnostic status's level (its ROS parser:
    topic/hardware_id/name/level)."""
    return '%s/%s/%s/level' % (topic, HARDWARE_ID, status)


def _pj_plot(area, p):
    plot = ET.SubElement(area, 'plot', mode='XYPlot' if p['kind'] == 'xy' else 'TimeSeries',
                         style='Lines', flip_x='false', flip_y='false')
    lim = ET.SubElement(plot, 'limitY')
    if p.get('y'):
        lim.set('min', repr(float(p['y'][0])))
        lim.set('max', repr(float(p['y'][1])))
    if p['kind'] == 'xy':
        for i, (label, y, x) in enumerate(p['series']):
            ET.SubElement(plot, 'curve', name='%s %s-%s' % (label, x.name, y.name),
                          color=COLORS[i], curve_x=x.plotjuggler, curve_y=y.plotjuggler)
    elif p['kind'] == 'states':
        for i, (s, _, _) in enumerate(p['statuses']):
            ET.SubElement(plot, 'curve', name=_pj_level_series(p['topic'], s),
                          color=COLORS[i])
    else:
        for i, (_, ch) in enumerate(p['series']):
            ET.SubElement(plot, 'curve', name=ch.plotjuggler, color=COLORS[i % 10])


def _pj_split(parent, ps, orientation='-'):
    """Nested DockSplitters, two panels a row."""
    rows = [ps[i:i + 2] for i in range(0, len(ps), 2)]
    split = ET.SubElement(parent, 'DockSplitter', orientation=orientation,
                          count=str(len(rows)), sizes=';'.join(['%.6f' % (1.0 / len(rows))]
                                                               * len(rows)))
    for row in rows:
        holder = split
        if len(row) > 1:
            holder = ET.SubElement(split, 'DockSplitter', orientation='|', count=str(len(row)),
                                   sizes=';'.join(['%.6f' % (1.0 / len(row))] * len(row)))
        for p in row:
            _pj_plot(ET.SubElement(holder, 'DockArea', name=p['title']), p)


def plotjuggler_layout(namespace='/', config=None, injection_axis='xa'):
    """The PlotJuggler layout (XML text)."""
    root = ET.Element('root')
    tw = ET.SubElement(root, 'tabbed_widget', name='Main Window', parent='main_window')
    for tab, ps in panels(namespace, config, injection_axis):
        t = ET.SubElement(tw, 'Tab', tab_name=tab, containers='1')
        _pj_split(ET.SubElement(t, 'Container'), ps)
    ET.SubElement(tw, 'currentTabIndex', index='0')
    ET.SubElement(root, 'use_relative_time_offset', enabled='1')
    ET.indent(root, ' ')
    return "<?xml version='1.0' encoding='UTF-8'?>\n" + ET.tostring(root, encoding='unicode') \
        + '\n'


def texts(namespace='/', config=None, injection_axis='xa'):
    """{file name: text} of both layouts."""
    return {FOXGLOVE_FILE: json.dumps(foxglove_layout(namespace, config, injection_axis),
                                      indent=1) + '\n',
            PLOTJUGGLER_FILE: plotjuggler_layout(namespace, config, injection_axis)}


def main(argv=None):
    ap = argparse.ArgumentParser(prog='python -m amb_ros.layouts',
                                 description='Write the Foxglove and PlotJuggler layouts of '
                                 'a run (generated from the registry).')
    ap.add_argument('--namespace', default='/', help='the stack\'s namespace (default /)')
    ap.add_argument('--config', metavar='FILE', help='params file whose amplifier limits '
                    'the voltage plots show (default: the schema\'s)')
    ap.add_argument('--injection-axis', default='xa', choices=('z', 'xa', 'ya', 'xb', 'yb'),
                    help='the axis a commissioning run sweeps (injection.axis; PlotJuggler '
                    'names the injection\'s series by it; default %(default)s)')
    ap.add_argument('--out', default=str(LAYOUT_DIR), help='folder (default: %(default)s)')
    a = ap.parse_args(argv)
    from amb_ros.config import ConfigError
    from amb_ros.cli.run.namespace import check_namespace
    try:
        ns = check_namespace(a.namespace)
        files = texts(ns, a.config, a.injection_axis)
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        for name, text in files.items():
            (out / name).write_text(text)
            print(out / name)
    except ConfigError as e:
        print('amb_ros.layouts: %s' % e, file=sys.stderr)
        return 2
    except OSError as e:
        print('amb_ros.layouts: cannot write into %s: %s' % (a.out, e.strerror or e),
              file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
