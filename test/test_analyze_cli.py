"""amb-analyze: JSON output for scripts, one-line errors with exit code 2."""
import json
import os
import subprocess
import sys

import pytest

from amb_ros.cli import analyze

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CFG = os.path.join(ROOT, 'config')


def run_cli(*args):
    return subprocess.run([sys.executable, '-m', 'amb_ros.cli.analyze'] + list(args),
                          capture_output=True, text=True, timeout=300)


def test_offset_and_roots_json_match_the_paper(capsys):
    assert analyze.main(['offset', '--config', os.path.join(CFG, 'starikov_2023.yaml'),
                         '--json']) == 0
    o = json.loads(capsys.readouterr().out)
    assert o['y_cardano'] == pytest.approx(92e-6, abs=0.5e-6)        # 45-degree case
    assert o['y_simple'] == pytest.approx(88e-6, abs=0.5e-6)
    assert analyze.main(['roots', '--config', os.path.join(CFG, 'starikov_2023.yaml'),
                         '--json']) == 0
    r = json.loads(capsys.readouterr().out)
    assert r['stable'] and r['stable_printed_a21_reading']
    assert r['coefficients_printed_a21_reading']['a21'] == pytest.approx(1.841e-5, rel=3e-4)
    assert all(e['stable'] for e in r['offset_sweep'])


def test_roa_and_transient_json_and_png(tmp_path, capsys):
    cfg = tmp_path / 'v.yaml'
    cfg.write_text(open(os.path.join(CFG, 'voronkov_1991.yaml')).read()
                   .replace('grid: 201', 'grid: 61'))
    png = tmp_path / 'roa.png'
    assert analyze.main(['roa', '--config', str(cfg), '--json', '--png', str(png)]) == 0
    o = json.loads(capsys.readouterr().out)
    assert o['area'] == pytest.approx(o['rhombus_area'], rel=0.05)
    assert [e['kind'] for e in o['equilibria']].count('saddle') == 4
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b'\x89PNG'
    png2 = tmp_path / 'fig4.png'
    assert analyze.main(['transient', '--config', str(cfg), '--json', '--png', str(png2)]) == 0
    t = json.loads(capsys.readouterr().out)
    assert t['duration_ratio'] == pytest.approx(t['lambda2'] / t['lambda1'], rel=0.01)
    assert png2.stat().st_size > 10_000


@pytest.mark.parametrize('body,needle', [
    ('/**:\n  ros__parameters:\n    voronkov:\n      kapa: 3.0\n',
     "unknown parameter 'voronkov.kapa'"),
    ('/**:\n  ros__parameters:\n    voronkov:\n      kappa: three\n', 'wrong type: expected float'),
    ('/**:\n  ros__parameters:\n    voronkov:\n      beta0: 0.5\n',
     'voronkov.beta0 = 0.5 is out of range: allowed > 0.5'),
    ('/**:\n  ros__parameters:\n    voronkov: [1, 2\n', 'malformed YAML (line'),
    ('voronkov:\n  kappa: 3.0\n', 'ros__parameters'),
])
def test_bad_config_is_one_line_and_exit_2(tmp_path, body, needle):
    cfg = tmp_path / 'bad.yaml'
    cfg.write_text(body)
    r = run_cli('roa', '--config', str(cfg))
    assert r.returncode == 2
    assert needle in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and 'Traceback' not in r.stderr


def test_missing_config_and_bad_physics(tmp_path):
    r = run_cli('offset', '--config', str(tmp_path / 'nope.yaml'))
    assert r.returncode == 2 and 'no such config file' in r.stderr
    cfg = tmp_path / 's.yaml'
    cfg.write_text('/**:\n  ros__parameters:\n    starikov:\n      loop:\n        L2: 0.0\n')
    r = run_cli('roots', '--config', str(cfg))
    assert r.returncode == 2 and 'L2 = 0.0 is out of range: allowed > 0' in r.stderr
    assert 'Traceback' not in r.stderr


