"""Commissioning as the field does it, on the core engine: a machine that is not its
model (truth.*), the shipped sweep safe (no saturation, zone A, result OK), an unsafe
sweep that stops itself, ks and ki identified from the sweep, the flags of a
measurement, and the report rendered in a real headless browser."""
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', 'config')
COMMISSIONING = os.path.join(CONFIG, 'commissioning.yaml')


def amb_run(tmp, *overlays, name='run', plots=False):
    """amb-run on the core engine over the commissioning sweep: (run folder, exit code,
    stdout); its plots drawn only when asked (the report embeds them)."""
    args = ['--config', COMMISSIONING]
    for i, text in enumerate(overlays):
        f = tmp / ('%s_%d.yaml' % (name, i))
        f.write_text(text)
        args += ['--config', str(f)]
    out = tmp / name
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run'] + args + [
        '--engine', 'core', '--out', str(out), '--quiet'] + ([] if plots else ['--no-plots']),
        capture_output=True, text=True, timeout=600)
    runs = sorted(p for p in out.glob('*') if p.is_dir())
    assert runs, r.stdout + r.stderr
    return runs[-1], r.returncode, r.stdout


def analyze(*args):
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.analyze'] + list(args),
                       capture_output=True, text=True, timeout=600)
    return r


TRUTH = """/**/plant:
  ros__parameters:
    truth:
      radial_bearing: {k: %r}
"""


@pytest.fixture(scope='module')
def stronger_magnets(tmp_path_factory):
    """The commissioning sweep on a machine whose radial magnet constant is 10 % above
    the model's (the controllers' and the analyses' value)."""
    from amb_ros.stack import load_stack
    k = load_stack(COMMISSIONING)['plant']['radial_bearing.k'] * 1.10
    run, rc, out = amb_run(tmp_path_factory.mktemp('truth'), TRUTH % k, plots=True)
    return run, rc, out, k


def test_the_summary_says_the_machine_is_not_its_model(stronger_magnets):
    run, rc, out, k = stronger_magnets
    assert rc == 0, out
    sm = json.loads((run / 'summary.json').read_text())
    d = sm['machine_vs_model']
    assert [(x['node'], x['parameter']) for x in d] == [('plant', 'radial_bearing.k')]
    assert d[0]['machine'] == k and d[0]['model'] == pytest.approx(k / 1.1)
    assert re.search(r'machine is not the model +plant radial_bearing\.k = [0-9.e-]+, the '
                     r'model [0-9.e-]+ \(\+10\.0 %\)', out), out
    # the controllers were given the model, the plant the machine
    from amb_ros.stack import load_stack
    cfg = load_stack(str(run / 'params.yaml'))
    assert cfg['radial_controller']['radial_bearing.k'] == pytest.approx(k / 1.1)
    assert cfg['plant']['truth.radial_bearing.k'] == k


def test_ks_and_ki_identified_from_the_sweep_within_3_percent_of_the_machine(
        stronger_magnets, tmp_path):
    """The fit against what the true machine has at its operating point (computed from
    its parameters by the magnets' own force law), and away from the model's."""
    from amb_ros.cli.analyze.identify import BearingModel, sweep_of
    run, rc, _, k = stronger_magnets
    overlay = tmp_path / 'identified.yaml'
    r = analyze('identify', str(run), '--out', str(overlay), '--json')
    assert r.returncode == 0, r.stderr
    o = json.loads(r.stdout)
    cfg, key, axis, good, _ = sweep_of(str(run))
    model = BearingModel(cfg, key, axis, 0.0)
    ks_true, ki_true = model.stiffness((k, cfg[key]['radial_bearing.gap']))
    assert o['ks_N_m'] == pytest.approx(ks_true, rel=0.03)
    assert o['ki_N_A'] == pytest.approx(ki_true, rel=0.03)
    # the model's own values are not within 3 %: the fit moved to the machine
    assert abs(o['model_ks_N_m'] / ks_true - 1) > 0.05
    assert abs(o['model_ki_N_A'] / ki_true - 1) > 0.05
    # the intervals are finite and the identified machine explains the sweep better
    assert 0 < o['ks_ci95_N_m'] < 0.1 * o['ks_N_m'] and 0 < o['ki_ci95_N_A'] < 0.1 * o['ki_N_A']
    assert o['residual_rms'] < o['model_residual_rms']
    # the overlay redoes the analyses on the identified machine
    text = overlay.read_text()
    assert 'radial_bearing' in text
    from amb_ros.stack import load_stack
    again = load_stack([str(run / 'params.yaml'), str(overlay)], check_gains=False)
    assert again['radial_controller']['radial_bearing.k'] == pytest.approx(o['k'], rel=1e-6)
    r = analyze('sensitivity', '--config', str(run / 'params.yaml'), '--config', str(overlay),
                '--axis', 'xa', '--json')
    assert r.returncode == 0, r.stderr


