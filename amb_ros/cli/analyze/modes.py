"""amb-analyze modes: the finite-element rotor's natural frequencies, mode shapes,
Campbell diagram and critical speeds."""
import math

import numpy as np

from amb_ros.cli.analyze.inputs import speed_grid
from amb_ros.errors import ParameterError


def _unbalances(a, p, n_nodes):
    """The point unbalances of --unbalance (NODE:AMOUNT[:PHASE_DEG], repeatable) or of
    shaft.unbalance_*; [] for the uniform eccentricity."""
    from amb_ros.analysis.forced_response import Unbalance
    out = []
    if a.unbalance:
        for text in a.unbalance:
            try:
                parts = text.split(':')
                if not 2 <= len(parts) <= 3:
                    raise ValueError
                node, amount = int(parts[0]), float(parts[1])
                phase = float(parts[2]) if len(parts) == 3 else 0.0
                if not (0 <= node < n_nodes and 0 <= amount <= 10 and abs(phase) <= 360):
                    raise ValueError
            except ValueError:
                raise ParameterError('--unbalance', text, 'NODE:AMOUNT[:PHASE], NODE 0..%d, '
                                     'AMOUNT m e in [0, 10] kg m, PHASE in [-360, 360] deg'
                                     % (n_nodes - 1)) from None
            out.append(Unbalance(node, amount, math.radians(phase)))
        return out
    nodes, am, ph = (p['shaft.unbalance_' + k] for k in ('nodes', 'amounts', 'phases'))
    if len(am) != len(nodes) or len(ph) not in (0, len(nodes)):
        raise ParameterError('shaft.unbalance_amounts', am, 'one amount (and phase, or none) '
                             'per node of shaft.unbalance_nodes (%d)' % len(nodes))
    for j, n in enumerate(nodes):
        if not 0 <= n < n_nodes:
            raise ParameterError('shaft.unbalance_nodes', nodes, 'nodes 0 to %d' % (n_nodes - 1))
        out.append(Unbalance(int(n), am[j], math.radians(ph[j]) if ph else 0.0))
    return out


def bearings_of(a, p, bn):
    """The two bearings (analysis.rotordynamics.Bearing) of bearings.* and the flags."""
    from amb_ros import stack
    from amb_ros.analysis.rotordynamics import Bearing
    ks = abs(stack.axis_pair(p, False).ks)
    vals = {}
    for key in ('kxx', 'kyy', 'kxy', 'kyx', 'cxx', 'cyy', 'cxy', 'cyx'):
        v = p['bearings.' + key]            # none or two: the schema's check
        vals[key] = list(v) if v else [ks if key in ('kxx', 'kyy') else 0.0] * 2
    for flag, keys in (('bearing_stiffness', ('kxx', 'kyy')), ('bearing_damping', ('cxx', 'cyy'))):
        x = getattr(a, flag, None)
        if x is not None:
            if not (math.isfinite(x) and 0 <= x <= 1e12):
                raise ParameterError('--' + flag.replace('_', '-'), x, '[0, 1e12]')
            for k in keys:
                vals[k] = [x, x]
    return [Bearing(n, **{k: vals[k][i] for k in vals}) for i, n in enumerate(bn)]


