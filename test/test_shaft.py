"""The finite-element rotor (model.shaft) against closed forms, its stiff-shaft limit
against the rigid rotor, and amb-analyze modes (issue: flexible rotor)."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import eig

from amb_ros.analysis.modes import campbell, critical_speeds
from amb_ros.errors import ParameterError
from amb_ros.model.shaft import (Disk, Element, Material, ShaftRotor, free_free_frequencies,
                                 modal_reduction, pinned_frequencies, whirl_frequencies)
from amb_ros.stack import load_stack, shaft_rotor

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')
STEEL = Material()


def uniform(L, d, n=40, mat=STEEL):
    return ShaftRotor([Element(L / n, d)] * n, mat)


def test_a_slender_free_free_beam_is_euler_bernoulli():
    """beta L = 4.7300, 7.8532, 10.9956 (free-free): within 0.5 % at L/d = 100."""
    L, d = 2.0, 0.02
    r = uniform(L, d)
    e = r.elements[0]
    c = math.sqrt(STEEL.E * e.inertia / (STEEL.rho * e.area)) / L ** 2 / (2 * math.pi)
    for f, bl in zip(free_free_frequencies(r, 3), (4.730040745, 7.853204624, 10.99560784)):
        assert f == pytest.approx(bl ** 2 * c, rel=5e-3)


def test_a_thick_pinned_beam_is_timoshenko_and_not_euler_bernoulli():
    """L/d = 5: the exact Timoshenko frequency equation of the simply supported beam
    EI k^4 - rho A w^2 - rho I k^2 w^2 (1 + E/(kappa G)) + rho^2 I w^4/(kappa G) = 0,
    k = n pi / L (within 0.5 %), while Euler-Bernoulli is 4 to 34 % higher."""
    L, d = 0.5, 0.1
    r = uniform(L, d)
    e = r.elements[0]
    A, I, kap, G = e.area, e.inertia, e.shear_factor(STEEL.nu), STEEL.G
    f = pinned_frequencies(r, [0, 40], 3)
    for n in (1, 2, 3):
        k = n * math.pi / L
        a = STEEL.rho ** 2 * I / (kap * G)
        b = -(STEEL.rho * A + STEEL.rho * I * k * k * (1 + STEEL.E / (kap * G)))
        c = STEEL.E * I * k ** 4
        w = math.sqrt((-b - math.sqrt(b * b - 4 * a * c)) / (2 * a))
        assert f[n - 1] == pytest.approx(w / (2 * math.pi), rel=5e-3)
        eb = k * k * math.sqrt(STEEL.E * I / (STEEL.rho * A)) / (2 * math.pi)
        assert f[n - 1] < 0.97 * eb
    # without shear the same element is Euler-Bernoulli's with rotary inertia only
    r0 = ShaftRotor(r.elements, STEEL, shear=False)
    assert pinned_frequencies(r0, [0, 40], 1)[0] > f[0] * 1.03


def test_gyroscopic_splitting_of_a_disk_rotor_is_the_analytic_one():
    """A disk (m, It, Ip) on a stiff, nearly massless shaft on two springs k at +-l/2:
    the conical mode splits as w = (+-Ip W + sqrt(Ip^2 W^2 + 2 It k l^2)) / (2 It), the
    cylindrical one stays at sqrt(2 k / m)."""
    l, k = 0.6, 1e6
    mat = Material(E=2.1e14, rho=1.0)
    r = ShaftRotor([Element(l / 10, 0.05)] * 10, mat, [Disk(5, 36.0, 0.3, 2.9)])
    M, K, Gp = r.plane_matrices()
    K[0, 0] += k
    K[20, 20] += k
    m, _, It, Ip = r.rigid_properties()
    for W in (0.0, 1000.0, 3000.0):
        fw, bw = whirl_frequencies(M, K, Gp, W)
        conical = math.sqrt(Ip ** 2 * W ** 2 + 2 * It * k * l * l)
        assert fw[1] == pytest.approx((Ip * W + conical) / (2 * It), rel=1e-3)
        assert bw[np.argmin(np.abs(bw - (conical - Ip * W) / (2 * It)))] == pytest.approx(
            (conical - Ip * W) / (2 * It), rel=1e-3)
        assert fw[0] == pytest.approx(math.sqrt(2 * k / m), rel=1e-3)


def _roots(M, C, K, Gp, W):
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, C - 1j * W * Gp)]])
    lam = eig(A, right=False)
    return np.sort_complex(lam)


def test_a_stiff_shaft_is_the_rigid_rotor_in_closed_loop():
    """The default machine's finite-element rotor with its shaft made 1e4 times stiffer,
    reduced to its rigid modes and 2 bending modes, on the bearings' negative stiffness
    k_s and a PD per bearing (k, c): its four lowest roots at 250 Hz spin equal those
    of the rigid 4-DOF rotor (m, Jt, Jp, s_a, s_b) of the same machine."""
    p = dict(load_stack(DEFAULT)['plant'])
    p['shaft.E'] *= 1e4
    rotor, bn, _ = shaft_rotor(p)
    m, zc, Jt, Jp = rotor.rigid_properties()
    z = rotor.nodes_z
    s = [z[bn[0]] - zc, z[bn[1]] - zc]
    ks, kpd, cpd = -1e6, 3e6, 3e3                 # magnets' negative stiffness, the PD
    W = 1570.8
    mm = modal_reduction(rotor, 2, damping=0.0)
    P = mm.Phi
    M, K, Gp = rotor.plane_matrices()
    Kb, Cb = np.zeros_like(M), np.zeros_like(M)
    for node in bn:
        Kb[2 * node, 2 * node] += ks + kpd
        Cb[2 * node, 2 * node] += cpd
    fe = _roots(P.T @ M @ P, P.T @ Cb @ P, P.T @ (K + Kb) @ P, P.T @ Gp @ P, W)
    # the rigid rotor: q = (x of the centre of mass, tilt)
    T = np.array([[1.0, s[0]], [1.0, s[1]]])
    Mr, Gr = np.diag([m, Jt]), np.diag([0.0, Jp])
    Kr = (ks + kpd) * T.T @ T
    Cr = cpd * T.T @ T
    rigid = _roots(Mr, Cr, Kr, Gr, W)
    fe_low = fe[np.argsort(np.abs(fe))][:4]
    for r in rigid:
        assert np.min(np.abs(fe_low - r)) < 1e-3 * abs(r), (r, fe_low)


def test_the_reduction_keeps_what_is_asked_and_refuses_more_than_the_model_has():
    r = uniform(1.0, 0.05, n=10)
    mm = modal_reduction(r, 3)
    assert mm.Phi.shape == (22, 5) and mm.n_rigid == 2
    M, _, _ = r.plane_matrices()
    np.testing.assert_allclose(mm.Phi.T @ M @ mm.Phi, np.eye(5), atol=1e-9)
    np.testing.assert_allclose(mm.omega[2:] / (2 * math.pi), free_free_frequencies(r, 3),
                               rtol=1e-9)
    with pytest.raises(ParameterError, match='bending_modes'):
        modal_reduction(r, 21)


def test_the_critical_speed_is_where_forward_whirl_meets_1x():
    rotor, bn, _ = shaft_rotor(load_stack(DEFAULT)['plant'])
    camp = campbell(rotor, bn, 1e6, np.linspace(0, 600, 61), 2)
    crit = critical_speeds(camp)
    assert crit
    for w in crit:
        c2 = campbell(rotor, bn, 1e6, [w], 2)
        assert np.min(np.abs(c2.forward[0] * 2 * math.pi - w)) < 1e-2 * w


def _analyze(*args):
    return subprocess.run([sys.executable, '-m', 'amb_ros.cli.analyze'] + list(args),
                          capture_output=True, text=True, timeout=300)


def test_amb_analyze_modes_prints_and_draws_the_default_rotor(tmp_path):
    r = _analyze('modes', '--config', DEFAULT, '--json', '--png', str(tmp_path))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    fe, cfg = out['rigid']['fe'], out['rigid']['config']
    r2 = _analyze('modes', '--config', DEFAULT)
    assert 'finite-element rotor: 16 elements, 0.800 m' in r2.stdout, r2.stdout
    assert 'Warning' not in r2.stderr, r2.stderr
    # the default shaft models the default rigid rotor
    for k in ('mass', 'Jt', 'Jp', 's_a', 's_b'):
        assert fe[k] == pytest.approx(cfg[k], rel=1e-2, abs=1e-3), k
    assert out['bending']['free_free_hz'][0] > 2 * out['spin_speed_rad_s'] / (2 * math.pi)
    assert out['reduced_max_rel_error'] < 0.05
    assert (tmp_path / 'campbell.png').stat().st_size > 10000
    assert (tmp_path / 'mode_shapes.png').stat().st_size > 10000


@pytest.mark.parametrize('yaml_text, key', [
    ('shaft: {lengths: [0.1, 0.0]}', 'shaft.lengths'),
    ('disks: {nodes: [40.0]}', 'disks.nodes'),
    ('shaft: {bearing_nodes: [2.0, 99.0]}', 'shaft.bearing_nodes'),
    ('shaft: {bending_modes: 60}', 'bending_modes'),
    ('shaft: {outer_diameters: [0.1, 0.1]}', 'shaft.outer_diameters'),
    ('disks: {masses: [1.0]}', 'disks.masses')])
def test_a_bad_shaft_is_one_line_exit_2(tmp_path, yaml_text, key):
    base = open(DEFAULT).read()
    f = tmp_path / 'bad.yaml'
    f.write_text(base.replace('    dt: 1.0e-4 ', '    %s\n    dt: 1.0e-4 ' % yaml_text, 1))
    r = _analyze('modes', '--config', str(f))
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and 'allowed' in lines[0], lines


def test_the_unbalance_response_of_a_stiff_rotor_is_jeffcotts():
    """A 1e4 times stiffer default rotor on springs k and dampers c at its bearings, with
    a uniform eccentricity e: the cylindrical mode only, |x| / e = m W^2 / |2k - m W^2 +
    2 i c W| at every speed (within 0.5 %)."""
    from amb_ros.analysis.modes import unbalance_response
    p = dict(load_stack(DEFAULT)['plant'])
    p['shaft.E'] *= 1e4
    rotor, bn, sn = shaft_rotor(p)
    m = rotor.rigid_properties()[0]
    k, c, e = 1e6, 3e3, 5e-6
    W = np.linspace(50.0, 1000.0, 20)
    got = unbalance_response(rotor, bn, k, W, e, sn, damping=0.0, c_bearing=c)
    want = e * m * W ** 2 / np.abs(2 * k - m * W ** 2 + 2j * c * W)
    np.testing.assert_allclose(got[:, 0], want, rtol=5e-3)
    np.testing.assert_allclose(got[:, 1], want, rtol=5e-3)
