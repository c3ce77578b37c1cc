"""The run summary: its figures from what the run recorded (what the bag writer was
handed, kept in memory, ``kept.Kept``, checked against the bag's index; or the bag
read back with rosbags) or, without a bag, from the nodes' own reports; its text; its
plots.

``summarize`` composes them: the recorded series (``series.judge``), the figures
(``metrics``: pure functions, unit-tested without ROS), the summary value (the dict
that summary.json holds), its text (``text``, rendered from that value) and the
plots (``plots``). Lift-off: the step after the last contact with the backup
bearing. At the setpoint: from then on every axis stays within 5 % of its clearance
of its setpoint. Steady error and mean coil currents: over the last 10 % of the run,
at speed its last whole revolutions. Peak orbit: the largest distance from the
setpoint from 0.1 s after reaching it, per bearing, as a fraction of the clearance,
with its ISO 14839-2 zone.
"""
import struct
from pathlib import Path

import numpy as np

from amb_ros.bag import RESERVE_BYTES, Foreign, foreign_text, indexed_counts, read_bag
from amb_ros.interfaces import CONTROLLERS, JUDGED, NAMES
from amb_ros.provenance import foreign_kinds
from amb_ros.report import metrics as m
from amb_ros.report.metrics import whole_turns
from amb_ros.report import plots
from amb_ros.report.text import HEAD, no_bag_text, summary_text
from amb_ros.series import Rows, judge

__all__ = ['summarize', 'whole_turns']


def _trips(out, trips):
    """The run's trips (each as control.protection.trip_of gives it), the first named."""
    from amb_ros.control.protection import describe
    trips = sorted(trips, key=lambda tr: tr['t'])
    out['trips'] = trips
    out['tripped'] = bool(trips)
    out['trip'] = dict(trips[0], text=describe(trips[0])) if trips else None


def _protection(out, data, final):
    """The trips (amb/protection/trip) and injected faults (diagnostics ``*/fault``) the
    bag holds, and the backup bearing's contact figures of the plant's final report."""
    from amb_ros.control.protection import trip_of
    faults = []
    # read as the controllers read them: what they did not obey is not a trip here
    trips = [tr for tr in (trip_of(msg, stamp) for stamp, msg in
                           data.get(NAMES['trip'], []) if msg is not None) if tr]
    for stamp, msg in data.get(NAMES['diagnostics'], []):
        for st in (msg.status if msg is not None else []):
            if st.name.endswith('/fault') and st.message not in [f['text'] for f in faults]:
                faults.append({'t': stamp * 1e-9, 'text': st.message, 'by': st.name})
            if st.name.endswith('/injection') and 'injection_stopped' not in out:
                out['injection_stopped'] = {'t': stamp * 1e-9, 'text': st.message}
    _trips(out, trips)
    out['faults_injected'] = faults
    out['backup_bearing'] = (final or {}).get('backup_bearing')


def _only_a_configured_sweep(cfg, out):
    """A sweep's stop counts only where a controller was given one (injection.axis): a
    status of that name from anyone else (diagnostics is everyone's) flips no verdict."""
    if out.get('injection_stopped') and not any(
            cfg[n].get('injection.axis') for n in CONTROLLERS):
        del out['injection_stopped']


def _without_bag(cfg, out, fault, stopped, final):
    """The summary from the plant's final report (--no-record), and a sweep that a
    controller stopped (``final['injection_stopped']``)."""
    p = cfg['plant']
    final = final or {}
    pos = final.get('positions')
    levitated = bool(out['linear_model'] or (
        pos is not None and m.inside(pos[:5], p['touchdown.axial_clearance'],
                                     p['touchdown.radial_clearance'],
                                     cfg['monitor']['levitation_margin'])[0]
        and final.get('last_contact_step', 0) < final.get('step', 0)))
    out['levitated'] = levitated
    _trips(out, final.get('trips') or [])
    out['faults_injected'] = [{'t': t, 'text': text, 'by': 'amb_ros/plant/fault'}
                              for t, text in final.get('faults_injected') or []]
    out['backup_bearing'] = final.get('backup_bearing')
    if final.get('injection_stopped'):     # a controller's, gathered beside the plant's
        out['injection_stopped'] = final['injection_stopped']
    _only_a_configured_sweep(cfg, out)
    out['ok'] = fault is None and not stopped and levitated and not out['tripped'] and \
        not out.get('injection_stopped')
    out['text'] = no_bag_text(out, fault, stopped)
    return out


