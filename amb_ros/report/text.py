"""The run summary as text: rendered from the summary's values alone (the dict that
summary.json holds), line by line as amb-run prints it."""
import math

from amb_ros.report.metrics import SETTLE_S

HEAD = ['', 'amb-run summary', '-' * 64]


def verdict(out, fault, stopped, lost):
    """The result line's verdict: OK, FAILED with why, or TRIPPED (exit 3) naming it."""
    if out['tripped'] and not fault and not lost:
        return 'TRIPPED (exit 3): %s' % out['trip']['text']
    if out.get('injection_stopped') and not fault and not lost:
        return 'FAILED: %s' % out['injection_stopped']['text']
    return 'OK' if out['ok'] else 'FAILED' + (
        ': ' + fault if fault else ' (stopped)' if stopped else
        ' (the bag is incomplete)' if lost else '')


def protection_lines(out):
    """The faults injected, the first trip and when it was detected, the backup bearing."""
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
        mount = bb.get('mount_deflection_m') or [0.0, 0.0]
        if any(mount):
            lines.append('   mount                 peak deflection of the housing A %.1f um, '
                         'B %.1f um' % (1e6 * mount[0], 1e6 * mount[1]))
        tds = bb.get('touchdowns') or []
        # the first ones (the landing) and the last ones (where the drop settled)
        shown = list(enumerate(tds))
        if len(shown) > 6:
            shown = shown[:4] + shown[-2:]
        for n, (i, e) in enumerate(shown):
            if n and i != shown[n - 1][0] + 1:
                lines.append('   ... %d touchdowns in all (summary.json)' % len(tds))
            lines.append('   touchdown %d (%s)       t %.4f-%.4f s at %.0f rad/s: peak %.3g N, '
                         'impulse %.3g N s, friction %.3g J, backward whirl %.3f s, whirl %s' % (
                             i + 1, e['bearing'], e['t_start_s'], e['t_end_s'], e['spin_rad_s'],
                             e['peak_force_N'], e['impulse_N_s'], e['friction_energy_J'],
                             e['backward_whirl_s'], '%+.1f Hz' % e['whirl_hz']
                             if e['whirl_hz'] is not None else 'none (it bounced or slid)'))
    return lines


def machine_lines(out):
    """Where the run's machine is not its model (the plant's and sensors' truth.*)."""
    lines = []
    for d in out.get('machine_vs_model') or []:
        a, b = d['model'], d['machine']
        rel = ' (%+.1f %%)' % (100.0 * (b / a - 1.0)) if a else ''
        lines.append('machine is not the model  %s %s = %.6g, the model %.6g%s' % (
            d['node'], d['parameter'], b, a, rel))
    return lines


def no_bag_text(out, fault, stopped):
    """--no-record: the plant's own report."""
    return '\n'.join(HEAD + [
        'no bag recorded (--no-record): %.0f steps/s; %s at the end (the plant\'s own '
        'report)' % (out['steps_per_s'], 'levitating' if out['levitated'] else
                     'NOT levitating')] + machine_lines(out) + ([
        'ISO 14839-3 sweep         STOPPED: %s' % out['injection_stopped']['text']]
        if out.get('injection_stopped') else []) + protection_lines(out) + [
        'result                    %s' % verdict(out, fault, stopped, False)])


def summary_text(out, dt, unbalance, fault, stopped, lost):
    """The whole summary of a run with a bag (``dt``: the step [s]; ``unbalance``: the
    rotor's eccentricity [m], to give the 1x orbit in units of it)."""
    linear = out['linear_model']
    u, unit = (1.0, '(Voronkov units)') if linear else (1e6, 'um')
    rate, lift, settled = out['steps_per_s'], out['lift_off_time_s'], out['settled_time_s']
    err, rms = out['steady_error_mean_m'], out['steady_error_rms_m']
    lines = HEAD + [
        'simulated                 %.4f s in %.2f s wall: %.0f steps/s, real-time factor %.3f'
        % (out['sim_time_s'], out['wall_s'], rate, rate * dt),
        'lift-off                  %s' % ('%.4f s' % lift if lift is not None else
                                          ('n/a (linear model)' if linear else 'NO')),
        'at the setpoint (5 %%)     %s' % ('%.4f s' % settled if settled is not None else '-'),
        'steady error (last 10 %)  ' + '  '.join(
            '%s %+.3f' % (a, u * e) for a, e in err.items()) + ' ' + unit,
        '   rms                    ' + '  '.join(
            '%s %.3f' % (a, u * e) for a, e in rms.items()) + ' ' + unit]
    lines += machine_lines(out)
    if not linear:
        pk, worst = out['peak_orbit_m'], out['peak_over_clearance']
        if settled is None or math.isnan(worst):
            lines.append('peak orbit at setpoint    - (not within 5 %% of the clearance of the '
                         'setpoint for the last %.1f s)' % SETTLE_S)
        else:
            lines.append('peak orbit at setpoint    A %.2f um, B %.2f um, z %.2f um: %.1f %% of '
                         'the clearance, ISO 14839-2 zone %s' % (
                             1e6 * pk['A'], 1e6 * pk['B'], 1e6 * pk['z'], 100 * worst,
                             out['iso_zone']))
        lines += ['backup bearing            %s' % (
                      'clear after lift-off' if out['clear_of_touchdown_after_lift_off']
                      else 'TOUCHED after lift-off'),
                  'coil currents (mean, end) ' + '  '.join(
                      '%s %.3f' % kv for kv in out['coil_current_mean_A'].items()) + ' A']
        sync = out['synchronous_last_10pct']
        if sync is not None:
            lines.append('1x (last 10 %%, %.1f Hz)   orbit A %.3f um, B %.3f um%s; coil current '
                         'A %.4f A, B %.4f A' % (
                             sync['speed_hz'], 1e6 * sync['orbit_1x_m']['A'],
                             1e6 * sync['orbit_1x_m']['B'],
                             ' (%.2f e)' % (sync['orbit_1x_m']['A'] / unbalance)
                             if unbalance > 0 else '',
                             sync['current_1x_A']['A'], sync['current_1x_A']['B']))
    lines.append('saturated voltage         %.2f %% of steps' % (100 * out['saturated_fraction']))
    if out.get('injection_stopped'):
        lines.append('ISO 14839-3 sweep         STOPPED: %s' % out['injection_stopped']['text'])
    lines += protection_lines(out)
    integrity = out['bag_integrity']
    repeats = sum(i['duplicates'] - i['conflicting'] for i in integrity.values())
    steps = '%d steps of each topic%s%s' % (
        out['steps_recorded'], '; INCOMPLETE: ' + '; '.join(lost) if lost else ', none missing',
        '; %d repeated messages kept as received' % repeats if repeats else '')
    if out['bag'] is None:                  # a study's case: recorded in memory alone
        lines.append('recorded (no bag)         %s' % steps)
    else:
        lines.append('bag                       %s; %.1f MB (%.1f MB expected)' % (
            steps, out['bag_bytes'] / 1e6, out['bag_expected_bytes'] / 1e6))
    if out['foreign']:
        lines.append('not the stack\'s messages  %s (kept in the bag as received, not used)'
                     % out['foreign'])
    lines.append('result                    %s' % verdict(out, fault, stopped, lost))
    return '\n'.join(lines)
