"""The backup bearing's touchdowns (model.touchdown.ContactState): each one's severity,
the machine's drop log, the sub-steps a contact needs, and a drop's peak force that
converges when the step is halved."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from amb_ros.bag import read_bag, step_series
from amb_ros.errors import ParameterError
from amb_ros.model.touchdown import MERGE_S, ContactModel, ContactState
from amb_ros.report.droplog import append, read_totals
from amb_ros.stack import build_plant, load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', 'config')
DEFAULT = os.path.join(CONFIG, 'default.yaml')


def _state(x, y, vx=0.0, vy=0.0):
    s = [0.0] * 21
    s[1], s[2], s[6], s[7] = x, y, vx, vy
    return s


def test_a_touchdown_is_booked_with_its_peak_impulse_and_backward_whirl():
    """Bearing A pressed 10 um into a 250 um clearance (1e8 N/m: 1000 N), its centre
    turning backward at 100 Hz for 20 ms; then free for 2 MERGE_S; then a short
    second contact: two touchdowns, the first with a whirl of -100 Hz."""
    m = ContactModel(2.5e-4, stiffness=1e8, damping=0.0, friction=0.0)
    st = ContactState(m)
    h, r, w = 1e-5, 2.6e-4, -2 * math.pi * 100.0
    n1 = 2000
    for k in range(n1):
        th = w * k * h
        st.after_substep(_state(r * math.cos(th), r * math.sin(th)), 0.0, h)
    for k in range(int(2 * MERGE_S / h)):
        st.after_substep(_state(0.0, 0.0), 0.0, h)
    for k in range(50):
        st.after_substep(_state(r, 0.0), 0.0, h)
    tds = st.touchdowns()
    assert [e['bearing'] for e in tds] == ['A', 'A']
    first = tds[0]
    assert first['peak_force_N'] == pytest.approx(1e8 * 1e-5)
    assert first['impulse_N_s'] == pytest.approx(1e3 * n1 * h, rel=1e-9)
    assert first['contact_s'] == pytest.approx(n1 * h)
    assert first['backward_whirl_s'] == pytest.approx((n1 - 1) * h)
    assert first['whirl_hz'] == pytest.approx(-100.0, rel=1e-3)
    assert tds[1]['whirl_hz'] is None                   # it did not turn round: no whirl
    assert tds[1]['t_start_s'] > first['t_end_s'] + MERGE_S


def test_the_drop_log_adds_up_a_machines_drops_and_skips_a_torn_line(tmp_path):
    log = tmp_path / 'm1' / 'drops.jsonl'
    ev = {'bearing': 'A', 't_start_s': 0.1, 't_end_s': 0.2, 'peak_force_N': 5e3,
          'impulse_N_s': 3.0, 'friction_energy_J': 40.0, 'contact_s': 0.05,
          'backward_whirl_s': 0.01, 'whirl_angle_rad': 0.0, 'spin_rad_s': 1570.8,
          'whirl_hz': None}
    assert append(str(log), 'run1', []) is None and not log.exists()
    append(str(log), 'run1', [ev, dict(ev, bearing='B', peak_force_N=7e3)], 1570.8)
    with open(log, 'a') as f:
        f.write('{"torn line\n')
    rec = append(str(log), 'run2', [ev], 1570.8)
    t = rec['totals']
    assert t['drops'] == 2 and t['touchdowns'] == 3 and t['peak_force_N'] == 7e3
    assert t['impulse_N_s'] == pytest.approx(9.0) and t['friction_energy_J'] == pytest.approx(120)
    assert read_totals(str(log)) == t
    lines = [json.loads(x) for x in log.read_text().splitlines() if x.startswith('{"utc')]
    assert [x['run'] for x in lines] == ['run1', 'run2']


def test_a_contact_too_stiff_for_the_sub_steps_is_refused():
    p = dict(load_stack(DEFAULT)['plant'], **{'touchdown.model': 'contact',
                                              'touchdown.stiffness': 1e11, 'substeps': 8})
    with pytest.raises(ParameterError) as e:
        build_plant(p)
    assert e.value.name == 'substeps' and '>= 25' in e.value.allowed


def test_a_housing_on_its_mount_settles_where_the_two_springs_balance():
    """The shaft held 10 um into the clearance of bearing A: the housing on its mount
    (k_m 1e8, c_m 5e4, 2 kg) settles at u = k_c (r - c) / (k_c + k_m), the two springs
    in series, and the contact force is k_m u; bearing B, free, does not move."""
    kc, km, c, r = 1e9, 1e8, 2.5e-4, 2.6e-4
    m = ContactModel(c, stiffness=kc, damping=0.0, friction=0.0, mount_stiffness=km,
                     mount_damping=5e4, mount_mass=2.0)
    st = ContactState(m)
    s = _state(r, 0.0)

    def rotor(x, *_):                                # the shaft held: only the forces count
        st.forces(x[1], x[2], x[6], x[7], x[3], x[4], x[8], x[9], 0.0)
        return [0.0] * len(x)
    for _ in range(20000):
        st.rk4(rotor, s, 1e-6, ((),) * 3)
    u = kc * (r - c) / (kc + km)
    assert st.u[0] == pytest.approx(u, rel=1e-6) and abs(st.u[1]) < 1e-15
    assert st.u[2:4] == [0.0, 0.0]
    st.forces(r, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert -st._f[0] == pytest.approx(km * u, rel=1e-5)
    assert st.touching(0, r, 0.0) and not st.touching(1, 0.0, 0.0)


def test_a_mount_without_a_housing_mass_a_damper_alone_or_a_housing_too_light_is_refused():
    with pytest.raises(ParameterError) as e:
        ContactModel(2.5e-4, mount_stiffness=1e8, mount_mass=0.0)
    assert e.value.name == 'touchdown.mount_mass'
    with pytest.raises(ParameterError) as e:         # a damper alone would do nothing
        ContactModel(2.5e-4, mount_damping=5e4)
    assert e.value.name == 'touchdown.mount_damping' and 'rigid' in e.value.allowed
    p = dict(load_stack(DEFAULT)['plant'], **{'touchdown.model': 'contact',
                                              'touchdown.stiffness': 1e9, 'substeps': 8,
                                              'touchdown.mount_stiffness': 1e8,
                                              'touchdown.mount_mass': 0.01})
    with pytest.raises(ParameterError) as e:           # sqrt(k (2/m + 1/m_h)): 50 kHz
        build_plant(p)
    assert e.value.name == 'substeps'


def _drop(tmp_path, substeps, shared='', tag=''):
    """The fault matrix's drop at speed in the core engine at ``substeps``; ``shared``: a
    YAML line of shared parameters on top (under /**). (summary.json, stdout)"""
    name = 's%d%s' % (substeps, tag)
    over = tmp_path / (name + '.yaml')
    over.write_text('/**/plant:\n  ros__parameters:\n    substeps: %d\n    touchdown: '
                    '{drop_log: %s}\n' % (substeps, tmp_path / 'drops.jsonl') +
                    ('/**:\n  ros__parameters:\n    %s\n' % shared if shared else ''))
    out = tmp_path / ('run_' + name)
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', DEFAULT, '--config',
                        os.path.join(CONFIG, 'faults', 'drop_at_speed.yaml'),
                        '--config', str(over), '--engine', 'core', '--out', str(out),
                        '--quiet'], capture_output=True, text=True, timeout=600)
    run = sorted(out.glob('*'))[-1]
    return json.loads((run / 'summary.json').read_text()), r.stdout, run


