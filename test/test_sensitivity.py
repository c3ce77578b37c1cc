"""ISO 14839-3 sensitivity of the implemented sampled loop: computed, checked against a
time-domain lock-in on the nonlinear core loop, and used to refuse live gain changes."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from amb_ros import stack
from amb_ros.analysis.margins import margins, zone
from amb_ros.model.plant import NonlinearPlant
from amb_ros.stack import load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')
STARIKOV = os.path.join(HERE, '..', 'config', 'starikov_2023.yaml')


def lock_in_S(cfg, axis, f, amp=2e-7, settle=0.3, periods=20):
    """S_ii at f [Hz] measured on the nonlinear core loop: a sine added to the measured
    position of ``axis`` at the controller input, e = y + d, demodulated at f."""
    p = cfg['plant']
    pp = stack.plant_params(p)
    from dataclasses import replace

    from amb_ros.model.rotor import SpinProfile
    pp = replace(pp, rotor=pp.rotor.with_(unbalance=0.0), spin=SpinProfile())
    plant = NonlinearPlant(pp)
    sp = stack.setpoints_of(cfg['axial_controller'], cfg['radial_controller'])
    bias = [stack.axis_pair(p, True).bias_voltage] + [stack.axis_pair(p, False).bias_voltage] * 4
    s, _ = plant.operating_point(sp, bias)
    # the probes' linear effects (bandwidth, delay) as configured; no noise, no counts
    quiet = dict(cfg['sensors'], **{'position.noise': 0.0, 'current.noise': 0.0,
                                    'position.counts_per_metre': 0.0,
                                    'current.counts_per_ampere': 0.0, 'position.runout': 0.0})
    sens = stack.build_sensors(quiet)
    ax, rd = stack.build_law(cfg['axial_controller'], True), stack.build_law(
        cfg['radial_controller'], False)
    dt = p['dt']
    n_settle = int(settle / dt)
    n_meas = int(round(periods / f / dt))
    w = 2 * math.pi * f
    D = E = 0j
    for k in range(n_settle + n_meas):
        t = k * dt
        pos, vel, cur = sens.measure(plant.positions(s), plant.velocities(s), plant.currents(s))
        d = amp * math.sin(w * t)
        e = list(pos)
        e[axis] += d
        v = ax.step(t, e[:1], vel[:1], cur[:2]) + rd.step(t, e[1:], vel[1:], cur[2:])
        if k >= n_settle:
            ph = complex(math.cos(w * t), -math.sin(w * t))
            D += d * ph
            E += (e[axis] - sp[axis]) * ph
        s, _ = plant.step(s, t, v, dt, p['substeps'])
    return E / D


def test_computed_sensitivity_equals_a_lock_in_on_the_nonlinear_loop_within_one_percent():
    cfg = load_stack(DEFAULT)
    lp = stack.sensitivity_loops(cfg['axial_controller'], cfg['radial_controller'], 0.0,
                                 cfg['sensors'])
    peak = margins(lp['radial'])[0]['f_peak_hz']
    # frequencies with whole samples per period (no leakage in the lock-in); 1e4/36 Hz
    # is next to the radial peak, 1e4/45 Hz to the axial one
    assert abs(peak - 1e4 / 36) < 10
    for axis, key, f in ((1, 'radial', 62.5), (1, 'radial', 1e4 / 36), (1, 'radial', 1250.0),
                         (3, 'radial', 200.0), (0, 'axial', 1e4 / 45)):
        loop = lp[key]
        i = loop.axes.index(axis)
        computed = loop.S([f])[0, i, i]
        measured = lock_in_S(cfg, axis, f)
        assert abs(measured / computed - 1) < 0.01, (axis, f, computed, measured)


def test_the_default_bearing_is_zone_a_and_a_raised_kdd_is_zone_d_at_the_same_radius():
    """The issue's case, on the gains it was found with (before the sampled-loop
    placement): only cascade.Kdd from 3.6 to 16; the spectral radius does not move
    (the common-mode coil pole), the peak |S| goes from zone A to zone D."""
    cfg = load_stack(DEFAULT)
    old = dict(cfg['radial_controller'], **{'cascade.Kp': 1.0577e6, 'cascade.Ki': 7.5999e7,
                                            'cascade.Kd': 2737.2, 'cascade.Kdd': 3.5954})
    for p in (cfg['radial_controller'], old):
        base = margins(stack.sensitivity_loops(None, p, only='radial')['radial'])
        assert all(m['zone'] == 'A' and m['peak'] < 2.0 for m in base)
    r = dict(old, **{'cascade.Kdd': 16.0})
    raised = margins(stack.sensitivity_loops(None, r, only='radial')['radial'])
    assert all(m['zone'] == 'D' and m['peak'] > 5.0 for m in raised)
    assert all(m['gain_margin_db'] < 3.0 and m['phase_margin_deg'] < 20 for m in raised)
    assert abs(stack.check_stability(r, False) - stack.check_stability(
        old, False)) < 1e-6 < 1 - stack.check_stability(r, False)


def test_a_live_change_that_keeps_the_radius_below_one_but_not_the_margin_is_refused():
    from rclpy.parameter import Parameter

    from amb_ros.cli.run import InProcessStack
    cfg = load_stack(DEFAULT)
    cfg['plant']['duration'] = 0.0
    st = InProcessStack(cfg, None, monitor=False)
    try:
        ctl = st.nodes['radial_controller']
        r = ctl.set_parameters([Parameter('cascade.Kdd', value=16.0)])[0]
        assert not r.successful
        assert r.reason.startswith('/radial_controller: cascade.Kdd = 16.0 is out of range')
        assert 'peak sensitivity |S| = 5.' in r.reason and 'zone D' in r.reason
        assert ctl.law.axes[0].gains.Kdd == cfg['radial_controller']['cascade.Kdd']
        assert ctl.get_parameter('cascade.Kdd').value == cfg['radial_controller']['cascade.Kdd']
        # a limit raised live lets it through: the limit is the operator's
        assert ctl.set_parameters([Parameter('margin.peak_limit', value=6.0)])[0].successful
        assert ctl.set_parameters([Parameter('cascade.Kdd', value=16.0)])[0].successful
        assert ctl.law.axes[0].gains.Kdd == 16.0
    finally:
        st.close()


def _analyze(*args):
    return subprocess.run([sys.executable, '-m', 'amb_ros.cli.analyze', 'sensitivity', *args],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('config, zones', [(DEFAULT, {'A'}), (STARIKOV, {'D'})])
def test_cli_json_per_axis(config, zones, tmp_path):
    r = _analyze('--config', config, '--json', '--png', str(tmp_path))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    axes = out['axes']
    assert {m['axis'] for m in axes} >= {'xa', 'ya', 'xb', 'yb'}
    for m in axes:
        assert m['stable'] and {m['zone']} <= zones
        assert m['zone'] == zone(m['peak'])
        assert 20 * math.log10(m['peak']) == pytest.approx(m['peak_db'])
        assert 10 < m['f_peak_hz'] < 5000 and m['phase_margin_deg'] > 0
    assert len(out['plots']) == 2 and all(os.path.getsize(f) > 10000 for f in out['plots'])


def test_spin_speed_changes_the_radial_sensitivity_through_the_gyroscopics():
    cfg = load_stack(DEFAULT)
    rest = margins(stack.sensitivity_loops(None, cfg['radial_controller'], 0.0,
                                           only='radial')['radial'])
    fast = margins(stack.sensitivity_loops(None, cfg['radial_controller'], 3000.0,
                                           only='radial')['radial'])
    assert fast[0]['peak'] != pytest.approx(rest[0]['peak'], rel=1e-4)


@pytest.mark.parametrize('args, words', [(('--speed', 'nan'), '--speed'),
                                         (('--speed', '-5'), '--speed'),
                                         (('--axis', 'xa,q'), '--axis')])
def test_bad_input_is_one_line_and_exit_2(args, words):
    r = _analyze(*args)
    assert r.returncode == 2 and words in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and 'Traceback' not in r.stderr


def sweep_and_measure(cfg, run_dir):
    """Run the stack in-process as amb-run would (its params.yaml in ``run_dir``, the bag
    in run_dir/bag) and estimate S from the bag as ``amb-analyze sensitivity --measure``."""
    import argparse

    from amb_ros.cli.analyze import sensitivity as analyze
    from amb_ros.cli.run import params_file
    from test_stack import run_stack
    params_file(cfg, run_dir, True)
    _, fault = run_stack(cfg, run_dir / 'bag', monitor=False, timeout=240)
    assert fault is None
    out, _ = analyze.measure_sensitivity(argparse.Namespace(
        measure=str(run_dir), bag=None, speed=None, png=None))
    return out


@pytest.mark.parametrize('speed, unbalance, mode', [
    (0.0, 0.0, 'off'), (1570.8, 0.0, 'off'), (1570.8, 5e-6, 'off'),
    (1570.8, 5e-6, 'displacement_free'), (1570.8, 0.0, 'force_free')])
def test_the_sensitivity_measured_through_the_node_graph_matches_the_computed(
        tmp_path, speed, unbalance, mode):
    """A stepped sine injected at the radial controller's input inside the running graph
    (published on amb/injection, recorded), estimated from the bag: the peak within 0.5 dB
    and 5 % of the computed one, at rest and at 250 Hz (gyroscopics).

    At 250 Hz with the default 5 um unbalance and no unbalance control, the synchronous
    current ripple (1.1 A on 2 A) modulates the force gain and the measured curve sits up
    to 6 % under the linearisation: the peak value agrees within 0.5 dB, its place on a
    top flat to 0.5 % does not. With unbalance control the ripple is gone and the loop
    as run, the compensator in it (analysis.synchronous.compensated_loop), is measured
    as computed: force-free (here without unbalance, so that its peak at 237 Hz, next
    to the 1x line, can be read) raises the peak from 1.45 to 1.71, displacement-free
    (with the unbalance: it carries the 1x current) to 2.0 at 125 Hz."""
    cfg = load_stack(os.path.join(HERE, '..', 'config', 'commissioning.yaml'))
    freqs = [200.0, 240.0, 260.0, 270.0, 280.0, 290.0, 300.0, 330.0, 420.0]
    if mode == 'displacement_free':
        freqs = [80.0, 100.0, 115.0, 125.0, 135.0, 150.0, 180.0, 330.0]
    elif mode == 'force_free':       # its notch at 1x puts the peak just below it
        freqs = [200.0, 220.0, 228.0, 234.0, 240.0, 246.0, 270.0, 300.0]
    # the unbalance orbit is in the signal, the compensator has a slow (~30 ms) mode
    dwell = 0.06 if not unbalance and mode == 'off' else 0.2
    start = 0.35 if mode == 'off' else 0.6      # the compensator converged by then
    cfg['radial_controller'].update({'injection.frequencies': freqs, 'injection.dwell': dwell,
                                     'injection.start': start, 'unbalance.mode': mode})
    cfg['plant']['duration'] = start + dwell * len(freqs)
    for p in cfg.values():
        p.update({'spin.speed': speed, 'spin.rate': 1e6, 'spin.start': 0.0,
                  'rotor.unbalance': unbalance})
    out = sweep_and_measure(cfg, tmp_path)
    assert out['speed_rad_s'] == speed
    assert abs(out['peak_difference_db']) < 0.5, out
    ripple = unbalance and mode != 'force_free'     # a 1x coil current modulates ki
    tol = 0.07 if ripple else 0.01
    for q in out['points']:
        assert abs(q['measured'] / q['computed'] - 1) < tol, q
    if not (unbalance and mode == 'off'):   # the plain loop's top is flat to 0.5 %
        assert abs(out['measured_peak_hz'] / out['computed_peak_hz'] - 1) < 0.05, out


@pytest.mark.parametrize('speed', [0.0, 1570.8])
def test_the_starikov_bearing_measured_through_the_graph_matches_the_computed(tmp_path, speed):
    """The paper's three-loop gains on its BTK-E bearing (zone D, peak 5.7 at 176 Hz with
    the default probes) measured through the graph from the operating point
    (``initial: levitated``: the rational offset with equal bias currents, which the
    three-loop law holds without a transient; a lift-off ends in the saturated limit
    cycle documented in the README), a 50 nm stepped sine on xa through the 12-bit PWM:
    the peak within 0.5 dB and 5 % of the computed one, every point within 2 %, at rest
    and at 250 Hz. The margin limit is raised for the run: the bearing is known bad."""
    from amb_ros.cli.analyze.inputs import starikov_stack
    cfg = starikov_stack(STARIKOV)
    freqs = [120.0, 150.0, 165.0, 172.0, 178.0, 185.0, 200.0, 250.0]
    for p in cfg.values():
        p.update({'spin.speed': speed, 'spin.rate': 1e6, 'spin.start': 0.0})
    cfg['plant'].update({'initial': 'levitated', 'duration': 0.1 + 0.1 * len(freqs)})
    cfg['radial_controller'].update({'injection.axis': 'xa', 'injection.amplitude': 5e-8,
                                     'injection.frequencies': freqs, 'injection.dwell': 0.1,
                                     'injection.start': 0.1, 'margin.peak_limit': 10.0})
    cfg['axial_controller']['margin.peak_limit'] = 100.0     # the paper has no axial design
    # noise-free probes: the paper's derivative gains (Kd 2.3e4 V s/m, Kdd 9.3 V s^2/m)
    # turn the default probes' 20 nm rms into about 19 V rms on the 0..60 V PWM, which
    # then clips most of the time: no linear loop is left to measure (README, findings)
    cfg['sensors'].update({'position.noise': 0.0, 'current.noise': 0.0,
                           'position.counts_per_metre': 0.0, 'current.counts_per_ampere': 0.0})
    out = sweep_and_measure(cfg, tmp_path)
    assert out['computed_peak'] > 5                              # zone D
    assert abs(out['peak_difference_db']) < 0.5, out
    assert abs(out['measured_peak_hz'] / out['computed_peak_hz'] - 1) < 0.05, out
    for q in out['points']:
        assert abs(q['measured'] / q['computed'] - 1) < 0.02, q


def test_bad_injections_are_refused(tmp_path):
    from amb_ros.config import ConfigError
    base = open(os.path.join(HERE, '..', 'config', 'commissioning.yaml')).read()
    for repl, words in ((('amplitude: 1.0e-6', 'amplitude: 1.0e-4'), 'touch the backup'),
                        (('frequencies: [50.0,', 'frequencies: [6000.0,'), 'Nyquist'),
                        (('axis: xa', 'axis: q'), 'injection.axis')):
        path = tmp_path / 'c.yaml'
        path.write_text(base.replace(*repl))
        with pytest.raises(ConfigError, match=words.replace('.', r'\.')):
            load_stack(str(path))
    r = _analyze('--measure', str(tmp_path / 'nowhere'))
    assert r.returncode == 2 and 'no params.yaml' in r.stderr


def test_the_controllers_publish_the_computed_zone_per_axis_on_diagnostics(tmp_path):
    from amb_ros.bag import read_bag
    from test_stack import run_stack
    cfg = load_stack(DEFAULT)
    cfg['plant']['duration'] = 1.2
    run_stack(cfg, tmp_path / 'bag', monitor=True)
    found = {}
    for _, m in read_bag(str(tmp_path / 'bag'), ['diagnostics'])['diagnostics']:
        for s in m.status:
            if s.name.endswith('margin') and s.values:
                found[s.name] = {kv.key: kv.value for kv in s.values}
    rad = found['amb_ros/radial_controller/margin']
    assert {rad[a + '.zone'] for a in ('xa', 'ya', 'xb', 'yb')} == {'A'}
    assert 1.4 < float(rad['xa.peak']) < 1.6
    assert found['amb_ros/axial_controller/margin']['z.zone'] == 'A'
    # and the monitor publishes the zone of every axis with its status
    mon = found['amb_ros/margin']
    assert {mon[a + '.zone'] for a in ('z', 'xa', 'ya', 'xb', 'yb')} == {'A'}
    assert mon['xa.peak'] == rad['xa.peak']


def test_the_default_gains_put_the_implemented_loop_at_the_configured_poles():
    """The comment of config/default.yaml: the poles of the 10 kHz sampled loop as the
    law runs it (ZOH, derivative filters, the unequal coils at the offset) are
    -350 +- 606j, -700, -87.5 1/s; and place_sampled puts any reachable set exactly."""
    from amb_ros.analysis.cascade_loop import magnet_axis, place_sampled, sampled_poles
    cfg = load_stack(DEFAULT)
    want = np.array([-350 + 606j, -350 - 606j, -700, -87.5])
    for key, axial, m in (('radial_controller', False, 18.0), ('axial_controller', True, 36.0)):
        p = cfg[key]
        y = p['setpoint'] if axial else stack.radial_setpoints(p)[0]
        ax = magnet_axis(stack.axis_pair(p, axial), y)
        got = sampled_poles(m, ax, stack.law_gains(p), p['dt'], p['derivative_filter'])
        for w in want:
            assert np.min(np.abs(got - w)) / abs(w) < 2e-4, (key, w, got)
        other = [-500 + 500j, -500 - 500j, -900, -120.0]
        g = place_sampled(m, ax, other, p['dt'], p['derivative_filter'])
        got = sampled_poles(m, ax, g, p['dt'], p['derivative_filter'])
        for w in other:
            assert np.min(np.abs(got - w)) / abs(w) < 1e-5   # the 8th-degree polynomial
    with pytest.raises(ValueError, match='negative gain'):
        place_sampled(18.0, ax, [-5 + 5j, -5 - 5j, -10, -3], 1e-4, 5e-5)
