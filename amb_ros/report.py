"""The run summary and plots, computed from the recorded bag (read with rosbags).

Lift-off time: the step after the last contact with the backup bearing. At the
setpoint: from then on every axis stays within 5 % of its clearance of its
setpoint. Steady error and mean coil currents: over the last 10 % of the run, at
speed its last whole revolutions (``whole_turns``). Peak orbit: the largest distance
from the setpoint from 0.1 s after reaching it, per bearing, as a fraction of the
clearance, with its ISO 14839-2 zone.
"""
import math

import numpy as np

from amb_ros.analysis.iso14839 import iso_zone
from amb_ros.bag import foreign_text, read_bag, step_series
from amb_ros.interfaces import BY_NAME, JUDGED, NAMES

SETTLE_S = 0.1      # the orbit is judged from this long after reaching the setpoint


def _inside(cfg, X):
    """Per step: every bearing within ``levitation_margin`` of its clearance."""
    p = cfg['plant']
    c_r, c_a = p['touchdown.radial_clearance'], p['touchdown.axial_clearance']
    m = cfg['monitor']['levitation_margin']
    X = np.atleast_2d(X)
    return (np.abs(X[:, 0]) < m * c_a) & (np.hypot(X[:, 1], X[:, 2]) < m * c_r) & \
        (np.hypot(X[:, 3], X[:, 4]) < m * c_r)


def _protection(out, data, final):
    """The trips (amb/protection/trip) and injected faults (diagnostics ``*/fault``) the
    bag holds, and the backup bearing's contact figures of the plant's final report."""
    from amb_ros.control.protection import trip_of
    faults = []
    # read as the controllers read them: what they did not obey is not a trip here
    trips = [tr for tr in (trip_of(m, stamp) for stamp, m in
                           data.get(NAMES['trip'], []) if m is not None) if tr]
    for stamp, m in data.get(NAMES['diagnostics'], []):
        for st in (m.status if m is not None else []):
            if st.name.endswith('/fault') and st.message not in [f['text'] for f in faults]:
                faults.append({'t': stamp * 1e-9, 'text': st.message, 'by': st.name})
    _trips(out, trips)
    out['faults_injected'] = faults
    out['backup_bearing'] = (final or {}).get('backup_bearing')


def whole_turns(theta, n):
    """How many of the last ``n`` steps to average over: all of them, or, when the shaft
    turned at least once in them, the last ones that span a whole number of revolutions
    (the shaft angle ``theta`` per step, wrapped), so that no part of the 1x is left in
    a mean."""
    if theta is None or n < 3:
        return n
    th = np.unwrap(np.asarray(theta[-n:], dtype=float))
    ahead = np.abs(th[-1] - th[:-1])           # the advance from each step to the last
    turns = math.floor(ahead[0] / (2.0 * math.pi) + 1e-9)
    if turns < 1:
        return n
    j = int(np.argmin(np.abs(ahead - turns * 2.0 * math.pi)))
    return n - 1 - j


def _trips(out, trips):
    """The run's trips (each as control.protection.trip_of gives it), the first named."""
    from amb_ros.control.protection import describe
    trips = sorted(trips, key=lambda tr: tr['t'])
    out['trips'] = trips
    out['tripped'] = bool(trips)
    out['trip'] = dict(trips[0], text=describe(trips[0])) if trips else None


def _verdict(out, fault, stopped, lost):
    """The result line's verdict: OK, FAILED with why, or TRIPPED (exit 3) naming it."""
    if out['tripped'] and not fault and not lost:
        return 'TRIPPED (exit 3): %s' % out['trip']['text']
    return 'OK' if out['ok'] else 'FAILED' + (
        ': ' + fault if fault else ' (stopped)' if stopped else
        ' (the bag is incomplete)' if lost else '')


def _protection_lines(out):
    lines = []
    for f in out['faults_injected'][:8]:
        lines.append('fault                     %s' % f['text'])
    if out['trip']:
        tr = out['trip']
        lines.append('protection                TRIPPED: %s' % tr['text'])
        if out['faults_injected']:
            lines.append('   detected after         %.1f ms of sim time' % (
                abs(1e3 * (tr['t'] - out['faults_injected'][0]['t']))))
    else:
        lines.append('protection                no trip')
    bb = out.get('backup_bearing')
    if bb:
        lines.append('backup bearing contact    peak force A %.0f N, B %.0f N; friction energy '
                     'A %.1f J, B %.1f J; whirl in contact A %+.1f Hz, B %+.1f Hz (- = '
                     'backward)%s' % (
                         bb['peak_contact_force_N'][0], bb['peak_contact_force_N'][1],
                         bb['friction_energy_J'][0], bb['friction_energy_J'][1],
                         bb['whirl_hz'][0], bb['whirl_hz'][1],
                         '; %d sub-steps at the hard stop (stiffness exceeded)' % bb['hard_stops']
                         if bb.get('hard_stops') else ''))
    return lines


