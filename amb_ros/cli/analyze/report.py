"""amb-analyze report RUN: a commissioning report of a run as one self-contained HTML
page (figures embedded as PNG data), computed apart from drawn: ``report_data``
gathers the figures of merit, ``render_html`` lays them out.

Per swept axis the measured and computed |S| with the ISO 14839-3 zone lines and
verdict; every axis's computed margins, and over the speed range the acceptance
judges; the identified ks and ki against the model's;
the ISO 14839-2 orbit zone; the 1x (unbalance) response; the trips, faults and a
stopped sweep; where the machine is not its model.
"""
import base64
import html
import io
import json
import os
from argparse import Namespace

import numpy as np

from amb_ros.cli.analyze.sensitivity import COHERENCE, coherence_arg
from amb_ros.config import ConfigError


def report_data(run, coherence=COHERENCE):
    """The report's content of run folder ``run`` as a dict (JSON-able but the curves)."""
    from amb_ros import stack
    from amb_ros.analysis.margins import frequency_grid, margins
    from amb_ros.cli.analyze.identify import identify
    from amb_ros.cli.analyze.sensitivity import measure_sensitivity, recorded_sweep, run_config
    cfg = run_config(run)
    summary = {}
    path = os.path.join(run, 'summary.json')
    if os.path.isfile(path):
        with open(path) as f:
            summary = json.load(f)
    result = 'result: no summary.txt in the run'
    path = os.path.join(run, 'summary.txt')
    if os.path.isfile(path):
        with open(path) as f:
            result = next((ln.strip() for ln in f if ln.startswith('result')), result)
    p = cfg['plant']
    speed = p['spin.speed']
    out = {'run': os.path.abspath(run), 'summary': summary, 'result': ' '.join(result.split()),
           'speed_rad_s': speed,
           'zone_limits': cfg['monitor']['sensitivity_zone_limits'],
           'machine_vs_model': [{'node': n, 'parameter': k, 'model': a, 'machine': b}
                                for n, k, a, b in stack.machine_differences(cfg)]}
    # the model's loops (the controllers' parameters, the model's probes) at the run's speed
    lps = stack.loops_as_run(cfg['axial_controller'], cfg['radial_controller'], speed,
                             cfg['sensors'], substeps=p['substeps'])
    f = frequency_grid(p['dt'])
    out['margins'], out['curves'] = [], {'f': f}
    for key in ('axial', 'radial'):
        lp = lps[key]
        for m in margins(lp, out['zone_limits'], f):
            out['margins'].append(m)
            if m['stable']:
                i = lp.axes.index(('z', 'xa', 'ya', 'xb', 'yb').index(m['axis']))
                out['curves'][m['axis']] = lp.S(f)[:, i, i]
    out['speeds'] = _over_speed(cfg, out['zone_limits'], f)
    swept = any(cfg[k]['injection.axis'] for k in ('axial_controller', 'radial_controller'))
    out['sweep'] = out['identified'] = None
    out['notes'] = []
    if swept:
        try:
            rec = recorded_sweep(run, cfg=cfg)        # the bag read once for both
            out['sweep'], _ = measure_sensitivity(Namespace(
                measure=run, bag=None, speed=None, png=None, coherence=coherence), rec)
        except ConfigError as e:
            out['notes'].append('sweep: %s' % e)
        if out['sweep'] is not None:
            try:
                ident = identify(run, None, coherence, sweep=rec)
                ident['S_identified'] = _identified_curve(cfg, ident, f)
                out['identified'] = ident
            except (ConfigError, ValueError) as e:
                out['notes'].append('identification: %s' % e)
    else:
        out['notes'].append('no sweep in this run (injection.axis unset): the sensitivity '
                            'shown is the computed one only')
    out['flight'] = summary.get('flight_recorder') or []
    return out


def _identified_curve(cfg, ident, f):
    from amb_ros.cli.analyze.identify import BearingModel
    key = 'axial_controller' if ident['bearing'] == 'axial_bearing' else 'radial_controller'
    model = BearingModel(cfg, key, ident['axis'], ident['speed_rad_s'])
    return model.S(model.set_identified(ident), f)


