"""The backup bearing's touchdowns (model.touchdown.ContactState): each one's severity,
the machine's drop log, the sub-steps a contact needs, and a drop's peak force that
converges when the step is halved."""
import json
import math
import os
import subprocess
import sys

import pytest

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


def _drop(tmp_path, substeps):
    over = tmp_path / ('s%d.yaml' % substeps)
    over.write_text('/**/plant:\n  ros__parameters:\n    substeps: %d\n    touchdown: '
                    '{drop_log: %s}\n' % (substeps, tmp_path / 'drops.jsonl'))
    out = tmp_path / ('run%d' % substeps)
    r = subprocess.run([sys.executable, '-m', 'amb_ros.run', '--config', DEFAULT, '--config',
                        os.path.join(CONFIG, 'faults', 'drop_at_speed_no_friction.yaml'),
                        '--config', str(over), '--engine', 'core', '--out', str(out),
                        '--quiet'], capture_output=True, text=True, timeout=600)
    run = sorted(out.glob('*'))[-1]
    return json.loads((run / 'summary.json').read_text()), r.stdout


def test_a_drop_at_speed_converges_when_the_contact_step_is_halved(tmp_path):
    """The frictionless drop at 250 Hz of the fault matrix: the landing of each bearing
    (its first touchdown: when, and its peak force) and the impulse of all its
    touchdowns change by less than 5 % from 8 to 16 sub-steps (the bounces after the
    landing are chaotic in detail: their number and split differ); the summary lists
    every touchdown, and the drop log holds the two runs."""
    a, text = _drop(tmp_path, 8)
    b, _ = _drop(tmp_path, 16)
    ta, tb = a['backup_bearing']['touchdowns'], b['backup_bearing']['touchdowns']
    assert ta and tb
    for bearing in 'AB':
        ea = [e for e in ta if e['bearing'] == bearing]
        eb = [e for e in tb if e['bearing'] == bearing]
        assert eb[0]['peak_force_N'] == pytest.approx(ea[0]['peak_force_N'], rel=0.05)
        assert eb[0]['t_start_s'] == pytest.approx(ea[0]['t_start_s'], abs=2e-4)
        assert sum(e['impulse_N_s'] for e in eb) == pytest.approx(
            sum(e['impulse_N_s'] for e in ea), rel=0.05)
    assert 'touchdown 1 (' in text and 'peak' in text and 'impulse' in text
    assert 'drop log' in text
    assert read_totals(str(tmp_path / 'drops.jsonl'))['drops'] == 2
