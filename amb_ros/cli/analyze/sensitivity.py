"""amb-analyze sensitivity: ISO 14839-3 sensitivity of the implemented sampled loop,
computed and measured from a run's sweep."""

import math

import numpy as np

from amb_ros.cli.analyze.inputs import _is_starikov, analysed_stack
from amb_ros.config import ConfigError
from amb_ros.errors import ParameterError

COHERENCE = 0.8       # below it a measured point is flagged (the line is < 80 % of e's power)


def cmd_sensitivity(a):
    """ISO 14839-3 sensitivity of the stack's implemented sampled loop, per axis."""
    import math

    from amb_ros import stack
    from amb_ros.analysis.margins import frequency_grid, margins
    if a.speed is not None and not (math.isfinite(a.speed) and 0 <= a.speed <= 1e5):
        raise ParameterError('--speed', a.speed, '[0, 1e5] rad/s')
    if a.measure:
        if getattr(a, 'speeds', None) or getattr(a, 'speeds_rpm', None):
            raise ParameterError('--speeds-rpm', a.speeds_rpm or a.speeds,
                                 'no speed range with --measure (one run, one speed)')
        return measure_sensitivity(a)
    starikov = isinstance(a.config, str) and _is_starikov(a.config)
    cfg = analysed_stack(a.config)
    p = cfg['plant']
    speed = p['spin.speed'] if a.speed is None else a.speed
    limits = cfg['monitor']['sensitivity_zone_limits']
    axes = ['xa', 'ya', 'xb', 'yb'] if starikov else None   # the paper's bearing is radial
    if a.axis:
        axes = [x.strip() for x in a.axis.split(',')]
        bad = [x for x in axes if x not in ('z', 'xa', 'ya', 'xb', 'yb')]
        if bad:
            raise ParameterError('--axis', a.axis, 'a comma list of z, xa, ya, xb, yb')
    if getattr(a, 'speeds', None) or getattr(a, 'speeds_rpm', None):
        return speed_margins(a, cfg, axes, limits, starikov)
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


def speed_margins(a, cfg, axes, limits, starikov):
    """``--speeds-rpm LO:HI:N`` (or ``--speeds`` in rad/s): peak |S| and its zone per axis
    at every speed of the range, the loops as run there (``stack.loops_as_run``)."""
    import os

    from amb_ros import stack
    from amb_ros.analysis.speedmap import (RPM, first_lost, margins_over_speed, speed_map,
                                           speed_map_plot, worst)
    from amb_ros.analysis.margins import frequency_grid
    from amb_ros.cli.analyze.inputs import speed_grid
    if a.speeds and a.speeds_rpm:
        raise ParameterError('--speeds-rpm', a.speeds_rpm, 'either --speeds or --speeds-rpm')
    if a.speed is not None:
        raise ParameterError('--speed', a.speed, 'one speed or a range (--speeds-rpm): '
                             'not both')
    speeds = speed_grid(a.speeds_rpm, '--speeds-rpm', 1e6, RPM) if a.speeds_rpm else \
        speed_grid(a.speeds, '--speeds', 1e5)
    p = cfg['plant']

    def mapped(radial):
        def loops_at(w):
            return stack.loops_as_run(cfg['axial_controller'], radial, w, cfg['sensors'],
                                      substeps=p['substeps'])
        rows = margins_over_speed(loops_at, speeds, limits, frequency_grid(p['dt']))
        for r in rows:
            r['axes'] = [m for m in r['axes'] if not axes or m['axis'] in axes]
        return rows
    rows = mapped(cfg['radial_controller'])
    lost = first_lost(rows, limits[1])
    # a scheduled law beside its own gains at every speed: what the schedule buys
    rc = cfg['radial_controller']
    plain = None
    if rc.get('schedule.speeds'):
        plain = mapped(dict(rc, **{k: [] for k in rc if k.startswith('schedule.')}))
    out = {'config': a.config, 'bearing': 'Starikov & Kostyukov BTK-E, three-loop law'
           if starikov else 'the stack of the config', 'rotor': p['rotor.model'],
           'speeds_rad_s': [r['speed_rad_s'] for r in rows],
           'speeds_rpm': [r['speed_rad_s'] * RPM for r in rows], 'zone_limits': limits,
           'axes': speed_map(rows),
           'worst': worst([{'speed_rad_s': r['speed_rad_s'], **m} for r in rows
                           for m in r['axes']]) if any(r['axes'] for r in rows) else None,
           'zone_c_from': None if lost is None else {'speed_rad_s': lost[0], **lost[1]}}
    if plain is not None:
        lost_plain = first_lost(plain, limits[1])
        out['unscheduled'] = {'axes': speed_map(plain), 'zone_c_from': None if lost_plain is
                              None else {'speed_rad_s': lost_plain[0], **lost_plain[1]}}
    if a.png:
        os.makedirs(a.png, exist_ok=True)
        out['plots'] = [speed_map_plot(os.path.join(a.png, 'sensitivity_speeds.png'), rows,
                                       limits, title='peak |S| over speed: %s' % (
                                           ' + '.join(a.config) if isinstance(a.config, list)
                                           else a.config), others=None if plain is None
                                       else {'without the schedule': plain})]
    return out, _text_speeds


