"""amb-analyze: the papers' analyses for any bearing described in YAML.

  amb-analyze roa --config config/voronkov_1991.yaml [--optimize] [--png roa.png]
  amb-analyze transient --config config/voronkov_1991.yaml [--png fig4.png]
  amb-analyze offset --config config/starikov_2023.yaml
  amb-analyze roots --config config/starikov_2023.yaml
  amb-analyze loop --config config/default.yaml [--place=-350+606j,-350-606j,-700,-87.5]
  amb-analyze modes --config config/default.yaml [--speeds 0:3200:81] [--png DIR]

Every command takes --json and then prints one JSON object with its numbers.
Exit codes: 0 done, 2 bad input (one line on stderr naming the key and range).
"""
import argparse
import json
import math
import sys

import numpy as np

from amb_ros.config import ConfigError, Schema, config_error_from, load_params_file, params_for
from amb_ros.errors import ParameterError

_pos = (lambda v: v > 0, '> 0')
_nonneg = (lambda v: v >= 0, '>= 0')

VORONKOV = Schema()
for _k, _d, _desc, _c in (
        ('kappa', 3.0, 'm l^2/(4J): 3 for a cylinder', _pos),
        ('h', 0.4, 'back-EMF damping b^2/(a R t_m)', _nonneg),
        ('T', 2.0, 'coil time constant L/(R t_m)', _pos),
        ('u_max', 1.0, 'symmetric saturation u+ = u- (dimensionless)', _pos),
        ('beta0', 10.0, 'amplifier gain of (3.5)', (lambda v: v > 0.5, '> 0.5')),
        ('grid', 201, 'region-of-attraction grid points per axis', (lambda v: 11 <= v <= 2001,
                                                                  '11..2001')),
        ('dt', 0.001, 'integration step of the transients (dimensionless)',
         (lambda v: 0 < v <= 0.05, '(0, 0.05]'))):
    VORONKOV.add('voronkov.' + _k, _d, _desc, _c[0], _c[1])

STARIKOV = Schema()
for _k, _d, _c in (('m', 18.0, _pos), ('U', 60.0, _pos), ('R', 96.6, _pos),
                   ('delta', 0.5e-3, _pos), ('k_F', 1424000.0, _pos),
                   ('k_em2', 4.121e-4, _pos), ('angle_deg', 0.0,
                                                (lambda v: -90 < v < 90, '(-90, 90)')),
                   ('F', 0.0, _nonneg), ('I20', 0.0, _nonneg), ('I40', 0.0, _nonneg)):
    STARIKOV.add('starikov.offset.' + _k, _d, 'offset section input [SI]', _c[0], _c[1])


def _loop_schema():
    from dataclasses import fields

    from amb_ros.analysis.starikov import ThreeLoopParams
    for f in fields(ThreeLoopParams):
        STARIKOV.add('starikov.loop.' + f.name, float(f.default),
                     'three-loop system input [SI]', None, 'see ThreeLoopParams')
    STARIKOV.add('starikov.sweep_fractions', [0.0, 0.1, 0.2, 0.4, 0.6, 0.8],
                 'offsets / delta for the stability sweep', lambda v: all(
                     isinstance(x, (int, float)) and 0 <= x < 1 for x in v), 'numbers in [0, 1)',
                 typ=list)
    STARIKOV.add('starikov.leakage_inductance', 0.9, 'coil inductance not through the gap [H]',
                 lambda v: v >= 0, '>= 0')


_loop_schema()


def section(path, schema, prefix):
    sections = load_params_file(path)
    merged = {}
    for name in sections:
        merged.update({k: v for k, v in params_for(sections, name).items()
                       if k.startswith(prefix)})
    vals = schema.validate(merged, where=path, prefix=prefix)
    return {k[len(prefix):]: v for k, v in vals.items()}


