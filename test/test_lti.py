"""Law ``lti``: a controller given in YAML as engineers design it elsewhere, realised
as second-order sections; checked against python-control (an independent
discretisation), through the node graph, and by the one acceptance path."""
from dataclasses import replace as dataclass_replace
import math
import os

import control
import numpy as np
import pytest

from amb_ros import stack
from amb_ros.control.lti import LtiSpec, SosFilter, discrete_zpk, sos_of
from amb_ros.errors import ParameterError

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')
DT = 1e-4
F = np.array([3.0, 30.0, 300.0, 1200.0, 2500.0, 4900.0])


def response(sos, f=F, dt=DT):
    A, B, C, D = SosFilter(sos).linear_form()
    z = np.exp(2j * np.pi * np.asarray(f, float) * dt)
    return np.array([(C @ np.linalg.solve(zz * np.eye(len(A)) - A, B) + D)[0, 0] for zz in z])


def notch_tf(f0, depth, width):
    w = 2 * math.pi * f0
    zp = width / (2 * f0)
    return control.tf([1, 2 * zp * 10 ** (-depth / 20) * w, w * w], [1, 2 * zp * w, w * w])


PID = ([2.96, 2040.0, 7.1e5, 4.86e7], [1e-8, 2e-4, 1.0, 0.0])


@pytest.mark.parametrize('method, prewarp', [('tustin', 0.0), ('tustin', 1200.0),
                                             ('zoh', 0.0)])
def test_sections_equal_python_control_c2d(method, prewarp):
    """A PID with roll-off, a 1200 Hz notch, a lead-lag and a low-pass: the sections
    run by the law have the exact Tustin map (1e-8) and python-control's ZOH (1e-6)."""
    spec = LtiSpec(num=PID[0], den=PID[1], discretisation=method, prewarp=prewarp,
                   notch_frequencies=(1200.0,), notch_depths=(30.0,), notch_widths=(200.0,),
                   lead_lag_zeros=(100.0,), lead_lag_poles=(400.0,),
                   lowpass_frequencies=(3000.0,), lowpass_damping=(0.7,))
    w = 2 * math.pi
    ll = control.tf([1 / (w * 100), 1], [1 / (w * 400), 1])
    lp = control.tf([(w * 3000) ** 2], [1, 2 * 0.7 * w * 3000, (w * 3000) ** 2])
    factors = [control.tf(*PID), notch_tf(1200.0, 30.0, 200.0), ll, lp]
    kw = {'prewarp_frequency': w * prewarp} if prewarp else {}
    zs = np.exp(2j * np.pi * F * DT)
    if method == 'tustin':      # exact: C(s) at s = (2/T)(z - 1)/(z + 1), T prewarped
        T = DT if not prewarp else 2 * math.tan(w * prewarp * DT / 2) / (w * prewarp)
        c = np.prod(factors)
        want = np.array([complex(c(2 / T * (z - 1) / (z + 1))) for z in zs])
        # python-control's c2d of the low-order factors agrees (its state-space path
        # loses digits on the 10th-order product)
        cds = [control.c2d(f, DT, method, **kw) for f in factors]
        np.testing.assert_allclose([np.prod([complex(f(z)) for f in cds]) for z in zs], want,
                                   rtol=1e-5)
    else:                       # ZOH: the factors' state spaces in series, then c2d
        c = control.ss(factors[0])
        for f in factors[1:]:
            c = control.ss(f) * c
        cd = control.c2d(c, DT, 'zoh')
        want = np.array([complex(cd(z)) for z in zs])
    np.testing.assert_allclose(response(sos_of(spec, DT)), want,
                               rtol=1e-8 if method == "tustin" else 1e-6)
    # and the notch is where it was asked, as deep: prewarped, exactly at 1200 Hz
    if prewarp:
        only = LtiSpec(num=(1.0,), den=(1.0,), prewarp=1200.0, notch_frequencies=(1200.0,),
                       notch_depths=(30.0,), notch_widths=(200.0,))
        assert 20 * np.log10(abs(response(sos_of(only, DT), [1200.0])[0])) == \
            pytest.approx(-30.0, abs=1e-6)