def summarize(cfg, bag_dir, plots_dir, steps_per_s, wall_s, fault=None, stopped=None,
              k_end=None, final=None):
    """The run's summary; ``final`` (the plant's end state and contacts) judges
    levitation when there is no bag, ``k_end`` (its last step) what the bag must hold."""
    from amb_ros.stack import radial_setpoints
    p = cfg['plant']
    linear = p['model'] == 'voronkov_linear'
    out = {'steps_per_s': steps_per_s, 'wall_s': wall_s, 'fault': fault,
           'stopped': bool(stopped), 'model': p['model'], 'bag': str(bag_dir) if bag_dir else None}
    lines = ['', 'amb-run summary', '-' * 64]
    if bag_dir is None:
        final = final or {}
        pos = final.get('positions')
        levitated = bool(linear or (pos is not None and _inside(cfg, pos[:5])[0]
                                    and final.get('last_contact_step', 0) < final.get('step', 0)))
        out['levitated'] = levitated
        _trips(out, final.get('trips') or [])
        out['faults_injected'] = [{'t': t, 'text': text, 'by': 'amb_ros/plant/fault'}
                                  for t, text in final.get('faults_injected') or []]
        out['backup_bearing'] = final.get('backup_bearing')
        out['ok'] = fault is None and not stopped and levitated and not out['tripped']
        lines.append('no bag recorded (--no-record): %.0f steps/s; %s at the end (the plant\'s '
                     'own report)' % (steps_per_s, 'levitating' if levitated else
                                      'NOT levitating'))
        lines += _protection_lines(out)
        lines.append('result                    %s' % _verdict(out, fault, stopped, False))
        out['text'] = '\n'.join(lines)
        return out
    try:
        data = read_bag(str(bag_dir), [t.name for t in JUDGED] + [NAMES['trip'],
                                                                   NAMES['diagnostics']])
    except Exception as e:  # noqa: BLE001 - a bag that cannot be read is reported, not raised
        out['ok'] = False
        lines.append('the bag %s cannot be read: %s' % (bag_dir, e))
        out['text'] = '\n'.join(lines)
        return out
    dt = p['dt']
    from amb_ros.model.channels import state_joints
    # the run's last step bounds every stamp: beyond it a message is not the stack's
    end = None if k_end is None else k_end * dt
    series = {t.key: step_series(data.get(t.name, []), t.field, dt, len(
        state_joints(p)) if t.key == 'state' else len(t.names), end) for t in JUDGED}
    t, names, X, _ = series['state']
    X = X[:, :6] if len(X) else X
    _, cnames, I, _ = series['coil_current']
    tv, _, Va, _ = series['axial_voltage']
    _, _, Vr, _ = series['radial_voltage']
    integrity = {tp.name: series[tp.key][3] for tp in JUDGED}
    out['bag_integrity'] = integrity
    _protection(out, data, final)
    lost = []
    # a controller the plant declared silent answered up to the step it went silent
    answers = {tp.owner: tp.name for tp in JUDGED}
    silent = {answers.get(tr['channel']): int(round(tr['t'] / p['dt'])) for tr in out['trips']
              if tr['rule'] == 'silent controller'}
    for topic, i in integrity.items():
        # every step 0..k_end on the plant's topics, and on the answers unless stopped
        want = None if k_end is None else k_end + 1 - (
            1 if (stopped or fault) and BY_NAME[topic].owner != 'plant' else 0)
        if topic in silent:
            want = silent[topic]
        short = (want - i['steps']) if want is not None and i['steps'] < want else 0
        if i['missing_steps'] or short > 0:
            lost.append('%s: %d steps missing' % (topic, i['missing_steps'] + max(short, 0)))
    out['bag_complete'] = not lost
    out['steps_recorded'] = int(len(t))
    if len(t) < 2:
        out['ok'] = False
        lines.append('the bag holds %d steps: nothing to summarize' % len(t))
        out['text'] = '\n'.join(lines)
        return out
    theta = X[:, 5] if X.shape[1] > 5 else None
    X = X[:, :5]
    c_r, c_a = p['touchdown.radial_clearance'], p['touchdown.axial_clearance']
    margin = cfg['monitor']['levitation_margin']
    limits = cfg['monitor']['iso_zone_limits']
    if linear:
        sp = np.zeros(5)
    else:
        sp = np.array([cfg['axial_controller']['setpoint']] + radial_setpoints(
            cfg['radial_controller']))
    if out['faults_injected']:
        # the largest excursion from the setpoint from the first fault on, per clearance
        k0 = int(np.searchsorted(t, out['faults_injected'][0]['t'] - 1e-9))
        d = X[k0:, :5] - sp
        out['peak_orbit_after_fault'] = float(max(
            np.max(np.abs(d[:, 0])) / c_a, np.max(np.hypot(d[:, 1], d[:, 2])) / c_r,
            np.max(np.hypot(d[:, 3], d[:, 4])) / c_r)) if len(d) else None
    rA, rB = np.hypot(X[:, 1], X[:, 2]), np.hypot(X[:, 3], X[:, 4])
    inside = (np.abs(X[:, 0]) < margin * c_a) & (rA < margin * c_r) & (rB < margin * c_r)
    contact = (np.abs(X[:, 0]) >= c_a * (1 - 1e-9)) | (rA >= c_r * (1 - 1e-9)) | \
        (rB >= c_r * (1 - 1e-9))
    lift = settled = None
    if not linear and inside[-1]:
        # lift-off: the rotor leaves the backup bearing for good
        bad = np.nonzero(contact)[0]
        lift = float(t[0 if len(bad) == 0 else min(bad[-1] + 1, len(t) - 1)])
        # settled: from then on every axis within 5 % of its clearance of the setpoint
        far = np.nonzero(np.any(np.abs(X - sp) > 0.05 * np.array([c_a] + [c_r] * 4), axis=1))[0]
        settled = float(t[0 if len(far) == 0 else min(far[-1] + 1, len(t) - 1)])
    n_tail = max(1, len(t) // 10)
    n_mean = whole_turns(theta, n_tail)         # means over whole revolutions at speed
    err = X[-n_mean:] - sp
    # the orbit is judged once the rotor is at its setpoint; touching is judged from lift-off
    k_after = np.searchsorted(t, settled + SETTLE_S) if settled is not None else len(t)
    k_lift = np.searchsorted(t, lift) if lift is not None else len(t)
    dev = X[k_after:] - sp
    peakA = float(np.max(np.hypot(dev[:, 1], dev[:, 2]))) if len(dev) else math.nan
    peakB = float(np.max(np.hypot(dev[:, 3], dev[:, 4]))) if len(dev) else math.nan
    peakZ = float(np.max(np.abs(dev[:, 0]))) if len(dev) else math.nan
    worst = max(peakA / c_r, peakB / c_r, peakZ / c_a) if len(dev) else math.nan
    zone = iso_zone(worst, limits) if len(dev) else '-'
    contact_after = bool(np.any(contact[k_lift:])) if lift is not None else True
    lo_a, hi_a = p['axial_bearing.v_min'], p['axial_bearing.v_max']
    lo_r, hi_r = p['radial_bearing.v_min'], p['radial_bearing.v_max']
    n = min(len(Va), len(Vr))
    if n and not linear:
        sat = (np.any((Va[:n] <= lo_a + 1e-9) | (Va[:n] >= hi_a - 1e-9), axis=1)
               | np.any((Vr[:n] <= lo_r + 1e-9) | (Vr[:n] >= hi_r - 1e-9), axis=1))
        sat_frac = float(np.mean(sat))
    elif n:
        # Voronkov's u = v- - v+ of each pair at its saturation u_max
        V = np.hstack([Va[:n], Vr[:n]])
        u = np.abs(V[:, 1::2] - V[:, 0::2])
        sat_frac = float(np.mean(np.any(u >= p['voronkov.u_max'] * (1 - 1e-9), axis=1)))
    else:
        sat_frac = 0.0
    out.update({
        'lift_off_time_s': lift, 'settled_time_s': settled,
        'levitated': lift is not None and bool(inside[-1]),
        'clear_of_touchdown_after_lift_off': not contact_after,
        'steady_error_mean_m': dict(zip(names[:5], err.mean(axis=0).tolist())),
        'steady_error_rms_m': dict(zip(names[:5], np.sqrt((err ** 2).mean(axis=0)).tolist())),
        'peak_orbit_m': {'A': peakA, 'B': peakB, 'z': peakZ},
        'peak_over_clearance': worst, 'iso_zone': zone,
        'coil_current_mean_A': dict(zip(cnames, I[-n_mean:].mean(axis=0).tolist())) if len(I) else {},
        'coil_current_max_A': dict(zip(cnames, I.max(axis=0).tolist())) if len(I) else {},
        'saturated_fraction': sat_frac, 'sim_time_s': float(t[-1]),
    })
    ok = fault is None and not stopped and (linear or (lift is not None and not contact_after)) \
        and not lost and not out['tripped']
    out['ok'] = bool(ok)
    sync = None
    if theta is not None and not linear and len(I) >= len(t):
        from amb_ros.analysis.synchronous import SynchronousFit
        fo, fc = SynchronousFit(4), SynchronousFit(8)
        for k in range(len(t) - n_tail, len(t)):
            fo.add(theta[k], X[k, 1:5])
            fc.add(theta[k], I[k, 2:10])
        ro, rc = fo.result(), fc.result()
        if ro is not None and rc is not None:
            f = abs(fo.turned) / (2 * math.pi * (n_tail - 1) * dt)
            sync = {'speed_hz': f, 'orbit_1x_m': {'A': max(ro[0][0], ro[1][0]),
                                                  'B': max(ro[2][0], ro[3][0])},
                    'current_1x_A': {'A': max(x[0] for x in rc[:4]),
                                     'B': max(x[0] for x in rc[4:])}}
    out['synchronous_last_10pct'] = sync
    u = 1e6 if not linear else 1.0
    unit = 'um' if not linear else '(Voronkov units)'
    lines += ['simulated                 %.4f s in %.2f s wall: %.0f steps/s, real-time factor %.3f'
              % (t[-1], wall_s, steps_per_s, steps_per_s * p['dt']),
              'lift-off                  %s' % ('%.4f s' % lift if lift is not None else
                                                 ('n/a (linear model)' if linear else 'NO')),
              'at the setpoint (5 %%)     %s' % ('%.4f s' % settled if settled is not None
                                                 else '-'),
              'steady error (last 10 %)  ' + '  '.join(
                  '%s %+.3f' % (a, u * e) for a, e in zip(names[:5], err.mean(axis=0))) + ' ' + unit,
              '   rms                    ' + '  '.join(
                  '%s %.3f' % (a, u * e) for a, e in zip(names[:5], np.sqrt((err ** 2).mean(axis=0))))
              + ' ' + unit]
    if not linear:
        if settled is None or not len(dev):
            lines.append('peak orbit at setpoint    - (not within 5 %% of the clearance of the '
                         'setpoint for the last %.1f s)' % SETTLE_S)
        else:
            lines.append('peak orbit at setpoint    A %.2f um, B %.2f um, z %.2f um: %.1f %% of '
                         'the clearance, ISO 14839-2 zone %s' % (
                             1e6 * peakA, 1e6 * peakB, 1e6 * peakZ, 100 * worst, zone))
        lines += ['backup bearing            %s' % ('clear after lift-off' if not contact_after
                                                   else 'TOUCHED after lift-off'),
                  'coil currents (mean, end) ' + '  '.join(
                      '%s %.3f' % (c, v) for c, v in zip(cnames, I[-n_mean:].mean(axis=0))) + ' A']
        if sync is not None:
            e = cfg['plant']['rotor.unbalance']
            lines.append('1x (last 10 %%, %.1f Hz)   orbit A %.3f um, B %.3f um%s; coil current '
                         'A %.4f A, B %.4f A' % (
                             sync['speed_hz'], 1e6 * sync['orbit_1x_m']['A'],
                             1e6 * sync['orbit_1x_m']['B'],
                             ' (%.2f e)' % (sync['orbit_1x_m']['A'] / e) if e > 0 else '',
                             sync['current_1x_A']['A'], sync['current_1x_A']['B']))
    lines.append('saturated voltage         %.2f %% of steps' % (100 * sat_frac))
    lines += _protection_lines(out)
    repeats = sum(i['duplicates'] - i['conflicting'] for i in integrity.values())
    lines.append('bag                       %d steps of each topic%s%s' % (
        len(t), '; INCOMPLETE: ' + '; '.join(lost) if lost else ', none missing',
        '; %d repeated messages kept as received' % repeats if repeats else ''))
    foreign = foreign_text(integrity)
    out['foreign'] = foreign
    if foreign:
        lines.append('not the stack\'s messages  %s (kept in the bag as received, not used)'
                     % foreign)
    lines.append('result                    %s' % _verdict(out, fault, stopped, lost))
    out['text'] = '\n'.join(lines)
    if plots_dir is not None:
        out['plots'] = plot(plots_dir, t, names, X, sp, cnames, I, tv, Va, Vr, c_r, linear)
        if p.get('touchdown.model') == 'contact':
            out['plots'].append(plot_whirl(plots_dir, t, X, c_r))
    return out


def plot(plots_dir, t, names, X, sp, cnames, I, tv, Va, Vr, c_r, linear):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from pathlib import Path
    d = Path(plots_dir)
    d.mkdir(parents=True, exist_ok=True)
    s = 1.0 if linear else 1e6
    unit = '' if linear else ' [um]'
    files = []

    def save(fig, name):
        f = d / name
        fig.tight_layout()
        fig.savefig(f, dpi=110)
        plt.close(fig)
        files.append(str(f))
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for j, a in enumerate(names[:5]):
        ax.plot(t, s * X[:, j], lw=0.8, label=a)
    ax.set_xlabel('t [s]')
    ax.set_ylabel('position' + unit)
    ax.legend(ncol=5)
    ax.grid(alpha=0.3)
    save(fig, 'positions.png')
    def channels(tt, Y, names, ylabel, name):
        fig, ax = plt.subplots(figsize=(9, 4.5))
        for j, c in enumerate(names[:Y.shape[1]]):
            ax.plot(tt[:len(Y)], Y[:, j], lw=0.7, label=c)
        ax.set_xlabel('t [s]')
        ax.set_ylabel(ylabel)
        ax.legend(ncol=5, fontsize=8)
        ax.grid(alpha=0.3)
        save(fig, name)
    if len(I):
        channels(t, I, cnames, 'coil current [A]', 'currents.png')
    if len(Va) and len(Vr):
        n = min(len(Va), len(Vr))
        channels(tv, np.hstack([Va[:n], Vr[:n]]), cnames, 'coil voltage [V]', 'voltages.png')
    fig, axs = plt.subplots(2, 2, figsize=(9, 9))
    th = np.linspace(0, 2 * np.pi, 361)
    tail = slice(max(0, len(t) - max(2, len(t) // 10)), None)     # the last 10 % of the run
    for col, (jx, jy, b) in enumerate(((1, 2, 'A'), (3, 4, 'B'))):
        ax = axs[0, col]
        ax.plot(s * X[:, jx], s * X[:, jy], lw=0.5)
        if not linear:
            ax.plot(s * c_r * np.cos(th), s * c_r * np.sin(th), 'k--', lw=0.8,
                    label='backup bearing')
            ax.plot(s * sp[jx], s * sp[jy], 'r+', ms=10, label='setpoint')
            ax.legend(fontsize=8)
        ax.set_title('bearing %s: the whole run' % b)
        zoom = axs[1, col]
        zoom.plot(s * (X[tail, jx] - sp[jx]), s * (X[tail, jy] - sp[jy]), lw=0.5)
        zoom.set_title('bearing %s: last 10 %%, about the setpoint' % b)
        for a in (ax, zoom):
            a.set_aspect('equal')
            a.set_xlabel(names[jx] + unit)
            a.set_ylabel(names[jy] + unit)
            a.grid(alpha=0.3)
    save(fig, 'orbit.png')
    return files


def plot_whirl(plots_dir, t, X, c_r):
    """``whirl.png``: the turns of each bearing's centre about the housing while it is on
    the backup bearing (r > 0.9 c_r): a falling line is backward whirl (against the spin,
    which turns positive), with the orbit of the contact period beside it."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from pathlib import Path
    d = Path(plots_dir)
    d.mkdir(parents=True, exist_ok=True)
    fig, (ax, orb) = plt.subplots(1, 2, figsize=(11, 4.5))
    th = np.linspace(0, 2 * np.pi, 361)
    for jx, jy, b in ((1, 2, 'A'), (3, 4, 'B')):
        r = np.hypot(X[:, jx], X[:, jy])
        on = r > 0.9 * c_r
        if not on.any():
            continue
        turns = np.unwrap(np.arctan2(X[:, jy], X[:, jx])) / (2 * np.pi)
        ax.plot(t[on], turns[on] - turns[on][0], '.', ms=1, label='bearing %s' % b)
        orb.plot(1e6 * X[on, jx], 1e6 * X[on, jy], lw=0.3, label='bearing %s' % b)
    orb.plot(1e6 * c_r * np.cos(th), 1e6 * c_r * np.sin(th), 'k--', lw=0.8,
             label='clearance')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('whirl of the centre [turns] (spin is +)')
    ax.set_title('on the backup bearing: falling = backward whirl')
    orb.set_aspect('equal')
    orb.set_xlabel('x [um]')
    orb.set_ylabel('y [um]')
    for a in (ax, orb):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    f = d / 'whirl.png'
    fig.tight_layout()
    fig.savefig(f, dpi=110)
    plt.close(fig)
    return str(f)
