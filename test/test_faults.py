"""Faults, protection and the backup bearing's contact (issue: protection and faults).

The core (model.faults, model.touchdown.ContactModel, control.protection) without
ROS, then the fault matrix through the node graph (amb-run --faults config/faults),
live injection with a parameter, and the trip topic as an input from the network.
"""
import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter

from amb_ros.bag import read_bag, step_series
from amb_ros.control.protection import Delevitation, OverCurrent, Protection
from amb_ros.model.faults import Shock
from amb_ros.model.touchdown import ContactModel, ContactState
from amb_ros.cli.run import InProcessStack
from amb_ros.stack import build_plant, load_stack, plant_faults, sensor_faults

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', 'config')
DEFAULT = os.path.join(CONFIG, 'default.yaml')
FAULTS = os.path.join(CONFIG, 'faults')


def _drop(friction, substeps=8, duration=0.3):
    """The default rotor levitated at 250 Hz, every coil at its lowest voltage: it falls
    onto the contact backup bearing. Returns the contact summary."""
    p = dict(load_stack(DEFAULT)['plant'])
    p.update({'touchdown.model': 'contact', 'touchdown.friction': friction,
              'touchdown.stiffness': 1e9, 'initial': 'levitated', 'spin.start': 0.0,
              'spin.rate': 1e6, 'substeps': substeps})
    pl, s = build_plant(p)
    v = pl.v_lo
    for k in range(int(round(duration / p['dt']))):
        s, _ = pl.step(s, k * p['dt'], v, p['dt'], substeps)
        assert all(math.isfinite(x) for x in s)
    return pl.contact.summary()


def test_a_drop_at_250_hz_whirls_backward_with_friction_and_not_without():
    with_f = _drop(0.3)
    without = _drop(0.0)
    for j in (0, 1):
        # backward: the centre turns against the spin, at hundreds of Hz
        assert with_f['whirl_hz'][j] < -100.0, with_f
        assert with_f['friction_energy_J'][j] > 0
        assert without['whirl_hz'][j] > -5.0, without
        assert without['friction_energy_J'][j] == 0.0
        assert without['peak_contact_force_N'][j] > 0        # it did land


def test_the_contact_force_is_the_penetration_spring_and_friction_opposes_the_slip():
    m = ContactModel(2.5e-4, stiffness=1e8, damping=0.0, friction=0.2, shaft_radius=0.05)
    # at the bottom (-y), 10 um in, not moving, spinning forward (+)
    fx, fy, N, vs = m.force(0.0, -2.6e-4, 0.0, 0.0, 100.0, 0.0)
    assert N == pytest.approx(1e8 * 1e-5)
    assert fy == pytest.approx(N)                               # pushed back up
    assert vs == pytest.approx(100.0 * 0.05)                    # the surface slips forward
    # tangent at the bottom is +x: friction pushes the centre the other way (backward)
    assert fx == pytest.approx(-0.2 * N * math.tanh(vs / 0.1))
    assert m.force(0.0, -2.4e-4, 0.0, 0.0, 100.0, 0.0) == (0.0, 0.0, 0.0, 0.0)   # no contact
    # moving out of contact faster than the spring pushes: no pulling force
    md = ContactModel(2.5e-4, stiffness=1e8, damping=2e4)
    assert md.force(0.0, -2.6e-4, 0.0, 1.0, 0.0, 0.0)[2] == 0.0
    assert md.force(0.0, -2.6e-4, 0.0, -0.01, 0.0, 0.0)[2] == pytest.approx(1e3 + 2e2)


def test_a_race_with_inertia_spins_up_to_rolling_and_no_further():
    m = ContactModel(2.5e-4, friction=0.2, shaft_radius=0.05, race_inertia=1e-3)
    cs = ContactState(m)
    s = [0.0] * 21
    s[2] = s[4] = -2.6e-4                                        # both planes 10 um in
    for _ in range(20000):
        cs.after_substep(s, 100.0, 1e-5)
    roll = 100.0 * 0.05 / (0.05 + 2.5e-4)
    assert cs.race[0] == pytest.approx(roll, rel=1e-9)          # rolling: no slip left
    assert cs.energy[0] > 0