def test_zpk_ss_and_z_forms_give_the_same_controller_as_tf():
    tf = control.tf(*PID)
    want = response(sos_of(LtiSpec(num=PID[0], den=PID[1]), DT))
    z, p, k = tf.zeros(), tf.poles(), PID[0][0] / PID[1][0]
    flat = lambda r: tuple(x for c in r if c.imag >= 0 for x in (c.real, c.imag))
    zpk = LtiSpec(form='zpk', zeros=flat(z), poles=flat(p), gain=k)
    np.testing.assert_allclose(response(sos_of(zpk, DT)), want, rtol=1e-7)
    s = control.ss(tf)
    D = float(np.asarray(s.D).ravel()[0])
    ss = LtiSpec(form='ss', A=tuple(np.asarray(s.A).ravel()), B=tuple(np.asarray(s.B).ravel()),
                 C=tuple(np.asarray(s.C).ravel()), D=(D,))
    np.testing.assert_allclose(response(sos_of(ss, DT)), want, rtol=1e-7)
    from scipy.signal import bilinear          # the polynomial path, not the law's zpk one
    bz, az = bilinear(PID[0], PID[1], 1 / DT)
    zt = LtiSpec(form='z_tf', num=tuple(bz), den=tuple(az))
    np.testing.assert_allclose(response(sos_of(zt, DT)), want, rtol=1e-7)


def test_a_strictly_proper_controller_keeps_its_delay():
    """scipy's zpk2sos pads missing zeros at z = 0, a time advance: the law adds the
    delay sections back, so a ZOH of 1/(s + a) starts answering one step late."""
    spec = LtiSpec(num=(1000.0,), den=(1.0, 1000.0), discretisation='zoh')
    f = SosFilter(sos_of(spec, DT))
    ys = []
    for x in (1.0, 0.0, 0.0):
        y, f.s = f.step(x)
        ys.append(y)
    assert ys[0] == 0.0 and ys[1] == pytest.approx(1 - math.exp(-1000 * DT), rel=1e-12)


@pytest.mark.parametrize('spec, words', [
    (dict(num=(1.0, 0.0, 0.0), den=(1.0, 1.0)), ['lti.num', 'proper']),
    (dict(num=(1.0,), den=(1.0, -10.0)), ['lti.den', 'stable controller', 'allow_unstable']),
    (dict(num=(1.0,), den=(1.0, 1.0), notch_frequencies=(6000.0,), notch_depths=(20.0,),
          notch_widths=(100.0,)), ['lti.notch.frequencies', 'Nyquist']),
    (dict(num=(1.0,), den=(1.0, 1.0), notch_frequencies=(600.0,), notch_depths=(20.0,),
          notch_widths=()), ['lti.notch.depths', 'one depth and one width']),
    (dict(form='ss', A=(1.0, 2.0, 3.0), B=(1.0,), C=(1.0,), D=(0.0,)), ['lti.A', 'n x n']),
    (dict(form='ss', A=(-1.0, 0.0, 0.0, -2.0), B=(1.0,), C=(1.0, 1.0), D=(0.0,)),
     ['lti.B', '2 numbers']),
    (dict(form='zpk', zeros=(1.0, 0.0, 2.0, 0.0), poles=(-1.0, 0.0), gain=1.0),
     ['lti.zeros', 'proper']),
    (dict(form='zpk', zeros=(1.0,), poles=(-1.0, 0.0)), ['lti.zeros', 'pairs']),
    (dict(form='z_tf', num=(1.0, 0.0), den=(1.0,)), ['lti.num', 'causal']),
    (dict(num=(0.0,), den=(1.0,)), ['lti.num', 'non-zero']),
])
def test_bad_controllers_are_refused_naming_the_key(spec, words):
    with pytest.raises(ParameterError) as e:
        sos_of(LtiSpec(**spec), DT)
    for w in words:
        assert w in str(e.value)