def to_jsonable(o):
    if isinstance(o, dict):
        return {k: to_jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [to_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return to_jsonable(o.tolist())
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, complex):
        return [o.real, o.imag]
    return o


# -------------------------------------------------------------------- commands

def cmd_roa(a):
    from amb_ros.analysis import voronkov as v
    p = section(a.config, VORONKOV, 'voronkov.')
    lam = v.radial_eigenvalues(p['kappa'], p['h'], p['T'])
    l1, l2 = lam[0].real, lam[1].real
    u = p['u_max']
    beta = v.proportional_beta(p['beta0'], p['beta0'], l1, l2)
    r = v.region_of_attraction(l1, l2, beta, u, u, n=p['grid'])
    eq = v.equilibria(l1, l2, beta, u, u)
    out = {'lambda1': l1, 'lambda2': l2, 'beta': beta, 'area': r.area,
           'rhombus_area': r.rhombus_area, 'extent_y1': r.extent_y1,
           'extent_y2': r.extent_y2, 'node_y1': 2 * u / l1, 'node_y2': 2 * u / l2,
           'bound_area': v.unstable_region_bound(l1, l2, u),
           'equilibria': [{'number': e.number, 'y': e.y, 'u': e.u, 'kind': e.kind}
                          for e in eq]}
    rb = None
    if a.optimize:
        best, area = v.optimize_gains(l1, l2, u, n=min(p['grid'], 81))
        rb = v.region_of_attraction(l1, l2, best, u, u, n=p['grid'])
        out['optimized'] = {'beta': best, 'area': rb.area,
                            'gain_over_proportional': rb.area / r.area,
                            'fraction_of_bound': rb.area / out['bound_area']}
    if a.png:
        _plot_roa(a.png, r, eq, rb)
        out['png'] = a.png
    return out, _text_roa


def _text_roa(o):
    lines = ['lambda1 = %.6f, lambda2 = %.6f' % (o['lambda1'], o['lambda2']),
             'region of attraction: area %.4f (rhombus of nodes 1-4: %.4f, bound for any '
             'admissible law: %.4f)' % (o['area'], o['rhombus_area'], o['bound_area']),
             'extents: |y1| < %.4f (node %.4f), |y2| < %.4f (node %.4f)' % (
                 o['extent_y1'], o['node_y1'], o['extent_y2'], o['node_y2'])]
    for e in o['equilibria']:
        lines.append('  equilibrium %d: y = (%+.4f, %+.4f), u = (%+.3f, %+.3f), %s' % (
            e['number'], e['y'][0], e['y'][1], e['u'][0], e['u'][1], e['kind']))
    if 'optimized' in o:
        b = o['optimized']
        lines.append('gain search: beta = (%s): area %.4f = %.3f x proportional, %.1f %% of '
                     'the bound' % (', '.join('%.4g' % x for x in b['beta']), b['area'],
                                    b['gain_over_proportional'], 100 * b['fraction_of_bound']))
    return '\n'.join(lines)


def _plot_roa(path, r, eq, best=None):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.contourf(r.y1, r.y2, r.attracted.astype(float), levels=[0.5, 1.5], colors=['#9ecae1'])
    if best is not None:
        ax.contour(best.y1, best.y2, best.attracted.astype(float), levels=[0.5],
                   colors=['#d62728'], linestyles='--')
    for e in eq:
        mk = 'o' if 'node' in e.kind else 's'
        ax.plot(e.y[0], e.y[1], mk, color='k', mfc='w' if 'unstable' in e.kind else 'k')
        ax.annotate(str(e.number), e.y, textcoords='offset points', xytext=(4, 4))
    ax.set_xlabel('y1 (translation mode)')
    ax.set_ylabel('y2 (tilt mode)')
    ax.set_title('Region of attraction of (2.8) (cf. Voronkov 1991, Fig. 3)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_transient(a):
    from amb_ros.analysis import voronkov as v
    p = section(a.config, VORONKOV, 'voronkov.')
    s = v.section5_transients(p['kappa'], p['h'], p['T'], p['beta0'], p['u_max'],
                              dt=p['dt'])
    out = {'lambda1': s['lambda1'], 'lambda2': s['lambda2'],
           'duration_ratio': s['duration_ratio'], 'sqrt_kappa': float(np.sqrt(p['kappa']))}
    for c in ('translation', 'tilt'):
        out[c] = {k: s[c][k] for k in ('saturated_time', 'overshoot', 'phase_error',
                                       'final_norm')}
        out[c]['x0'] = s[c]['x0']
    out['diverging_outside'] = v.diverging_outside(p['kappa'], p['h'], p['T'], p['beta0'],
                                                   p['u_max'], dt=p['dt'])
    if a.png:
        _plot_transient(a.png, s)
        out['png'] = a.png
    return out, _text_transient


def _text_transient(o):
    return '\n'.join([
        'from near node 1 (translation): %.3f on the limits, overshoot %.2g, in phase to %.1e'
        % (o['translation']['saturated_time'], o['translation']['overshoot'],
           o['translation']['phase_error']),
        'from near node 2 (tilt): %.3f on the limits, overshoot %.2g, anti-phase to %.1e'
        % (o['tilt']['saturated_time'], o['tilt']['overshoot'], o['tilt']['phase_error']),
        'duration ratio %.4f (lambda2/lambda1 = %.4f; the paper\'s h << 1 estimate sqrt(kappa)'
        ' = %.4f)' % (o['duration_ratio'], o['lambda2'] / o['lambda1'], o['sqrt_kappa']),
        'just outside the region: growth x%.3g (translation), x%.3g (tilt)' % (
            o['diverging_outside']['translation'], o['diverging_outside']['tilt'])])


def _plot_transient(path, s):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex='col')
    for col, c in enumerate(('translation', 'tilt')):
        d = s[c]
        axes[0, col].plot(d['t'], d['x'][:, 0], label='x1 (bearing 1)')
        axes[0, col].plot(d['t'], d['x'][:, 3], '--', label='x4 (bearing 2)')
        axes[0, col].set_title('%s (cf. Fig. 4%s)' % (c, 'a' if col == 0 else 'b'))
        axes[1, col].plot(d['t'], d['u'][:, 0], label='u1')
        axes[1, col].plot(d['t'], d['u'][:, 1], '--', label='u2')
        axes[1, col].set_xlabel("t' (dimensionless)")
        for ax in axes[:, col]:
            ax.legend(loc='best', fontsize=8)
            ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_offset(a):
    from amb_ros.analysis import starikov as s
    p = section(a.config, STARIKOV, 'starikov.')
    o = {k[len('offset.'):]: v for k, v in p.items() if k.startswith('offset.')}
    rep = s.offset_report(o['m'], o['U'], o['R'], o['delta'], o['k_F'], k_em2=o['k_em2'],
                          angle_deg=o['angle_deg'])
    if o['F'] > 0:
        rep['k_em2_from_force'] = s.k_em2_from_force(o['F'], o['delta'], o['I20'], o['I40'])
    return rep, _text_offset


def _text_offset(r):
    c = r['cardano']
    lines = ['mass per axis %.4f kg (axes at %.1f deg), k_em2 = %.4e N m^2/A^2' % (
        r['m_axis'], r['angle_deg'], r['k_em2'])]
    if 'k_em2_from_force' in r:
        lines.append('k_em2 from the measured force (14): %.4e' % r['k_em2_from_force'])
    lines += ['Cardano: Q = %.5g, A = %.5g, B = %.5g, a = %.5g' % (c['Q'], c['A'], c['B'], c['a']),
              '  v1 = %.5g, v2,3 = %.5g +- j%.5g' % (c['v1'], c['v2'][0], c['v2'][1]),
              'offset by (10): %.2f um; by the roots of (4): %.2f um; by bracketing (2): %.2f um'
              % (1e6 * r['y_cardano'], 1e6 * r['y_polynomial'], 1e6 * r['y_bracketing']),
              'simple estimate (12) m g/k_F: %.2f um (%.2f %% apart)' % (
                  1e6 * r['y_simple'], r['difference_percent'])]
    return '\n'.join(lines)


def cmd_roots(a):
    from amb_ros.analysis import starikov as s
    p = section(a.config, STARIKOV, 'starikov.')
    loop = s.ThreeLoopParams(**{k[len('loop.'):]: v for k, v in p.items()
                                if k.startswith('loop.')})
    o = {k[len('offset.'):]: v for k, v in p.items() if k.startswith('offset.')}
    rep = s.roots_report(loop, sweep={'k_em2': o['k_em2'], 'delta': o['delta'],
                                      'fractions': p['sweep_fractions'],
                                      'L_leak': p['leakage_inductance']})
    return rep, _text_roots


def _text_roots(r):
    f = lambda rs: ', '.join('%.3f%+.3fj' % tuple(z) if abs(z[1]) > 0 else '%.3f' % z[0]
                             for z in rs)
    c, cp = r['coefficients'], r['coefficients_printed_a21_reading']
    lines = ['(17) by the formulas: ' + ', '.join('%s = %.5g' % kv for kv in c.items()),
             '  roots: %s -> %s' % (f(r['roots']), 'stable' if r['stable'] else 'UNSTABLE'),
             '  state-space model roots: ' + f(r['state_space_roots']),
             'printed-a21 reading (a21 = %.5g): roots %s -> %s' % (
                 cp['a21'], f(r['roots_printed_a21_reading']),
                 'stable' if r['stable_printed_a21_reading'] else 'UNSTABLE')]
    for e in r.get('offset_sweep', []):
        if 'error' in e:
            lines.append('  offset %.2f delta: %s' % (e['fraction'], e['error']))
        else:
            lines.append('  offset %.2f delta (%.1f um): I2 = %.3f A, I4 = %.3f A, slowest '
                         'root %.3f -> %s' % (e['fraction'], 1e6 * e['offset'], e['I2'],
                                              e['I4'], e['max_real'],
                                              'stable' if e['stable'] else 'UNSTABLE'))
    return '\n'.join(lines)


def cmd_loop(a):
    """The stack's controllers on their linearised axes: roots, sampled stability, and
    (``--place``) the cascade gains for chosen poles."""
    from amb_ros.analysis.cascade import (cascade_roots, magnet_axis, place_sampled,
                                          sampled_poles, sampled_spectral_radius)
    from amb_ros import stack
    from amb_ros.analysis.starikov import sort_roots
    cfg = stack.load_stack(a.config, check_gains=False)
    poles = None
    if a.place:
        try:
            poles = [complex(x.replace(' ', '').replace('i', 'j')) for x in a.place.split(',')]
        except ValueError:
            raise ParameterError('--place', a.place, 'four poles, e.g. '
                                 '"-350+606j,-350-606j,-700,-87.5"')
        if len(poles) != 4 or any(p.real >= 0 for p in poles):
            raise ParameterError('--place', a.place, 'four poles with negative real parts')
    out = {}
    for name, axial in (('axial_controller', True), ('radial_controller', False)):
        p = cfg[name]
        if p['law'] == 'voronkov':
            out[name] = {'law': 'voronkov', 'note': 'see amb-analyze roa / transient'}
            continue
        pair = stack.axis_pair(p, axial)
        gains = stack.law_gains(p)
        sps = [p['setpoint']] if axial else stack.radial_setpoints(p)
        masses = stack.modal_masses(p, axial)
        points = stack.operating_points(p, axial)
        rows = []
        for y, m in points:
            ax = magnet_axis(pair, y)
            r = sort_roots(cascade_roots(m, ax, gains, p['derivative_filter']))
            rho = sampled_spectral_radius(m, ax, gains, p['dt'], p['derivative_filter'])
            rows.append({'setpoint': y, 'mass': m, 'roots': r, 'spectral_radius': rho,
                         'stable': rho < 1, 'sampled_poles': sort_roots(sampled_poles(
                             m, ax, gains, p['dt'], p['derivative_filter']))})
        o = {'law': p['law'], 'gains': gains.__dict__, 'setpoints': sps, 'ks': pair.ks,
             'ki': pair.ki, 'L0': pair.L0, 'cases': rows}
        if poles is not None:
            m0 = masses[0]
            ax0 = magnet_axis(pair, sps[0])
            g = place_sampled(m0, ax0, poles, p['dt'], p['derivative_filter'])
            o['placed'] = {'poles': poles, 'mass': m0, 'gains': g.__dict__,
                           'what': 'the implemented sampled loop (dt, ZOH, derivative filter, '
                                   'the coils at the setpoint) of the first operating point',
                           'sampled_poles': sort_roots(sampled_poles(
                               m0, ax0, g, p['dt'], p['derivative_filter'])),
                           'spectral_radius': max(
                               sampled_spectral_radius(m, magnet_axis(pair, y), g, p['dt'],
                                                       p['derivative_filter'])
                               for y, m in points)}
        out[name] = o
    return out, _text_loop


def _text_loop(o):
    f = lambda rs: ', '.join('%.1f%+.1fj' % tuple(z) if abs(z[1]) > 0 else '%.1f' % z[0]
                             for z in rs)
    lines = []
    for name, c in o.items():
        if c.get('law') == 'voronkov':
            lines.append('%s: voronkov law (%s)' % (name, c['note']))
            continue
        g = c['gains']
        lines.append('%s: %s, Kp %.5g V/m, Ki %.5g V/(m s), Kd %.5g V s/m, Kdd %.5g V s^2/m; '
                     'pair ks %.4g N/m, ki %.4g N/A, L0 %.4g H' % (
                         name, c['law'], g['Kp'], g['Ki'], g['Kd'], g['Kdd'], c['ks'], c['ki'],
                         c['L0']))
        for r in c['cases']:
            lines.append('  setpoint %+.2f um, mass %.3f kg: roots %s; sampled spectral radius '
                         '%.6f -> %s' % (1e6 * r['setpoint'], r['mass'], f(r['roots']),
                                         r['spectral_radius'],
                                         'stable' if r['stable'] else 'UNSTABLE'))
            lines.append('    the implemented 10 kHz loop: poles %s' % f(r['sampled_poles']))
        if 'placed' in c:
            pg = c['placed']['gains']
            lines.append('  placed for %.3f kg: cascade: {Kp: %.5g, Ki: %.5g, Kd: %.5g, '
                         'Kdd: %.5g}  (on the implemented sampled loop; worst sampled '
                         'spectral radius %.6f)' % (
                             c['placed']['mass'], pg['Kp'], pg['Ki'], pg['Kd'], pg['Kdd'],
                             c['placed']['spectral_radius']))
    return '\n'.join(lines)


def starikov_stack(path):
    """The stack of Starikov & Kostyukov's BTK-E bearing from a starikov_2023.yaml:
    the default stack with the paper's magnets (k_em2 (15), gap delta, R, the
    leakage inductance, bias U/2R, a PWM of 0..U), its 36 kg rotor on 45-degree axes,
    and the three-loop law with the paper's gains on every axis (derivative filter
    dt/2, the README's finding)."""
    from amb_ros import stack
    off = section(path, STARIKOV, 'starikov.offset.')
    lp = section(path, STARIKOV, 'starikov.loop.')
    leak = section(path, STARIKOV, 'starikov.')['leakage_inductance']
    cfg = stack.load_stack(default_config('default.yaml'), check_gains=False)
    for p in cfg.values():
        for b in ('radial_bearing', 'axial_bearing'):
            p.update({b + '.k': off['k_em2'], b + '.gap': off['delta'], b + '.R': off['R'],
                      b + '.L_leak': leak, b + '.bias_current': 0.5 * off['U'] / off['R'],
                      b + '.v_max': off['U'], b + '.v_min': 0.0})
        p.update({'rotor.mass': 2 * off['m'], 'axes_angle_deg': off['angle_deg'],
                  'rotor.unbalance': 0.0})
    for key in ('axial_controller', 'radial_controller'):
        c = cfg[key]
        c['law'] = 'three_loop'
        c['derivative_filter'] = 0.5 * c['dt']
        for g in ('k_pwm', 'U', 'k_os', 'k_pd', 'T_pd', 'k_p', 'k_v', 'T_i'):
            c['three_loop.' + g] = lp[g]
    return cfg


def _is_starikov(path):
    sections = load_params_file(path)
    return any(k.startswith('starikov.') for v in sections.values() for k in v)


def cmd_sensitivity(a):
    """ISO 14839-3 sensitivity of the stack's implemented sampled loop, per axis."""
    import math

    from amb_ros import stack
    from amb_ros.analysis.sensitivity import frequency_grid, margins
    if a.speed is not None and not (math.isfinite(a.speed) and 0 <= a.speed <= 1e5):
        raise ParameterError('--speed', a.speed, '[0, 1e5] rad/s')
    if a.measure:
        return measure_sensitivity(a)
    starikov = isinstance(a.config, str) and _is_starikov(a.config)
    cfg = starikov_stack(a.config) if starikov else stack.load_stack(a.config,
                                                                      check_gains=False)
    p = cfg['plant']
    speed = p['spin.speed'] if a.speed is None else a.speed
    limits = cfg['monitor']['sensitivity_zone_limits']
    axes = ['xa', 'ya', 'xb', 'yb'] if starikov else None   # the paper's bearing is radial
    if a.axis:
        axes = [x.strip() for x in a.axis.split(',')]
        bad = [x for x in axes if x not in ('z', 'xa', 'ya', 'xb', 'yb')]
        if bad:
            raise ParameterError('--axis', a.axis, 'a comma list of z, xa, ya, xb, yb')
    lps = stack.loops_as_run(cfg['axial_controller'], cfg['radial_controller'], speed,
                             cfg['sensors'], substeps=p['substeps'])
    rows, curves = [], {}
    f = frequency_grid(p['dt'])
    for key in ('axial', 'radial'):
        lp = lps[key]
        for m in margins(lp, limits, f):
            if axes and m['axis'] not in axes:
                continue
            rows.append(m)
            if m['stable']:
                i = [n for n in ('z', 'xa', 'ya', 'xb', 'yb')].index(m['axis'])
                curves[m['axis']] = lp.S(f)[:, lp.axes.index(i), lp.axes.index(i)]
    out = {'config': a.config, 'bearing': 'Starikov & Kostyukov BTK-E, three-loop law'
           if starikov else 'the stack of the config', 'speed_rad_s': speed,
           'injection': 'added to the measured position at the controller input (ISO 14839-3)',
           'zone_limits': limits, 'axes': rows,
           'unbalance_control': cfg['radial_controller']['unbalance.mode']
           if speed >= cfg['radial_controller']['unbalance.min_speed'] else 'off'}
    if a.png:
        out['plots'] = _sensitivity_plots(a.png, f, curves, limits)
    return out, _text_sensitivity


def measured_sensitivity(messages, dt, settle=1.0 / 3.0):
    """{f: (S, coherence)} from the ``amb/injection`` messages of a stepped-sine run:
    per frequency window, after ``settle`` of it, a Hann-windowed lock-in over whole
    periods of e - mean(e) against d; the coherence is the share of e's power at f."""
    from amb_ros.bag import step_series
    t, _, E, _ = step_series(messages, 'effort', dt, 1)
    _, _, F, _ = step_series(messages, 'velocity', dt, 1)
    _, _, Dd, _ = step_series(messages, 'position', dt, 1)
    out = {}
    if not len(t):
        return out
    f_all, e_all, d_all = F[:, 0], E[:, 0], Dd[:, 0]
    edges = np.nonzero(np.diff(f_all))[0] + 1
    for seg in np.split(np.arange(len(t)), edges):
        f = float(f_all[seg[0]])
        seg = seg[int(len(seg) * settle):]
        n = int(np.floor(len(seg) * f * dt) / (f * dt))
        if n < 8:
            continue
        seg = seg[-n:]
        # a Hann window keeps other lines (the unbalance response at speed, noise) out
        w = np.hanning(len(seg))
        ph = w * np.exp(-2j * np.pi * f * t[seg])
        e = e_all[seg] - np.mean(e_all[seg])
        Ef, Df = np.sum(e * ph), np.sum(d_all[seg] * ph)
        # the line's power (amplitude^2 / 2, from the Hann-weighted sum) over e's variance
        coh = float(min(1.0, 2 * abs(Ef) ** 2 / np.sum(w) ** 2 /
                        max(np.sum(e * e) / len(seg), 1e-300)))
        out[f] = (complex(Ef / Df), coh)
    return out


def measure_sensitivity(a):
    """The sensitivity measured in a recorded run (``amb-run`` with ``injection.axis``
    set), next to the one computed for the same stack and spin speed."""
    import os

    from amb_ros import stack
    from amb_ros.analysis.sensitivity import frequency_grid, margins
    from amb_ros.bag import read_bag
    run = a.measure
    params = os.path.join(run, 'params.yaml')
    bag = a.bag or os.path.join(run, 'bag')
    if not os.path.isfile(params):
        raise ConfigError('%s: no params.yaml: give the folder of an amb-run run' % run)
    cfg = stack.load_stack(params, check_gains=False)
    which = [(k, cfg[k]['injection.axis']) for k in ('axial_controller', 'radial_controller')
             if cfg[k]['injection.axis']]
    if not which:
        raise ConfigError('%s: no injection in this run (set injection.axis of a controller)'
                          % params)
    try:
        from amb_ros.interfaces import NAMES
        msgs = read_bag(bag, [NAMES['injection']]).get(NAMES['injection'], [])
    except Exception as e:  # noqa: BLE001 - a missing or damaged bag is one line
        raise ConfigError('%s: cannot read the bag: %s' % (bag, e))
    p = cfg['plant']
    meas = measured_sensitivity(msgs, p['dt'])
    if not meas:
        raise ConfigError('%s: no complete injection window recorded' % bag)
    key, axis = which[0]
    speed = p['spin.speed'] if a.speed is None else a.speed
    lps = stack.loops_as_run(cfg['axial_controller'], cfg['radial_controller'], speed,
                             cfg['sensors'], substeps=p['substeps'])
    loop = lps['axial' if key == 'axial_controller' else 'radial']
    i = loop.axes.index(('z', 'xa', 'ya', 'xb', 'yb').index(axis))
    # a line at the running speed is the unbalance response, not the injection's
    f_run = speed / (2 * np.pi)
    # (within five lock-in resolutions of the analysed two thirds of a window)
    res = 5.0 / (cfg[key]['injection.dwell'] * (2.0 / 3.0))
    synchronous = sorted(f for f in meas if f_run > 0 and p['rotor.unbalance'] > 0
                         and abs(f - f_run) < res)
    fs = sorted(f for f in meas if f not in synchronous)
    if not fs:
        raise ConfigError('%s: every injected frequency is at the running speed %.1f Hz'
                          % (bag, f_run))
    comp = loop.S(fs)[:, i, i]
    m = [x for x in margins(loop, cfg['monitor']['sensitivity_zone_limits'],
                            frequency_grid(p['dt'])) if x['axis'] == axis][0]
    mags = np.array([abs(meas[f][0]) for f in fs])
    k = int(np.argmax(mags))
    f_peak, peak = fs[k], mags[k]
    if 0 < k < len(fs) - 1:
        # a parabola in log f through the top three points: on a flat top the stepped
        # maximum alone says little about where the peak is
        x = np.log(fs[k - 1:k + 2])
        c = np.polyfit(x, mags[k - 1:k + 2], 2)
        if c[0] < 0:
            xv = -c[1] / (2 * c[0])
            top = float(np.polyval(c, xv))
            if x[0] <= xv <= x[2] and top <= 1.02 * mags[k]:
                f_peak, peak = float(np.exp(xv)), top
    out = {'run': run, 'axis': axis, 'speed_rad_s': speed,
           'points': [{'f_hz': f, 'measured': abs(meas[f][0]), 'computed': abs(c),
                       'coherence': meas[f][1],
                       'phase_measured_deg': float(np.degrees(np.angle(meas[f][0]))),
                       'phase_computed_deg': float(np.degrees(np.angle(c)))}
                      for f, c in zip(fs, comp)],
           'measured_peak': peak, 'measured_peak_hz': f_peak,
           'excluded_synchronous_hz': synchronous,
           'computed_peak': m['peak'], 'computed_peak_hz': m['f_peak_hz']}
    out['peak_difference_db'] = 20 * np.log10(out['measured_peak'] / out['computed_peak'])
    if a.png:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        os.makedirs(a.png, exist_ok=True)
        f = frequency_grid(p['dt'])
        fig, ax = plt.subplots(figsize=(9, 4.5))
        ax.semilogx(f, 20 * np.log10(np.abs(loop.S(f)[:, i, i])), label='computed')
        ax.semilogx(fs, [20 * np.log10(abs(meas[x][0])) for x in fs], 'o', label='measured')
        ax.set_xlabel('f [Hz]')
        ax.set_ylabel('|S| %s [dB]' % axis)
        ax.grid(alpha=0.3, which='both')
        ax.legend()
        fig.tight_layout()
        out['plots'] = [os.path.join(a.png, 'sensitivity_measured.png')]
        fig.savefig(out['plots'][0], dpi=110)
        plt.close(fig)
    return out, _text_measured


def _text_measured(o):
    lines = ['measured sensitivity of axis %s in %s at %.1f rad/s' % (o['axis'], o['run'],
                                                                     o['speed_rad_s']),
             '      f [Hz]  measured |S|  computed |S|  coherence']
    for q in o['points']:
        lines.append('  %10.1f  %12.3f  %12.3f  %9.3f' % (q['f_hz'], q['measured'],
                                                          q['computed'], q['coherence']))
    lines.append('peak: measured %.3f at %.1f Hz, computed %.3f at %.1f Hz (%+.2f dB)' % (
        o['measured_peak'], o['measured_peak_hz'], o['computed_peak'], o['computed_peak_hz'],
        o['peak_difference_db']))
    return '\n'.join(lines)


def _sensitivity_plots(d, f, curves, limits):
    import os

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from amb_ros.analysis.sensitivity import draw_zone_limits
    os.makedirs(d, exist_ok=True)
    files = []
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for ax, S in curves.items():
        L = 1 / S - 1
        a1.semilogx(f, 20 * np.log10(np.abs(S)), label='|S| ' + ax)
        a2.semilogx(f, 20 * np.log10(np.abs(L)), label='|L| ' + ax)
    draw_zone_limits(a1, f[0], limits)
    a1.set_ylabel('sensitivity [dB]')
    a2.set_ylabel('open loop L [dB]')
    a2.set_xlabel('f [Hz]')
    for a in (a1, a2):
        a.grid(alpha=0.3, which='both')
        a.legend(fontsize=8, ncol=3)
    fig.tight_layout()
    files.append(os.path.join(d, 'sensitivity_bode.png'))
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    th = np.linspace(0, 2 * np.pi, 361)
    for name, S in curves.items():
        L = 1 / S - 1
        ax.plot(L.real, L.imag, lw=0.8, label=name)
    r = 1 / limits[1]
    ax.plot(-1 + r * np.cos(th), r * np.sin(th), 'k--', lw=0.8,
            label='|S| = %g circle (zone B/C)' % limits[1])
    ax.plot([-1], [0], 'r+', ms=12)
    ax.set_xlim(-3, 1)
    ax.set_ylim(-2, 2)
    ax.set_aspect('equal')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title('Nyquist of L at the injection point')
    files.append(os.path.join(d, 'sensitivity_nyquist.png'))
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files


def _text_sensitivity(o):
    lines = ['%s at %.1f rad/s%s; injection %s' % (
        o['bearing'], o['speed_rad_s'], '' if o.get('unbalance_control', 'off') == 'off' else
        ' with %s unbalance control in the loop' % o['unbalance_control'], o['injection']),
             'axis  peak |S|        at        gain margin  gain-reduction  phase margin  zone']
    for m in o['axes']:
        if not m['stable']:
            lines.append('%-4s  UNSTABLE (spectral radius %.4f)' % (m['axis'],
                                                                    m['spectral_radius']))
            continue
        fmt = lambda v, u: ('%.1f %s' % (v, u)) if v is not None else '-'
        lines.append('%-4s  %.2f (%.1f dB)  %7.1f Hz  %11s  %14s  %12s  %s' % (
            m['axis'], m['peak'], m['peak_db'], m['f_peak_hz'],
            fmt(m['gain_margin_db'], 'dB'), fmt(m['gain_reduction_margin_db'], 'dB'),
            fmt(m['phase_margin_deg'], 'deg'), m['zone']))
    lines.append('ISO 14839-3 zones by peak |S|: A < %g <= B < %g <= C < %g <= D' % tuple(
        o['zone_limits']))
    return '\n'.join(lines)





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
    if r['model'] != 'nonlinear':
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
    from amb_ros.analysis.simulate import run_loop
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


def cmd_modes(a):
    """The finite-element rotor (shaft.*, disks.*): its rigid-body properties beside the
    rigid model's, free-free and pinned natural frequencies, the Campbell diagram on
    bearing springs with the critical speeds, and the modal reduction's accuracy."""
    from amb_ros import stack
    from amb_ros.analysis.modes import campbell, critical_speeds, mode_table
    from amb_ros.model.shaft import modal_reduction
    cfg = stack.load_stack(a.config, check_gains=False)
    p = cfg['plant']
    rotor, bn, sn = stack.shaft_rotor(p)
    nb = p['shaft.bending_modes']
    modal_reduction(rotor, nb)                           # refuses a count the model lacks
    k = a.bearing_stiffness if a.bearing_stiffness is not None else \
        abs(stack.axis_pair(p, False).ks)
    if a.speeds:
        try:
            lo, hi, n = a.speeds.split(':')
            speeds = np.linspace(float(lo), float(hi), int(n))
            if not (0 <= float(lo) < float(hi) <= 1e5 and 2 <= int(n) <= 2001):
                raise ValueError
        except ValueError:
            raise ParameterError('--speeds', a.speeds, 'LO:HI:N rad/s, 0 <= LO < HI <= 1e5, '
                                 'N in 2..2001') from None
    else:
        speeds = np.linspace(0.0, max(2.0 * p['spin.speed'], 1000.0), 81)
    full = campbell(rotor, bn, k, speeds, 4)
    # the reduced model against the full one on the modes it keeps (2 rigid + nb)
    red = campbell(rotor, bn, k, speeds, 2 + nb, reduced=nb)
    ref = campbell(rotor, bn, k, speeds, 2 + nb)
    m, zc, Jt, Jp = rotor.rigid_properties()
    z = rotor.nodes_z
    err = float(np.nanmax(np.abs(red['forward'] - ref['forward']) / ref['forward']))
    out = {'rigid': {'fe': {'mass': m, 'Jt': Jt, 'Jp': Jp, 's_a': z[bn[0]] - zc,
                            's_b': z[bn[1]] - zc},
                     'config': {'mass': p['rotor.mass'], 'Jt': p['rotor.Jt'],
                                'Jp': p['rotor.Jp'], 's_a': p['rotor.s_a'],
                                's_b': p['rotor.s_b']}},
           'bending': mode_table(rotor, bn),
           'bearing_stiffness_N_m': k, 'speeds_rad_s': speeds.tolist(),
           'forward_hz': full['forward'].tolist(), 'backward_hz': full['backward'].tolist(),
           'critical_speeds_rad_s': critical_speeds(full),
           'reduced_modes_kept': 2 + nb, 'reduced_max_rel_error': float(err),
           'spin_speed_rad_s': p['spin.speed']}
    from amb_ros.analysis.modes import unbalance_response
    e = p['rotor.unbalance'] if p['rotor.unbalance'] > 0 else 1e-6
    # the bearings' damping: 0.3 of critical for the rotor's translation on the springs
    cb = 2 * 0.3 * math.sqrt(k * m / len(bn))
    ur = unbalance_response(rotor, bn, k, speeds, e, list(sn), p['shaft.modal_damping'], cb)
    out['unbalance_response'] = {'eccentricity_m': e, 'bearing_damping_N_s_m': cb,
                                 'probe_orbit_m': ur.tolist(),
                                 'peak_m': float(np.max(ur)),
                                 'at_speed_rad_s': float(speeds[int(np.argmax(ur) //
                                                                    ur.shape[1])])}
    # the closed loops with the configured controllers (the flexible model when
    # rotor.model is flexible): their least damped poles
    out['closed_loop_poles'] = {}
    for name, axial in (('axial', True), ('radial', False)):
        sec = cfg['axial_controller' if axial else 'radial_controller']
        if sec['law'] == 'voronkov':
            continue
        loop = stack.sensitivity_loops(sec if axial else None, None if axial else sec,
                                       only=name)[name]
        zp = loop.poles[loop.poles.imag >= 0]
        sp = np.log(zp.astype(complex)) / p['dt']
        rows = sorted(({'f_hz': abs(x.imag) / (2 * math.pi), 'damping': -x.real / abs(x),
                        '|z|': abs(zz)} for x, zz in zip(sp, zp) if abs(x) > 1.0),
                      key=lambda r: r['damping'])[:4]
        out['closed_loop_poles'][name] = rows
    if a.png:
        out['png'] = _modes_png(a.png, rotor, bn, sn, full, out)

    def text(o):
        r, c = o['rigid']['fe'], o['rigid']['config']
        lines = ['finite-element rotor: %d elements, %.3f m; bearings at nodes %s, probes at '
                 '%s' % (len(rotor.elements), z[-1], bn, sn),
                 '  rigid-body properties   FE: m %.3f kg, Jt %.4f, Jp %.4f kg m^2, bearings '
                 'at %+.3f / %+.3f m' % (r['mass'], r['Jt'], r['Jp'], r['s_a'], r['s_b']),
                 '                      config: m %.3f kg, Jt %.4f, Jp %.4f kg m^2, bearings '
                 'at %+.3f / %+.3f m' % (c['mass'], c['Jt'], c['Jp'], c['s_a'], c['s_b']),
                 '  free-free bending       ' + ', '.join('%.1f' % f for f in
                                                          o['bending']['free_free_hz']) + ' Hz',
                 '  pinned at the bearings  ' + ', '.join(
                     '%.1f' % f for f in o['bending']['pinned_at_bearings_hz']) + ' Hz',
                 '  on bearing springs %.3g N/m, forward whirl at 0 and %.0f rad/s: %s / %s Hz'
                 % (o['bearing_stiffness_N_m'], o['speeds_rad_s'][-1],
                    ', '.join('%.1f' % f for f in o['forward_hz'][0]),
                    ', '.join('%.1f' % f for f in o['forward_hz'][-1])),
                 '  critical speeds (forward whirl = 1x): %s' % (
                     ', '.join('%.0f rad/s (%.1f Hz)' % (w, w / (2 * math.pi))
                               for w in o['critical_speeds_rad_s']) or 'none in the range'),
                 '  modal reduction: %d modes per plane (2 rigid + shaft.bending_modes), their '
                 'forward frequencies within %.2g %% of the full model over the speeds' % (
                     o['reduced_modes_kept'], 100 * o['reduced_max_rel_error'])]
        u = o['unbalance_response']
        lines.append('  unbalance response (uniform eccentricity %.3g m, on the springs with '
                     'dampers %.3g N s/m, 0.3 of critical): largest probe orbit %.3g um at %.0f '
                     'rad/s' % (u['eccentricity_m'], u['bearing_damping_N_s_m'],
                                1e6 * u['peak_m'], u['at_speed_rad_s']))
        for name, rows in o['closed_loop_poles'].items():
            lines.append('  closed loop (%s, %s model), least damped poles: %s' % (
                name, p['rotor.model'], '; '.join(
                    '%.1f Hz zeta %.4f%s' % (r['f_hz'], r['damping'], ' UNSTABLE'
                                             if r['|z|'] >= 1 else '') for r in rows)))
        if 'png' in o:
            lines.append('  figures: ' + ', '.join(o['png']))
        return '\n'.join(lines)
    return out, text


def _modes_png(d, rotor, bn, sn, camp, out):
    import os

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from amb_ros.analysis.modes import draw_campbell
    from amb_ros.model.shaft import modal_reduction
    os.makedirs(d, exist_ok=True)
    files = []

    def save(fig, ax, name):
        ax.legend(fontsize=8)
        f = os.path.join(d, name)
        fig.tight_layout()
        fig.savefig(f, dpi=100)
        plt.close(fig)
        files.append(f)
    sp = camp['speeds']
    fig, ax = plt.subplots(figsize=(8, 5.5))
    draw_campbell(ax, camp, out['critical_speeds_rad_s'], out['spin_speed_rad_s'])
    ax.set_title('Campbell diagram on bearing springs %.3g N/m' % out['bearing_stiffness_N_m'])
    save(fig, ax, 'campbell.png')
    fig, ax = plt.subplots(figsize=(8, 4))
    ur = np.array(out['unbalance_response']['probe_orbit_m'])
    for j, lab in enumerate(('probe A', 'probe B')):
        ax.semilogy(sp, 1e6 * ur[:, j], label=lab)
    ax.set_xlabel('spin speed [rad/s]')
    ax.set_ylabel('synchronous orbit [um]')
    ax.set_title('unbalance response, eccentricity %.3g m on every section' %
                 out['unbalance_response']['eccentricity_m'])
    ax.grid(alpha=0.3, which='both')
    save(fig, ax, 'unbalance_response.png')
    # the first three free-free bending modes, as the modal reduction has them
    mm = modal_reduction(rotor, min(3, 2 * rotor.n_nodes - 2))
    z = rotor.nodes_z
    fig, ax = plt.subplots(figsize=(8, 4))
    for j in range(2, len(mm.omega)):
        u = mm.Phi[0::2, j]
        ax.plot(z, u / np.max(np.abs(u)), '-o', ms=3,
                label='%.1f Hz' % (mm.omega[j] / (2 * math.pi)))
    for n, lab in zip(bn, ('bearing A', 'bearing B')):
        ax.axvline(z[n], color='k', lw=0.8)
        ax.text(z[n], 1.05, lab, ha='center', fontsize=8)
    for n in sn:
        ax.axvline(z[n], color='g', lw=0.6, ls='--')
    ax.set_xlabel('z along the shaft [m]')
    ax.set_ylabel('mode shape (free-free)')
    ax.grid(alpha=0.3)
    save(fig, ax, 'mode_shapes.png')
    return files


COMMANDS = {'roa': cmd_roa, 'transient': cmd_transient, 'offset': cmd_offset,
            'roots': cmd_roots, 'loop': cmd_loop, 'sensitivity': cmd_sensitivity,
            'design': cmd_design, 'modes': cmd_modes}


def build_parser():
    ap = argparse.ArgumentParser(prog='amb-analyze', description=__doc__.split('\n')[0],
                                 epilog=__doc__.split('\n', 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest='command', required=True)
    for name, helptext, default in (
            ('roa', 'region of attraction of the Voronkov law (Fig. 3)', 'voronkov_1991.yaml'),
            ('transient', 'the section-5 transients (Fig. 4)', 'voronkov_1991.yaml'),
            ('offset', 'rational magnetic-centre offset (Starikov 2023)', 'starikov_2023.yaml'),
            ('roots', 'characteristic polynomial (17) and its roots', 'starikov_2023.yaml'),
            ('loop', "the stack's controllers: roots, sampled stability, pole placement",
             'default.yaml'),
            ('sensitivity', 'ISO 14839-3 sensitivity of the implemented sampled loop per '
             'axis: peak |S|, margins, zone', 'default.yaml'),
            ('design', 'design lti controllers from the model (python-control LQG or pole '
             'placement), write a runnable stack YAML, compare with the config', 'default.yaml'),
            ('modes', 'the finite-element rotor (shaft.*, disks.*): natural frequencies, mode '
             'shapes, Campbell diagram and critical speeds', 'default.yaml')):
        sp = sub.add_parser(name, help=helptext, description=helptext)
        sp.add_argument('--config', action='append', metavar='FILE',
                        help='ROS params-file YAML (default: %s); repeated, later files '
                        'override earlier ones' % default_config(default))
        sp.set_defaults(default_config=default_config(default))
        sp.add_argument('--json', action='store_true', help='print one JSON object')
        if name in ('roa', 'transient'):
            sp.add_argument('--png', help='write the figure to this PNG file')
        if name == 'roa':
            sp.add_argument('--optimize', action='store_true',
                            help='search the admissible gains (3.2) for the largest region')
        if name == 'sensitivity':
            sp.add_argument('--speed', type=float, metavar='RAD_S',
                            help='spin speed of the linearisation [rad/s] (default: spin.speed '
                            'of the config)')
            sp.add_argument('--axis', help='only these axes, e.g. xa,yb (default: all)')
            sp.add_argument('--png', metavar='DIR', help='write Bode and Nyquist plots here')
            sp.add_argument('--measure', metavar='RUN', help='estimate S from a recorded run '
                            'folder (amb-run with injection.axis set) and compare')
            sp.add_argument('--bag', help='the bag of --measure (default: RUN/bag)')
        if name == 'design':
            sp.add_argument('--method', choices=('lqg', 'place'), default='lqg',
                            help='discrete LQG with integral action, or pole placement '
                            '(default: %(default)s)')
            sp.add_argument('--out', metavar='YAML', help='write the designed stack here')
            sp.add_argument('--force', action='store_true', help='overwrite --out')
            for k, d, h in (('pos_scale', 1e-6, 'LQG: position error weighed as 1 at this [m]'),
                            ('volt_scale', 0.3, 'LQG: voltage weighed as 1 at this [V]'),
                            ('int_time', 0.01, 'LQG: integral weight time [s]'),
                            ('sensor_noise', 1e-9, 'LQG: Kalman filter position noise [m]'),
                            ('process_noise', 1.0, 'LQG: Kalman filter voltage noise [V]')):
                sp.add_argument('--' + k.replace('_', '-'), dest=k, type=float, default=d,
                                help=h + ' (default: %(default)g)')
            sp.add_argument('--poles', help='place: state-feedback poles [1/s], the integral '
                            'included (n + 1 for an n-state model), with =: '
                            '--poles=-300+300j,-300-300j,-600,-80')
            sp.add_argument('--observer', help='place: observer poles [1/s] (n)')
        if name == 'modes':
            sp.add_argument('--speeds', metavar='LO:HI:N', help='spin speeds of the Campbell '
                            'diagram [rad/s] (default: 0 to 2 spin.speed, 81)')
            sp.add_argument('--bearing-stiffness', dest='bearing_stiffness', type=float,
                            metavar='N_M', help='isotropic bearing springs [N/m] (default: '
                            '|k_s| of the radial bearing, the negative stiffness a controller '
                            'typically turns into a positive one of the same size)')
            sp.add_argument('--png', metavar='DIR', help='write campbell.png and '
                            'mode_shapes.png here')
        if name == 'loop':
            sp.add_argument('--place', metavar='POLES',
                            help='four closed-loop poles [1/s], e.g. --place=-350+606j,-350-606j,'
                            '-700,-87.5 (with =): print the cascade gains that place them')
    return ap


def default_config(name):
    import os
    here = os.path.dirname(os.path.abspath(__file__))
    for cand in (os.path.join(here, '..', 'config', name),
                 os.path.join(here, '..', '..', '..', '..', 'share', 'amb_ros', 'config', name)):
        if os.path.exists(cand):
            return os.path.normpath(cand)
    return os.path.join('config', name)


def main(argv=None):
    a = build_parser().parse_args(argv)
    paths = a.config or [a.default_config]
    if len(paths) > 1 and a.command in ('roa', 'transient', 'offset', 'roots'):
        print('amb-analyze: %s reads one --config (the paper\'s section of it)' % a.command,
              file=sys.stderr)
        return 2
    a.config = paths[0] if len(paths) == 1 else paths
    try:
        out, text = COMMANDS[a.command](a)
    except (ConfigError, ParameterError) as e:
        where = a.config if isinstance(a.config, str) else ' + '.join(a.config)
        print('amb-analyze: %s' % config_error_from(e, where), file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(to_jsonable(out)))
    else:
        print(text(to_jsonable(out)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
