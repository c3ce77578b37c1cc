"""amb-analyze modes: the finite-element rotor's natural frequencies, mode shapes,
Campbell diagram and critical speeds."""
import math

import numpy as np

from amb_ros.errors import ParameterError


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
    # the full model's whirl frequencies, solved once per speed; the first 4 modes are
    # the diagram's, the first 2 + nb the reduced model's reference
    n_ref = max(4, 2 + nb)
    whole = campbell(rotor, bn, k, speeds, n_ref)
    full = {'speeds': whole['speeds'], 'forward': whole['forward'][:, :4],
            'backward': whole['backward'][:, :4]}
    ref = {'speeds': whole['speeds'], 'forward': whole['forward'][:, :2 + nb],
           'backward': whole['backward'][:, :2 + nb]}
    # the reduced model against the full one on the modes it keeps (2 rigid + nb)
    red = campbell(rotor, bn, k, speeds, 2 + nb, reduced=nb)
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
        if stack.kind_of(sec).saturating_law:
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