def _indexed(bag_dir):
    """The bag's message counts by its index, None when it has no whole index."""
    try:
        return indexed_counts(str(bag_dir))
    except (OSError, ValueError, struct.error):
        return None


def _recorded(bag_dir, kept, p, names_of):
    """What the bag holds, as the summary judges it: ({topic key: (its stream's
    ``series.Rows``, marked, its foreign messages)}, {trip and diagnostics topics:
    [(stamp, message)]}, 'memory' or 'bag'). From ``kept`` (what the writer was handed,
    ``kept.Kept``) when the bag's index counts the same messages, else read back."""
    from amb_ros.stack.recording import inbox_checks
    others = (NAMES['trip'], NAMES['diagnostics'])
    if kept is not None and kept.error is None and (
            bag_dir is None or _indexed(bag_dir) == kept.counts()):
        rows = {}
        for t in JUDGED:
            r, aside = kept.rows(t.name, t.field, len(names_of[t.key]), inbox_checks(t.key, p))
            rows[t.key] = (r, kept.is_marked(t.name), aside)
        return rows, {n: kept.messages(n) for n in others}, 'memory'
    foreign = Foreign()
    data = read_bag(str(bag_dir), [t.name for t in JUDGED] + list(others), foreign)
    rows = {t.key: (Rows.from_messages(data.get(t.name, []), t.field, len(names_of[t.key]),
                                       inbox_checks(t.key, p)),
                    t.name in foreign.marked, foreign.messages.get(t.name, []))
            for t in JUDGED}
    return rows, data, 'bag'


