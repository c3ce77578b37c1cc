"""The margin over the speed range (analysis.speedmap): amb-analyze sensitivity
--speeds-rpm maps peak |S| per axis over speed, and the acceptance judges a gain set
over margin.speed_range, naming the speed where the margin is lost."""
import json
import os
import subprocess
import sys

import pytest

from amb_ros import stack
from amb_ros.analysis.margins import margins
from amb_ros.analysis.speedmap import RPM, first_lost, speed_range
from amb_ros.config import ConfigError
from amb_ros.errors import ParameterError
from amb_ros.stack import load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')
FLEXIBLE = os.path.join(HERE, '..', 'config', 'flexible.yaml')


def analyze(*args):
    return subprocess.run([sys.executable, '-m', 'amb_ros.cli.analyze', 'sensitivity', *args],
                          capture_output=True, text=True, timeout=600)


def overlay(tmp_path, name, radial):
    """A params file over config/flexible.yaml: the spin speed and the radial
    controller's own ``radial`` values."""
    f = tmp_path / name
    lines = ['/**:', '  ros__parameters:', '    spin:', '      speed: 600.0',
             '      rate: 100.0']
    if radial:
        lines += ['radial_controller:', '  ros__parameters:']
        lines += ['    %s: %s' % (k, v) for k, v in radial.items()]
    f.write_text('\n'.join(lines) + '\n')
    return [FLEXIBLE, str(f)]


def radial_margins(cfg, w, as_run=True):
    """The radial loop's margins at ``w`` [rad/s]: as amb-analyze maps it (the sensors as
    configured), or as the acceptance judges it (ideal probes)."""
    if as_run:
        return margins(stack.loops_as_run(cfg['axial_controller'], cfg['radial_controller'],
                                          w, cfg['sensors'],
                                          substeps=cfg['plant']['substeps'])['radial'])
    return margins(stack.sensitivity_loops(None, cfg['radial_controller'], w,
                                           only='radial')['radial'])


def test_the_speeds_of_a_range():
    assert speed_range(0.0, -1.0, 5, 1570.8).tolist() == pytest.approx(
        [0.0, 392.7, 785.4, 1178.1, 1570.8])
    assert speed_range(0.0, -1.0, 5, 0.0).tolist() == [0.0]          # at rest: one
    assert speed_range(100.0, 300.0, 3, 1570.8).tolist() == [100.0, 200.0, 300.0]
    assert speed_range(100.0, 300.0, 1, 1570.8).tolist() == [100.0]


def test_the_default_rotor_holds_zone_a_over_its_speed_range(tmp_path):
    """Each speed's row is the loop at that speed (the sensors as configured), rpm and
    rad/s agree, and the rigid default rotor stays in zone A up to its 15,000 rpm."""
    r = analyze('--speeds-rpm', '0:15000:3', '--json', '--png', str(tmp_path))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out['speeds_rpm'] == pytest.approx([0.0, 7500.0, 15000.0])
    assert out['speeds_rad_s'] == pytest.approx([w / RPM for w in out['speeds_rpm']])
    assert list(out['axes']) == ['z', 'xa', 'ya', 'xb', 'yb']
    cfg = load_stack(DEFAULT)
    for j, w in enumerate(out['speeds_rad_s']):
        lp = stack.loops_as_run(cfg['axial_controller'], cfg['radial_controller'], w,
                                cfg['sensors'], substeps=cfg['plant']['substeps'])
        for m in margins(lp['axial']) + margins(lp['radial']):
            assert out['axes'][m['axis']]['peak'][j] == pytest.approx(m['peak'], rel=1e-9)
    assert {z for a in out['axes'].values() for z in a['zone']} == {'A'}
    assert out['zone_c_from'] is None
    assert out['axes']['xa']['peak'][0] != out['axes']['xa']['peak'][-1]   # gyroscopics
    assert os.path.getsize(out['plots'][0]) > 10000


def test_the_flexible_rotor_loses_its_margin_at_speed_and_the_map_says_from_where():
    """config/flexible.yaml's fixed notch is tuned at standstill: spinning, the
    gyroscopics move the bending mode out of it. The map finds the first speed where
    the radial loop is lost; the loops on either side of it say the same."""
    r = analyze('--config', FLEXIBLE, '--speeds-rpm', '0:6000:5', '--json')
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out['axes']['z']['zone']) == {'A'}          # the axial loop: no speed in it
    assert out['axes']['xa']['zone'][0] == 'A' and out['axes']['xa']['zone'][-1] in (
        'C', 'D', 'unstable')
    lost = out['zone_c_from']
    assert lost is not None and lost['axis'] in ('xa', 'ya', 'xb', 'yb')
    j = out['speeds_rad_s'].index(lost['speed_rad_s'])
    cfg = load_stack(FLEXIBLE)
    before = radial_margins(cfg, out['speeds_rad_s'][j - 1])
    at = radial_margins(cfg, lost['speed_rad_s'])
    assert all(m['stable'] and m['peak'] < 4.0 for m in before)
    assert any(not m['stable'] or m['peak'] >= 4.0 for m in at)
    r = analyze('--config', FLEXIBLE, '--speeds-rpm', '0:6000:5')
    assert 'the margin is lost from %.0f rpm' % (lost['speed_rad_s'] * RPM) in r.stdout