def _prot(**kw):
    from amb_ros.stack import trip_rules
    p = dict(load_stack(DEFAULT)['radial_controller'])
    p.update(kw)
    return trip_rules(p)


def _armed(prot, sp):
    for k in range(600):                   # readings that move a little, as probes do
        assert prot.check(k * 1e-4, [x + 1e-9 * (k % 3) for x in sp]) is None
    assert prot.armed


def test_each_trip_rule_names_its_channel_value_and_limit():
    sp = [0.0, -1e-5, -1e-5, -1e-5, -1e-5]
    c = 2.5e-4
    # orbit: bearing A at 0.6 c for longer than orbit_time (10 ms: the 101st sample)
    pr = Protection(_prot(**{'protection.sensor_jump': 0.0}), [None] + sp[1:], 1e-4)
    _armed(pr, sp)
    far = list(sp)
    far[1] = sp[1] + 0.6 * c
    trips = [pr.check(0.1 + k * 1e-4, far) for k in range(200)]
    first = next(k for k, t in enumerate(trips) if t)
    assert first == 100 and trips[first]['rule'] == 'orbit' and trips[first]['channel'] == 'A'
    assert trips[first]['value'] == pytest.approx(0.6) and trips[first]['limit'] == 0.5
    # the amplifiers' over-current trip: a coil above its rating for 20 ms
    oc = OverCurrent(10.0, 0.02, 1e-4)
    cur = [2.0] * 10
    cur[5] = 12.0
    trips = [oc.check(0.1, cur) for _ in range(400)]
    t = next(t for t in trips if t)
    assert t['rule'] == 'coil current' and t['channel'] == 'ya-' and t['value'] == 12.0
    assert trips.index(t) == 200                                  # 20 ms
    assert OverCurrent(0.0, 0.02, 1e-4).check(0.1, [1e3] * 10) is None
    # a reading where the rotor cannot be: at once
    pr = Protection(_prot(), [None] + sp[1:], 1e-4)
    _armed(pr, sp)
    bad = list(sp)
    bad[4] = 1e-3
    t = pr.check(0.1, bad)
    assert t['rule'] == 'sensor range' and t['channel'] == 'yb' and t['limit'] == 1.5 * c
    # a jump no force gives
    pr = Protection(_prot(), [None] + sp[1:], 1e-4)
    _armed(pr, sp)
    bad = list(sp)
    bad[2] += 1.5e-4
    assert pr.check(0.1, bad)['rule'] == 'sensor jump'
    # frozen: only when asked for
    pr = Protection(_prot(**{'protection.frozen_samples': 50}), [None] + sp[1:], 1e-4)
    _armed(pr, sp)
    trips = [pr.check(0.1, sp) for _ in range(60)]
    assert next(t for t in trips if t)['rule'] == 'sensor frozen'
    # not armed before the rotor levitated: a resting rotor never trips
    pr = Protection(_prot(), [None] + sp[1:], 1e-4)
    rest = [0.0, -1.77e-4, -1.77e-4, -1.77e-4, -1.77e-4]
    assert all(pr.check(k * 1e-4, rest) is None for k in range(2000))
    assert not pr.armed


def test_the_ramp_brings_the_coil_currents_to_zero_in_the_ramp_time():
    """On an RL coil (R 1 Ohm, L 36 mH) the ramp's current loop follows i0 (1 - t/T)."""
    R, L, dt, T = 1.0, 0.0362, 1e-4, 0.05
    d = Delevitation('ramp', T, [-100.0], [100.0], [R], [L], dt)
    i, out = 5.0, []
    for k in range(int(0.08 / dt)):
        v = d.step(k * dt, [i])[0]
        i = max(0.0, i + dt * (v - R * i) / L)          # the coil, two-quadrant
        out.append(i)
    assert abs(out[int(0.025 / dt)] - 2.5) < 0.1                  # half-way
    assert out[int(0.06 / dt)] < 0.01                             # gone after T
    assert Delevitation('coils_off', T, [-100.0], [100.0], [R], [L], dt).step(0.0, [5.0]) == \
        [-100.0]