def _text_speeds(o):
    from amb_ros.analysis.speedmap import RPM
    axes = list(o['axes'])
    lines = ['%s (%s rotor): peak |S| (ISO 14839-3 zone) over the speed range' % (
        o['bearing'], o['rotor']),
             ('  speed [rpm]  [rad/s]  ' + ''.join('%-14s' % x for x in axes)).rstrip()]
    for j, (rpm, w) in enumerate(zip(o['speeds_rpm'], o['speeds_rad_s'])):
        cells = []
        for x in axes:
            pk, z = o['axes'][x]['peak'][j], o['axes'][x]['zone'][j]
            cells.append('%-14s' % ('UNSTABLE' if z == 'unstable' else '%.2f (%s)' % (pk, z)))
        lines.append(('  %11.0f  %7.1f  %s' % (rpm, w, ''.join(cells))).rstrip())
    c = o['zone_c_from']
    w = o['worst']
    if c is None:
        lines.append('the margin holds over the range: worst %.2f (zone %s) on %s at %.0f rpm'
                     % (w['peak'], w['zone'], w['axis'], w['speed_rad_s'] * RPM)
                     if w is not None else 'no axis')
    else:
        lines.append('the margin is lost from %.0f rpm (%.1f rad/s) on: axis %s %s' % (
            c['speed_rad_s'] * RPM, c['speed_rad_s'], c['axis'],
            'unstable' if not c['stable'] else 'peak |S| %.2f, zone %s' % (c['peak'],
                                                                            c['zone'])))
    u = o.get('unscheduled')
    if u is not None:
        c = u['zone_c_from']
        lines.append('without its schedule (the law\'s own gains at every speed): %s' % (
            'the margin holds over the range' if c is None else
            'the margin is lost from %.0f rpm (%.1f rad/s) on: axis %s %s' % (
                c['speed_rad_s'] * RPM, c['speed_rad_s'], c['axis'], 'unstable' if not
                c['stable'] else 'peak |S| %.2f, zone %s' % (c['peak'], c['zone']))))
    lines.append('ISO 14839-3 zones by peak |S|: A < %g <= B < %g <= C < %g <= D' % tuple(
        o['zone_limits']))
    return '\n'.join(lines)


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


def coherence_arg(value, flag='--coherence'):
    """A coherence threshold: ``value`` if in [0, 1], else ParameterError naming ``flag``."""
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise ParameterError(flag, value, '[0, 1]')
    return value


def run_config(run):
    """The validated stack of an amb-run run folder (its params.yaml)."""
    import os

    from amb_ros import stack
    params = os.path.join(run, 'params.yaml')
    if not os.path.isfile(params):
        raise ConfigError('%s: no params.yaml: give the folder of an amb-run run' % run)
    return stack.load_stack(params, check_gains=False)


def synchronous_lines(cfg, key, freqs, speed):
    """The injected frequencies [Hz] at the running speed ``speed`` [rad/s] of an
    unbalanced rotor: there the line is the unbalance response, not the injection's
    (within five lock-in resolutions of the analysed two thirds of a window)."""
    f_run = speed / (2 * np.pi)
    res = 5.0 / (cfg[key]['injection.dwell'] * (2.0 / 3.0))
    return sorted(f for f in freqs if f_run > 0 and cfg['plant']['rotor.unbalance'] > 0
                  and abs(f - f_run) < res)