def test_the_shipped_sweep_is_safe_and_an_unsafe_one_stops_itself(tmp_path):
    """config/commissioning.yaml: no saturated step, ISO 14839-2 zone A, result OK. The
    same sweep without the computed amplitudes saturates at 1 and 2 kHz: it stops
    itself, the run is not OK, and the summary says why."""
    run, rc, out = amb_run(tmp_path, name='safe')
    sm = json.loads((run / 'summary.json').read_text())
    assert rc == 0 and sm['ok'], out
    assert sm['saturated_fraction'] == 0.0 and sm['iso_zone'] == 'A'
    assert 'injection_stopped' not in sm
    # the sweep reached its last frequency
    from amb_ros.bag import read_bag
    inj = read_bag(str(run / 'bag'), ['amb/injection'])['amb/injection']
    from amb_ros.stack import load_stack
    freqs = load_stack(COMMISSIONING)['radial_controller']['injection.frequencies']
    assert inj[-1][1].velocity[0] == freqs[-1]
    run, rc, out = amb_run(tmp_path, '/**/radial_controller:\n  ros__parameters:\n'
                           '    injection: {safe: false}\n', name='unsafe')
    sm = json.loads((run / 'summary.json').read_text())
    assert rc != 0 and not sm['ok']
    why = sm['injection_stopped']['text']
    assert 'the sweep stopped itself' in why and 'saturated' in why, why
    assert re.search(r'result +FAILED: radial_controller: the sweep stopped itself', out), out
    # it stopped before its last frequency: the injection is off from then on
    inj = read_bag(str(run / 'bag'), ['amb/injection'])['amb/injection']
    assert inj[-1][1].velocity[0] < freqs[-1] or inj[-1][0] * 1e-9 < sm['sim_time_s'] - 0.1


def test_the_safe_amplitudes_keep_the_computed_voltage_and_orbit_within_half(tmp_path):
    """Per frequency the amplitude is the configured one or less, and with it the
    computed loop's voltage swing and motion stay within half their limits."""
    from amb_ros.stack import injection_plan, load_stack, loop_of, safe_injection
    cfg = load_stack(COMMISSIONING)
    p = cfg['radial_controller']
    plan = safe_injection(p, False, injection_plan(p, False))
    j, amps, freqs = plan[0], np.array(plan[1]), np.array(plan[2])
    assert np.all(amps <= p['injection.amplitude']) and amps[-1] < amps[0]
    loop = loop_of(p, False)
    v = np.abs(loop.KS(freqs)[:, :, j]).max(axis=1) * amps
    x = np.abs(loop.S(freqs)[:, j, j] - 1.0) * amps
    head = p['radial_bearing.v_max'] - p['radial_bearing.R'] * p['radial_bearing.bias_current']
    assert np.all(v <= 0.5 * head * (1 + 1e-9))
    assert np.all(x <= 0.5 * p['injection.max_orbit'] * p['touchdown.radial_clearance'] *
                  (1 + 1e-9))
    # where the amplitude was lowered, one of the two is at its bound
    low = amps < p['injection.amplitude']
    assert low.any()
    assert np.all(np.isclose(v[low], 0.5 * head) |
                  np.isclose(x[low], 0.5 * p['injection.max_orbit'] *
                             p['touchdown.radial_clearance']))


