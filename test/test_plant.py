"""The nonlinear plant: exact linearisation, Voronkov's models as special cases,
touchdown, batch = scalar, gyroscopics, unbalance, bad parameters."""
import math

import numpy as np
import pytest
from scipy.linalg import expm

from amb_ros.errors import ParameterError
from amb_ros.model.linear import (nondimensionalize, radial_plane_dimensionless,
                                  radial_plane_physical)
from amb_ros.model.magnet import MagnetPair
from amb_ros.model.plant import LinearVoronkovPlant, NonlinearPlant, PlantParams
from amb_ros.model.rotor import RotorParams, SpinProfile
from amb_ros.model.touchdown import TouchdownBearing

PAIR = MagnetPair(k=7.8e-6, gap=5e-4, R=1.0, L_leak=0.005, bias_current=2.0, v_max=100.0,
                  v_min=-100.0)
ROTOR = RotorParams(m=36.0, Jt=2.9, Jp=0.3, s_a=-0.3, s_b=0.3)
TD = TouchdownBearing(2.5e-4, 2.5e-4)


def plant(**kw):
    base = dict(rotor=ROTOR, axial=PAIR, radial=PAIR, touchdown=TD, gravity=(0.0, 0.0, 0.0))
    base.update(kw)
    return NonlinearPlant(PlantParams(**base))


def test_linearisation_is_the_derivative_of_the_force_law():
    """ks and ki (Voronkov's a, b) equal finite differences of k (i+^2/g+^2 - i-^2/g-^2)."""
    I0, h = PAIR.bias_current, 1e-9
    f = PAIR.force
    ks_fd = (f(h, I0, I0) - f(-h, I0, I0)) / (2 * h)
    # I = (i- - i+)/2: i+ = I0 - I, i- = I0 + I, f = ks x - ki I
    dI = 1e-6
    ki_fd = -(f(0.0, I0 - dI, I0 + dI) - f(0.0, I0 + dI, I0 - dI)) / (2 * dI)
    assert ks_fd == pytest.approx(PAIR.ks, rel=1e-7)
    assert ki_fd == pytest.approx(PAIR.ki, rel=1e-7)
    # back-EMF: u = v- - v+ = d(psi- - psi+)/dt + ..., d(psi- - psi+)/dx = -ki (-b eta' of (2.1))
    fp, fm = PAIR.flux(h, I0, I0), PAIR.flux(-h, I0, I0)
    emf = ((fp[1] - fp[0]) - (fm[1] - fm[0])) / (2 * h) / 2
    assert 2 * emf == pytest.approx(-PAIR.ki, rel=1e-7)


def test_plant_currents_are_the_magnet_pairs():
    """The plant's inlined i = psi/L(g) equals MagnetPair.currents of each pair."""
    pl = plant()
    s = pl.state((1e-5, -2e-5, 3e-5, 4e-5, -5e-5), currents=[1.0, 2.0, 1.5, 2.5, 0.5,
                                                            3.0, 1.1, 1.2, 1.3, 1.4])
    want = []
    for j in range(5):
        want += PAIR.currents(s[j], s[10 + 2 * j], s[11 + 2 * j])
    assert pl.currents(s) == pytest.approx(want, rel=1e-14)
    assert want == pytest.approx([1.0, 2.0, 1.5, 2.5, 0.5, 3.0, 1.1, 1.2, 1.3, 1.4])


def test_small_motion_follows_voronkov_linear_model():
    """Open loop at the bias voltage from 0.1 um: the nonlinear plant's x plane follows
    (2.1) built from the same pair (L = 2 L0, R = 2 R) for 20 ms of divergence."""
    pl = plant()
    rp = pl.p.radial_plane()
    A, B = radial_plane_physical(rp)
    x0 = 1e-7
    s = pl.state((0.0, x0, 0.0, -0.5 * x0, 0.0))
    # initial I: both coils at bias current -> I = 0
    X = np.array([x0, 0.0, 0.0, -0.5 * x0, 0.0, 0.0])
    dt, n = 1e-4, 200
    Ad = expm(A * dt)
    U0 = PAIR.bias_voltage
    for _ in range(n):
        s, _ = pl.step(s, 0.0, [U0] * 10, dt, 2)
        X = Ad @ X
    assert abs(X[0]) > 10 * x0                         # it did diverge (unstable plant)
    assert s[1] == pytest.approx(X[0], rel=2e-3)
    assert s[3] == pytest.approx(X[3], rel=2e-3)
    cur = pl.currents(s)
    assert 0.5 * (cur[3] - cur[2]) == pytest.approx(X[2], rel=5e-3)