def test_an_unstable_controller_is_accepted_only_when_allowed():
    spec = LtiSpec(num=(1.0,), den=(1.0, -10.0), allow_unstable=True)
    assert max(abs(p) for p in discrete_zpk(spec, DT)[1]) > 1


def lti_config(**radial):
    cfg = stack.load_stack(DEFAULT)
    for key in ('axial_controller', 'radial_controller'):
        cfg[key]['law'] = 'lti'
    cfg['radial_controller'].update(radial)
    return cfg


def test_the_default_lti_is_accepted_and_modes_equal_bearings_for_one_controller():
    """One acceptance path: the lti law's loop (its linear_form) through the same
    spectral radius and ISO 14839-3 peak as the cascade's; the same controller on both
    rigid-body modes is the per-bearing law, to round-off."""
    cfg = lti_config()
    d_b, d_m = [], []
    rho, peak = stack.accept(cfg['radial_controller'], False, details=d_b)
    assert rho < 1 and peak < 3                                    # zone A
    modes = dict(cfg['radial_controller'], **{'lti.coordinates': 'modes'})
    stack.accept(modes, False, details=d_m)
    for a, b in zip(d_b, d_m):
        assert a['peak'] == pytest.approx(b['peak'], rel=1e-9)
    # the tilt mode shaped alone: a tilt gain 3x lower is judged by the same check
    weak = dict(modes, **{'lti_tilt.num': [x / 3 for x in modes['lti_tilt.num']]})
    with pytest.raises(ParameterError) as e:
        stack.accept(weak, False)
    assert 'zone D' in str(e.value) and 'lti controller' in str(e.value)


def test_bad_lti_in_a_config_is_one_line_naming_the_key(tmp_path):
    import subprocess
    import sys
    path = tmp_path / 'c.yaml'
    text = open(DEFAULT).read()
    old = '    law: cascade\n    centre_offset: rational'
    assert old in text
    path.write_text(text.replace(old, '    law: lti\n    lti:\n      notch: {frequencies: '
                                      '[7000.0], depths: [20.0], widths: [100.0]}\n'
                                      '    centre_offset: rational'))
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', str(path),
                        '--duration', '0.1', '--out', str(tmp_path / 'runs')],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert 'radial_controller.lti.notch.frequencies = 7000' in r.stderr
    assert 'Nyquist' in r.stderr and 'Traceback' not in r.stderr


def _linear_axial_prediction(cfg, num, den, target, steps):
    """The axial loop as python-control sees it: the plant's step map at the centre
    (analysis.sensitivity) with c2d(C, tustin) in negative feedback, a setpoint step."""
    from amb_ros.analysis.sensitivity import plant_map
    from amb_ros.model.plant import AXIAL_STATES
    from amb_ros.model.plant import NonlinearPlant
    p = cfg['plant']
    pl = NonlinearPlant(stack.plant_params(p))
    bias = [stack.axis_pair(p, True).bias_voltage] + [stack.axis_pair(p, False).bias_voltage] * 4
    sp = stack.setpoints_of(cfg['axial_controller'], cfg['radial_controller'])
    s0, v0 = pl.operating_point([0.0] + sp[1:], bias)
    Phi, Gam, _ = plant_map(pl, s0, v0, p['dt'], p['substeps'])
    ix = list(AXIAL_STATES)
    A, B = Phi[np.ix_(ix, ix)], Gam[ix, 0] - Gam[ix, 1]          # dV: v+ = U0 + dV
    Kd = control.ss(control.c2d(control.tf(num, den), p['dt'], 'tustin'))
    Ak, Bk, Ck, Dk = (np.asarray(m, float) for m in (Kd.A, Kd.B, Kd.C, Kd.D))
    x, xk = np.zeros(len(ix)), np.zeros(len(Ak))
    out = []
    for _ in range(steps + 1):
        e = x[0] - target
        out.append(x[0])
        u = -(Ck @ xk + Dk[:, 0] * e)[0]
        xk = Ak @ xk + Bk[:, 0] * e
        x = A @ x + B * u
    return np.array(out)