def test_a_measurement_flags_low_coherence_and_a_sweep_that_misses_the_peak(tmp_path):
    run, rc, _ = amb_run(tmp_path, '/**/plant:\n  ros__parameters:\n    duration: 0.45\n'
                         '/**/radial_controller:\n  ros__parameters:\n    injection:\n'
                         '      frequencies: [50.0, 100.0, 150.0]\n      dwell: 0.05\n'
                         '      start: 0.3\n', name='short')
    r = analyze('sensitivity', '--measure', str(run), '--coherence', '0.999', '--json')
    assert r.returncode == 0, r.stderr
    o = json.loads(r.stdout)
    assert not o['brackets_computed_peak']
    assert any('does not bracket the computed peak' in w for w in o['warnings'])
    # compared within the sweep: the computed peak is the largest computed point swept
    assert o['computed_peak'] == pytest.approx(max(q['computed'] for q in o['points']))
    weak = [q['f_hz'] for q in o['points'] if q['coherence'] < 0.999]
    assert [q['f_hz'] for q in o['points'] if not q['trusted']] == weak
    if weak:
        assert any('below coherence 0.999' in w for w in o['warnings'])
    r = analyze('sensitivity', '--measure', str(run), '--coherence', '1.5')
    assert r.returncode == 2 and '--coherence' in r.stderr and '[0, 1]' in r.stderr


PROBES = """/**/sensors:
  ros__parameters:
    truth:
      position: {%s: %s}
"""


@pytest.fixture(scope='module')
def weaker_probes(tmp_path_factory):
    """The sweep on a machine whose position probes read 0.95 of the truth."""
    run, rc, out = amb_run(tmp_path_factory.mktemp('gain'), PROBES % ('gain', 0.95))
    assert rc == 0, out
    return run


@pytest.fixture(scope='module')
def later_probes(tmp_path_factory):
    """The sweep on a machine whose position probes are one sample later than the
    model's (0)."""
    run, rc, out = amb_run(tmp_path_factory.mktemp('delay'), PROBES % ('delay', 1))
    assert rc == 0, out
    return run


def _identified(run, tmp_path):
    r = analyze('identify', str(run), '--out', str(tmp_path / 'identified.yaml'), '--json')
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def _machine_stiffness(run):
    """(ks, ki) of the true machine at its operating point (the probes' truth in force)."""
    from amb_ros.cli.analyze.identify import BearingModel, sweep_of
    from amb_ros.stack import load_stack
    cfg, key, axis, _, _ = sweep_of(str(run))
    truth = load_stack(str(run / 'params.yaml'))['sensors']
    model = BearingModel(cfg, key, axis, 0.0)
    p = cfg[key]
    return model.stiffness((p['radial_bearing.k'], p['radial_bearing.gap'])), truth


def test_the_probe_gain_is_calibrated_at_rest_and_the_magnets_fitted_with_it(
        weaker_probes, tmp_path):
    """Probes reading 0.95 of the truth: their gain from the readings at rest on the
    backup bearing (a known position) within 3 % (here 1e-4), and with it ks and ki
    within 3 % of the machine's; the overlay carries the gain. Without the rest (a run
    that started levitated) the sweep alone cannot tell the gain from the magnets:
    reported as not identifiable, not guessed."""
    o = _identified(weaker_probes, tmp_path)
    assert o['probe_gain_from'] == 'rest' and set(o['probe_gain_axes']) == {'xa', 'ya', 'xb',
                                                                            'yb'}
    assert o['probe_gain'] == pytest.approx(0.95, rel=0.03)
    assert abs(o['probe_gain'] - 0.95) < 3 * o['probe_gain_ci95'] + 1e-4
    (ks, ki), _ = _machine_stiffness(weaker_probes)
    assert o['ks_N_m'] == pytest.approx(ks, rel=0.03) and o['ki_N_A'] == pytest.approx(ki,
                                                                                      rel=0.03)
    assert 'gain: 0.95' in (tmp_path / 'identified.yaml').read_text()
    from amb_ros.cli.analyze.identify import identify
    from amb_ros.cli.analyze.sensitivity import recorded_sweep
    cfg, key, axis, meas = recorded_sweep(str(weaker_probes))
    cfg['plant']['initial'] = 'levitated'
    o = identify(str(weaker_probes), sweep=(cfg, key, axis, meas))
    assert o['probe_gain'] is None
    (u,) = [x for x in o['not_identifiable'] if x['parameter'] == 'probe gain']
    assert 'correlation' in u['why'] or 'leaves the machine' in u['why'], u


