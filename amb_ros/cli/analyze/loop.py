"""amb-analyze loop: the stack's controllers: roots, sampled stability, pole placement."""

from amb_ros.errors import ParameterError


def cmd_loop(a):
    """The stack's controllers on their linearised axes: roots, sampled stability, and
    (``--place``) the cascade gains for chosen poles."""
    from amb_ros.analysis.cascade_loop import (cascade_roots, magnet_axis, place_sampled,
                                               sampled_poles, sampled_spectral_radius)
    from amb_ros import stack
    from amb_ros.analysis.starikov_loop import sort_roots
    from amb_ros.cli.analyze.inputs import analysed_stack
    cfg = analysed_stack(a.config)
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
        if stack.kind_of(p).saturating_law:
            out[name] = {'law': 'voronkov', 'note': 'see amb-analyze roa / transient'}
            continue
        if stack.kind_of(p).lti_law:
            # no gains to root or place: the sampled loop as implemented, as the
            # acceptance judges every linear law (stack.acceptance)
            if poles is not None:
                raise ParameterError('--place', a.place, 'a cascade, pid or three_loop law '
                                     'to place (%s runs %s)' % (name, p['law']))
            from amb_ros.stack.acceptance import loop_and_margins
            loop, ms = loop_and_margins(p, axial)
            out[name] = {'law': 'lti', 'form': p['lti.form'],
                         'spectral_radius': loop.spectral_radius, 'stable': loop.stable,
                         'margins': ms}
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
        if c.get('law') == 'lti':
            lines.append('%s: lti law (%s): the implemented sampled loop\'s spectral radius '
                         '%.6f -> %s; peak |S| %s' % (
                             name, c['form'], c['spectral_radius'],
                             'stable' if c['stable'] else 'UNSTABLE',
                             ', '.join('%s %.2f at %.0f Hz' % (m['axis'], m['peak'],
                                                               m['f_peak_hz'])
                                       for m in c['margins'] if m.get('stable'))))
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