def test_plant_faults_shock_sag_stuck_open_and_blade_loss():
    cfg = load_stack(DEFAULT)
    p = dict(cfg['plant'])
    p.update({'fault.shock.at': 0.1, 'fault.shock.force': 1000.0, 'fault.shock.duration': 0.002,
              'fault.shock.direction_deg': -90.0, 'fault.supply.at': 0.2,
              'fault.supply.duration': 0.01, 'fault.supply.fraction': 0.3,
              'fault.amplifier.at': 0.3, 'fault.amplifier.kind': 'stuck',
              'fault.amplifier.coils': 'xb+', 'fault.amplifier.voltage': 12.0,
              'fault.blade_loss.at': 0.4, 'fault.blade_loss.eccentricity': 1e-4,
              'fault.blade_loss.phase': math.pi / 2})
    pl, _ = build_plant(p)
    fa = plant_faults(p, pl.p.axes_angle)
    assert [type(h).__name__ for h in fa.hooks] == ['Shock', 'BladeLoss', 'SupplySag',
                                                   'AmplifierFault']
    dt = 1e-5
    v = [50.0] * 10
    # the half-sine's impulse F T 2/pi, downwards: on the 45-degree bearing axes -x, -y
    loads = []
    for k in range(-10, 300):
        fa.apply(0.1 + k * dt, pl, v)
        loads.append(pl.load)
    imp = np.sum(loads, axis=0) * dt
    J = 1000.0 * 0.002 * 2 / math.pi
    np.testing.assert_allclose(imp[1] + imp[3], -J / math.sqrt(2), rtol=2e-3)
    np.testing.assert_allclose(imp[2] + imp[4], -J / math.sqrt(2), rtol=2e-3)
    assert fa.apply(0.205, pl, v) == [30.0] * 10                      # 0.3 x 100 V
    assert list(pl.load) == [0.0] * 5                                # the shock is over
    assert fa.apply(0.25, pl, v) == v                                 # sag over
    out = fa.apply(0.35, pl, v)
    assert out[6] == 12.0 and out[:6] == v[:6] and out[7:] == v[7:]
    e0, ph0 = pl.me, pl.phase
    fa.apply(0.45, pl, v)
    fa.apply(0.46, pl, v)                                             # added once
    zx = e0 * math.cos(ph0)
    zy = e0 * math.sin(ph0) + pl.m * 1e-4
    assert pl.me == pytest.approx(math.hypot(zx, zy))
    assert [e[1].split()[0] for e in fa.events] == ['shock', 'supply', 'amplifier', 'blade']
    p['fault.amplifier.kind'] = 'open'
    fa = plant_faults(p, pl.p.axes_angle)
    fa.apply(0.29, pl, v)
    assert pl.open_coils == ()
    assert fa.apply(0.3, pl, v) == v and pl.open_coils == (6,)


def test_a_shock_is_a_pulse_on_the_planes_it_names():
    sh = Shock(at=0.1, duration=0.002, force=1000.0, shape='rectangular', direction_deg=0.0,
               plane='a', axes_angle=0.0)
    assert sh.load(0.099) is None and sh.load(0.1025) is None
    assert sh.load(0.101) == (0.0, 1000.0, 0.0, 0.0, 0.0)        # +X on bearing A only
    sh = Shock(0.1, 0.002, 1000.0, 'half_sine', 90.0, 'both', 0.0)
    f = sh.load(0.101)                                           # the half-sine's peak
    assert f[2] == pytest.approx(500.0) and f[4] == pytest.approx(500.0)
    assert abs(f[1]) < 1e-9 and abs(f[3]) < 1e-9


def test_sensor_faults_stuck_open_intermittent():
    p = dict(load_stack(DEFAULT)['sensors'])
    p.update({'fault.position.at': 0.1, 'fault.position.axis': 'xa',
              'fault.position.kind': 'stuck'})
    fa = sensor_faults(p)
    assert fa.position(0.05, [0.0, 1e-6, 0, 0, 0])[1] == 1e-6
    assert fa.position(0.1, [0.0, 2e-6, 0, 0, 0])[1] == 2e-6
    assert fa.position(0.2, [0.0, 9e-6, 0, 0, 0])[1] == 2e-6          # held
    p.update({'fault.position.kind': 'intermittent', 'fault.position.period': 0.01})
    fa = sensor_faults(p)
    got = [fa.position(0.1 + k * 1e-3, [0.0] * 5)[1] for k in range(20)]
    assert got == [0.0] * 5 + [1e-3] * 5 + [0.0] * 5 + [1e-3] * 5    # full scale half the time
    p.update({'fault.current.at': 0.0, 'fault.current.coils': 'z', 'fault.current.kind': 'open'})
    fa = sensor_faults(p)
    assert fa.current(0.0, [2.0] * 10) == [0.0, 0.0] + [2.0] * 8


