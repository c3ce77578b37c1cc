"""Unbalance control at speed through the node graph (real rclpy and DDS): the
keyphasor from the sensors node, the synchronous compensator in the radial
controller, the monitor's 1x report; the exact stability analysis behind the gain
schedule; bad input."""
import math
import os

import numpy as np
import pytest

from amb_ros import stack
from amb_ros.bag import read_bag
from amb_ros.errors import ParameterError

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')
WINDOW = 2000                      # the last 0.2 s, at 250 Hz


def scenario(mode):
    """The default scenario, the spin-up started at 0.3 s: 250 Hz from 1.3 s, to 1.6 s."""
    cfg = stack.load_stack(DEFAULT)
    for sec in cfg.values():
        sec['spin.start'] = 0.3
    cfg['plant']['duration'] = 1.6
    cfg['monitor']['status_period'] = 0.2
    cfg['radial_controller']['unbalance.mode'] = mode
    return cfg


def fit_1x(theta, x):
    """Least-squares 1x amplitude and phase (x = m + |X| cos(theta + arg X))."""
    A = np.column_stack([np.ones_like(theta), np.cos(theta), np.sin(theta)])
    c, *_ = np.linalg.lstsq(A, x, rcond=None)
    X = c[1] - 1j * c[2]
    return abs(X), np.angle(X)


def bag_1x(bag):
    """1x of the orbit (xa, ya, xb, yb) and of the 8 radial coil currents over the last
    WINDOW steps, from the bag's truth, and the monitor's last synchronous report."""
    data = read_bag(str(bag), ['amb/rotor/state', 'amb/coil/current', 'diagnostics',
                               'amb/radial/voltage'])
    st = data['amb/rotor/state'][-WINDOW:]
    cur = {s: m for s, m in data['amb/coil/current']}
    theta = np.array([m.position[5] for _, m in st])
    X = np.array([m.position[1:5] for _, m in st])
    I = np.array([cur[s].effort[2:10] for s, _ in st])
    orbit = [fit_1x(theta, X[:, j]) for j in range(4)]
    current = [fit_1x(theta, I[:, j]) for j in range(8)]
    report = None
    for _, m in data['diagnostics']:
        for s in m.status:
            if s.name == 'amb_ros/synchronous' and s.values:
                report = {kv.key: float(kv.value) for kv in s.values}
    V = np.array([m.effort for _, m in data['amb/radial/voltage']])
    return orbit, current, report, V


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    from test_stack import run_stack
    out = {}
    for mode in ('off', 'force_free', 'displacement_free'):
        bag = tmp_path_factory.mktemp(mode) / 'bag'
        k, fault = run_stack(scenario(mode), bag)
        assert fault is None and k == 16000, (mode, fault)
        out[mode] = bag_1x(bag)
    return out


def test_the_plain_cascade_drives_a_synchronous_current_and_orbit(runs):
    orbit, current, _, _ = runs['off']
    assert 1.4 < max(a for a, _ in orbit) / 5e-6 < 1.5          # 7.3 um = 1.46 e
    assert 0.9 < max(a for a, _ in current) < 1.5               # A of 1x ripple


def test_force_free_cuts_the_1x_coil_current_by_20_db_and_the_orbit_tends_to_e(runs):
    plain, ff = runs['off'], runs['force_free']
    cut = 20 * math.log10(max(a for a, _ in plain[1]) / max(a for a, _ in ff[1]))
    assert cut >= 20.0, cut
    e = 5e-6
    assert all(abs(a / e - 1) < 0.05 for a, _ in ff[0])        # about the axis of inertia
    assert np.max(np.abs(ff[3])) < 100.0 - 1e-9                 # never at the amplifier limit


def test_displacement_free_cuts_the_1x_orbit_by_20_db(runs):
    plain, df = runs['off'], runs['displacement_free']
    cut = 20 * math.log10(max(a for a, _ in plain[0]) / max(a for a, _ in df[0]))
    assert cut >= 20.0, cut
    assert np.max(np.abs(df[3])) < 100.0 - 1e-9


@pytest.mark.parametrize('mode', ['off', 'force_free', 'displacement_free'])
def test_the_monitors_1x_agrees_with_a_fourier_fit_of_the_bag(runs, mode):
    orbit, current, rep, _ = runs[mode]
    assert rep is not None and rep['speed_hz'] == pytest.approx(250.0, rel=1e-3)
    for j, a in enumerate(('xa', 'ya', 'xb', 'yb')):
        amp, ph = orbit[j]
        assert rep[a + '.orbit_1x_m'] == pytest.approx(amp, rel=1e-3, abs=1e-10)
        if amp > 1e-7:
            assert abs(math.remainder(rep[a + '.orbit_1x_phase_rad'] - ph, 2 * math.pi)) < 1e-3
    coils = [a + s for a in ('xa', 'ya', 'xb', 'yb') for s in '+-']
    for j, c in enumerate(coils):
        assert rep[c + '.current_1x_A'] == pytest.approx(current[j][0], rel=1e-3, abs=1e-5)
    assert rep['A.current_1x_A'] == pytest.approx(max(c[0] for c in current[:4]), rel=1e-3)


