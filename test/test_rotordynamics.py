"""analysis.rotordynamics against closed forms and an independent finite-element code
(ROSS 3.0.0, its results in test/data/ross_two_disk.json: see ross_two_disk.py),
and amb-analyze modes' flags."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from amb_ros.analysis import rotordynamics as rd
from amb_ros.analysis import forced_response as fr
from amb_ros.model.shaft import Disk, Element, Material, ShaftRotor, whirl_frequencies
from amb_ros.stack import load_stack, shaft_rotor

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')
ROSS = os.path.join(HERE, 'data', 'ross_two_disk.json')


@pytest.fixture(scope='module')
def two_disk():
    """The rotor of ross_two_disk.json, built here from the same inputs."""
    with open(ROSS) as f:
        d = json.load(f)
    mat = Material(d['E'], d['E'] / (2 * d['G']) - 1.0, d['rho'])
    rotor = ShaftRotor([Element(d['L'], d['od'], 0.0) for _ in range(d['n_elements'])], mat,
                       [Disk(x['node'], x['mass'], x['Ip'], x['It']) for x in d['disks']])
    bearings = [rd.Bearing.isotropic(n, d['k'], d['c']) for n in (0, d['n_elements'])]
    return d, rotor, bearings, rd.assemble(rotor, bearings)


def test_damped_modes_and_log_decrements_are_rosss(two_disk):
    d, rotor, bearings, (M, K, C, G) = two_disk
    for ref in d['modal']:
        if ref['speed_rad_s'] == 0:        # one double root per mode pair: no whirl order
            continue
        md = rd.modes(M, K, C, G, ref['speed_rad_s'], len(ref['wd']))
        np.testing.assert_allclose(md.wd, ref['wd'], rtol=1e-2)
        np.testing.assert_allclose(md.log_dec, ref['log_dec'], rtol=2e-2)
        assert md.whirl == ref['whirl']
        # the damping ratio and wd/wn are the same roots seen two ways
        np.testing.assert_allclose(md.log_dec, 2 * np.pi * md.zeta / np.sqrt(1 - md.zeta ** 2),
                                   rtol=1e-9)


def test_both_whirls_critical_speeds_in_rpm_are_rosss(two_disk):
    """Every lateral critical speed ROSS finds below 1200 rad/s, forward and backward
    (its 'mixed' ones included), is one of ours within 1 %, the whirl where ROSS names it."""
    d, rotor, bearings, (M, K, C, G) = two_disk
    tr = rd.track(rotor, M, K, C, G, np.linspace(0.0, 1500.0, 61), 10)
    crit = rd.critical_speeds(rotor, M, K, C, G, tr)
    assert {c['whirl'] for c in crit} == {'forward', 'backward'}
    ours = np.array([c['speed_rad_s'] for c in crit])
    for w, whirl in zip(d['critical']['wd_rad_s'], d['critical']['whirl']):
        if whirl == 'none' or w > 1200:    # ROSS's axial/torsional modes; beyond our grid
            continue
        k = int(np.argmin(np.abs(ours - w)))
        assert ours[k] == pytest.approx(w, rel=1e-2), (w, whirl)
        assert crit[k]['speed_rpm'] == pytest.approx(ours[k] * 60 / (2 * math.pi))
        if whirl in ('forward', 'backward'):
            assert crit[k]['whirl'] == whirl, (w, crit[k])
        # a root: the tracked mode's wd there is the speed
        md = rd.modes(M, K, C, G, ours[k], 12)
        assert np.min(np.abs(md.wd - ours[k])) < 1e-5 * ours[k]


def test_unbalance_response_at_bearings_and_disks_is_rosss(two_disk):
    """Amplitude and phase of x and y at the bearings (0, 6) and disks (2, 4)."""
    d, rotor, bearings, _ = two_disk
    u = d['unbalance']
    r = fr.unbalance_response(rotor, bearings, u['speeds_rad_s'],
                              [fr.Unbalance(u['node'], u['magnitude'], u['phase'])])
    for key, v in u['response'].items():
        node, axis = int(key[:-1]), key[-1]
        ref = np.array(v['re']) + 1j * np.array(v['im'])
        got = getattr(r, axis)[:, node]
        np.testing.assert_allclose(np.abs(got), np.abs(ref), rtol=1e-2, err_msg=key)
        np.testing.assert_allclose(np.angle(got / ref), 0.0, atol=1e-2, err_msg=key)
    # the bearing forces are the bearings' springs and dampers on that motion
    W = np.array(u['speeds_rad_s'])
    f = r.bearing_forces[0]
    np.testing.assert_allclose(f[:, 0], (d['k'] + 1j * W * d['c']) * r.x[:, 0], rtol=1e-12)


@pytest.mark.parametrize('end, beta_l', [
    ('free', (4.7300408, 7.8532046, 10.9956078, 14.1371655)),
    ('pinned', tuple(math.pi * n for n in (1, 2, 3, 4)))])
def test_a_uniform_euler_bernoulli_beam_is_the_closed_form(end, beta_l):
    """w_n = (beta_n L)^2 sqrt(E I / (rho A L^4)): within 0.1 % (40 elements)."""
    from amb_ros.model.shaft import free_free_frequencies, pinned_frequencies
    mat = Material(2.1e11, 0.3, 7850.0)
    el = [Element(0.05, 0.05) for _ in range(40)]
    rotor = ShaftRotor(el, mat, shear=False, rotary=False)
    L, e = 2.0, el[0]
    scale = math.sqrt(mat.E * e.inertia / (mat.rho * e.area * L ** 4)) / (2 * math.pi)
    want = np.array(beta_l) ** 2 * scale
    got = free_free_frequencies(rotor, 4) if end == 'free' else \
        pinned_frequencies(rotor, [0, 40], 4)
    np.testing.assert_allclose(got, want, rtol=1e-3)
    # the Rayleigh and Timoshenko beams of this slender shaft are lower, and not by 0.1 %
    for shear, rotary in ((False, True), (True, True)):
        other = ShaftRotor(el, mat, shear=shear, rotary=rotary)
        f = free_free_frequencies(other, 4) if end == 'free' else \
            pinned_frequencies(other, [0, 40], 4)
        assert np.all(f < got) and f[3] < got[3] * (1 - 1e-3)


def test_modes_are_tracked_by_shape_where_their_frequencies_cross():
    """The default rotor on |ks| springs: its backward conical whirl falls through the
    cylindrical ones before 30,000 rpm. Sorted by frequency the columns would swap;
    tracked, each keeps its family (the shape at the end is still the one labelled)."""
    cfg = load_stack(DEFAULT, check_gains=False)
    rotor, bn, _ = shaft_rotor(cfg['plant'])
    M, K, C, G = rd.assemble(rotor, [rd.Bearing.isotropic(n, 1e6) for n in bn])
    speeds = np.linspace(0.0, 30000 / rd.RPM, 61)
    tr = rd.track(rotor, M, K, C, G, speeds, 6)
    assert tr.label[:4] == ['cylindrical backward', 'cylindrical forward',
                               'conical backward', 'conical forward']
    cyl, con = tr.wd[:, 0], tr.wd[:, 2]
    assert con[0] > cyl[0] and con[-1] < cyl[-1]          # they cross
    assert np.all(np.diff(con) < 0)                        # backward conical only falls
    assert np.ptp(cyl) < 1e-3 * cyl[0]                     # the cylindrical stays
    md = rd.modes(M, K, C, G, speeds[-1], 8)
    for j in range(4):
        k = int(np.argmin(np.abs(md.wd - tr.wd[-1, j])))
        assert rd.family(rotor, md.shapes[k]) == tr.family[j]
        assert md.whirl[k] == tr.whirl[j]
    # undamped and isotropic, the whirls are the complex formulation's to rounding
    from amb_ros.analysis.modes import on_bearings
    M1, K1, _, Gp = on_bearings(rotor, bn, 1e6)
    f, b = whirl_frequencies(M1, K1, Gp, speeds[-1])
    fw = sorted(md.wd[j] for j in range(6) if md.whirl[j] == 'forward')
    np.testing.assert_allclose(fw, f[:len(fw)], rtol=1e-9)


def test_anisotropic_and_damped_bearings_give_the_closed_forms_of_a_stiff_rotor():
    """A 1e4 times stiffer default rotor: on kxx != kyy its cylindrical mode splits into
    two planar ones at sqrt(2 k / m); with dampers c the log decrement is
    2 pi zeta / sqrt(1 - zeta^2), zeta = 2 c / (2 sqrt(2 k m))."""
    p = dict(load_stack(DEFAULT, check_gains=False)['plant'])
    p['shaft.E'] *= 1e4
    rotor, bn, _ = shaft_rotor(p)
    m = rotor.rigid_properties()[0]
    kx, ky = 1e6, 2e6
    M, K, C, G = rd.assemble(rotor, [rd.Bearing(n, kx, ky) for n in bn])
    md = rd.modes(M, K, C, G, 0.0 + rd.EPS_SPEED, 6)
    cyl = [w for w, wh, s in zip(md.wd, md.whirl, md.shapes)
           if wh == 'planar' and rd.family(rotor, s) == 'cylindrical']
    assert len(cyl) == 2
    np.testing.assert_allclose(sorted(cyl)[:2], [math.sqrt(2 * kx / m), math.sqrt(2 * ky / m)],
                               rtol=5e-3)
    c = 2e3
    M, K, C, G = rd.assemble(rotor, [rd.Bearing.isotropic(n, kx, c) for n in bn])
    md = rd.modes(M, K, C, G, rd.EPS_SPEED, 2)
    zeta = 2 * c / (2 * math.sqrt(2 * kx * m))
    np.testing.assert_allclose(md.log_dec[:2], 2 * math.pi * zeta / math.sqrt(1 - zeta ** 2),
                               rtol=1e-2)


def test_a_point_unbalance_at_the_centre_of_a_stiff_rotor_is_jeffcotts():
    """m e at the centre node: x = m e W^2 / (2 k - M W^2 + 2 i c W), amplitude and
    phase; y lags x by 90 deg; a circular forward orbit; the force on each bearing."""
    p = dict(load_stack(DEFAULT, check_gains=False)['plant'])
    p['shaft.E'] *= 1e4
    rotor, bn, _ = shaft_rotor(p)
    Mr = rotor.rigid_properties()[0]
    k, c, me = 1e6, 3e3, 1e-4
    W = np.linspace(50.0, 1000.0, 20)
    bs = [rd.Bearing.isotropic(n, k, c) for n in bn]
    centre = rotor.n_nodes // 2
    r = fr.unbalance_response(rotor, bs, W, [fr.Unbalance(centre, me, 0.3)])
    want = me * W ** 2 * np.exp(0.3j) / (2 * k - Mr * W ** 2 + 2j * c * W)
    np.testing.assert_allclose(r.x[:, centre], want, rtol=5e-3)
    np.testing.assert_allclose(r.y[:, centre], -1j * r.x[:, centre], rtol=1e-6)
    np.testing.assert_allclose(r.major[:, centre], np.abs(want), rtol=5e-3)
    np.testing.assert_allclose(r.minor[:, centre], r.major[:, centre], rtol=1e-6)
    np.testing.assert_allclose(np.abs(r.bearing_forces[bn[0]][:, 0]),
                               np.abs((k + 1j * W * c) * r.x[:, bn[0]]), rtol=1e-12)


def test_orbit_axes_of_circles_and_lines():
    X = np.array([1.0, 1.0, 2.0])
    Y = np.array([-1j, 1j, 0.0])          # forward circle, backward circle, a line
    a, b = fr.orbit_axes(X, Y)
    np.testing.assert_allclose(a, [1.0, 1.0, 2.0])
    np.testing.assert_allclose(b, [1.0, 1.0, 0.0], atol=1e-15)


def test_the_amb_as_a_bearing_is_ks_and_the_law_through_the_coils():
    """A proportional law (Kp) on a coil without inductance: k_eq = ki Kp / (2 R) - ks at
    low frequency, and no damping but the back-EMF's."""
    from amb_ros.analysis.sensitivity import Discrete
    from amb_ros.model.magnet import MagnetPair
    pair = MagnetPair(k=7.8e-6, gap=5e-4, R=1.0, L_leak=0.0, bias_current=2.0, v_max=100.0)
    Kp = 1e4
    law = Discrete.gain(np.array([[-Kp / 2], [Kp / 2]]))   # v+ down, v- up for +x
    f = np.array([0.01])
    L, R = pair.differential_circuit
    k, c = fr.amb_equivalent(law, pair, 1e-6, f)
    assert L > 0          # the coils' own inductance at the gap stays (2 k / g)
    w = 2 * math.pi * f[0]
    want = (pair.ki * (Kp + pair.ki * 1j * w) / (L * 1j * w + R)) - pair.ks
    assert k[0] == pytest.approx(want.real, rel=1e-6)
    assert c[0] == pytest.approx(want.imag / w, rel=1e-3)