# ------------------------------------------------------------------ through the graph

EXPECTED = {'shock_small': 'rode through', 'supply_sag': 'rode through',
            'current_sensor_open': 'rode through',
            'shock_large': 'recovered'}       # every other case trips safely
RULES = {'amplifier_open': 'orbit', 'amplifier_stuck': 'coil current', 'blade_loss': 'orbit',
         'controller_stops': 'silent controller', 'probe_open': 'sensor range',
         'probe_stuck': 'sensor frozen', 'probe_noisy': 'sensor jump',
         'probe_intermittent': 'sensor range', 'supply_lost': 'orbit'}


def test_the_fault_matrix_rides_through_or_trips_and_lands_and_the_bags_hold_it(tmp_path):
    """amb-run --faults config/faults --keep-cases: every case on the core engine; the small
    ones ride through, the others trip by the rule meant for them within a bounded time
    and land the rotor; nothing crashes, nothing non-finite; each bag holds every step
    of the event; the drop at speed whirls backward with friction only."""
    env = dict(os.environ, AMB_DISCOVERY_WAIT='0.5')
    # two cases at once, each in a worker process and a namespace of its own
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--faults', FAULTS, '--jobs', '2',
                        '--keep-cases', '--out', str(tmp_path)], capture_output=True, text=True,
                       timeout=900, env=env)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert 'Traceback' not in r.stderr
    (run,) = tmp_path.iterdir()
    rows = {row['case']: row for row in json.loads((run / 'faults.json').read_text())}
    names = sorted(f[:-5] for f in os.listdir(FAULTS) if f.endswith('.yaml'))
    assert sorted(rows) == names
    for name, row in rows.items():
        sm = row['summary']
        assert sm['bag_complete'], name
        assert row['outcome'] == EXPECTED.get(name, 'tripped safely'), (name, row['outcome'])
        assert row['fault'] != '-' and row['fault_t'] == pytest.approx(0.15, abs=1e-6), name
        if row['outcome'] == 'tripped safely':
            assert 0 <= row['detected_after_s'] < 0.05, (name, row['detected_after_s'])
            assert row['peak_orbit_over_clearance'] > 1.0, name    # it landed
        elif row['outcome'] == 'rode through':
            assert row['peak_orbit_over_clearance'] < 0.5, name
        else:                                      # it touched and levitates again
            assert row['peak_orbit_over_clearance'] >= 1.0 and sm['levitated'], name
        if name in RULES:
            assert row['trip']['rule'] == RULES[name], (name, row['trip'])
        # the whole event is in the bag: every step from 0 to the end, once
        data = read_bag(str(run / name / 'bag'), ['amb/rotor/state'])
        t, _, X, integ = step_series(data['amb/rotor/state'], 'position', 1e-4, 6)
        assert integ['missing_steps'] == 0 and np.isfinite(X).all(), name
        assert t[-1] == pytest.approx(load_stack([DEFAULT, os.path.join(
            FAULTS, name + '.yaml')])['plant']['duration']), name
        assert (run / name / 'plots').is_dir()
        if row['outcome'] == 'tripped safely' and row['action'] == 'coils_off':
            # every controller obeys the trip within one step: all its coils at the
            # amplifier's lowest voltage from then on
            k = int(round(row['trip']['t'] / 1e-4))
            d = read_bag(str(run / name / 'bag'), ['amb/axial/voltage', 'amb/radial/voltage'])
            for topic, n in (('amb/axial/voltage', 2), ('amb/radial/voltage', 8)):
                tv, _, V, _ = step_series(d[topic], 'effort', 1e-4, n)
                after = np.round(tv / 1e-4).astype(int) >= k + 1
                if name == 'controller_stops' and topic == 'amb/axial/voltage':
                    assert not after.any()            # it stopped answering
                    continue
                assert after.any() and np.all(V[after] <= -100.0 + 1e-9), (name, topic)
    bw, nf = rows['drop_at_speed'], rows['drop_at_speed_no_friction']
    assert max(bw['whirl_hz']) < -100.0 and min(nf['whirl_hz']) > -5.0
    assert bw['peak_contact_force_N'] > 0 and nf['peak_contact_force_N'] > 0
    assert 'backward' in (run / 'drop_at_speed' / 'summary.txt').read_text()
    assert 'TRIPPED' in r.stdout or 'tripped safely' in r.stdout


