"""amb-analyze design: lti controllers designed from the model, a runnable stack YAML,
and the comparison with the config."""
import math

import numpy as np

from amb_ros.errors import ParameterError


DESIGN_KEYS = ('pos_scale', 'volt_scale', 'int_time', 'sensor_noise', 'process_noise')


def designed_stack(cfg, method='lqg', pos_scale=1e-6, volt_scale=0.3, int_time=0.01,
                   sensor_noise=1e-9, process_noise=1.0, poles=None, observer=None):
    """(stack with both controllers replaced by the designed ``lti`` laws, the design's
    notes): analysis.design on the configured machine's model, axial z and the radial
    translation and tilt (``coordinates: modes``)."""
    import copy

    from amb_ros import stack
    from amb_ros.analysis import design
    a, r = cfg['axial_controller'], cfg['radial_controller']
    if stack.kind_of(r).linear_model:
        raise ParameterError('model', r['model'], 'nonlinear for a model-based design')
    sp = stack.setpoints_of(a, r)
    bias = [stack.axis_pair(r, True).bias_voltage] + [stack.axis_pair(r, False).bias_voltage] * 4
    models = design.coordinate_models(stack.plant_params(r), sp, bias, r['dt'],
                                      cfg['plant']['substeps'])
    out = copy.deepcopy(cfg)
    notes = {}
    for name, m in models.items():
        if method == 'lqg':
            comp = design.lqg(m, pos_scale, volt_scale, int_time, 1.0, process_noise,
                              sensor_noise)
        else:
            n = m.nstates
            if poles is None or len(poles) != n + 1 or observer is None or len(observer) != n:
                raise ParameterError('--poles', poles, '%d state-feedback poles (--poles, the '
                                     'integral included) and %d observer poles (--observer) '
                                     'for the %s model' % (n + 1, n, name))
            comp = design.place(m, poles, observer)
        z, p, k = design.as_zpk(*comp)
        notes[name] = {'model_states': m.nstates, 'model_poles_per_s': [
            complex(x) for x in np.log(np.asarray(m.poles(), complex)) / r['dt']],
            'controller_order': len(p)}
        keys = ('axial_controller', 'lti') if name == 'axial' else (
            'radial_controller', 'lti' if name == 'translation' else 'lti_tilt')
        sec = out[keys[0]]
        sec['law'] = 'lti'
        sec.update({keys[1] + '.form': 'z_zpk', keys[1] + '.zeros': design.pairs(z),
                    keys[1] + '.poles': design.pairs(p), keys[1] + '.gain': k})
        for key in ('notch.frequencies', 'notch.depths', 'notch.widths', 'lead_lag.zeros',
                    'lead_lag.poles', 'lowpass.frequencies', 'lowpass.damping'):
            sec[keys[1] + '.' + key] = []
    out['radial_controller']['lti.coordinates'] = 'modes'
    return out, notes


def controller_figures(cfg):
    """What an AMB engineer compares two controllers by, on the configured machine:
    peak |S| per axis (ISO 14839-3), lift-off time from the backup bearing, settling
    of a 5 um step of every radial setpoint (to 2 %), its overshoot, and the coil
    current noise (rms) with the sensors' noise on, levitated (core loop, no ROS)."""
    from amb_ros import stack
    from amb_ros.engine.simulate import run_loop
    res = {}
    for name, axial in (('axial_controller', True), ('radial_controller', False)):
        d = []
        stack.check_margin(dict(cfg[name], **{'margin.peak_limit': 100.0}), axial, details=d)
        res.update({m['axis']: m['peak'] for m in d})
    pl, s0 = stack.build_plant(dict(cfg['plant'], **{'spin.speed': 0.0}))
    sens = stack.build_sensors(cfg['sensors'])
    ax = stack.build_law(cfg['axial_controller'], True)
    rl = stack.build_law(cfg['radial_controller'], False)
    dt = cfg['plant']['dt']
    c = cfg['plant']['touchdown.radial_clearance']
    n1 = int(round(0.4 / dt))
    o1 = run_loop(pl, sens, ax, rl, s0, dt, n1, cfg['plant']['substeps'])
    P = o1['positions']
    inside = (np.hypot(P[:, 1], P[:, 2]) < 0.9 * c) & (np.hypot(P[:, 3], P[:, 4]) < 0.9 * c)
    lift = float(np.argmax(inside) * dt) if inside.any() else None
    I = o1['currents'][-int(0.1 / dt):, 2:]
    noise = float(np.sqrt(np.mean(np.var(I, axis=0))))
    sp = stack.radial_setpoints(cfg['radial_controller'])
    targets = [y + 5e-6 for y in sp]
    rl.set_targets(targets)
    n2 = int(round(0.1 / dt))
    o2 = run_loop(pl, sens, ax, rl, o1['state'], dt, n2, cfg['plant']['substeps'],
                  t0=n1 * dt)
    err = np.abs(o2['positions'][:, 1:5] - np.asarray(targets))
    out_band = np.nonzero(np.max(err, axis=1) > 0.1e-6)[0]
    settle = float((out_band[-1] + 1) * dt) if len(out_band) else 0.0
    over = float(np.max((o2['positions'][:, 1:5] - np.asarray(sp)) / 5e-6) - 1.0)
    res.update({'lift_off_s': lift, 'step_settling_s': settle, 'step_overshoot': over,
                'current_noise_rms_A': noise})
    return res