def _steady_whirl_hz(run, last=0.1):
    """The whirl frequency [Hz] of each bearing's centre over the run's last ``last``
    seconds, from its bag: the slope of the unwrapped angle (negative: backward)."""
    data = read_bag(str(run / 'bag'), ['amb/rotor/state'])
    t, _, X, _ = step_series(data['amb/rotor/state'], 'position', 1e-4, 6)
    tail = t >= t[-1] - last
    return [np.polyfit(t[tail], np.unwrap(np.arctan2(X[tail, iy], X[tail, ix])), 1)[0] /
            (2 * math.pi) for ix, iy in ((1, 2), (3, 4))]


def test_a_drop_at_speed_converges_when_the_contact_step_is_halved(tmp_path):
    """The drop at 250 Hz of the fault matrix (mu 0.3, the sleeve's housing on a damped
    mount): from 8 to 16 sub-steps the landing of each bearing (its first touchdown:
    when, its peak force) and the backward whip it settles into (its last touchdown:
    the whirl frequency and the peak force) change by less than 5 %, and it never
    reaches the hard stop (the bounces in between are chaotic in detail: their number
    and split differ); the summary lists the touchdowns; the drop log holds both runs.
    At a lower spin the whip keeps its frequency (it is the machine's)."""
    a, text, run_a = _drop(tmp_path, 8)
    b, _, _ = _drop(tmp_path, 16)
    ta, tb = a['backup_bearing']['touchdowns'], b['backup_bearing']['touchdowns']
    for bearing in 'AB':
        ea = [e for e in ta if e['bearing'] == bearing]
        eb = [e for e in tb if e['bearing'] == bearing]
        assert eb[0]['peak_force_N'] == pytest.approx(ea[0]['peak_force_N'], rel=0.05)
        assert eb[0]['t_start_s'] == pytest.approx(ea[0]['t_start_s'], abs=2e-4)
        wa, wb = ea[-1], eb[-1]
        assert wa['whirl_hz'] < -100.0 and wa['backward_whirl_s'] > 0.1, wa   # a whip
        assert wb['whirl_hz'] == pytest.approx(wa['whirl_hz'], rel=0.05)
        assert wb['peak_force_N'] == pytest.approx(wa['peak_force_N'], rel=0.05)
    assert a['backup_bearing']['hard_stops'] == b['backup_bearing']['hard_stops'] == 0
    assert 'touchdown 1 (' in text and 'peak' in text and 'impulse' in text
    assert 'mount' in text and 'drop log' in text
    assert read_totals(str(tmp_path / 'drops.jsonl'))['drops'] == 2
    # dry whip, not a forced 1x whirl: at 1200 rad/s (191 Hz) instead of 1570.8 (250
    # Hz) the machine whips backward at the same steady frequency (its last 0.1 s)
    slow, _, run_s = _drop(tmp_path, 8, 'spin: {speed: 1200.0, rate: 1.0e+6, start: 0.0}',
                           'slow')
    assert slow['backup_bearing']['touchdowns'][0]['spin_rad_s'] == pytest.approx(1200.0)
    for fa, fs in zip(_steady_whirl_hz(run_a), _steady_whirl_hz(run_s)):
        assert fa < -100.0 and fs == pytest.approx(fa, rel=0.05), (fa, fs)