def _stack(tmp_path, extra=None):
    cfg = load_stack([DEFAULT] + ([extra] if extra else []))
    cfg['plant']['initial'] = 'levitated'
    cfg['plant']['duration'] = 0.0
    return InProcessStack(cfg, tmp_path / 'bag', monitor=True)


def test_a_fault_fired_live_with_a_parameter_trips_and_a_bad_value_is_refused(tmp_path):
    st = _stack(tmp_path)
    try:
        assert st.spin_until(lambda: st.plant.k >= 1500, 120)
        sensors = st.nodes['sensors']
        bad = sensors.set_parameters([Parameter('fault.position.at', value=float('nan'))])[0]
        assert not bad.successful and 'fault.position.at' in bad.reason
        res = sensors.set_parameters([Parameter('fault.position.kind', value='open'),
                                      Parameter('fault.position.at', value=0.0)])
        assert all(r.successful for r in res)
        k0 = st.plant.k
        assert st.spin_until(lambda: st.nodes['radial_controller'].trip is not None, 60)
        ax = st.nodes['axial_controller']
        assert st.spin_until(lambda: ax.trip is not None, 10)
        tr = st.nodes['radial_controller'].trip
        assert tr['rule'] == 'sensor range' and tr['t'] <= (k0 + 3) * 1e-4
        assert st.spin_until(lambda: st.nodes['monitor'].trips, 10)
    finally:
        st.close()


def test_a_forged_trip_is_ignored_and_an_operator_trip_is_obeyed(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.node import Node

    from amb_ros.nodes.base import QOS, TOPICS, trip_message
    st = _stack(tmp_path)
    try:
        op = Node('operator', context=st.ctx)
        pub = op.create_publisher(DiagnosticArray, TOPICS['trip'], QOS)
        st.ex.add_node(op)
        assert st.spin_until(lambda: st.plant.k >= 1000 and pub.get_subscription_count() >= 3,
                             120)
        pub.publish(DiagnosticArray())                       # no status: not a trip
        garbage = DiagnosticArray(status=[DiagnosticStatus(name='x' * 10000)] * 9)
        pub.publish(garbage)                                 # too many statuses
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            st.spin_once(0.05)
        assert st.nodes['radial_controller'].trip is None
        pub.publish(trip_message(st.plant.k * 100000, {'rule': 'operator stop', 'channel': '-',
                                                       'value': 1.0, 'limit': 0.0,
                                                       't': st.plant.k * 1e-4}, 'operator'))
        for n in ('axial_controller', 'radial_controller'):
            assert st.spin_until(lambda: st.nodes[n].trip is not None, 10), n
        assert st.nodes['radial_controller'].trip['by'] == 'operator'
        k = st.plant.k
        assert st.spin_until(lambda: st.plant.k >= k + 3000, 60)
        c = st.plant.model.c_r
        assert math.hypot(*st.plant.s[1:3]) > 0.95 * c           # landed
    finally:
        st.close()


def test_a_bad_fault_or_protection_value_is_one_line_exit_2(tmp_path):
    for text, key in (('/**/plant:\n  ros__parameters:\n    fault: {amplifier: {coils: qq}}\n',
                       'fault.amplifier.coils'),
                      ('/**/sensors:\n  ros__parameters:\n    fault: {position: {at: .nan}}\n',
                       'fault.position.at'),
                      ('/**/radial_controller:\n  ros__parameters:\n    protection: '
                       '{action: explode}\n', 'protection.action'),
                      ('/**:\n  ros__parameters:\n    touchdown: {friction: -1.0}\n',
                       'touchdown.friction')):
        f = tmp_path / 'bad.yaml'
        f.write_text(text)
        r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', DEFAULT,
                            '--config', str(f), '--out', str(tmp_path / 'o')],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and key in lines[0] and 'allowed' in lines[0], lines
        assert not (tmp_path / 'o').exists()