def test_dimensionless_model_is_the_same_code_scaled():
    """(2.2) from the 5-DOF machine's RadialPlaneParams equals (2.2) of its kappa, h, T."""
    rp = plant().p.radial_plane()
    kappa, h, T = rp.dimensionless
    assert kappa == pytest.approx(ROTOR.kappa)
    A, B = nondimensionalize(*radial_plane_physical(rp), rp)
    A2, B2 = radial_plane_dimensionless(kappa, h, T)
    np.testing.assert_allclose(A, A2, atol=1e-9)
    np.testing.assert_allclose(B, B2, atol=1e-9)


def test_radial_plane_needs_symmetric_bearings():
    with pytest.raises(ParameterError, match='rotor.s_a'):
        plant(rotor=ROTOR.with_(s_a=-0.2)).p.radial_plane()


def test_resting_on_touchdown_has_no_penetration_and_no_nan():
    pl = plant(gravity=(0.0, -9.80665, 0.0))
    s = pl.resting_state()
    r0 = math.hypot(s[1], s[2])
    assert r0 == pytest.approx(TD.radial_clearance)
    # drop it hard: start at the centre with 0.5 m/s downwards, coils off
    s = pl.state(velocities=(0.0, -0.35, -0.35, -0.35, -0.35), currents=[0.0] * 10)
    touched = False
    for k in range(500):
        s, c = pl.step(s, k * 1e-4, [0.0] * 10, 1e-4, 2)
        touched = touched or c[1]
        assert math.hypot(s[1], s[2]) <= TD.radial_clearance * (1 + 1e-12)
        assert all(map(math.isfinite, s))
    assert touched


def test_restitution_bounces_back():
    pl = plant(touchdown=TouchdownBearing(2.5e-4, 2.5e-4, restitution=0.5))
    s = pl.state((0.0, 2.4e-4, 0.0, 0.0, 0.0), (0.0, 0.1, 0.0, 0.0, 0.0), currents=[0.0] * 10)
    for _ in range(20):
        s, c = pl.step(s, 0.0, [0.0] * 10, 1e-4, 1)
        if c[1]:
            break
    assert c[1] and s[6] == pytest.approx(-0.05, rel=0.05)


def test_batch_equals_scalar():
    pl = plant(gravity=(0.0, -9.80665, 0.0),
               rotor=ROTOR.with_(unbalance=1e-5),
               spin=SpinProfile(speed=2000.0, rate=1e4))
    rng = np.random.default_rng(1)
    S = np.array([pl.state(rng.uniform(-2e-4, 2e-4, 5) * [0, 1, 1, 1, 1],
                           rng.normal(0, 1e-2, 5)) for _ in range(4)])
    V = rng.uniform(-5, 5, (4, 10)) + PAIR.bias_voltage
    Sb = S.copy()
    ss = [list(row) for row in S]
    for k in range(50):
        t = k * 1e-4
        Sb, cb = pl.step_batch(Sb, t, V, 1e-4, 2)
        for j in range(4):
            ss[j], c = pl.step(ss[j], t, list(V[j]), 1e-4, 2)
            assert tuple(cb[j]) == c
    np.testing.assert_allclose(Sb, np.array(ss), rtol=1e-12, atol=1e-18)


def _free_whirl(Jp, speed):
    """Tilt free motion, magnets unpowered (coils off, no force): returns the y response."""
    pl = plant(rotor=ROTOR.with_(Jp=Jp), spin=SpinProfile(speed=speed, rate=1e9))
    s = pl.state((0.0,) * 5, (0.0, -1e-3, 0.0, 1e-3, 0.0),
                 currents=[0.0] * 10)
    s, _ = pl.step(s, 1.0, [0.0] * 10, 1e-3, 10)     # t = 1 s: at full speed
    return s


def test_gyroscopic_coupling_turns_tilt_rate_into_the_other_plane():
    """Jt by'' = Jp Omega bx' (Euler, small tilts): a pure x tilt rate bends y."""
    s0, s1 = _free_whirl(0.0, 1000.0), _free_whirl(0.3, 1000.0)
    assert s0[2] == 0.0 and s0[4] == 0.0            # no coupling without Jp
    # precession of the tilt rate at gamma = Jp Omega/Jt: by = wx (1 - cos(gamma t))/gamma
    wx, gamma, t = 2e-3 / 0.6, 0.3 * 1000.0 / 2.9, 1e-3
    by = wx * (1 - math.cos(gamma * t)) / gamma
    assert s1[4] == pytest.approx(0.3 * by, rel=2e-3)
    assert s1[2] == pytest.approx(-0.3 * by, rel=2e-3)
    # and none at rest
    assert _free_whirl(0.3, 0.0)[4] == 0.0