def summarize(cfg, bag_dir, plots_dir, steps_per_s, wall_s, fault=None, stopped=None,
              k_end=None, final=None, kept=None, paint=None):
    """The run's summary; ``final`` (the plant's end state and contacts) judges
    levitation when there is no bag, ``k_end`` (its last step) what the bag must hold;
    ``kept`` (``kept.Kept``: what the bag writer was handed) spares reading the bag
    back when the bag's index counts the same messages, and stands for the bag when
    there is none (``bag_dir`` None: a study's case, ``kept.MemoryBag``); ``paint``
    draws the plots' jobs (``report.plots.draw`` here by default,
    ``report.painter.Painters.paint`` beside this process)."""
    from amb_ros.stack import kind_of, machine_differences, setpoints_of, state_joints
    from amb_ros.stack.recording import expected_bytes, inbox_checks
    p = cfg['plant']
    linear = kind_of(p).linear_model
    out = {'steps_per_s': steps_per_s, 'wall_s': wall_s, 'fault': fault,
           'stopped': bool(stopped), 'model': p['model'], 'linear_model': linear,
           'bag': str(bag_dir) if bag_dir else None,
           'machine_vs_model': [{'node': n, 'parameter': k, 'model': a, 'machine': b}
                                for n, k, a, b in machine_differences(cfg)]}
    if bag_dir is None and kept is None:
        return _without_bag(cfg, out, fault, stopped, final)
    names_of = {t.key: state_joints(p) if t.key == 'state' else t.names for t in JUDGED}
    try:
        rows, data, out['summary_from'] = _recorded(bag_dir, kept, p, names_of)
    except Exception as e:  # noqa: BLE001 - a bag that cannot be read is reported, not raised
        out['ok'] = False
        out['text'] = '\n'.join(HEAD + [
            'the bag %s cannot be read: %s' % (bag_dir, e) if bag_dir is not None else
            'the run was recorded in memory alone and not kept: %s (a study\'s keep_bags: '
            'true records its cases in bags)' % kept.error])
        return out
    dt = p['dt']
    # the run's last step bounds every stamp: beyond it a message is not the stack's
    end = None if k_end is None else k_end * dt
    series = {t.key: judge(rows[t.key][0], dt, end, own=rows[t.key][1]) for t in JUDGED}
    t, names, X, _ = series['state']
    X = X[:, :6] if len(X) else X
    _, cnames, I, _ = series['coil_current']
    tv, _, Va, _ = series['axial_voltage']
    _, _, Vr, _ = series['radial_voltage']
    integrity = {tp.name: series[tp.key][3] for tp in JUDGED}
    for tp in JUDGED:              # what the recorder marked as not the stack's, judged
        ts, _, vals, _ = series[tp.key]
        integrity[tp.name]['marked'] = rows[tp.key][1]
        aside = rows[tp.key][2]           # the stack's stream by stamp, where it is needed
        integrity[tp.name]['foreign'] = dict(foreign_kinds(
            aside, tp.field, names_of[tp.key], inbox_checks(tp.key, p), dt,
            dict(zip(np.round(ts * 1e9).astype(np.int64).tolist(), vals)) if aside else {}))
    out['bag_integrity'] = integrity
    _protection(out, data, final)
    _only_a_configured_sweep(cfg, out)
    # a controller the plant declared silent answered up to the step it went silent
    answers = {tp.owner: tp.name for tp in JUDGED}
    silent = {answers.get(tr['channel']): int(round(tr['t'] / dt)) for tr in out['trips']
              if tr['rule'] == 'silent controller'}
    lost = m.bag_losses(integrity, k_end, bool(stopped or fault), silent, NAMES['state'])
    out['bag_complete'] = not lost
    out['steps_recorded'] = int(len(t))
    out['bag_bytes'] = None if bag_dir is None else sum(
        f.stat().st_size for f in Path(bag_dir).iterdir() if f.is_file())
    out['bag_expected_bytes'] = expected_bytes(cfg, len(t)) - RESERVE_BYTES
    if len(t) < 2:
        out['ok'] = False
        out['text'] = '\n'.join(HEAD + ['the bag holds %d steps: nothing to summarize' % len(t)])
        return out
    theta = X[:, 5] if X.shape[1] > 5 else None
    X = X[:, :5]
    c_r, c_a = p['touchdown.radial_clearance'], p['touchdown.axial_clearance']
    sp = np.zeros(5) if linear else np.array(setpoints_of(cfg['axial_controller'],
                                                          cfg['radial_controller']))
    if out['faults_injected']:
        out['peak_orbit_after_fault'] = m.peak_after(t, X, sp, out['faults_injected'][0]['t'],
                                                     c_a, c_r)
    levitating = m.inside(X, c_a, c_r, cfg['monitor']['levitation_margin'])
    contact = m.in_contact(X, c_a, c_r)
    lift, settled = (None, None) if linear else m.lift_off_and_settled(
        t, X, sp, c_a, c_r, levitating, contact)
    n_tail = max(1, len(t) // 10)
    n_mean = whole_turns(theta, n_tail)         # means over whole revolutions at speed
    err = X[-n_mean:] - sp
    peak, worst, zone = m.peak_orbit(t, X, sp, settled, c_a, c_r,
                                     cfg['monitor']['iso_zone_limits'])
    # touching is judged from lift-off
    contact_after = bool(np.any(contact[np.searchsorted(t, lift):])) if lift is not None \
        else True
    out.update({
        'lift_off_time_s': lift, 'settled_time_s': settled,
        'levitated': lift is not None and bool(levitating[-1]),
        'clear_of_touchdown_after_lift_off': not contact_after,
        'steady_error_mean_m': dict(zip(names[:5], err.mean(axis=0).tolist())),
        'steady_error_rms_m': dict(zip(names[:5], np.sqrt((err ** 2).mean(axis=0)).tolist())),
        'peak_orbit_m': peak, 'peak_over_clearance': worst, 'iso_zone': zone,
        'coil_current_mean_A': dict(zip(cnames, I[-n_mean:].mean(axis=0).tolist()))
        if len(I) else {},
        'coil_current_max_A': dict(zip(cnames, I.max(axis=0).tolist())) if len(I) else {},
        'saturated_fraction': m.saturated_fraction(
            Va, Vr, (p['axial_bearing.v_min'], p['axial_bearing.v_max']),
            (p['radial_bearing.v_min'], p['radial_bearing.v_max']), linear,
            p['voronkov.u_max']),
        'sim_time_s': float(t[-1]),
    })
    out['ok'] = bool(fault is None and not stopped and (
        linear or (lift is not None and not contact_after)) and not lost and not out['tripped']
        and not out.get('injection_stopped'))
    out['synchronous_last_10pct'] = m.synchronous(theta, X, I, n_tail, dt) if (
        theta is not None and not linear and len(I) >= len(t)) else None
    out['foreign'] = foreign_text(integrity)
    out['text'] = summary_text(out, dt, p['rotor.unbalance'], fault, stopped, lost)
    if plots_dir is not None:
        out['plots'] = (paint or plots.draw)(plots.jobs(
            plots_dir, t, names, X, sp, cnames, I, tv, Va, Vr, c_r, linear,
            whirl=p.get('touchdown.model') == 'contact'))
    return out