def test_a_fault_fired_again_live_with_a_new_onset_is_reported_again():
    p = dict(load_stack(DEFAULT)['plant'], **{'fault.shock.at': 0.1})
    pl, _ = build_plant(p)
    fa = plant_faults(p, pl.p.axes_angle)
    for k in range(30):
        fa.apply(0.1 + k * 1e-4, pl, [0.0] * 10)
    assert len(fa.events) == 1                         # once per firing, not per step
    again = plant_faults(dict(p, **{'fault.shock.at': 0.3}), pl.p.axes_angle)
    again.keep(fa)                                     # as the plant node rebuilds them
    again.apply(0.3, pl, [0.0] * 10)
    again.apply(0.3001, pl, [0.0] * 10)
    assert [round(t, 4) for t, _ in again.events] == [0.1, 0.3]


@pytest.mark.parametrize('args, key', [(['--jobs', '0'], '--jobs = 0'),
                                       (['--jobs', '2'], '--faults DIR'),
                                       (['--keep-cases'], '--keep-cases')])
def test_a_bad_jobs_value_is_one_line_exit_2(tmp_path, args, key):
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--out', str(tmp_path / 'o')] +
                       args, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0], lines
    assert not (tmp_path / 'o').exists()


def test_sigint_stops_a_parallel_fault_matrix_with_its_bags_closed(tmp_path):
    """Ctrl-C (SIGINT to the process group) while two cases run at once: the run ends
    with 130, no traceback, the cases that ran have readable bags, no other case
    starts and no worker process is left."""
    import shutil
    import signal
    cases = tmp_path / 'cases'
    cases.mkdir()
    for name in ('probe_open', 'probe_stuck', 'shock_small', 'supply_lost', 'supply_sag'):
        shutil.copy(os.path.join(FAULTS, name + '.yaml'), cases)
    env = dict(os.environ, AMB_DISCOVERY_WAIT='0.5')
    p = subprocess.Popen([sys.executable, '-m', 'amb_ros.cli.run', '--faults', str(cases),
                          '--jobs', '2', '--keep-cases', '--out', str(tmp_path / 'o')],
                         stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        line = ''
        t_end = time.monotonic() + 120
        while 'tripped safely' not in line and time.monotonic() < t_end:
            line = p.stdout.readline()            # the first case's row
            assert line or p.poll() is None
        time.sleep(0.5)                           # the next two cases are running
        os.killpg(p.pid, signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 130, err[-2000:]
    assert 'Traceback' not in err
    (run,) = (tmp_path / 'o').iterdir()
    ran = sorted(d.name for d in run.iterdir() if d.is_dir())
    assert 1 <= len(ran) < 5, ran
    states = {}
    for name in ran:                 # every bag readable; a case stopped before its first
        data = read_bag(str(run / name / 'bag'), ['amb/rotor/state'])    # step is empty
        states[name] = len(data.get('amb/rotor/state', []))
    assert max(states.values()) > 100, states
    rows = json.loads((run / 'faults.json').read_text())
    assert {r['case'] for r in rows} <= set(ran)
    # nothing left behind (multiprocessing's resource tracker ends just after its parent)
    t_end = time.monotonic() + 10
    while time.monotonic() < t_end:
        r = subprocess.run(['pgrep', '-a', '-s', str(p.pid)], capture_output=True, text=True)
        if not r.stdout.strip():
            break
        time.sleep(0.2)
    assert r.stdout.strip() == '', 'processes left in the session: %s' % r.stdout


@pytest.mark.parametrize('layout', [[], ['--processes']])
def test_without_a_bag_a_trip_is_named_and_exits_3(tmp_path, layout):
    """--no-record: the summary comes from the plant's own report, which keeps every
    trip of the run: the trip is named and amb-run exits 3, as with a bag."""
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config',
                        os.path.join(FAULTS, 'probe_open.yaml'), '--no-record', '--quiet',
                        '--out', str(tmp_path)] + layout, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 3, r.stdout + r.stderr
    assert 'protection                TRIPPED: trip at t = 0.1500 s: sensor range on ya' \
        in r.stdout, r.stdout
    assert 'result                    TRIPPED (exit 3)' in r.stdout