def test_on_a_rigid_mount_the_same_whip_has_no_steady_state_and_reaches_the_hard_stop(
        tmp_path):
    """The same drop with the sleeve fixed to the frame (mount_stiffness 0): nothing takes
    the friction's tangential force, the whip runs away to the hard stop."""
    a, text, _ = _drop(tmp_path, 8, 'touchdown: {mount_stiffness: 0.0, mount_damping: 0.0, '
                             'mount_mass: 0.0}')
    assert a['backup_bearing']['hard_stops'] > 0
    assert 'stiffness exceeded' in text


@pytest.mark.parametrize('config', ['default.yaml', 'flexible.yaml'])
def test_a_rotor_resting_on_mounted_backup_bearings_deflects_each_mount_by_its_share(config):
    """Coils off, no spin: the rotor comes to rest on both backup bearings; each housing
    then sits at N / k_m under its bearing's contact force N, and the two forces carry
    the weight (the rigid plant's lists and the flexible one's arrays alike)."""
    p = dict(load_stack(os.path.join(CONFIG, config))['plant'], **{
        'touchdown.model': 'contact', 'touchdown.stiffness': 1e8, 'touchdown.damping': 2e4,
        'touchdown.friction': 0.0, 'touchdown.mount_stiffness': 5e7,
        'touchdown.mount_damping': 5e4, 'touchdown.mount_mass': 2.0, 'substeps': 4,
        'spin.speed': 0.0})
    pl, s = build_plant(p)
    dt = p['dt']
    for k in range(3000):
        s, _ = pl.step(s, k * dt, [0.0] * 10, dt, p['substeps'])
    st = pl.contact
    view = pl._bearing_view(s) if config == 'flexible.yaml' else s
    N = [st.model.force(*st.relative(j, view[1 + 2 * j], view[2 + 2 * j], view[6 + 2 * j],
                                     view[7 + 2 * j], st.u), 0.0, 0.0)[2] for j in (0, 1)]
    for j in (0, 1):
        assert math.hypot(st.u[2 * j], st.u[2 * j + 1]) == pytest.approx(N[j] / 5e7, rel=1e-3)
    assert sum(N) == pytest.approx(pl.m * math.hypot(*p['gravity']), rel=0.02)
    assert pl.hard_stops == 0


def test_amb_run_names_a_mount_damper_without_its_stiffness_in_one_line(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    touchdown: {model: contact, '
                   'mount_damping: 5.0e+4}\n')
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--engine', 'core', '--config',
                        DEFAULT, '--config', str(bad), '--out', str(tmp_path / 'o'),
                        '--quiet'], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and 'Traceback' not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and 'touchdown.mount_damping' in lines[0]
    assert 'touchdown.mount_stiffness 0' in lines[0]
    assert not (tmp_path / 'o').exists()