def cmd_modes(a):
    """The finite-element rotor (shaft.*, disks.*) on its bearings (bearings.*): its
    rigid-body properties beside the rigid model's, free-free and pinned natural
    frequencies, the damped modes tracked over speed (wd, wn, damping ratio, log
    decrement, whirl, family), the forward and backward critical speeds, the response
    to point unbalances, the AMB's equivalent stiffness and damping, and the modal
    reduction's accuracy."""
    from amb_ros import stack
    from amb_ros.analysis import rotordynamics as rd
    from amb_ros.analysis import forced_response as fr
    from amb_ros.analysis.modes import campbell, mode_table
    from amb_ros.model.shaft import modal_reduction
    cfg = stack.load_stack(a.config, check_gains=False)
    p = cfg['plant']
    if getattr(a, 'theory', None):
        p = dict(p, **{'shaft.theory': a.theory})
    rotor, bn, sn = stack.shaft_rotor(p)
    nb = p['shaft.bending_modes']
    modal_reduction(rotor, nb)                           # refuses a count the model lacks
    n_modes = a.modes if getattr(a, 'modes', None) is not None else 8
    if not 1 <= n_modes <= 2 * rotor.n_nodes:
        raise ParameterError('--modes', n_modes, '1 to %d for this shaft' % (2 * rotor.n_nodes))
    if a.speeds and getattr(a, 'speeds_rpm', None):
        raise ParameterError('--speeds-rpm', a.speeds_rpm, 'either --speeds or --speeds-rpm')
    if a.speeds:
        speeds = speed_grid(a.speeds, '--speeds', 1e5)
    elif getattr(a, 'speeds_rpm', None):
        speeds = speed_grid(a.speeds_rpm, '--speeds-rpm', 1e6, rd.RPM)
    else:
        speeds = np.linspace(0.0, max(2.0 * p['spin.speed'], 1000.0), 81)
    ub_speeds = speed_grid(a.unbalance_speeds_rpm, '--unbalance-speeds-rpm', 1e6, rd.RPM) \
        if getattr(a, 'unbalance_speeds_rpm', None) else speeds
    bearings = bearings_of(a, p, bn)
    damping = p['shaft.modal_damping']
    M, K, C, G = rd.assemble(rotor, bearings, damping)
    tr = rd.track(rotor, M, K, C, G, speeds, n_modes)
    crit = rd.critical_speeds(rotor, M, K, C, G, tr)
    at = p['spin.speed']
    md = rd.modes(M, K, C, G, max(at, rd.EPS_SPEED), n_modes)
    m, zc, Jt, Jp = rotor.rigid_properties()
    z = rotor.nodes_z
    kb = float(np.mean([b.kxx for b in bearings] + [b.kyy for b in bearings]))
    # the reduced model against the full one on the modes it keeps (undamped, isotropic)
    whole = campbell(rotor, bn, kb, speeds, 2 + nb)
    red = campbell(rotor, bn, kb, speeds, 2 + nb, reduced=nb)
    err = float(np.nanmax(np.abs(red.forward - whole.forward) / whole.forward))
    fw = [j for j, w in enumerate(tr.whirl) if w == 'forward']
    bw = [j for j, w in enumerate(tr.whirl) if w != 'forward']
    out = {'rigid': {'fe': {'mass': m, 'Jt': Jt, 'Jp': Jp, 's_a': z[bn[0]] - zc,
                            's_b': z[bn[1]] - zc},
                     'config': {'mass': p['rotor.mass'], 'Jt': p['rotor.Jt'],
                                'Jp': p['rotor.Jp'], 's_a': p['rotor.s_a'],
                                's_b': p['rotor.s_b']}},
           'theory': p['shaft.theory'],
           'bending': mode_table(rotor, bn),
           'bearings': [vars(b) for b in bearings], 'bearing_stiffness_N_m': kb,
           'speeds_rad_s': speeds.tolist(), 'speeds_rpm': (speeds * rd.RPM).tolist(),
           'modes': [{'label': tr.label[j], 'whirl': tr.whirl[j],
                      'family': tr.family[j],
                      'wd_hz': (tr.wd[:, j] / (2 * math.pi)).tolist(),
                      'zeta': tr.zeta[:, j].tolist(), 'log_dec': tr.log_dec[:, j].tolist()}
                     for j in range(len(tr.label))],
           'forward_hz': (tr.wd[:, fw] / (2 * math.pi)).tolist(),
           'backward_hz': (tr.wd[:, bw] / (2 * math.pi)).tolist(),
           'critical_speeds': crit,
           'critical_speeds_rad_s': [c['speed_rad_s'] for c in crit if c['whirl'] == 'forward'],
           'at_spin_speed': {'speed_rad_s': at, 'speed_rpm': at * rd.RPM, 'modes': [
               {'wd_hz': float(md.wd[j] / (2 * math.pi)), 'wn_hz': float(md.wn[j] / (2 * math.pi)),
                'wd_over_wn': float(md.wd[j] / md.wn[j]), 'zeta': float(md.zeta[j]),
                'log_dec': float(md.log_dec[j]), 'whirl': md.whirl[j]}
               for j in range(len(md.wd))]},
           'reduced_modes_kept': 2 + nb, 'reduced_max_rel_error': float(err),
           'spin_speed_rad_s': at, 'n_nodes': rotor.n_nodes}
    # the response to the unbalances (point ones, or a uniform eccentricity), on the
    # bearings or (--bearings amb) on the AMBs as the radial law makes them at each speed
    ubs = _unbalances(a, p, rotor.n_nodes)
    e = p['rotor.unbalance'] if p['rotor.unbalance'] > 0 else 1e-6
    r = cfg['radial_controller']
    # the radial law's discrete form: the AMB as a bearing (below, and --bearings amb)
    lf = stack.build_law(r, False).linear_form() if stack.kind_of(r).linear_loop else None
    on = bearings
    if getattr(a, 'bearings', 'config') == 'amb':
        if lf is None:
            raise ParameterError('--bearings', 'amb', 'config with a radial law that has a '
                                 'linear form (not %s)' % r['law'])
        on = fr.amb_bearings(lf, stack.axis_pair(r, False), r['dt'], bn)
    nodes = sorted(set(bn) | {d.node for d in rotor.disks} | set(sn))
    if getattr(a, 'response_nodes', None):
        try:
            nodes = sorted({int(x) for x in a.response_nodes.split(',')})
            if not all(0 <= x < rotor.n_nodes for x in nodes) or len(nodes) > 40:
                raise ValueError
        except ValueError:
            raise ParameterError('--response-nodes', a.response_nodes, 'a comma list of up '
                                 'to 40 nodes, 0 to %d' % (rotor.n_nodes - 1)) from None
    ur = fr.unbalance_response(rotor, on, ub_speeds, ubs, damping,
                               eccentricity=None if ubs else e)
    peak = np.max(ur.major[:, sn], axis=1)
    out['unbalance_response'] = {
        'unbalances': [{'node': u.node, 'amount_kg_m': u.amount,
                        'phase_deg': math.degrees(u.phase)} for u in ubs],
        'eccentricity_m': None if ubs else e, 'speeds_rad_s': ub_speeds.tolist(),
        'on': 'the AMBs (the radial law\'s equivalent stiffness and damping at each speed)'
        if on is not bearings else 'the bearings',
        'speeds_rpm': (ub_speeds * rd.RPM).tolist(),
        'nodes': {str(n): {'x_amplitude_m': np.abs(ur.x[:, n]).tolist(),
                           'x_phase_deg': np.degrees(np.angle(ur.x[:, n])).tolist(),
                           'y_amplitude_m': np.abs(ur.y[:, n]).tolist(),
                           'y_phase_deg': np.degrees(np.angle(ur.y[:, n])).tolist(),
                           'major_m': ur.major[:, n].tolist(),
                           'minor_m': ur.minor[:, n].tolist()} for n in nodes},
        'bearing_forces_N': {str(n): np.abs(f).tolist() for n, f in
                             ur.bearing_forces.items()},
        'probe_orbit_m': ur.major[:, sn].tolist(),
        'peak_m': float(np.max(peak)), 'at_speed_rad_s': float(ub_speeds[int(np.argmax(peak))])}
    # the AMB's own equivalent stiffness and damping (the radial law, at the centre)
    if lf is not None:
        fq = np.array([10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0])
        ke, ce = fr.amb_equivalent(lf, stack.axis_pair(r, False), r['dt'], fq)
        out['amb_equivalent'] = {'f_hz': fq.tolist(), 'k_N_m': ke.tolist(),
                                 'c_N_s_m': ce.tolist()}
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
        out['png'] = _modes_png(a.png, rotor, bn, sn, tr, crit, out, M, K, C, G, ur, nodes)

    def text(o):
        rr, c = o['rigid']['fe'], o['rigid']['config']
        b0 = o['bearings'][0]
        lines = ['finite-element rotor: %d elements, %.3f m, %s beams; bearings at nodes %s, '
                 'probes at %s' % (len(rotor.elements), z[-1], o['theory'].replace('_', '-'),
                                   bn, sn),
                 '  rigid-body properties   FE: m %.3f kg, Jt %.4f, Jp %.4f kg m^2, bearings '
                 'at %+.3f / %+.3f m' % (rr['mass'], rr['Jt'], rr['Jp'], rr['s_a'], rr['s_b']),
                 '                      config: m %.3f kg, Jt %.4f, Jp %.4f kg m^2, bearings '
                 'at %+.3f / %+.3f m' % (c['mass'], c['Jt'], c['Jp'], c['s_a'], c['s_b']),
                 '  free-free bending       ' + ', '.join('%.1f' % f for f in
                                                          o['bending']['free_free_hz']) + ' Hz',
                 '  pinned at the bearings  ' + ', '.join(
                     '%.1f' % f for f in o['bending']['pinned_at_bearings_hz']) + ' Hz',
                 '  bearings: kxx %.4g, kyy %.4g N/m, cxx %.4g, cyy %.4g N s/m (A)%s' % (
                     b0['kxx'], b0['kyy'], b0['cxx'], b0['cyy'],
                     '' if o['bearings'][1] == dict(b0, node=o['bearings'][1]['node'])
                     else '; B differs'),
                 '  damped modes at %.1f rad/s (%.0f rpm):' % (
                     o['at_spin_speed']['speed_rad_s'], o['at_spin_speed']['speed_rpm']),
                 '      wd [Hz]     wn [Hz]   wd/wn    zeta      log dec   whirl']
        for q in o['at_spin_speed']['modes']:
            lines.append('  %11.2f %11.2f  %6.4f  %8.5f  %9.5f   %s' % (
                q['wd_hz'], q['wn_hz'], q['wd_over_wn'], q['zeta'], q['log_dec'], q['whirl']))
        lines.append('  tracked over %.0f..%.0f rpm: %s' % (
            o['speeds_rpm'][0], o['speeds_rpm'][-1], ', '.join(
                '%s %.1f -> %.1f Hz' % (q['label'], q['wd_hz'][0], q['wd_hz'][-1])
                for q in o['modes'])))
        lines.append('  critical speeds (wd = speed): %s' % ('; '.join(
            '%s %.1f rad/s = %.0f rpm' % (q['label'], q['speed_rad_s'], q['speed_rpm'])
            for q in o['critical_speeds']) or 'none in the range'))
        lines.append('  modal reduction: %d modes per plane (2 rigid + shaft.bending_modes), '
                     'their forward frequencies within %.2g %% of the full model over the '
                     'speeds' % (o['reduced_modes_kept'], 100 * o['reduced_max_rel_error']))
        u = o['unbalance_response']
        what = (', '.join('%g kg m at node %d (%g deg)' % (q['amount_kg_m'], q['node'],
                                                         q['phase_deg'])
                          for q in u['unbalances']) if u['unbalances'] else
                'a uniform eccentricity %.3g m' % u['eccentricity_m'])
        lines.append('  unbalance response to %s on %s: largest probe orbit %.3g um at %.0f '
                     'rad/s (%.0f rpm); bearing forces up to %s N' % (
                         what, u['on'], 1e6 * u['peak_m'], u['at_speed_rad_s'],
                         u['at_speed_rad_s'] * rd.RPM, ', '.join(
                             '%.3g (node %s)' % (max(max(f) for f in v), n)
                             for n, v in u['bearing_forces_N'].items())))
        if 'amb_equivalent' in o:
            q = o['amb_equivalent']
            lines.append('  the AMB as a bearing (radial law at the centre): ' + ', '.join(
                '%g Hz k %.3g N/m c %.3g N s/m' % x for x in zip(q['f_hz'], q['k_N_m'],
                                                              q['c_N_s_m'])))
        for name, rows in o['closed_loop_poles'].items():
            lines.append('  closed loop (%s, %s model), least damped poles: %s' % (
                name, p['rotor.model'], '; '.join(
                    '%.1f Hz zeta %.4f%s' % (r['f_hz'], r['damping'], ' UNSTABLE'
                                             if r['|z|'] >= 1 else '') for r in rows)))
        if 'png' in o:
            lines.append('  figures: ' + ', '.join(o['png']))
        return '\n'.join(lines)
    return out, text