def _modes(*args):
    return subprocess.run([sys.executable, '-m', 'amb_ros.cli.analyze', 'modes'] + list(args),
                          capture_output=True, text=True, timeout=600)


def test_amb_analyze_modes_in_rpm_with_point_unbalances_and_damped_bearings(tmp_path):
    r = _modes('--config', DEFAULT, '--speeds-rpm', '0:30000:21', '--modes', '6',
               '--bearing-damping', '500', '--unbalance', '0:1e-4', '--unbalance', '16:1e-4:180',
               '--unbalance-speeds-rpm', '1000:5000:9', '--json', '--png', str(tmp_path))
    assert r.returncode == 0, r.stderr
    o = json.loads(r.stdout)
    assert o['speeds_rpm'][-1] == pytest.approx(30000.0)
    assert len(o['modes']) == 6 and all(m['log_dec'][-1] > 0 for m in o['modes'])
    assert all(b['cxx'] == 500.0 for b in o['bearings'])
    assert {c['whirl'] for c in o['critical_speeds']} == {'forward', 'backward'}
    u = o['unbalance_response']
    assert [x['node'] for x in u['unbalances']] == [0, 16]
    assert len(u['speeds_rpm']) == 9 and set(u['nodes']) >= {'0', '2', '14', '16'}
    assert set(u['nodes']['2']) >= {'x_amplitude_m', 'x_phase_deg', 'y_amplitude_m',
                                    'y_phase_deg', 'major_m', 'minor_m'}
    for name in ('campbell.png', 'mode_shapes.png', 'unbalance_response.png'):
        assert (tmp_path / name).stat().st_size > 10000
    text = _modes('--config', DEFAULT, '--speeds-rpm', '0:30000:11').stdout
    assert 'rpm' in text and 'log dec' in text and 'conical backward' in text
    r = _modes('--config', DEFAULT, '--speeds', '0:100:2', '--response-nodes', '8,0', '--json')
    assert set(json.loads(r.stdout)['unbalance_response']['nodes']) == {'0', '8'}


