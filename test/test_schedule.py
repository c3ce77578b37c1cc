"""Gains scheduled over the spin speed (control.schedule): the interpolation rule, the
bumpless switch, the loop analysis and the acceptance at every scheduled and
interpolated speed, the shipped flywheel that keeps zone A only with its schedule, and
one clear line for every bad schedule."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from amb_ros import stack
from amb_ros.analysis.cascade import A_W, G_KI, CascadeGains
from amb_ros.analysis.margins import margins
from amb_ros.config import ConfigError
from amb_ros.control.cascade_axis import CascadeAxis
from amb_ros.control.schedule import GainSchedule, ScheduledCascade, schedule_point
from amb_ros.errors import ParameterError
from amb_ros.model.rotor import SpinProfile
from amb_ros.stack import load_stack
from amb_ros.stack.acceptance import accept, judged_speeds

CFG = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'config')
FLYWHEEL = [os.path.join(CFG, f) for f in ('default.yaml', 'flywheel.yaml')]
UNSCHEDULED = FLYWHEEL + [os.path.join(CFG, 'flywheel_unscheduled.yaml')]


def overlay(tmp_path, radial, base=FLYWHEEL):
    f = tmp_path / 'over.yaml'
    f.write_text('/**/radial_controller:\n  ros__parameters:\n' + ''.join(
        '    %s: %s\n' % kv for kv in radial.items()))
    return base + [str(f)]


def test_each_gain_is_linear_in_the_speed_between_points_and_held_beyond():
    speeds = (0.0, 100.0, 400.0)
    s = GainSchedule(speeds, {'Kp': (), 'Ki': (), 'Kd': (10.0, 30.0, 0.0), 'Kdd': ()})
    base = CascadeGains(Kp=5.0, Ki=2.0, Kd=1.0, Kdd=0.5)
    for w in (-5.0, 0.0, 37.5, 100.0, 250.0, 399.0, 400.0, 1e4):
        g = s.gains_at(base, w)
        assert g.Kd == pytest.approx(np.interp(w, speeds, (10.0, 30.0, 0.0)), abs=1e-12)
        assert (g.Kp, g.Ki, g.Kdd) == (5.0, 2.0, 0.5)       # not scheduled: the law's own
    assert schedule_point(speeds, 250.0) == (1, 0.5)


def test_a_change_of_ki_in_the_running_loop_moves_no_voltage():
    """The integral term is carried across a re-tune: after Ki is doubled the voltage
    moves by the new period's own integral increment alone; set_gains (a live set) would
    jump by the whole integral's share."""
    dt = 1e-4
    axes = [CascadeAxis(CascadeGains(Kp=7e5, Ki=4.8e7, Kd=1900.0, Kdd=2.8), dt, 2.0, -1e6,
                        1e6) for _ in range(3)]
    for a in axes:
        for k in range(200):
            a.step(1e-7 * math.sin(0.01 * k) + 2e-6)
    new = CascadeGains(Kp=7e5, Ki=9.6e7, Kd=1900.0, Kdd=2.8)
    ki_w = axes[0].G[G_KI] * axes[0].A[A_W]
    axes[1].retune(new)
    axes[2].set_gains(new)
    assert axes[1].G[G_KI] * axes[1].A[A_W] == pytest.approx(ki_w, rel=1e-12)
    e = 2e-6
    v0, v1, v2 = (a.step(e)[0] for a in axes)
    # only this period's own error meets the new Ki (v+ = U0 - (... + Ki w))
    assert v1 - v0 == pytest.approx(-(new.Ki - 4.8e7) * e * dt, rel=1e-6)
    assert abs(v2 - v0) > 100 * abs(v1 - v0)          # the plain write is the bump


def test_the_scheduled_law_follows_the_spin_profile():
    spin = SpinProfile(1000.0, 1000.0, 0.5)
    sched = GainSchedule((0.0, 1000.0), {'Kp': (), 'Ki': (), 'Kd': (1000.0, 3000.0),
                                         'Kdd': ()})
    law = ScheduledCascade([CascadeAxis(CascadeGains(Kp=7e5, Kd=1.0), 1e-4, 2.0, -100.0,
                                        100.0)], sched, spin)
    for t, kd in ((0.2, 1000.0), (0.75, 1500.0), (1.5, 3000.0), (9.0, 3000.0)):
        law.step(t, [0.0], [0.0], [0.0])
        assert law.axes[0].gains.Kd == pytest.approx(kd)
    law.set_gains(CascadeGains(Kp=8e5, Kd=5.0))       # a live set of what is not scheduled
    assert (law.axes[0].gains.Kp, law.axes[0].gains.Kd) == (8e5, 3000.0)