def _modes_png(d, rotor, bn, sn, tr, crit, out, M, K, C, G, ur, nodes):
    import os

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from amb_ros.analysis import rotordynamics as rd
    os.makedirs(d, exist_ok=True)
    files = []

    def save(fig, name):
        f = os.path.join(d, name)
        fig.tight_layout()
        fig.savefig(f, dpi=100)
        plt.close(fig)
        files.append(f)
    rpm = tr.speeds * rd.RPM
    fig, ax = plt.subplots(figsize=(8.5, 5.5))
    for j, lab in enumerate(tr.label):
        ax.plot(rpm, tr.wd[:, j] / (2 * math.pi), '-' if tr.whirl[j] == 'forward'
                else '--', lw=1.2, label=lab)
    ax.plot(rpm, tr.speeds / (2 * math.pi), 'k:', label='1x')
    for c in crit:
        ax.plot([c['speed_rpm']], [c['speed_rad_s'] / (2 * math.pi)], 'ko', ms=4)
    if out['spin_speed_rad_s'] > 0:
        ax.axvline(out['spin_speed_rad_s'] * rd.RPM, color='g', lw=0.8, label='spin.speed')
    ax.set_xlabel('spin speed [rpm]')
    ax.set_ylabel('damped whirl frequency [Hz]')
    ax.set_title('Campbell diagram, modes tracked by shape (solid forward, dashed backward)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    save(fig, 'campbell.png')
    # the mode shapes at the spin speed on the bearings
    sp = max(out['spin_speed_rad_s'], rd.EPS_SPEED)
    md = rd.modes(M, K, C, G, sp, min(6, len(tr.label)))
    z = rotor.nodes_z
    fig, ax = plt.subplots(figsize=(8.5, 4))
    nn = len(z)
    for j in range(len(md.wd)):
        s = md.shapes[j]
        part = s[:nn] if np.sum(np.abs(s[:nn])) >= np.sum(np.abs(s[nn:])) else s[nn:]
        k = int(np.argmax(np.abs(part)))
        u = np.real(part * np.exp(-1j * np.angle(part[k])))
        ax.plot(z, u / np.max(np.abs(u)), '-o', ms=3, label='%.1f Hz %s, log dec %.3f' % (
            md.wd[j] / (2 * math.pi), md.whirl[j], md.log_dec[j]))
    for n, lab in zip(bn, ('bearing A', 'bearing B')):
        ax.axvline(z[n], color='k', lw=0.8)
        ax.text(z[n], 1.05, lab, ha='center', fontsize=8)
    for n in sn:
        ax.axvline(z[n], color='g', lw=0.6, ls='--')
    ax.set_xlabel('z along the shaft [m]')
    ax.set_ylabel('mode shape')
    ax.set_title('damped modes on the bearings at %.0f rpm' % (sp * rd.RPM))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    save(fig, 'mode_shapes.png')
    # the unbalance response: a Bode plot per node (bearings, disks, probes)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8.5, 6), sharex=True)
    urpm = ur.speeds * rd.RPM
    for n in nodes:
        a1.semilogy(urpm, 1e6 * np.abs(ur.x[:, n]), label='node %d' % n)
        a2.plot(urpm, np.degrees(np.angle(ur.x[:, n])), label='node %d' % n)
    a1.set_ylabel('|x| [um]')
    a2.set_ylabel('phase of x [deg]')
    a2.set_xlabel('spin speed [rpm]')
    a1.set_title('unbalance response (x; y lags it by 90 deg on isotropic bearings)')
    for ax in (a1, a2):
        ax.grid(alpha=0.3, which='both')
    a1.legend(fontsize=7, ncol=3)
    save(fig, 'unbalance_response.png')
    return files