@pytest.mark.parametrize('args, key', [
    (['--unbalance', '99:1e-4'], '--unbalance'),
    (['--unbalance', '2:abc'], '--unbalance'),
    (['--speeds-rpm', '0:10'], '--speeds-rpm'),
    (['--speeds', '0:100:5', '--speeds-rpm', '0:100:5'], '--speeds-rpm'),
    (['--modes', '0'], '--modes'),
    (['--bearing-damping', '-1'], '--bearing-damping'),
    (['--response-nodes', '3,99'], '--response-nodes')])
def test_a_bad_modes_flag_is_one_line_exit_2(args, key):
    r = _modes('--config', DEFAULT, *args)
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and 'allowed' in lines[0], lines


def test_a_shaft_without_disks_is_a_shaft(tmp_path):
    """disks.nodes: [] is a rotor of the shaft alone (not a refusal about masses)."""
    f = tmp_path / 'bare.yaml'
    f.write_text('/**:\n  ros__parameters:\n    disks: {nodes: [], masses: [], Ip: [], It: []}\n')
    r = _modes('--config', DEFAULT, '--config', str(f), '--speeds', '0:100:3', '--json')
    # the rigid rotor of the config is no longer the shaft's: that is the one refusal
    if r.returncode:
        assert 'rotor.mass' in r.stderr and 'disks' not in r.stderr.split('allowed')[0], \
            r.stderr
    p = dict(load_stack(DEFAULT, check_gains=False)['plant'])
    p.update({'disks.nodes': [], 'disks.masses': [], 'disks.Ip': [], 'disks.It': []})
    rotor, _, _ = shaft_rotor(p)
    assert rotor.disks == [] and rotor.rigid_properties()[0] < 36.0