def test_the_loop_at_a_speed_is_the_loop_of_the_interpolated_gains():
    """The analysis and the acceptance see at each speed exactly the gains the running
    law has there: the scheduled loop's margins are those of one unscheduled set with the
    interpolated Kd."""
    cfg = load_stack(FLYWHEEL)
    p = cfg['radial_controller']
    w = 1100.0                                           # inside the second interval
    kd = float(np.interp(w, p['schedule.speeds'], p['schedule.Kd']))
    fixed = dict(p, **{'schedule.speeds': [], 'schedule.Kd': [], 'cascade.Kd': kd})
    a = margins(stack.sensitivity_loops(None, p, w, only='radial')['radial'])
    b = margins(stack.sensitivity_loops(None, fixed, w, only='radial')['radial'])
    assert [m['peak'] for m in a] == pytest.approx([m['peak'] for m in b], rel=1e-12)


def test_the_acceptance_judges_every_scheduled_point_and_the_midpoints():
    p = load_stack(FLYWHEEL)['radial_controller']
    speeds = judged_speeds(p, False)
    for w in (0.0, 785.4, 1570.8, 392.7, 1178.1):
        assert any(abs(w - x) < 1e-9 for x in speeds), (w, speeds)
    p = dict(p, **{'schedule.speeds': [0.0, 100.0, 3000.0], 'schedule.Kd': [1898.6] * 3})
    speeds = judged_speeds(p, False)
    assert 100.0 in speeds and 50.0 in speeds and 3000.0 not in speeds   # inside the range


def test_the_flywheel_keeps_zone_a_only_with_its_schedule(tmp_path):
    """Scheduled: zone A over the whole range (worst below 3). The same gains without
    the schedule lose it at speed, and the acceptance refuses them naming the speed."""
    sched = load_stack(FLYWHEEL)['radial_controller']
    _, worst = accept(sched, False)
    assert worst < 3.0
    with pytest.raises(ConfigError) as e:
        load_stack(overlay(tmp_path, {'margin.enforce': 'true'}, UNSCHEDULED))
    msg = str(e.value)
    assert 'rpm' in msg and 'margin.speed_range' in msg and '\n' not in msg, msg
    lost = float(msg.split(' rpm')[0].split('at ')[-1])
    assert 5000.0 < lost < 15000.0, msg


def _run(tmp_path, files, name):
    args = []
    for f in files:
        args += ['--config', f]
    out = tmp_path / name
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run'] + args + [
        '--engine', 'core', '--out', str(out), '--quiet', '--no-plots'],
        capture_output=True, text=True, timeout=900)
    runs = sorted(p for p in out.glob('*') if p.is_dir())
    assert runs, r.stdout + r.stderr
    return r.returncode, json.loads((runs[-1] / 'summary.json').read_text())


def test_the_scheduled_spin_up_runs_in_zone_a_and_the_unscheduled_one_does_not(tmp_path):
    """The default scenario's spin-up to 250 Hz on the flywheel: with the schedule the
    rotor settles, ISO 14839-2 zone A, result OK; the at-rest gains at every speed
    (margin.enforce false) never settle again once the backward tilt mode loses its
    damping: no zone, an orbit several times larger."""
    rc, sm = _run(tmp_path, FLYWHEEL, 'scheduled')
    assert rc == 0 and sm['ok'] and sm['iso_zone'] == 'A', sm.get('text')
    rc, bad = _run(tmp_path, UNSCHEDULED, 'unscheduled')
    assert bad['iso_zone'] != 'A', bad.get('text')
    rms = max(bad['steady_error_rms_m'][a] for a in ('xa', 'ya', 'xb', 'yb'))
    assert rms > 2.0 * max(sm['steady_error_rms_m'][a] for a in ('xa', 'ya', 'xb', 'yb'))