def test_the_gain_schedule_keeps_the_exact_compensated_loop_stable_where_a_fixed_gain_is_not():
    """At 40 Hz the force-free notch with mu = 0.005 (time constant 20 ms) is unstable
    (the loop's stiffness is needed there against the magnets' negative stiffness),
    though the averaged rule Re(eig(Phi S)) > 0 holds: the exact analysis sees it, and
    the schedule stays below it."""
    from amb_ros.analysis.synchronous import compensated_radius
    p = dict(scenario('force_free')['radial_controller'])
    sched = stack.unbalance_schedule(p)
    for c in sched['checks']:
        assert c['lambda_min_re'] > 0.9                        # averaged: fine everywhere
        assert c['radius'] < 1.0                               # scheduled: stable everywhere
    w = 2 * math.pi * 40
    loop = stack.sensitivity_loops(None, p, speed=w, only='radial')['radial']
    assert compensated_radius(loop, sched['table'](w), 0.005, 'force_free', w) > 1.0
    assert sched['mu_limit'](w) < 0.005


def test_the_compensator_switches_live_and_follows_the_graph(tmp_path):
    """ros2 param set unbalance.mode mid-run: off -> force_free, the 1x current falls;
    off and on again, the cached compensator runs again; a refused mode leaves the
    controller as it was."""
    from rclpy.parameter import Parameter

    from amb_ros.cli.run import InProcessStack
    cfg = scenario('off')
    for sec in cfg.values():
        sec['spin.start'] = 0.2
        sec['spin.rate'] = 1e4                       # at 250 Hz by 0.36 s
    cfg['plant']['duration'] = 0.0
    # the sets below run in this (the loop's) thread while the plant is held: a machine 5x
    # slower than this one builds a schedule for about 10 s (test_live sets through the
    # service, with the shipped timeout, while the loop runs)
    cfg['plant']['lockstep_timeout'] = 60.0
    st = InProcessStack(cfg, tmp_path / 'bag', True)
    try:
        ctl = st.nodes['radial_controller']
        st.plant.n_end = 5000
        assert st.spin_until(lambda: st.plant.finished, 120)
        r = ctl.set_parameters([Parameter('unbalance.mode', value='force_free')])[0]
        assert r.successful, r.reason
        bad = ctl.set_parameters([Parameter('unbalance.mode', value='sideways')])[0]
        assert not bad.successful and 'unbalance.mode' in bad.reason
        comp = ctl.comp
        for mode in ('off', 'force_free'):
            r = ctl.set_parameters([Parameter('unbalance.mode', value=mode)])[0]
            assert r.successful, r.reason
        assert ctl.comp is comp and comp.mode == 'force_free' and ctl.needs_key
        st.plant.finished = False
        st.plant.n_end = 9000
        assert st.spin_until(lambda: st.plant.finished, 120)
        assert st.fault() is None and st.plant.k == 9000
        st.drain()
    finally:
        st.close()
    _, current, _, _ = bag_1x(tmp_path / 'bag')
    assert max(a for a, _ in current) < 0.1


def test_unbalance_control_with_voronkovs_law_is_refused():
    p = dict(scenario('force_free')['radial_controller'], law='voronkov')
    with pytest.raises(ParameterError) as e:
        stack.build_compensator(p)
    assert 'unbalance.mode' in str(e.value) and 'linear law' in str(e.value)


@pytest.mark.parametrize('below', ['freeze', 'off'])
def test_below_min_speed_the_coefficients_are_held_or_forgotten(below):
    """The compensator learns at 250 Hz; when the keyphasor speed falls below
    min_speed, ``freeze`` holds the coefficients (and keeps applying them), ``off``
    forgets them."""
    from amb_ros.control.unbalance import SpeedTable, SynchronousCompensator
    table = SpeedTable([100.0, 2000.0], [np.eye(4, dtype=complex)] * 2)
    comp = SynchronousCompensator('force_free', 1e-4, 0.01, 188.5, table, below)
    w = 1570.8
    for k in range(3000):
        th = (w * k * 1e-4) % (2 * math.pi)
        comp.step([1e-6 * math.cos(th)] * 4, th, w)
    learnt = comp.C.copy()
    assert abs(learnt[0] - 1e-6) < 1e-8                          # it found the 1x
    comp.step([0.0] * 4, 0.3, 100.0)                             # below min_speed
    if below == 'freeze':
        assert np.array_equal(comp.C, learnt) and not comp.active
    else:
        assert not np.any(comp.C)


def test_a_new_time_constant_takes_effect_at_a_constant_speed():
    """The gain is part of the cached Phi: a live time constant recomputes it."""
    from amb_ros.control.unbalance import SpeedTable, SynchronousCompensator
    table = SpeedTable([100.0, 2000.0], [np.eye(4, dtype=complex)] * 2)
    comp = SynchronousCompensator('force_free', 1e-4, 0.01, 188.5, table)
    comp.step([1e-6] * 4, 0.0, 1570.8)
    assert comp._phi[0, 0] == pytest.approx(2 * 1e-4 / 0.01)
    comp.set_time_constant(0.05)
    comp.step([1e-6] * 4, 0.1, 1570.8)                       # the same speed
    assert comp._phi[0, 0] == pytest.approx(2 * 1e-4 / 0.05)