def test_the_probe_delay_is_found_to_the_sample(later_probes, stronger_magnets, tmp_path):
    """One sample of probe delay that the model lacks is found exactly; the machine with
    stronger magnets and the model's probes gets the model's 0. The identified loop
    explains at least 98 % of each measured sensitivity, more than the model does."""
    o = _identified(later_probes, tmp_path)
    assert o['delay_samples'] == 1 and o['model_delay_samples'] == 0
    r = o['delay_residuals']
    assert r['1'] < 0.5 * min(v for d, v in r.items() if d != '1' and v is not None)
    (ks, ki), _ = _machine_stiffness(later_probes)
    assert o['ks_N_m'] == pytest.approx(ks, rel=0.03) and o['ki_N_A'] == pytest.approx(ki,
                                                                                      rel=0.03)
    assert 'delay: 1' in (tmp_path / 'identified.yaml').read_text()
    m = _identified(stronger_magnets[0], tmp_path)
    assert m['delay_samples'] == 0
    for x in (o, m):
        assert x['fit_percent'] >= 98.0 and x['fit_percent'] > x['model_fit_percent'], x
    assert o['model_fit_percent'] < 90.0                  # a delay the model lacks shows


def test_the_fit_quality_is_the_share_of_the_frf_a_model_explains():
    from amb_ros.analysis.identify import fit_percent
    m = np.array([1.0 + 1.0j, 2.0, 3.0 - 1.0j, 2.5j])
    assert fit_percent(m, m) == 100.0
    assert fit_percent(m, np.full(4, m.mean())) == pytest.approx(0.0, abs=1e-12)
    err = m + 0.1 * np.array([1, -1j, 1j, -1])
    want = 100 * (1 - np.linalg.norm(err - m) / np.linalg.norm(m - m.mean()))
    assert fit_percent(m, err) == pytest.approx(want, rel=1e-12) and want < 100


def test_a_bad_max_delay_is_one_line_exit_2(stronger_magnets):
    for bad in ('-1', '51'):
        r = analyze('identify', str(stronger_magnets[0]), '--max-delay', bad)
        assert r.returncode == 2 and '--max-delay' in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and 'Traceback' not in r.stderr


def test_stiffness_at_the_centre_is_the_closed_form():
    from amb_ros.analysis.identify import stiffness_at
    from amb_ros.model.magnet import MagnetPair
    mp = MagnetPair(k=7.8e-6, gap=5e-4, R=1.0, L_leak=0.005, bias_current=2.0, v_max=100.0)
    ks, ki = stiffness_at(mp, 0.0, 2.0, 2.0)
    assert ks == pytest.approx(mp.ks, rel=1e-6) and ki == pytest.approx(mp.ki, rel=1e-6)


def test_a_fit_recovers_known_parameters_with_honest_intervals():
    """A second-order S with known natural frequency and damping, with 0.1 % noise: the
    fit returns them, and the 95 % interval holds the truth."""
    from amb_ros.analysis.identify import fit_sensitivity
    rng = np.random.default_rng(3)
    f = np.geomspace(20, 2000, 25)

    def S(v, f):
        wn, zeta = v
        s = 2j * np.pi * np.asarray(f)
        return s * (s + 2 * zeta * wn) / (s * s + 2 * zeta * wn * s + wn * wn)
    truth = (2 * np.pi * 300.0, 0.3)
    meas = S(truth, f) * (1 + 1e-3 * (rng.standard_normal(len(f)) +
                                      1j * rng.standard_normal(len(f))))
    fit = fit_sensitivity(f, meas, S, (2 * np.pi * 200.0, 0.5), ('wn', 'zeta'))
    v, half = fit.derived(lambda x: x)
    assert np.all(np.abs(v - truth) < 3 * half) and np.all(half < 0.01 * np.array(truth))
    assert fit.residual_rms == pytest.approx(1e-3, rel=0.5)      # the noise it was given