@pytest.mark.parametrize('radial, key', [
    ({'schedule.speeds': '[0.0]', 'schedule.Kd': '[1898.6]'}, 'schedule.speeds'),
    ({'schedule.speeds': '[0.0, 800.0, 400.0]'}, 'schedule.speeds'),
    ({'schedule.speeds': '[0.0, 0.0, 400.0]'}, 'schedule.speeds'),
    ({'schedule.speeds': '[-1.0, 800.0, 1570.8]'}, 'schedule.speeds'),
    ({'schedule.speeds': '[0.0, 800.0, 2.0e+5]'}, 'schedule.speeds'),
    ({'schedule.speeds': '[0.0, .nan, 1570.8]'}, 'schedule.speeds'),
    ({'schedule.Kd': '[1898.6, 2500.0]'}, 'schedule.Kd'),
    ({'schedule.Kd': '[1898.6, -1.0, 3200.0]'}, 'schedule.Kd'),
    ({'schedule.Kd': '[1898.6, .inf, 3200.0]'}, 'schedule.Kd'),
    ({'schedule.Kp': '[0.0, 7.0e+5, 7.0e+5]'}, 'schedule.Kp'),
    ({'schedule.Kd': '[]'}, 'schedule.speeds'),
    ({'schedule.speeds': '[]'}, 'schedule.Kd'),
    ({'schedule.Kd': 'fast'}, 'schedule.Kd'),
    ({'law': 'lti'}, 'schedule.Kd'),             # an lti law schedules its notches only
    ({'law': 'three_loop'}, 'schedule.speeds'),
    ({'law': 'pid', 'schedule.Kdd': '[1.0, 1.0, 1.0]'}, 'schedule.Kdd')])
def test_a_bad_schedule_is_one_line_naming_the_key(tmp_path, radial, key):
    with pytest.raises(ConfigError) as e:
        load_stack(overlay(tmp_path, radial))
    msg = str(e.value)
    assert key + ' = ' in msg and 'allowed' in msg and '\n' not in msg, msg


def test_a_bad_schedule_on_the_command_line_is_exit_2_without_a_traceback(tmp_path):
    files = overlay(tmp_path, {'schedule.speeds': '[0.0, 800.0, 400.0]'})
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', files[0],
                        '--config', files[1], '--config', files[2], '--engine', 'core'],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and 'schedule.speeds' in r.stderr, r.stderr
    assert 'Traceback' not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_live_set_of_a_scheduled_gain_is_refused_naming_the_schedule():
    p = load_stack(FLYWHEEL)['radial_controller']
    new = dict(p, **{'cascade.Kd': 2000.0})
    with pytest.raises(ParameterError) as e:
        accept(new, False, ['cascade.Kd'])
    assert e.value.name == 'cascade.Kd' and 'schedule.Kd' in e.value.allowed
    # a gain the schedule leaves to the law is judged at every speed as usual
    assert accept(dict(p, **{'cascade.Kp': 7.2e5}), False, ['cascade.Kp'])[1] < 3.0


def test_live_sets_on_a_scheduled_controller_as_ros2_param_set_sends_them():
    """ros2 param set semantics on the running radial controller of the flywheel: a
    scheduled gain is refused naming its schedule, the schedule itself is read-only, a
    gain the schedule leaves to the law is judged over the range and put in force under
    the schedule; nothing else changes."""
    from rclpy.parameter import Parameter

    from amb_ros.cli.run import InProcessStack
    cfg = load_stack(FLYWHEEL)
    cfg['plant']['duration'] = 0.0
    st = InProcessStack(cfg, None, monitor=False)
    try:
        ctl = st.nodes['radial_controller']
        r = ctl.set_parameters([Parameter('cascade.Kd', value=2000.0)])[0]
        assert not r.successful and 'cascade.Kd' in r.reason, r.reason
        assert 'schedule.Kd' in r.reason and '\n' not in r.reason, r.reason
        r = ctl.set_parameters([Parameter('schedule.Kd', value=[1.0, 2.0, 3.0])])[0]
        assert not r.successful and 'schedule.Kd' in r.reason, r.reason
        assert list(ctl.get_parameter('schedule.Kd').value) == [1898.6, 2500.0, 3200.0]
        r = ctl.set_parameters([Parameter('cascade.Kp', value=7.2e5)])[0]
        assert r.successful, r.reason
        st.spin_until(lambda: ctl.law.base.Kp == 7.2e5, 30)
        law = ctl.law
        assert law.base.Kp == 7.2e5 and law.axes[0].gains.Kd == 1898.6   # at rest
    finally:
        st.close()