def cmd_design(a):
    """A controller for the configured machine from its model (python-control), written
    as a stack YAML that amb-run runs as it is, compared with the config's own."""
    from amb_ros import stack
    from amb_ros.config import ConfigError
    cfg = stack.load_stack(a.config, check_gains=False)
    parse = lambda s: [complex(x.replace(' ', '').replace('i', 'j')) for x in s.split(',')] \
        if s else None
    try:
        poles, observer = parse(a.poles), parse(a.observer)
    except ValueError:
        raise ParameterError('--poles', a.poles, 'comma-separated poles [1/s], e.g. '
                             '-300+300j,-300-300j,-600,-60')
    kw = {k: getattr(a, k) for k in DESIGN_KEYS}
    for k, v in kw.items():
        if not (v > 0 and math.isfinite(v)):
            raise ParameterError('--' + k.replace('_', '-'), v, 'a positive number')
    new, notes = designed_stack(cfg, a.method, poles=poles, observer=observer, **kw)
    details = {}
    for name, axial in (('axial_controller', True), ('radial_controller', False)):
        d = []
        try:
            stack.accept(new[name], axial, details=d)
        except ParameterError as e:
            raise ParameterError('the %s design' % a.method, name, e.allowed) from None
        details[name] = d
    compare = {'config': controller_figures(cfg), 'designed': controller_figures(new)}
    out = {'method': a.method, 'settings': kw, 'models': notes, 'margins': details,
           'compare': compare, 'out': a.out}
    if a.out:
        import os
        if os.path.exists(a.out) and not a.force:
            raise ConfigError('%s: exists (give --force to overwrite)' % a.out)
        head = ('# amb_ros: %s controllers designed by amb-analyze design from the model of %s\n'
                '# (analysis.design; settings %s). Worst peak |S|: axial %.2f, radial %.2f.\n'
                '# Run it as it is: amb-run --config %s\n' % (
                    a.method, ' + '.join(os.path.basename(c) for c in (
                        [a.config] if isinstance(a.config, str) else a.config)), kw,
                    max(m['peak'] for m in details['axial_controller']),
                    max(m['peak'] for m in details['radial_controller']), a.out))
        with open(a.out, 'w') as f:
            f.write(stack.stack_yaml(new, head))
    return out, _text_design


def _text_design(o):
    lines = ['%s design (settings %s)' % (o['method'], o['settings'])]
    for name, m in o['models'].items():
        lines.append('  %-11s model: %d states, poles %s 1/s; controller order %d' % (
            name, m['model_states'], ', '.join('%.1f%+.1fj' % (p[0], p[1]) if abs(p[1]) > 1e-6
                                               else '%.1f' % p[0]
                                               for p in m['model_poles_per_s']),
            m['controller_order']))
    c, d = o['compare']['config'], o['compare']['designed']
    lines.append('%-28s %12s %12s' % ('', 'config', 'designed'))
    for k in ('z', 'xa', 'ya', 'xb', 'yb'):
        lines.append('%-28s %12.2f %12.2f' % ('peak |S| ' + k, c[k], d[k]))
    for k, label, f in (('lift_off_s', 'lift-off [ms]', 1e3),
                        ('step_settling_s', '5 um step: settling 2 % [ms]', 1e3),
                        ('step_overshoot', '5 um step: overshoot [%]', 100.0),
                        ('current_noise_rms_A', 'current noise rms [mA]', 1e3)):
        fmt = lambda v: '%12.2f' % (v * f) if v is not None else '%12s' % 'none'
        lines.append('%-28s %s %s' % (label, fmt(c[k]), fmt(d[k])))
    if o['out']:
        lines.append('written: %s' % o['out'])
    return '\n'.join(lines)