def _chromium():
    for name in ('chromium', 'chromium-browser'):
        path = shutil.which(name)
        if path:
            return path
    return None


def test_the_report_renders_in_a_headless_browser(stronger_magnets, tmp_path):
    """amb-analyze report: one page, every figure embedded and decoded by a real
    browser (Debian's chromium, which ./amb test installs as root), the verdicts and
    the identified parameters on it."""
    run, _, _, _ = stronger_magnets
    out = tmp_path / 'report'
    r = analyze('report', str(run), '--out', str(out), '--json')
    assert r.returncode == 0, r.stderr
    page = (out / 'report.html').read_text()
    assert 'http://' not in page and 'https://' not in page     # self-contained
    browser = _chromium()
    assert browser, ('no chromium on PATH: ./amb test installs Debian\'s as root, or '
                     'apt-get install chromium')
    flags = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
             '--disable-background-networking', '--disable-component-update',
             '--disable-sync', '--user-data-dir=%s' % (tmp_path / 'profile')]
    url = (out / 'report.html').as_uri()
    dom = subprocess.run([browser] + flags + ['--virtual-time-budget=10000', '--dump-dom', url],
                         capture_output=True, text=True, timeout=180).stdout
    m = re.search(r'<body[^>]*data-images="(\d+)/(\d+)"', dom)
    assert m, dom[:500]
    assert int(m.group(1)) == int(m.group(2)) >= 3             # every image decoded
    for anchor in ('id="verdict"', 'id="sweep-verdict"', 'id="margins"', 'id="identified"',
                   'id="orbit"', 'id="unbalance"', 'id="trips"'):
        assert anchor in dom, anchor
    assert 'radial_bearing.k' in dom and 'result OK' in dom
    # the fit quality as the identification computed it, and the probes' calibration
    idf = json.loads(r.stdout)['identified']
    q = re.search(r'id="fit-quality">([0-9.]+) %', dom)
    assert q and float(q.group(1)) == pytest.approx(idf['fit_percent'], abs=0.05), dom[-800:]
    assert 'probe gain (at rest)' in dom and 'probe delay [samples]' in dom
    shot = tmp_path / 'report.png'
    subprocess.run([browser] + flags + ['--window-size=1100,1600', '--hide-scrollbars',
                                        '--screenshot=%s' % shot, url],
                   capture_output=True, timeout=180)
    import matplotlib.image as mpimg
    img = mpimg.imread(str(shot))
    assert img.shape[0] == 1600 and img.shape[1] == 1100
    assert float(np.std(img[..., :3])) > 0.05                   # not a blank page


def test_the_report_after_identify_shows_that_identification(stronger_magnets, tmp_path):
    """amb-analyze identify keeps its identification in the run folder; the next identify
    and the report show it instead of fitting again (and say so), the same numbers; a
    change of the run, the arguments or amb_ros makes it stale."""
    from amb_ros.cli.analyze import identified
    run = tmp_path / 'run'
    shutil.copytree(stronger_magnets[0], run)
    kept = run / identified.NAME
    kept.unlink(missing_ok=True)
    first = analyze('identify', str(run), '--json')
    assert first.returncode == 0, first.stderr
    o1 = json.loads(first.stdout)
    assert 'reused' not in o1 and kept.is_file()
    again = analyze('identify', str(run))
    assert again.returncode == 0 and 'the identification kept in %s' % kept in again.stdout
    o2 = json.loads(analyze('identify', str(run), '--json').stdout)
    assert o2.pop('reused') == str(kept) and o2 == o1
    rep = analyze('report', str(run), '--out', str(tmp_path / 'report'), '--json')
    assert rep.returncode == 0, rep.stderr
    o3 = json.loads(rep.stdout)['identified']
    assert o3['reused'] == str(kept)
    for k in ('ks_N_m', 'ki_N_A', 'fit_percent', 'probe_gain', 'delay_samples'):
        assert o3[k] == o1[k], k
    # the key: everything the fit depends on
    from amb_ros.cli.analyze.sensitivity import run_config
    cfg = run_config(str(run))
    args = (0.9, None, 3)
    key = identified.key_of(str(run), str(run / 'bag'), args, cfg)
    assert key == identified.key_of(str(run), str(run / 'bag'), args, run_config(str(run)))
    assert identified.key_of(str(run), str(run / 'bag'), (0.95, None, 3), cfg) != key
    assert identified.key_of(str(run), str(run / 'bag'), (0.9, None, 2), cfg) != key
    cfg['plant']['initial'] = 'levitated'             # a config a caller changed
    assert identified.key_of(str(run), str(run / 'bag'), args, cfg) != key
    cfg['plant']['initial'] = 'resting'
    st = os.stat(run / 'params.yaml')
    os.utime(run / 'params.yaml', ns=(st.st_atime_ns, st.st_mtime_ns + 1))
    assert identified.key_of(str(run), str(run / 'bag'), args, cfg) != key
    assert identified.key_of(str(run), str(tmp_path / 'no_bag'), args, cfg) is None
    assert identified.load(str(run), None) is None
    kept.write_text('{"key": ')                      # damaged: made again, never an error
    assert identified.load(str(run), key) is None