def test_help_lists_the_commands():
    r = run_cli('--help')
    assert r.returncode == 0
    for c in ('roa', 'transient', 'offset', 'roots'):
        assert c in r.stdout


def test_loop_reports_the_stack_controllers_and_places_poles():
    import json
    r = run_cli('loop', '--json', '--place=-350+606j,-350-606j,-700,-87.5')
    assert r.returncode == 0, r.stderr
    o = json.loads(r.stdout)
    rad = o['radial_controller']
    assert rad['law'] == 'cascade' and all(c['stable'] for c in rad['cases'])
    assert len(rad['cases']) == 2                      # translation and tilt masses
    assert rad['setpoints'][0] > 0                     # the rational offset, upwards
    g = rad['placed']['gains']
    assert g['Kp'] == pytest.approx(rad['gains']['Kp'], rel=0.01)   # the config's own design
    bad = run_cli('loop', '--place=1,2')
    assert bad.returncode == 2 and '--place' in bad.stderr and 'Traceback' not in bad.stderr


@pytest.mark.parametrize('name', ['flexible.yaml', 'lti_example.yaml'])
def test_loop_judges_an_lti_law_as_its_acceptance_does(capsys, name):
    """An lti law has no gains to root or place: the loop command gives the implemented
    sampled loop's spectral radius and peak |S| per axis, the numbers the acceptance
    judged (it exited 2 naming the law as out of range)."""
    from amb_ros.stack import load_stack
    from amb_ros.stack.acceptance import loop_and_margins
    path = os.path.join(CFG, name)
    assert analyze.main(['loop', '--config', path, '--json']) == 0
    o = json.loads(capsys.readouterr().out)['radial_controller']
    loop, ms = loop_and_margins(load_stack(path)['radial_controller'], False)
    assert o['law'] == 'lti' and o['stable'] and o['spectral_radius'] == loop.spectral_radius
    assert [m['peak'] for m in o['margins']] == [m['peak'] for m in ms]
    r = run_cli('loop', '--config', path, '--place=-350+606j,-350-606j,-700,-87.5')
    assert r.returncode == 2 and 'a cascade, pid or three_loop law to place' in r.stderr
    assert 'Traceback' not in r.stderr


def _stack_configs():
    """The shipped params files of the stack (not the files of other tools: the bag's
    QoS overrides, the diagnostic aggregator's analyzers)."""
    import glob

    from amb_ros.config import ConfigError, load_params_file
    from amb_ros.interfaces import NODE_NAMES
    out = []
    for path in sorted(glob.glob(os.path.join(CFG, '*.yaml'))):
        try:
            sections = load_params_file(path)
        except ConfigError:
            continue
        if '/**' in sections or set(sections) & set(NODE_NAMES):
            out.append(os.path.basename(path))
    return out


@pytest.mark.parametrize('name', _stack_configs())
def test_loop_and_sensitivity_answer_on_every_shipped_config(capsys, name):
    """Every law answers the analyses through the one Law interface: amb-analyze loop
    and sensitivity exit 0 on every shipped stack config (Starikov's bearing included),
    with a verdict per controller; only the 1991 model, dimensionless and under a
    saturating state-feedback law, has no sensitivity, and says so naming the
    parameter."""
    path = os.path.join(CFG, name)
    assert analyze.main(['loop', '--config', path, '--json']) == 0
    loop = json.loads(capsys.readouterr().out)
    assert {'axial_controller', 'radial_controller'} <= set(loop), loop
    from amb_ros.cli.analyze.inputs import analysed_stack
    if analysed_stack(path)['plant']['model'] == 'voronkov_linear':
        assert analyze.main(['sensitivity', '--config', path]) == 2
        assert "model = 'voronkov_linear' is out of range" in capsys.readouterr().err
        return
    assert analyze.main(['sensitivity', '--config', path, '--json']) == 0
    sens = json.loads(capsys.readouterr().out)
    assert sens['axes'], name
    for ax in sens['axes']:      # a verdict per axis: its zone, from a finite peak |S|
        assert ax['peak'] >= 1.0 and ax['zone'] in 'ABCD', (name, ax)