def test_a_gain_set_fine_at_rest_is_refused_where_it_loses_the_margin_at_speed(tmp_path):
    """The flexible rotor spun to 600 rad/s: its gains pass over margin.speed_range
    [0, 200] rad/s and are refused over the default range, up to spin.speed, in one line
    that names the speed."""
    ok = load_stack(overlay(tmp_path, 'low.yaml', {'margin.speed_range': '[0.0, 200.0]'}))
    assert ok['radial_controller']['margin.speed_range'] == [0.0, 200.0]
    with pytest.raises((ConfigError, ParameterError)) as e:
        load_stack(overlay(tmp_path, 'top.yaml', {}))
    msg = str(e.value)
    assert 'rpm' in msg and 'margin.speed_range' in msg, msg
    rows = [{'speed_rad_s': w, 'axes': radial_margins(ok, w, as_run=False)} for w in
            speed_range(0.0, 600.0, 5, 600.0)]
    w, _ = first_lost(rows, 4.0)
    assert '%.0f rpm' % (w * RPM) in msg


def test_a_live_set_is_judged_over_the_speed_range_with_the_speed_named(tmp_path):
    """ros2 param set semantics on the running radial controller: widening
    margin.speed_range to where the loop is lost is refused, naming the speed, and
    nothing changes; the range it was accepted on stays in force."""
    from rclpy.parameter import Parameter

    from amb_ros.cli.run import InProcessStack
    cfg = load_stack(overlay(tmp_path, 'low.yaml', {'margin.speed_range': '[0.0, 200.0]'}))
    cfg['plant']['duration'] = 0.0
    st = InProcessStack(cfg, None, monitor=False)
    try:
        ctl = st.nodes['radial_controller']
        r = ctl.set_parameters([Parameter('margin.speed_range', value=[0.0, 600.0])])[0]
        assert not r.successful
        assert r.reason.startswith('/radial_controller: margin.speed_range = ')
        assert 'rpm' in r.reason and 'rad/s' in r.reason and 'axes xa' in r.reason, r.reason
        assert list(ctl.get_parameter('margin.speed_range').value) == [0.0, 200.0]
        for bad in ([float('nan'), 100.0], [0.0, float('inf')], [300.0, 100.0]):
            r = ctl.set_parameters([Parameter('margin.speed_range', value=bad)])[0]
            assert not r.successful and 'margin.speed_range' in r.reason, r.reason
            assert 'allowed' in r.reason and '\n' not in r.reason, r.reason
        r = ctl.set_parameters([Parameter('margin.speed_points', value=0)])[0]
        assert not r.successful and 'margin.speed_points' in r.reason, r.reason
        assert list(ctl.get_parameter('margin.speed_range').value) == [0.0, 200.0]
        r = ctl.set_parameters([Parameter('margin.speed_range', value=[0.0, 150.0])])[0]
        assert r.successful, r.reason
    finally:
        st.close()


@pytest.mark.parametrize('args, words', [
    (('--speeds-rpm', '5000:1000:3'), '--speeds-rpm'),
    (('--speeds-rpm', '0:1000:1'), '--speeds-rpm'),
    (('--speeds', '0:nan:3'), '--speeds'),
    (('--speeds-rpm', '0:1000:3', '--speeds', '0:100:3'), '--speeds-rpm'),
    (('--speeds-rpm', '0:1000:3', '--speed', '5'), '--speed')])
def test_a_bad_speed_range_is_one_line_and_exit_2(args, words):
    r = analyze(*args)
    assert r.returncode == 2 and words in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and 'Traceback' not in r.stderr


@pytest.mark.parametrize('key, value', [
    ('margin.speed_range', '[5.0, 1.0]'), ('margin.speed_range', '[-1.0, 100.0]'),
    ('margin.speed_range', '[0.0]'), ('margin.speed_range', '[0.0, 2.0e+5]'),
    ('margin.speed_range', '[.nan, 100.0]'), ('margin.speed_range', '[0.0, .inf]'),
    ('margin.speed_range', 'fast'), ('margin.speed_points', '0'),
    ('margin.speed_points', '102'), ('margin.speed_points', '2.5'),
    ('margin.speed_points', '.nan')])
def test_a_bad_margin_speed_parameter_is_one_line_naming_it(tmp_path, key, value):
    with pytest.raises(ConfigError) as e:
        load_stack(overlay(tmp_path, 'bad.yaml', {key: value}))
    msg = str(e.value)
    assert key in msg and 'allowed' in msg and '\n' not in msg, msg


def test_the_report_shows_the_margin_over_the_speed_range(tmp_path):
    """amb-analyze report of a run that spins: a row per judged speed, its verdict and
    the figure; of one at rest, a note that the rest is the whole range."""
    from amb_ros.cli.analyze.report import figures, render_html, report_data
    from amb_ros.cli.run import params_file
    for name, cfg, rows in (('spins', load_stack(DEFAULT), 5),
                            ('rest', load_stack(FLEXIBLE), 0)):
        run = tmp_path / name
        run.mkdir()
        params_file(cfg, run, True)
        d = report_data(str(run))
        page = render_html(d, figures(d))
        if rows:
            table = page.split('id="speed_margins"', 1)[1].split('</table>', 1)[0]
            assert table.count('<tr><td>') == rows
            assert len(d['speeds']) == rows and 'the margin holds over the range' in page
            assert 'alt="peak sensitivity over the speed range"' in page
        else:
            assert d['speeds'] is None and 'the rest alone' in page