@pytest.mark.parametrize('command', ['identify', 'report'])
def test_a_folder_that_is_not_a_sweep_is_one_line_exit_2(tmp_path, command):
    """No params.yaml; a run without injection; a coherence out of [0, 1]."""
    from amb_ros.stack import load_stack, stack_yaml
    r = analyze(command, str(tmp_path))
    assert r.returncode == 2 and 'no params.yaml' in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    (tmp_path / 'params.yaml').write_text(stack_yaml(load_stack(os.path.join(CONFIG,
                                                                             'default.yaml'))))
    r = analyze(command, str(tmp_path))
    if command == 'identify':
        assert r.returncode == 2 and 'no injection in this run' in r.stderr, r.stderr
    r = analyze(command, str(tmp_path), '--coherence', '2')
    assert r.returncode == 2 and '--coherence = 2.0' in r.stderr and '[0, 1]' in r.stderr


def test_the_flexible_rotor_s_first_bending_mode_is_identified(tmp_path):
    """config/commissioning_flexible.yaml on a flexible machine whose shaft is 9.75 %
    softer (its first bending mode 5 % lower, the modes scale with the square root of
    the modulus) and more damped (0.008 against the model's 0.005): the identified loop
    finds the mode's frequency and damping within 3 %, the magnets as they are, and
    explains the sweep that the model does not."""
    args = ['--config', os.path.join(CONFIG, 'flexible.yaml'), '--config',
            os.path.join(CONFIG, 'commissioning_flexible.yaml')]
    (tmp_path / 'truth.yaml').write_text('/**/plant:\n  ros__parameters:\n    truth:\n'
                                         '      shaft: {E: 1.89525e+11, modal_damping: 0.008}\n')
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run'] + args + [
        '--config', str(tmp_path / 'truth.yaml'), '--engine', 'core', '--out',
        str(tmp_path / 'runs'), '--quiet', '--no-plots'], capture_output=True, text=True,
        timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    (run,) = [d for d in (tmp_path / 'runs').iterdir() if d.is_dir()]
    o = _identified(run, tmp_path)
    b = o['bending_mode']
    assert b['frequency_hz'] == pytest.approx(0.95 * b['model_frequency_hz'], rel=0.03)
    assert b['modal_damping'] == pytest.approx(0.008, rel=0.03)
    assert b['model_modal_damping'] == 0.005
    (ks, ki), _ = _machine_stiffness(run)
    assert o['ks_N_m'] == pytest.approx(ks, rel=0.03) and o['ki_N_A'] == pytest.approx(ki,
                                                                                      rel=0.03)
    assert o['fit_percent'] >= 98.0 and o['model_fit_percent'] < 80.0, o
    text = (tmp_path / 'identified.yaml').read_text()
    assert 'shaft:' in text and 'modal_damping: 0.008' in text
    r = analyze('report', str(run), '--out', str(tmp_path / 'report'))
    assert r.returncode == 0, r.stderr
    page = (tmp_path / 'report' / 'report.html').read_text()
    assert 'first bending mode [Hz]</td><td>%.5g' % b['frequency_hz'] in page