def test_the_rotor_on_the_ambs_equivalent_bearings_predicts_the_simulated_1x_orbit(tmp_path):
    """Two independent models of the same machine at 250 Hz with a 5 um unbalance: the
    nonlinear plant in closed loop with the cascade (the core engine, the orbit's 1x
    fit of the last 10 %), and the finite-element rotor in the frequency domain on the
    AMBs as bearings (the law's equivalent stiffness and damping at 250 Hz,
    --bearings amb). The orbits agree within 2 % (0.3 % seen)."""
    over = tmp_path / 'ub.yaml'
    over.write_text('/**:\n  ros__parameters:\n    rotor: {unbalance: 5.0e-6}\n'
                    '    spin: {speed: 1570.8, rate: 1.0e+6, start: 0.0}\n'
                    '/**/plant:\n  ros__parameters:\n    initial: levitated\n'
                    '    duration: 0.4\n')
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', DEFAULT, '--config',
                        str(over), '--engine', 'core', '--out', str(tmp_path / 'run'),
                        '--json'], capture_output=True, text=True, timeout=600)
    sim = json.loads(r.stdout.strip().splitlines()[-1])
    assert sim['ok'], r.stderr
    orbit = sim['synchronous_last_10pct']['orbit_1x_m']
    m = _modes('--config', DEFAULT, '--config', str(over), '--bearings', 'amb',
               '--unbalance-speeds-rpm', '14999.9:15000:2', '--speeds', '0:100:2', '--json')
    assert m.returncode == 0, m.stderr
    u = json.loads(m.stdout)['unbalance_response']
    assert 'the AMBs' in u['on']
    fe = u['probe_orbit_m'][-1]                        # probes A and B at 15,000 rpm
    assert fe[0] == pytest.approx(orbit['A'], rel=0.02)
    assert fe[1] == pytest.approx(orbit['B'], rel=0.02)