FLEXIBLE = os.path.join(CFG, 'flexible.yaml')
NOTCHES = {'schedule.speeds': [0.0, 314.16], 'schedule.notch_frequencies': [365.0, 380.0]}


def _flexible_radial(**over):
    return dict(load_stack(FLEXIBLE, check_gains=False)['radial_controller'], **over)


def test_a_scheduled_notch_is_at_each_point_the_law_designed_there():
    """At each scheduled speed the loop is exactly that of the lti law whose notch sits
    where the schedule puts it there."""
    p = _flexible_radial(**NOTCHES)
    for w, f in zip(NOTCHES['schedule.speeds'], NOTCHES['schedule.notch_frequencies']):
        a = stack.sensitivity_loops(None, p, w, only='radial')['radial']
        b = stack.sensitivity_loops(None, _flexible_radial(**{'lti.notch.frequencies': [f]}),
                                    w, only='radial')['radial']
        assert a.spectral_radius == pytest.approx(b.spectral_radius, rel=1e-12)
        assert [m['peak'] for m in margins(a)] == pytest.approx(
            [m['peak'] for m in margins(b)], rel=1e-9)


def test_between_points_the_sections_are_interpolated_and_the_states_kept():
    from amb_ros.control.lti import S_A1, S_A2, S_B0, S_B1, S_B2, sos_of
    from amb_ros.stack import build_law, lti_specs
    p = _flexible_radial(**NOTCHES)
    law = build_law(p, False)
    rows = []
    for f in NOTCHES['schedule.notch_frequencies']:
        s = lti_specs(_flexible_radial(**{'lti.notch.frequencies': [f]}), False)[0]
        r = np.atleast_2d(sos_of(s, p['dt']))
        rows.append(r / r[:, 3:4])
    for k in range(50):                               # some state in the filters
        law.step(0.0, [1e-6 * math.sin(0.3 * k)] * 4, [0.0] * 4, [])
    states = [list(map(list, f.s)) for f in law.filters]
    law.schedule_to(0.25 * 314.16)
    want = rows[0] + 0.25 * (rows[1] - rows[0])
    got = np.array([[r[S_B0], r[S_B1], r[S_B2], 1.0, r[S_A1], r[S_A2]]
                    for r in law.filters[0].SOS])
    assert got == pytest.approx(want, rel=1e-12, abs=1e-15)
    assert [list(map(list, f.s)) for f in law.filters] == states      # no bump, no reset
    assert all(a is b for a, b in zip(law.filters[0].SOS, law.SOS))   # the loop's rows


def test_the_notch_schedule_is_judged_at_its_points_and_refused_live_on_its_notches():
    p = _flexible_radial(**NOTCHES)
    p['margin.speed_range'] = [0.0, 400.0]
    speeds = judged_speeds(p, False)
    assert 314.16 in speeds and 157.08 in speeds
    with pytest.raises(ParameterError) as e:
        accept(dict(p, **{'lti.notch.frequencies': [370.0]}), False, ['lti.notch.frequencies'])
    assert 'schedule.notch_frequencies' in e.value.allowed


@pytest.mark.parametrize('over, key', [
    ({'schedule.notch_frequencies': [365.0]}, 'schedule.notch_frequencies'),
    ({'schedule.notch_frequencies': [365.0, 6000.0]}, 'schedule.notch_frequencies'),
    ({'schedule.notch_frequencies': [365.0, -1.0]}, 'schedule.notch_frequencies'),
    ({'schedule.speeds': [314.16, 0.0]}, 'schedule.speeds'),
    ({'schedule.Kd': [1.0, 2.0]}, 'schedule.Kd'),
    ({'schedule.speeds': []}, 'schedule.notch_frequencies'),
    ({'lti.notch.frequencies': [], 'lti.notch.depths': [], 'lti.notch.widths': []},
     'schedule.notch_frequencies')])
def test_a_bad_notch_schedule_names_the_key(over, key):
    from amb_ros.stack import build_law
    p = _flexible_radial(**dict(NOTCHES, **over))
    with pytest.raises(ParameterError) as e:
        build_law(p, False)
    assert e.value.name == key, e.value


def test_a_notch_schedule_on_a_law_without_notches_is_refused(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_stack(overlay(tmp_path, {'schedule.notch_frequencies': '[365.0, 380.0, 400.0]'}))
    msg = str(e.value)
    assert 'schedule.notch_frequencies' in msg and 'only an lti law' in msg, msg
