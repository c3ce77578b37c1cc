"""The drop log of a machine: one JSON line per run that had touchdowns, with each
touchdown's severity (model.touchdown.ContactState) and the running totals over the
machine's life (drops, touchdowns, impulse, friction energy, time in backward whirl),
what a condition indicator of the backup bearings reads (ISO 14839-5 counts and
weighs drops); and one line per event the flight recorder captured (a trip, a fault:
its cause, time, speed and bag), as a controller's shutdown history lists them.
Appending never rewrites the earlier lines; an unreadable line is skipped when the
totals are summed."""
import json
import os
import time

TOTALS = ('touchdowns', 'impulse_N_s', 'friction_energy_J', 'backward_whirl_s')


def read_totals(path):
    """The totals of the last readable line of ``path`` ({} when none)."""
    last = {}
    try:
        with open(path) as f:
            for line in f:
                try:
                    rec = json.loads(line)
                except ValueError:
                    continue
                if isinstance(rec, dict) and isinstance(rec.get('totals'), dict):
                    last = rec['totals']
    except FileNotFoundError:
        return {}
    return last


def append(path, run, touchdowns, peak_speed=None):
    """Append this run's touchdowns to the log at ``path``; returns the line written
    (None when the run had none)."""
    if not touchdowns:
        return None
    prev = read_totals(path)
    run_totals = {'touchdowns': len(touchdowns),
                  'impulse_N_s': sum(e['impulse_N_s'] for e in touchdowns),
                  'friction_energy_J': sum(e['friction_energy_J'] for e in touchdowns),
                  'backward_whirl_s': sum(e['backward_whirl_s'] for e in touchdowns)}
    totals = {k: float(prev.get(k, 0.0)) + run_totals[k] for k in TOTALS}
    totals['touchdowns'] = int(totals['touchdowns'])
    totals['drops'] = int(prev.get('drops', 0)) + 1
    totals['peak_force_N'] = max(float(prev.get('peak_force_N', 0.0)),
                                 max(e['peak_force_N'] for e in touchdowns))
    rec = {'utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()), 'run': str(run),
           'spin_rad_s': peak_speed, 'touchdowns': touchdowns, 'run_totals': run_totals,
           'totals': totals}
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    line = json.dumps(rec, allow_nan=False)
    with open(path, 'a') as f:
        f.write(line + '\n')
    return rec


def append_events(path, run, events, spin=None):
    """One line per flight-recorder capture of run ``run`` (``events``: the summary's
    ``flight_recorder`` entries): its rule, cause, sim time, the spin speed then
    (``spin(t) -> rad/s``) and its bag. Returns the lines written."""
    out = []
    for e in events:
        t = float(e['t_s'])
        out.append({'utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()), 'run': str(run),
                    'event': str(e.get('rule', 'event')), 'cause': str(e.get('reason', '')),
                    't_s': t, 'spin_rad_s': None if spin is None else float(spin(t)),
                    'bag': str(e.get('bag', ''))})
    if out:
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        with open(path, 'a') as f:
            f.write(''.join(json.dumps(r, allow_nan=False) + '\n' for r in out))
    return out