def test_unbalance_force_is_m_e_omega_squared():
    e, w = 1e-5, 1500.0
    pl = plant(rotor=ROTOR.with_(unbalance=e), spin=SpinProfile(speed=w, rate=1e12))
    s = pl.state(currents=[0.0] * 10)
    d = pl.derivative(s, [0.0] * 10, w, 0.0)
    # both bearings accelerate by e w^2 along x at theta = 0 (force through the centre)
    assert d[6] == pytest.approx(e * w * w) and d[8] == pytest.approx(e * w * w)
    assert d[7] == pytest.approx(0.0, abs=1e-12)


def test_gravity_is_projected_on_45_degree_axes():
    pl = plant(gravity=(0.0, -9.81, 0.0))
    gx, gy, gz = pl.g
    assert gx == pytest.approx(-9.81 / math.sqrt(2)) and gy == pytest.approx(gx)
    pl0 = plant(gravity=(0.0, -9.81, 0.0), axes_angle=math.pi / 2)
    assert pl0.g[0] == pytest.approx(-9.81) and pl0.g[1] == pytest.approx(0.0, abs=1e-12)


def test_two_quadrant_amplifier_never_drives_negative_current():
    pl = plant()
    s = pl.state()
    for _ in range(200):
        s, _ = pl.step(s, 0.0, [-100.0] * 10, 1e-4, 2)
    assert min(pl.currents(s)) == 0.0


def test_amplifier_limits_are_applied():
    pl = plant()
    assert pl.clip([1e3] * 5 + [-1e3] * 5) == [100.0] * 5 + [-100.0] * 5


@pytest.mark.parametrize('make, name', [
    (lambda: RotorParams(m=-1.0, Jt=1, Jp=0.1, s_a=-0.1, s_b=0.1), 'm'),
    (lambda: RotorParams(m=1.0, Jt=1, Jp=3.0, s_a=-0.1, s_b=0.1), 'Jp'),
    (lambda: RotorParams(m=1.0, Jt=1, Jp=0.1, s_a=0.1, s_b=0.1), 's_b'),
    (lambda: PAIR.with_(gap=0.0), 'gap'),
    (lambda: PAIR.with_(gap=-1e-3), 'gap'),
    (lambda: PAIR.with_(R=0.0), 'R'),
    (lambda: PAIR.with_(bias_current=200.0), 'bias_current'),
    (lambda: TouchdownBearing(-1e-4, 1e-4), 'radial_clearance'),
    (lambda: TouchdownBearing(1e-4, 1e-4, restitution=1.5), 'restitution'),
    (lambda: PlantParams(ROTOR, PAIR, PAIR, TouchdownBearing(6e-4, 1e-4)), 'radial_clearance'),
    (lambda: PlantParams(ROTOR, PAIR, PAIR, TouchdownBearing(1e-4, 5e-4)), 'axial_clearance'),
    (lambda: SpinProfile(speed=100.0, rate=0.0), 'spin.rate'),
])
def test_bad_parameters_name_the_parameter_and_range(make, name):
    with pytest.raises(ParameterError) as e:
        make()
    assert e.value.name == name and 'allowed' in str(e.value)


def test_linear_voronkov_plant_is_exact_zoh_of_2_2():
    lp = LinearVoronkovPlant(3.0, 0.4, 2.0)
    A, B = radial_plane_dimensionless(3.0, 0.4, 2.0)
    x0 = np.array([0.1, 0.0, 0.0, -0.05, 0.0, 0.0])
    s = lp.state_from_planes(x0)
    u = 0.3
    # u = v- - v+ on bearing A of plane x
    v = [0.0] * 10
    v[2], v[3] = -u / 2, u / 2
    s1, _ = lp.step(s, 0.0, v, 0.01)
    M = expm(np.block([[A * 0.01, B * 0.01], [np.zeros((2, 8))]]))
    np.testing.assert_allclose(s1[:6], M[:6, :6] @ x0 + M[:6, 6:] @ [u, 0.0], atol=1e-14)
    assert lp.positions(s1)[1] == s1[0] and lp.positions(s1)[3] == s1[3]