def recorded_sweep(run, bag=None, cfg=None):
    """(cfg, controller key, axis, {f: (S, coherence)}) of a recorded sweep: the run
    folder's params.yaml (or ``cfg``, already read from it) and its bag's
    amb/injection; ConfigError in one line."""
    import os

    from amb_ros.bag import read_bag
    from amb_ros.interfaces import NAMES
    params = os.path.join(run, 'params.yaml')
    bag = bag or os.path.join(run, 'bag')
    cfg = run_config(run) if cfg is None else cfg
    which = [(k, cfg[k]['injection.axis']) for k in ('axial_controller', 'radial_controller')
             if cfg[k]['injection.axis']]
    if not which:
        raise ConfigError('%s: no injection in this run (set injection.axis of a controller)'
                          % params)
    try:
        msgs = read_bag(bag, [NAMES['injection']]).get(NAMES['injection'], [])
    except Exception as e:  # noqa: BLE001 - a missing or damaged bag is one line
        raise ConfigError('%s: cannot read the bag: %s' % (bag, e))
    meas = measured_sensitivity(msgs, cfg['plant']['dt'])
    if not meas:
        raise ConfigError('%s: no complete injection window recorded' % bag)
    key, axis = which[0]
    return cfg, key, axis, meas


def measure_sensitivity(a, sweep=None):
    """The sensitivity measured in a recorded run (``amb-run`` with ``injection.axis``
    set), next to the one computed for the same stack and spin speed; ``sweep``: what
    ``recorded_sweep`` read of it, if it was read already."""
    import os

    from amb_ros import stack
    from amb_ros.analysis.margins import frequency_grid, margins
    lo = coherence_arg(getattr(a, 'coherence', COHERENCE))
    run = a.measure
    cfg, key, axis, meas = sweep or recorded_sweep(run, a.bag)
    p = cfg['plant']
    speed = p['spin.speed'] if a.speed is None else a.speed
    lps = stack.loops_as_run(cfg['axial_controller'], cfg['radial_controller'], speed,
                             cfg['sensors'], substeps=p['substeps'])
    loop = lps['axial' if key == 'axial_controller' else 'radial']
    i = loop.axes.index(('z', 'xa', 'ya', 'xb', 'yb').index(axis))
    synchronous = synchronous_lines(cfg, key, meas, speed)
    fs = sorted(f for f in meas if f not in synchronous)
    if not fs:
        raise ConfigError('%s: every injected frequency is at the running speed %.1f Hz'
                          % (run, speed / (2 * np.pi)))
    comp = loop.S(fs)[:, i, i]
    m = [x for x in margins(loop, cfg['monitor']['sensitivity_zone_limits'],
                            frequency_grid(p['dt'])) if x['axis'] == axis][0]
    mags = np.array([abs(meas[f][0]) for f in fs])
    trusted = np.array([meas[f][1] >= lo for f in fs])
    k = int(np.argmax(np.where(trusted, mags, -np.inf))) if trusted.any() else \
        int(np.argmax(mags))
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
    warnings = []
    weak = [f for f in fs if meas[f][1] < lo]
    if weak:
        warnings.append('%d point(s) below coherence %g, not to be trusted: %s Hz' % (
            len(weak), lo, ', '.join('%g' % f for f in weak)))
    bracketed = fs[0] < m['f_peak_hz'] < fs[-1]
    if not bracketed:
        # the global computed peak is outside the sweep: compare within the sweep
        m = dict(m, peak=float(np.max(np.abs(comp))),
                 f_peak_hz=float(fs[int(np.argmax(np.abs(comp)))]))
        warnings.append('the sweep (%g to %g Hz) does not bracket the computed peak of |S| '
                        'at %.1f Hz: the measured peak is compared with the computed one '
                        'within the sweep' % (fs[0], fs[-1], m['f_peak_hz']))
    out = {'run': run, 'axis': axis, 'speed_rad_s': speed, 'coherence_threshold': lo,
           'warnings': warnings, 'brackets_computed_peak': bracketed,
           'points': [{'f_hz': f, 'measured': abs(meas[f][0]), 'computed': abs(c),
                       'coherence': meas[f][1], 'trusted': meas[f][1] >= lo,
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
        lines.append('  %10.1f  %12.3f  %12.3f  %9.3f%s' % (
            q['f_hz'], q['measured'], q['computed'], q['coherence'],
            '' if q['trusted'] else '  LOW COHERENCE'))
    lines.append('peak: measured %.3f at %.1f Hz, computed %.3f at %.1f Hz (%+.2f dB)' % (
        o['measured_peak'], o['measured_peak_hz'], o['computed_peak'], o['computed_peak_hz'],
        o['peak_difference_db']))
    lines += ['warning: ' + w for w in o['warnings']]
    return '\n'.join(lines)


def _sensitivity_plots(d, f, curves, limits):
    import os

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from amb_ros.analysis.margins import draw_zone_limits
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