def test_a_transfer_function_from_yaml_runs_through_the_graph_as_python_control_predicts(
        tmp_path):
    """Through the node graph (real rclpy and DDS): the axial lti law from a levitated
    centre, a 0.1 um setpoint step (small enough that the derivative kick of a step
    stays inside the amplifier's range), against python-control's c2d of the same
    transfer function with the linear plant: equal to 1e-4 of the step."""
    from test_stack import positions, run_stack
    cfg = lti_config()
    cfg['radial_controller']['law'] = 'cascade'
    cfg['plant'].update(duration=0.03, initial='centred')
    cfg['sensors'].update({'position.noise': 0.0, 'position.counts_per_metre': 0.0,
                           'current.noise': 0.0, 'current.counts_per_ampere': 0.0})
    ax = cfg['axial_controller']
    step = 1e-7
    ax.update({'setpoint': step, 'ramp_time': 0.0})      # the default lti (a PID + roll-off)
    k, fault = run_stack(cfg, tmp_path / 'bag', monitor=False)
    assert fault is None
    _, X = positions(tmp_path / 'bag')
    want = _linear_axial_prediction(cfg, ax['lti.num'], ax['lti.den'], step, len(X) - 1)
    assert np.max(want) > 1.1 * step                      # it overshoots: a real transient
    assert np.max(np.abs(X[:, 0] - want)) < 1e-4 * step
    assert abs(X[-1, 0] - step) < 0.01 * step


def test_saturation_holds_the_integrator_and_the_state_stays_bounded():
    """A PI held against a constant error that saturates the amplifier for 1 s: the
    integrating section stops (its state stays where it was when the limit was hit),
    the stable roll-off section runs on, and the action leaves the limit on the step
    the error reverses (a wound-up integral would hold it there for seconds)."""
    from amb_ros.control.lti import LtiLaw
    spec = LtiSpec(num=(1e5, 1e7), den=(1.0, 0.0), lowpass_frequencies=(1000.0,),
                   lowpass_damping=(0.7,))
    law = LtiLaw([spec], DT, 0.0, -10.0, 10.0, [0.0])
    states = []
    for _ in range(10000):
        v = law.step(0.0, [-1e-3], [0.0], [])     # e = -1 mm: u = +100 V wanted
        states.append(max(abs(x) for s in law.filters[0].s for x in s))
    assert law.saturated and v == [10.0, -10.0]
    assert max(states[-5000:]) <= max(states[:5000]) * (1 + 1e-12)   # no growth
    free = LtiLaw([dataclass_replace(spec)], DT, 0.0, -1e9, 1e9, [0.0])  # no limit
    for _ in range(10000):
        free.step(0.0, [-1e-3], [0.0], [])
    assert max(abs(x) for s in free.filters[0].s for x in s) > 100 * max(states)
    for k in range(20):                               # the error reverses
        v = law.step(0.0, [1e-3], [0.0], [])
        if not law.saturated or v[0] < 10.0:
            break
    assert k < 10


CONFIGS = os.path.join(HERE, '..', 'config')


@pytest.mark.parametrize('name, sections', [
    ('lti_example', {'radial_controller'}),
    ('unbalance_force_free', {'radial_controller'}),
    ('unbalance_displacement_free', {'radial_controller'}),
    ('lqg_designed', {'axial_controller', 'radial_controller'})])
def test_the_shipped_controller_configs_are_the_default_machine_with_their_law(name, sections):
    """Each is accepted by the one path, and equals config/default.yaml outside its
    controller sections (no drift of the machine between the files)."""
    cfg = stack.load_stack(os.path.join(CONFIGS, name + '.yaml'))
    ref = stack.load_stack(DEFAULT)
    for sec in ref:
        if sec not in sections:
            assert cfg[sec] == ref[sec], (name, sec)
    for key, axial in (('axial_controller', True), ('radial_controller', False)):
        rho, peak = stack.accept(cfg[key], axial)
        assert rho < 1 and peak < 3                                  # ISO 14839-3 zone A