def test_the_axial_bearing_is_identified_from_its_own_sweep(tmp_path):
    """The same commissioning on the axial axis (injection.axis: z) of a machine whose
    axial magnets are 10 % stronger: the axial ks and ki within 3 % of the machine's.
    The probes' one gain (position.gain) is calibrated at rest on the radial axes: a
    horizontal shaft rests at the axial centre."""
    from amb_ros.cli.analyze.identify import BearingModel, sweep_of
    from amb_ros.stack import load_stack
    k = load_stack(COMMISSIONING)['plant']['axial_bearing.k'] * 1.10
    run, rc, out = amb_run(tmp_path, '/**/plant:\n  ros__parameters:\n    truth:\n'
                           '      axial_bearing: {k: %r}\n' % k,
                           '/**/radial_controller:\n  ros__parameters:\n    injection: '
                           '{axis: ""}\n/**/axial_controller:\n  ros__parameters:\n'
                           '    injection: {axis: z, amplitude: 1.0e-6, frequencies: [50.0, '
                           '100.0, 200.0, 280.0, 300.0, 320.0, 360.0, 500.0, 1000.0], '
                           'dwell: 0.1, start: 0.5}\n', name='axial')
    assert rc == 0, out
    o = _identified(run, tmp_path)
    assert o['axis'] == 'z' and o['bearing'] == 'axial_bearing'
    cfg, key, axis, _, _ = sweep_of(str(run))
    ks, ki = BearingModel(cfg, key, axis, 0.0).stiffness((k, cfg[key]['axial_bearing.gap']))
    assert o['ks_N_m'] == pytest.approx(ks, rel=0.03) and o['ki_N_A'] == pytest.approx(ki,
                                                                                      rel=0.03)
    assert abs(o['model_ks_N_m'] / ks - 1) > 0.05
    assert o['probe_gain_from'] == 'rest' and 'z' not in o['probe_gain_axes']
    assert o['fit_percent'] >= 98.0


def test_two_sweeps_of_one_machine_give_one_overlay_of_both_bearings(tmp_path):
    """A machine whose radial and axial magnets are both 10 % stronger, swept twice (xa,
    then z): `identify RUN RUN` fits each bearing from its own sweep and writes one
    overlay of both, each within 3 % of the machine; the same bearing twice is one line,
    exit 2."""
    import yaml

    from amb_ros.stack import load_stack
    base = load_stack(COMMISSIONING)['plant']
    kr, ka = base['radial_bearing.k'] * 1.10, base['axial_bearing.k'] * 1.10
    truth = ('/**/plant:\n  ros__parameters:\n    truth:\n      radial_bearing: {k: %r}\n'
             '      axial_bearing: {k: %r}\n' % (kr, ka))
    radial, rc, out = amb_run(tmp_path, truth, name='xa')
    assert rc == 0, out
    axial, rc, out = amb_run(tmp_path, truth, '/**/radial_controller:\n  ros__parameters:\n'
                             '    injection: {axis: ""}\n/**/axial_controller:\n'
                             '  ros__parameters:\n    injection: {axis: z, amplitude: 1.0e-6, '
                             'frequencies: [50.0, 100.0, 200.0, 300.0, 500.0, 1000.0], '
                             'dwell: 0.1, start: 0.5}\n', name='z')
    assert rc == 0, out
    overlay = tmp_path / 'both.yaml'
    r = analyze('identify', str(radial), str(axial), '--out', str(overlay), '--json')
    assert r.returncode == 0, r.stderr
    o = json.loads(r.stdout)
    assert [x['bearing'] for x in o['runs']] == ['radial_bearing', 'axial_bearing']
    doc = yaml.safe_load(overlay.read_text())['/**']['ros__parameters']
    assert doc['radial_bearing']['k'] == pytest.approx(kr, rel=0.03)
    assert doc['axial_bearing']['k'] == pytest.approx(ka, rel=0.03)
    again = load_stack([str(radial / 'params.yaml'), str(overlay)], check_gains=False)
    assert again['radial_controller']['axial_bearing.k'] == pytest.approx(ka, rel=0.03)
    r = analyze('identify', str(radial), str(radial))
    assert r.returncode == 2 and 'one run per bearing' in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and 'Traceback' not in r.stderr