def _over_speed(cfg, limits, f):
    """The margin over the radial controller's ``margin.speed_range`` (its
    ``margin.speed_points`` speeds, the loops as run: ``analysis.speedmap``), as the
    acceptance judges it; None where the range is the rest alone."""
    from amb_ros import stack
    from amb_ros.analysis.speedmap import margins_over_speed
    from amb_ros.stack.acceptance import judged_speeds
    p = cfg['plant']
    speeds = judged_speeds(cfg['radial_controller'], False)
    if len(speeds) < 2:
        return None
    return margins_over_speed(lambda w: stack.loops_as_run(
        cfg['axial_controller'], cfg['radial_controller'], w, cfg['sensors'],
        substeps=p['substeps']), speeds, limits, f)


# ------------------------------------------------------------------ figures

def _png(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format='png', dpi=100)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode('ascii')


def figures(d):
    """{name: base64 PNG} of the report's figures."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from amb_ros.analysis.margins import draw_zone_limits
    f = d['curves']['f']
    out = {}
    sw = d['sweep']
    if sw is not None:
        ax_name = sw['axis']
        fig, ax = plt.subplots(figsize=(8.5, 4.2))
        if ax_name in d['curves']:
            ax.semilogx(f, 20 * np.log10(np.abs(d['curves'][ax_name])), label='computed (model)')
        if d['identified'] is not None:
            ax.semilogx(f, 20 * np.log10(np.abs(d['identified']['S_identified'])), '--',
                        label='computed (identified machine)')
        good = [q for q in sw['points'] if q['trusted']]
        weak = [q for q in sw['points'] if not q['trusted']]
        ax.semilogx([q['f_hz'] for q in good], [20 * np.log10(q['measured']) for q in good],
                    'o', label='measured')
        if weak:
            ax.semilogx([q['f_hz'] for q in weak], [20 * np.log10(q['measured']) for q in weak],
                        'x', color='grey', label='measured, low coherence')
        draw_zone_limits(ax, f[0], d['zone_limits'])
        ax.set_ylim(-30.0, 20 * np.log10(d['zone_limits'][-1]) + 4.0)
        ax.set_xlabel('f [Hz]')
        ax.set_ylabel('|S| %s [dB]' % ax_name)
        ax.set_title('ISO 14839-3 sensitivity of %s: measured and computed' % ax_name)
        ax.grid(alpha=0.3, which='both')
        ax.legend(fontsize=8)
        fig.tight_layout()
        out['sweep'] = _png(fig)
    fig, ax = plt.subplots(figsize=(8.5, 4.2))
    for name, S in d['curves'].items():
        if name != 'f':
            ax.semilogx(f, 20 * np.log10(np.abs(S)), label=name)
    draw_zone_limits(ax, f[0], d['zone_limits'])
    ax.set_xlabel('f [Hz]')
    ax.set_ylabel('|S| [dB]')
    ax.set_title('computed sensitivity of every axis (the model, %.0f rad/s)' % d['speed_rad_s'])
    ax.grid(alpha=0.3, which='both')
    ax.legend(fontsize=8, ncol=5)
    fig.tight_layout()
    out['all_axes'] = _png(fig)
    if d.get('speeds'):
        from amb_ros.analysis.speedmap import speed_map_plot
        buf = io.BytesIO()
        speed_map_plot(buf, d['speeds'], d['zone_limits'])
        out['speeds'] = base64.b64encode(buf.getvalue()).decode('ascii')
    for name in ('orbit', 'positions', 'voltages'):
        path = os.path.join(d['run'], 'plots', name + '.png')
        if os.path.isfile(path):
            with open(path, 'rb') as fh:
                out['run_' + name] = base64.b64encode(fh.read()).decode('ascii')
    out['flight'] = []
    for c in d.get('flight') or []:
        path = os.path.join(d['run'], 'trips', os.path.basename(str(c.get('png', ''))))
        if os.path.isfile(path):
            with open(path, 'rb') as fh:
                out['flight'].append((c, base64.b64encode(fh.read()).decode('ascii')))
    return out


# ------------------------------------------------------------------ the page

CSS = """body{font-family:sans-serif;max-width:60em;margin:1em auto;color:#222}
h1{font-size:1.5em}h2{font-size:1.15em;border-bottom:1px solid #ccc;margin-top:1.6em}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .6em;
text-align:right}th{background:#f2f2f2}td.l,th.l{text-align:left}
.zone{font-weight:bold;padding:0 .4em;border-radius:.3em}.A{background:#b7e4b7}
.B{background:#f3e59a}.C{background:#f5b971}.D{background:#ef8a8a}
.verdict{font-size:1.1em;padding:.4em .8em;display:inline-block;border-radius:.3em}
.ok{background:#b7e4b7}.bad{background:#ef8a8a}img{max-width:100%}.note{color:#555}"""


def _e(x):
    return html.escape(str(x))


def _zone(z):
    return '<span class="zone %s">%s</span>' % (_e(z), _e(z))


def _num(v, fmt='%.3g'):
    return '-' if v is None else fmt % v


def _speed_section(add, d, figs):
    """The margin over the speed range: per speed the worst axis, its peak and zone."""
    from amb_ros.analysis.speedmap import RPM, first_lost, worst
    add('<h3 id="speeds">Over the speed range</h3>')
    rows = d.get('speeds')
    if not rows:
        add('<p class="note">the run does not spin (margin.speed_range is the rest '
            'alone): the margins above are the whole range</p>')
        return
    add('<table id="speed_margins"><tr><th>speed [rpm]</th><th>worst axis</th>'
        '<th>peak |S|</th><th>zone</th></tr>')
    for r in rows:
        m = worst(r['axes'])
        add('<tr><td>%.0f</td><td>%s</td><td>%s</td><td>%s</td></tr>' % (
            r['speed_rad_s'] * RPM, _e(m['axis']), '%.2f' % m['peak'] if m['stable']
            else 'UNSTABLE', _zone(m['zone']) if m['stable'] else _zone('D')))
    add('</table>')
    lost = first_lost(rows, d['zone_limits'][1])
    add('<p>%s</p>' % ('the margin holds over the range' if lost is None else
                       'the margin is lost from %.0f rpm on (axis %s)' % (
                           lost[0] * RPM, _e(lost[1]['axis']))))
    add('<img alt="peak sensitivity over the speed range" src="data:image/png;base64,%s">'
        % figs['speeds'])


def render_html(d, figs):
    """The report page (one string, no external resource)."""
    sm = d['summary']
    rows = []
    add = rows.append
    add('<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        '<title>amb_ros commissioning report</title><style>%s</style></head><body>' % CSS)
    add('<h1>Commissioning report</h1><p class="note">%s</p>' % _e(d['run']))
    ok = sm.get('ok')
    add('<p><span id="verdict" class="verdict %s">%s</span></p>' % (
        'ok' if ok else 'bad', _e(d['result'])))
    if d['machine_vs_model']:
        add('<h2>The machine against its model</h2><table><tr><th class="l">parameter</th>'
            '<th>model</th><th>machine</th></tr>')
        for m in d['machine_vs_model']:
            add('<tr><td class="l">%s %s</td><td>%.6g</td><td>%.6g</td></tr>' % (
                _e(m['node']), _e(m['parameter']), m['model'], m['machine']))
        add('</table>')
    add('<h2 id="sensitivity">Sensitivity (ISO 14839-3)</h2>')
    sw = d['sweep']
    if sw is not None:
        from amb_ros.analysis.margins import zone
        lim = d['zone_limits']
        add('<table id="sweep-verdict"><tr><th class="l">axis %s</th><th>peak |S|</th>'
            '<th>at [Hz]</th><th>zone</th></tr>' % _e(sw['axis']))
        add('<tr><td class="l">measured</td><td>%.3f</td><td>%.1f</td><td>%s</td></tr>' % (
            sw['measured_peak'], sw['measured_peak_hz'], _zone(zone(sw['measured_peak'], lim))))
        add('<tr><td class="l">computed</td><td>%.3f</td><td>%.1f</td><td>%s</td></tr>' % (
            sw['computed_peak'], sw['computed_peak_hz'], _zone(zone(sw['computed_peak'], lim))))
        add('</table>')
        for w in sw['warnings']:
            add('<p class="note">warning: %s</p>' % _e(w))
        add('<img alt="measured and computed sensitivity" src="data:image/png;base64,%s">'
            % figs['sweep'])
    add('<table id="margins"><tr><th class="l">axis</th><th>peak |S|</th><th>at [Hz]</th>'
        '<th>gain margin [dB]</th><th>gain-reduction margin [dB]</th><th>phase margin '
        '[deg]</th><th>zone</th></tr>')
    for m in d['margins']:
        if not m['stable']:
            add('<tr><td class="l">%s</td><td colspan="6">UNSTABLE (spectral radius %.4f)'
                '</td></tr>' % (_e(m['axis']), m['spectral_radius']))
            continue
        add('<tr><td class="l">%s</td><td>%.2f</td><td>%.1f</td><td>%s</td><td>%s</td>'
            '<td>%s</td><td>%s</td></tr>' % (
                _e(m['axis']), m['peak'], m['f_peak_hz'], _num(m['gain_margin_db'], '%.1f'),
                _num(m['gain_reduction_margin_db'], '%.1f'), _num(m['phase_margin_deg'], '%.1f'),
                _zone(m['zone'])))
    add('</table><img alt="computed sensitivity of every axis" '
        'src="data:image/png;base64,%s">' % figs['all_axes'])
    _speed_section(add, d, figs)
    idf = d['identified']
    add('<h2 id="identification">Identified parameters</h2>')
    if idf is not None:
        add('<table id="identified"><tr><th class="l">%s, axis %s</th><th>identified</th>'
            '<th>95 %%</th><th>model</th><th>difference</th></tr>' % (
                _e(idf['bearing']), _e(idf['axis'])))
        for name, unit, key in (('ks', 'N/m', 'ks_N_m'), ('ki', 'N/A', 'ki_N_A')):
            v, m = idf[key], idf['model_' + key]
            add('<tr><td class="l">%s [%s]</td><td>%.5g</td><td>&plusmn; %.3g</td><td>%.5g'
                '</td><td>%+.2f %%</td></tr>' % (name, unit, v, idf[key.replace(
                    '_N', '_ci95_N')], m, 100 * (v / m - 1)))
        if idf.get('probe_gain') is not None:
            g, g0 = idf['probe_gain'], idf['model_probe_gain']
            add('<tr><td class="l">probe gain (%s)</td><td>%.5g</td><td>&plusmn; %.3g</td>'
                '<td>%.5g</td><td>%+.2f %%</td></tr>' % (
                    'at rest' if idf['probe_gain_from'] == 'rest' else 'sweep', g,
                    idf['probe_gain_ci95'], g0, 100 * (g / g0 - 1)))
        b = idf.get('bending_mode')
        if b:
            for label, v, half, m in (('first bending mode [Hz]', b['frequency_hz'],
                                       b['frequency_ci95_hz'], b['model_frequency_hz']),
                                      ('its modal damping', b['modal_damping'],
                                       b['modal_damping_ci95'], b['model_modal_damping'])):
                add('<tr><td class="l">%s</td><td>%.5g</td><td>&plusmn; %.3g</td><td>%.5g'
                    '</td><td>%+.2f %%</td></tr>' % (label, v, half, m, 100 * (v / m - 1)))
        if idf.get('delay_samples') is not None:
            add('<tr><td class="l">probe delay [samples]</td><td>%d</td><td>exact</td>'
                '<td>%d</td><td></td></tr>' % (idf['delay_samples'],
                                               idf['model_delay_samples']))
        add('</table><p class="note">fitted to %d points of coherence &ge; %g; the '
            'identified loop explains <b id="fit-quality">%.1f %%</b> of the measured '
            'sensitivity (the model: %.1f %%; 100 (1 - |S<sub>m</sub> - S| / '
            '|S<sub>m</sub> - mean|)); overlay %s</p>' % (
                idf['points'], idf['coherence_threshold'], idf['fit_percent'],
                idf['model_fit_percent'], _e(idf.get('overlay', '-'))))
        for u in idf.get('not_identifiable', ()):
            add('<p class="note">not identifiable from this run: %s (%s)</p>' % (
                _e(u['parameter']), _e(u['why'])))
    else:
        add('<p class="note">no identification (no sweep with enough trusted points)</p>')
    add('<h2 id="orbit">Orbit (ISO 14839-2)</h2>')
    if sm.get('iso_zone'):
        pk = sm.get('peak_orbit_m') or {}

        def num(x):                       # a summary's null (not computed) is NaN here
            return np.nan if x is None else x
        add('<p>peak orbit at the setpoint: A %.2f um, B %.2f um, z %.2f um: %.1f %% of the '
            'clearance, zone %s</p>' % (1e6 * num(pk.get('A')), 1e6 * num(pk.get('B')),
                                        1e6 * num(pk.get('z')),
                                        100 * num(sm.get('peak_over_clearance')),
                                        _zone(sm['iso_zone'])))
    else:
        add('<p class="note">no orbit zone in the summary</p>')
    if 'run_orbit' in figs:
        add('<img alt="orbit" src="data:image/png;base64,%s">' % figs['run_orbit'])
    add('<h2 id="unbalance">Unbalance response (1x)</h2>')
    sync = sm.get('synchronous_last_10pct')
    if sync:
        add('<p>at %.1f Hz: orbit A %.3f um, B %.3f um; coil current A %.4f A, B %.4f A</p>' % (
            sync['speed_hz'], 1e6 * sync['orbit_1x_m']['A'], 1e6 * sync['orbit_1x_m']['B'],
            sync['current_1x_A']['A'], sync['current_1x_A']['B']))
    else:
        add('<p class="note">not at speed in the last 10 %% of the run (%.0f rad/s final): no '
            '1x response</p>' % d['speed_rad_s'])
    add('<h2 id="trips">Trips, faults and the sweep</h2><ul>')
    events = [('trip', t.get('text') or t.get('rule')) for t in sm.get('trips') or []]
    events += [('fault', f['text']) for f in sm.get('faults_injected') or []]
    if sm.get('injection_stopped'):
        events.append(('sweep stopped', sm['injection_stopped']['text']))
    for kind, text in events:
        add('<li><b>%s</b>: %s</li>' % (_e(kind), _e(text)))
    if not events:
        add('<li>none: no trip, no fault, the sweep ran to its end</li>')
    add('</ul>')
    for c, png in figs.get('flight', ()):
        add('<p>flight recorder, %s at t = %.4f s: the bag <code>trips/%s</code></p>'
            '<img alt="flight recorder: %s" src="data:image/png;base64,%s">' % (
                _e(c.get('rule')), c.get('t_s', np.nan), _e(os.path.basename(str(
                    c.get('bag', '')))), _e(c.get('reason')), png))
    for n in d['notes']:
        add('<p class="note">%s</p>' % _e(n))
    if 'run_positions' in figs:
        add('<h2>The run</h2><img alt="positions" src="data:image/png;base64,%s">'
            % figs['run_positions'])
    # what a browser made of the page: the images it decoded (read by the test)
    add('<script>window.addEventListener("load",function(){var i=[].slice.call('
        'document.images);document.body.setAttribute("data-images",i.filter(function(x){'
        'return x.complete&&x.naturalWidth>0;}).length+"/"+i.length);});</script>')
    add('</body></html>')
    return '\n'.join(rows)


def cmd_report(a):
    """amb-analyze report RUN [--out DIR]: RUN/report.html (or DIR/report.html)."""
    d = report_data(a.run, coherence_arg(a.coherence))
    page = render_html(d, figures(d))
    out_dir = a.out or a.run
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, 'report.html')
    with open(path + '.tmp', 'w') as f:
        f.write(page)
    os.replace(path + '.tmp', path)
    res = {'report': path, 'bytes': len(page), 'ok': bool(d['summary'].get('ok')),
           'sweep_axis': (d['sweep'] or {}).get('axis'),
           'identified': None if d['identified'] is None else {
               k: d['identified'].get(k) for k in (
                   'ks_N_m', 'ki_N_A', 'model_ks_N_m', 'model_ki_N_A', 'probe_gain',
                   'delay_samples', 'fit_percent', 'model_fit_percent', 'reused')}}
    return res, lambda o: 'report: %s (%d kB)' % (o['report'], o['bytes'] // 1024)