def _analyze(*args):
    import subprocess
    import sys
    return subprocess.run([sys.executable, '-m', 'amb_ros.cli.analyze'] + list(args),
                          capture_output=True, text=True, timeout=300)


def test_design_writes_the_shipped_lqg_controller_and_compares_it(tmp_path):
    """amb-analyze design on default.yaml gives config/lqg_designed.yaml's controllers
    (the design is deterministic), and its comparison table is computed: the LQG's
    peak |S| is zone A, and it lifts off, settles and is quieter in current than the
    cascade on this machine (numbers from the core loop)."""
    import json
    out = tmp_path / 'd.yaml'
    r = _analyze('design', '--config', DEFAULT, '--out', str(out), '--json')
    assert r.returncode == 0, r.stderr
    o = json.loads(r.stdout)
    new, shipped = stack.load_stack(str(out)), stack.load_stack(
        os.path.join(CONFIGS, 'lqg_designed.yaml'))
    for sec in ('axial_controller', 'radial_controller'):
        for k, v in shipped[sec].items():
            if k.endswith(('.zeros', '.poles', '.gain')) and \
                    shipped[sec].get(k.rsplit('.', 1)[0] + '.form') == 'z_zpk':
                # the design is not bit-for-bit the same on another processor (seen: an
                # AMD EPYC against the machine that wrote the file: the roots near z = 1
                # move by 1e-5, the response by up to 12 % at 1 kHz): the same controller
                # is asked of its margins (below), not of its digits
                continue
            elif isinstance(v, list):
                np.testing.assert_allclose(new[sec][k], v, rtol=1e-9, atol=1e-12, err_msg=k)
            elif isinstance(v, float):
                assert new[sec][k] == pytest.approx(v, rel=1e-9), k
            else:
                assert new[sec][k] == v, k
    c, d = o['compare']['config'], o['compare']['designed']
    for sec, axial in (('axial_controller', True), ('radial_controller', False)):
        peaks = [stack.accept(cfg[sec], axial)[1] for cfg in (new, shipped)]
        assert peaks[0] == pytest.approx(peaks[1], rel=1e-2), (sec, peaks)
    assert all(d[a] < 3 for a in ('z', 'xa', 'ya', 'xb', 'yb'))
    assert d['lift_off_s'] is not None and d['step_settling_s'] < 0.1
    assert 0 < d['current_noise_rms_A'] < c['current_noise_rms_A']
    assert {m['model_states'] for m in o['models'].values()} <= {3, 4}


@pytest.mark.parametrize('args, words', [
    (['--volt-scale', '-1'], ['--volt-scale', 'positive']),
    (['--method', 'place', '--poles=-100,-200'], ['--poles', 'state-feedback poles']),
    (['--method', 'place', '--poles', 'abc'], ['--poles', 'comma-separated'])])
def test_bad_design_input_is_one_line_and_exit_2(args, words):
    r = _analyze('design', '--config', DEFAULT, *args)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert 'Traceback' not in r.stderr
    for w in words:
        assert w in r.stderr


