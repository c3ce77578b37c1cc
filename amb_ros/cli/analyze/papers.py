"""amb-analyze roa, transient (Voronkov 1991), offset, roots (Starikov & Kostyukov
2023): the papers' analyses for any bearing described in YAML."""

import numpy as np

from amb_ros.cli.analyze.inputs import VORONKOV, STARIKOV, section


def cmd_roa(a):
    from amb_ros.analysis import voronkov as v
    from amb_ros.analysis import voronkov_nonlinear as vn
    p = section(a.config, VORONKOV, 'voronkov.')
    lam = v.radial_eigenvalues(p['kappa'], p['h'], p['T'])
    l1, l2 = lam[0].real, lam[1].real
    u = p['u_max']
    beta = v.proportional_beta(p['beta0'], p['beta0'], l1, l2)
    r = vn.region_of_attraction(l1, l2, beta, u, u, n=p['grid'])
    eq = v.equilibria(l1, l2, beta, u, u)
    out = {'lambda1': l1, 'lambda2': l2, 'beta': beta, 'area': r.area,
           'rhombus_area': r.rhombus_area, 'extent_y1': r.extent_y1,
           'extent_y2': r.extent_y2, 'node_y1': 2 * u / l1, 'node_y2': 2 * u / l2,
           'bound_area': vn.unstable_region_bound(l1, l2, u),
           'equilibria': [{'number': e.number, 'y': e.y, 'u': e.u, 'kind': e.kind}
                          for e in eq]}
    rb = None
    if a.optimize:
        best, area = vn.optimize_gains(l1, l2, u, n=min(p['grid'], 81))
        rb = vn.region_of_attraction(l1, l2, best, u, u, n=p['grid'])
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
    from amb_ros.analysis import voronkov_nonlinear as vn
    p = section(a.config, VORONKOV, 'voronkov.')
    s = vn.section5_transients(p['kappa'], p['h'], p['T'], p['beta0'], p['u_max'],
                              dt=p['dt'])
    out = {'lambda1': s['lambda1'], 'lambda2': s['lambda2'],
           'duration_ratio': s['duration_ratio'], 'sqrt_kappa': float(np.sqrt(p['kappa']))}
    for c in ('translation', 'tilt'):
        out[c] = {k: s[c][k] for k in ('saturated_time', 'overshoot', 'phase_error',
                                       'final_norm')}
        out[c]['x0'] = s[c]['x0']
    out['diverging_outside'] = vn.diverging_outside(p['kappa'], p['h'], p['T'], p['beta0'],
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
                          angle_deg=o['angle_deg']).to_dict()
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
    from amb_ros.analysis import starikov_loop as sl
    p = section(a.config, STARIKOV, 'starikov.')
    loop = sl.ThreeLoopParams(**{k[len('loop.'):]: v for k, v in p.items()
                                if k.startswith('loop.')})
    o = {k[len('offset.'):]: v for k, v in p.items() if k.startswith('offset.')}
    rep = sl.roots_report(loop, sweep={'k_em2': o['k_em2'], 'delta': o['delta'],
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