def test_pole_placement_design_puts_the_sampled_poles_where_asked():
    """--method place: the closed loop of the model with the compensator has exactly the
    state-feedback and observer poles asked (separation principle), as z = e^{s dt}."""
    from amb_ros.analysis import design
    cfg = stack.load_stack(DEFAULT)
    r = cfg['radial_controller']
    sp = stack.setpoints_of(cfg['axial_controller'], r)
    bias = [stack.axis_pair(r, True).bias_voltage] + [stack.axis_pair(r, False).bias_voltage] * 4
    m = design.coordinate_models(stack.plant_params(r), sp, bias, r['dt'])['axial']
    poles = [-300 + 300j, -300 - 300j, -600, -80]
    obs = [-2000, -2500, -3000]
    Ac, Bc, Cc, _ = design.place(m, poles, obs)
    A, B, C = (np.asarray(x, float) for x in (m.A, m.B, m.C))
    n, nc = A.shape[0], Ac.shape[0]
    M = np.zeros((n + nc, n + nc))             # plant x+ = A x - B Cc xc, xc+ = Ac xc + Bc C x
    M[:n, :n], M[:n, n:] = A, -B @ Cc
    M[n:, :n], M[n:, n:] = Bc @ C, Ac
    got = np.sort_complex(np.linalg.eigvals(M))
    want = np.sort_complex(np.exp(np.array(poles + obs, complex) * r['dt']))
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_the_designed_controller_lifts_off_and_holds_through_the_graph(tmp_path):
    from test_stack import config, positions, run_stack
    cfg = config(os.path.join(CONFIGS, 'lqg_designed.yaml'), duration=0.4)
    k, fault = run_stack(cfg, tmp_path / 'bag', monitor=False)
    assert fault is None and k == 4000
    _, X = positions(tmp_path / 'bag')
    sp = stack.setpoints_of(cfg['axial_controller'], cfg['radial_controller'])
    c = cfg['plant']['touchdown.radial_clearance']
    assert np.hypot(X[0, 1], X[0, 2]) == pytest.approx(c)          # it started resting
    assert np.max(np.abs(X[-500:, :5] - sp)) < 0.5e-6


def test_a_live_lti_change_goes_through_the_one_acceptance_path():
    """ros2 param set on an lti coefficient: a change that keeps the loop in zone A is
    applied to the running sections; one that leaves it stable but past the margin
    limit, one that makes the controller unstable, and a notch above Nyquist are
    refused with the key named, the old controller in force."""
    from rclpy.parameter import Parameter

    from amb_ros.cli.run import InProcessStack
    from test_stack import config
    cfg = config(duration=0.0)
    cfg['radial_controller']['law'] = 'lti'
    st = InProcessStack(cfg, None, monitor=False)
    try:
        ctl = st.nodes['radial_controller']
        num = list(cfg['radial_controller']['lti.num'])
        before = [list(f.sos.ravel()) for f in ctl.law.filters]
        ok = ctl.set_parameters([Parameter('lti.num', value=[1.1 * x for x in num])])[0]
        assert ok.successful, ok.reason
        assert [list(f.sos.ravel()) for f in ctl.law.filters] != before
        applied = [list(f.sos.ravel()) for f in ctl.law.filters]
        for name, value, words in (
                ('lti.num', [0.45 * x for x in num], ['lti.num', 'zone D']),   # radius < 1
                ('lti.den', [1e-8, 2e-4, 1.0, -1.0], ['lti.den', 'stable controller']),
                ('lti.notch.frequencies', [6000.0], ['lti.notch', 'Nyquist'])):
            if name == 'lti.notch.frequencies':
                bad = ctl.set_parameters_atomically([   # a notch is three lists at once
                    Parameter(name, value=value), Parameter('lti.notch.depths', value=[20.0]),
                    Parameter('lti.notch.widths', value=[100.0])])
            else:
                bad = ctl.set_parameters([Parameter(name, value=value)])[0]
            assert not bad.successful, name
            for w in words:
                assert w in bad.reason, (w, bad.reason)
            assert [list(f.sos.ravel()) for f in ctl.law.filters] == applied
        st.plant.n_end = 300
        assert st.spin_until(lambda: st.plant.finished, 60) and st.fault() is None
    finally:
        st.close()


def test_nan_or_a_list_too_long_in_an_lti_config_is_one_line(tmp_path):
    import subprocess
    import sys
    text = open(DEFAULT).read()
    old = '    law: cascade\n    centre_offset: rational'
    for lti, words in (('num: [1.0, .nan]', ['lti.num', 'not a finite number']),
                       ('den: [%s]' % ', '.join(['1.0'] * 70), ['lti.den', 'at most 64'])):
        path = tmp_path / 'c.yaml'
        path.write_text(text.replace(old, '    law: lti\n    lti: {%s}\n    centre_offset: '
                                          'rational' % lti))
        r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', str(path),
                            '--duration', '0.1', '--out', str(tmp_path / 'runs')],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
        for w in words:
            assert w in r.stderr, (w, r.stderr)
