"""amb-analyze identify RUN: the swept bearing's ks and ki, the probes' gain and delay
fitted to the sensitivity measured in a run (analysis.identify), against the model's,
with the fit quality and a params overlay of the identified machine for redoing the
analyses on it."""
import math
import os

import numpy as np

from amb_ros.analysis.identify import Z95
from amb_ros.cli.analyze.sensitivity import COHERENCE, coherence_arg
from amb_ros.config import ConfigError
from amb_ros.errors import ParameterError

AXES = ('z', 'xa', 'ya', 'xb', 'yb')
MAX_DELAY = 3                       # probe delays tried [samples]
CORRELATED = 0.95                   # a probe gain this correlated with k or g0 is not seen
BENDING = ('shaft.E', 'shaft.modal_damping')
BEND_GRID = np.linspace(0.8, 1.2, 41)   # the first bending mode tried at these shares


def sweep_of(run, bag=None, coherence=COHERENCE, sweep=None, cfg=None):
    """(cfg, controller key, axis, {f: (S, coherence)} trusted, excluded [(f, why)]) of
    a recorded sweep: the run folder's params.yaml (or ``cfg``, read from it already)
    and its bag's amb/injection (``sweep``: what ``recorded_sweep`` read of them
    already)."""
    from amb_ros.cli.analyze.sensitivity import recorded_sweep, synchronous_lines
    cfg, key, axis, meas = sweep or recorded_sweep(run, bag, cfg=cfg)
    at_speed = synchronous_lines(cfg, key, meas, cfg['plant']['spin.speed'])
    good, excluded = {}, []
    for f, (S, coh) in sorted(meas.items()):
        if f in at_speed:
            excluded.append((f, 'at the running speed'))
        elif coh < coherence:
            excluded.append((f, 'coherence %.3f' % coh))
        else:
            good[f] = (S, coh)
    return cfg, key, axis, good, excluded


class BearingModel:
    """S of the swept axis for candidate ``values`` of the plant's free parameters
    ``names`` (the swept bearing pair's magnet constant and gap; with ``with_bending``
    the shaft's modulus and modal damping too), then optionally the probe gain (else
    ``gain0``), with the probes' ``delay`` [samples]; everything else the model's (the
    controllers' parameters: what the run's laws were designed on), the laws as run."""

    def __init__(self, cfg, key, axis, speed):
        from amb_ros.stack import build_law, setpoints_of
        self.axial = key == 'axial_controller'
        self.pair = 'axial_bearing' if self.axial else 'radial_bearing'
        self.p = dict(cfg[key])                       # the model's shared values
        self.flexible = self.p.get('rotor.model') == 'flexible'
        self.names = (self.pair + '.k', self.pair + '.gap')
        self.sensor_p = cfg['sensors']                # the model's probes, not the truth
        self.gain0, self.delay0 = (self.sensor_p['position.gain'],
                                   self.sensor_p['position.delay'])
        self.delay = self.delay0
        self._sensors = {}
        self.sm = self.sensors(self.gain0)
        self.law = build_law(cfg[key], self.axial)
        self.sp = setpoints_of(cfg['axial_controller'], cfg['radial_controller'])
        self.j = AXES.index(axis)
        self.speed = speed
        self.substeps = cfg['plant']['substeps']

    def with_bending(self):
        """The shaft's Young's modulus and modal damping free too (a flexible rotor)."""
        self.names = self.names[:2] + BENDING
        return self

    def x0(self):
        """The model's values of ``names``."""
        return tuple(float(self.p[n]) for n in self.names)

    def sensors(self, gain):
        """The model's SensorModel with this probe gain and the current ``delay``."""
        from amb_ros.stack import build_sensors
        key = (float(gain), self.delay)
        if key not in self._sensors:
            if len(self._sensors) > 64:
                self._sensors.clear()
            self._sensors[key] = build_sensors(dict(self.sensor_p, **{
                'position.gain': float(gain), 'position.delay': self.delay}))
        return self._sensors[key]

    def params(self, values):
        """PlantParams with ``values`` of ``names`` (any further value is the gain's)."""
        from amb_ros.stack import plant_params
        return plant_params(dict(self.p, **dict(zip(self.names, values))))

    def _gain(self, values):
        return values[len(self.names)] if len(values) > len(self.names) else self.gain0

    def _bias(self, pp):
        return [pp.axial.bias_voltage] + [pp.radial.bias_voltage] * 4

    def S(self, values, freqs):
        from amb_ros.analysis.sensitivity import loops
        pp = self.params(values)
        sm = self.sensors(self._gain(values))
        L = loops(pp, sm, self.law if self.axial else None,
                  None if self.axial else self.law, self.sp, self._bias(pp), self.p['dt'],
                  self.substeps, self.speed, sm.interp, compiled=True)[
                      'axial' if self.axial else 'radial']
        i = L.axes.index(self.j)
        return L.S(freqs)[:, i, i]

    def stiffness(self, values):
        """(ks, ki) of the swept axis at the operating point of this machine."""
        from amb_ros.analysis.identify import stiffness_at
        from amb_ros.analysis.sensitivity import _constant_spin
        from amb_ros.model.flexible import make_plant
        pp = self.params(values)
        plant = make_plant(_constant_spin(pp, self.speed))
        s0, _ = plant.operating_point(plant.probe_setpoints(self.sp, self.sm.interp),
                                      self._bias(pp))
        cur = plant.currents(s0)
        x = plant.positions(s0)[self.j]
        pair = pp.axial if self.axial else pp.radial
        return np.array(stiffness_at(pair, x, cur[2 * self.j], cur[2 * self.j + 1]))

    def bending(self, values):
        """(frequency [Hz], modal damping) of the free rotor's first bending mode."""
        fe = self.params(values).flexible
        w = [x for x in fe.omega if x > 1e-6]
        return np.array([w[0] / (2 * math.pi), fe.damping[list(fe.omega).index(w[0])]])

    def set_identified(self, o):
        """This model as ``identify`` left it: its values (``o['values']``), the probes'
        gain and delay where they were identified."""
        self.names = tuple(o['values'])
        if o['probe_gain'] is not None:
            self.gain0 = o['probe_gain']
        if o['delay_samples'] is not None:
            self.delay = o['delay_samples']
        return tuple(o['values'].values())


REST_STEPS = 10                     # readings at rest on the backup bearing used
REST_SHARE = 0.25                   # axes displaced by at least this share of the clearance


def rest_readings(bag, dt, steps=REST_STEPS):
    """{step: the probe readings (z, xa, ya, xb, yb)} of the run's first ``steps`` steps
    of ``dt`` [s] (the first message of each), read from the start of the bag only."""
    from pathlib import Path

    from rosbags.rosbag2 import Reader

    from amb_ros.bag import decoded, relative, typestore
    from amb_ros.interfaces import NAMES
    ts, out = typestore(), {}
    with Reader(Path(bag)) as r:
        conns = [c for c in r.connections if relative(c.topic) == NAMES['sensor_position']]
        for c, _, raw in r.messages(connections=conns):
            stamp, m = decoded(raw, c.msgtype, ts)[:2]
            if m is None or len(m.position) != 5:
                continue
            k = int(round(stamp * 1e-9 / dt)) if stamp >= 0 else -1
            if 0 <= k < steps:
                out.setdefault(k, list(m.position))
            if len(out) >= steps or k >= 10 * steps:
                break
    return out


def probe_gain_at_rest(cfg, bag):
    """(gain, 95 % half-width, axes used) of the position probes from their readings
    while the rotor rests on the backup bearing at the run's start (``initial:
    resting``), against where the model's geometry puts it there (the clearance along
    gravity): gain = sum r t / sum t^2 over the axes displaced by a quarter of the
    clearance or more (the probes' offsets as modelled); None where the run did not start
    at rest."""
    from amb_ros.stack import build_plant, build_sensors
    if cfg['plant']['initial'] != 'resting':
        return None
    got = rest_readings(bag, cfg['plant']['dt'])
    if len(got) < 3:
        return None
    plant, s0 = build_plant(dict(cfg['plant'], kernel='python'))
    ideal = build_sensors(dict(cfg['sensors'], **{
        'position.noise': 0.0, 'position.counts_per_metre': 0.0, 'position.gain': 1.0,
        'position.delay': 0, 'position.offset': 0.0, 'position.bandwidth': 0.0}))
    pos = plant.positions(s0)
    t = np.asarray(ideal.measure(pos, [0.0] * 5, [0.0] * 10)[0], dtype=float)
    c = np.array([plant.c_a] + [plant.c_r] * 4)
    use = [j for j in range(5) if abs(t[j]) >= REST_SHARE * c[j]]
    if not use:
        return None
    r = np.array([got[k] for k in sorted(got)], dtype=float)[:, use] - cfg['sensors'][
        'position.offset']
    tt = np.tile(t[use], (len(r), 1))
    g = float(np.sum(r * tt) / np.sum(tt * tt))
    resid = r - g * tt
    dof = max(resid.size - 1, 1)
    half = Z95 * math.sqrt(float(np.sum(resid ** 2)) / dof / float(np.sum(tt * tt)))
    return g, half, [AXES[j] for j in use]


def _fit_loop(model, fs, meas, x0, max_delay, fit_gain):
    """(fit, the probe delay, whether it stands, {delay: residual}, why the probe gain
    was not seen or None): the delay of least residual over 0..max_delay (k and g0
    fitted at each), then (``fit_gain``) k, g0 and the probe gain fitted at it; the gain
    left at the model's where its interval or its correlation says the sweep cannot tell
    it from the magnets."""
    from amb_ros.analysis.identify import best_choice, fit_sensitivity, identifiable
    fits, residuals = {}, {}
    for d in range(max_delay + 1):
        model.delay = d
        try:
            fits[d] = fit_sensitivity(fs, meas, model.S, x0, model.names)
            residuals[d] = fits[d].residual_rms
        except ParameterError:             # no machine near the model explains it
            residuals[d] = math.inf
    if not fits:
        raise ConfigError('no magnet constant and gap near the model\'s explain the sweep '
                          'with a probe delay of 0..%d samples' % max_delay)
    delay, stands = best_choice(residuals)
    if model.delay0 not in fits:
        stands = True                      # no machine fits the model's delay: the best
    model.delay = delay if stands else model.delay0
    two = fits[model.delay]
    if not fit_gain:
        return two, delay, stands, residuals, None
    n = len(model.names)
    try:
        three = fit_sensitivity(fs, meas, model.S, tuple(two.values) + (model.gain0,),
                                model.names + ('position.gain',))
    except ParameterError as e:          # it wandered off the machine trading gain for gap
        return two, delay, stands, residuals, 'the fit with it leaves the machine (%s)' % (
            e.name,)
    vals, half = three.derived(lambda v: v)
    g, dg = vals[n], half[n]
    rho = three.correlation()
    worst = float(np.max(np.abs(rho[n, :2])))
    if not identifiable(g, dg) or worst > CORRELATED:
        return two, delay, stands, residuals, (
            'it trades with the magnets (correlation %.3f with %s, 95 %% interval +-%.1f %%): '
            'a sweep of S sees their product with ki' % (
                worst, 'the gap' if abs(rho[n, 1]) >= abs(rho[n, 0]) else 'k',
                100 * dg / g))
    return three, delay, stands, residuals, None


def _bending_start(model, fs, meas):
    """The model's values with the shaft's modulus set where the first bending mode
    explains the sweep best over BEND_GRID of the model's frequency (the modes scale
    with the square root of the modulus): a start the local fit cannot miss."""
    x0 = list(model.x0())
    E0, best = x0[2], None
    for share in BEND_GRID:
        x = x0[:2] + [E0 * share ** 2, x0[3]]
        try:
            r = float(np.linalg.norm((model.S(x, fs) - meas) / np.abs(meas)))
        except ParameterError:
            continue
        if best is None or r < best[0]:
            best = (r, x)
    return tuple(best[1]) if best is not None else tuple(x0)


def identify(run, bag=None, coherence=COHERENCE, speed=None, sweep=None, max_delay=MAX_DELAY):
    """The identification of ``run``'s swept bearing and probes as a dict (see
    ``cmd_identify``); ``sweep``: what ``recorded_sweep`` read of the run already (its
    config as the caller changed it, if it did). The one kept in the run folder when its
    inputs have not changed since (``cli.analyze.identified``: then ``reused`` names
    the file), else made and kept."""
    from amb_ros.cli.analyze import identified
    from amb_ros.cli.analyze.sensitivity import run_config
    cfg = sweep[0] if sweep is not None else run_config(run)
    stamp = identified.key_of(run, bag or os.path.join(run, 'bag'),
                              (coherence, speed, max_delay), cfg)
    kept = identified.load(run, stamp)
    if kept is not None:
        return kept
    out = _identify(run, bag, coherence, speed, sweep, max_delay, cfg)
    identified.keep(run, stamp, out)
    return out


def _identify(run, bag, coherence, speed, sweep, max_delay, cfg):
    from amb_ros.analysis.identify import IDENTIFIABLE, fit_percent, identifiable
    cfg, key, axis, good, excluded = sweep_of(run, bag, coherence, sweep, cfg)
    if len(good) < 3:
        raise ConfigError('%s: %d trusted sweep points (coherence >= %g): at least 3 are needed '
                          'to fit the loop' % (run, len(good), coherence))
    speed = cfg['plant']['spin.speed'] if speed is None else speed
    model = BearingModel(cfg, key, axis, speed)
    rest = probe_gain_at_rest(cfg, bag or os.path.join(run, 'bag'))
    if rest is not None:                   # calibrated at rest: the sweep fits the magnets
        model.gain0 = rest[0]
    fs = sorted(good)
    meas = np.array([good[f][0] for f in fs])
    if model.flexible:
        model.with_bending()
    x_model = model.x0()
    x0 = _bending_start(model, fs, meas) if model.flexible else x_model
    fit, delay, delay_stands, residuals, gain_unseen = _fit_loop(model, fs, meas, x0,
                                                                 max_delay, rest is None)
    gain_seen = gain_unseen is None
    n = len(model.names)
    (ks, ki), (dks, dki) = fit.derived(model.stiffness)
    ks0, ki0 = model.stiffness(x_model)
    vals, half = fit.derived(lambda v: v)
    (k, g), (dk, dg) = vals[:2], half[:2]
    S_fit = model.S(fit.values, fs)
    model.delay = model.delay0
    S_model = model.S(x_model + (cfg['sensors']['position.gain'],), fs)
    unseen, bending = [], None
    if model.flexible:
        (f1, z1), (df1, dz1) = fit.derived(lambda v: model.bending(v[:n]))
        f0, z0 = model.bending(x_model)
        bending = {'frequency_hz': float(f1), 'frequency_ci95_hz': float(df1),
                   'modal_damping': float(z1), 'modal_damping_ci95': float(dz1),
                   'model_frequency_hz': float(f0), 'model_modal_damping': float(z0)}
        for what, v, d in (('bending frequency', f1, df1), ('bending damping', z1, dz1)):
            if not identifiable(v, d, IDENTIFIABLE):
                unseen.append({'parameter': what, 'why': 'its 95 %% interval is +-%.0f %% of '
                               'it: sweep closer to the mode' % (100 * d / v)})
    if not gain_seen:
        unseen.append({'parameter': 'probe gain', 'why': gain_unseen + ', and the run did '
                       'not start at rest on the backup bearing; ks and ki are those of the '
                       'probes as modelled'})
    if not delay_stands:
        unseen.append({'parameter': 'probe delay', 'why': 'no delay of 0..%d samples fits '
                       'clearly better than the next (residuals %s)' % (max_delay, ', '.join(
                           '%d: %.2g' % kv for kv in sorted(residuals.items())))})
    return {
        'run': run, 'axis': axis, 'bearing': model.pair, 'speed_rad_s': speed,
        'coherence_threshold': coherence, 'points': len(fs),
        'excluded': [{'f_hz': f, 'why': why} for f, why in excluded],
        'ks_N_m': ks, 'ks_ci95_N_m': dks, 'ki_N_A': ki, 'ki_ci95_N_A': dki,
        'model_ks_N_m': ks0, 'model_ki_N_A': ki0,
        'k': k, 'k_ci95': dk, 'gap_m': g, 'gap_ci95_m': dg,
        'model_k': x_model[0], 'model_gap_m': x_model[1],
        'values': {name: float(v) for name, v in zip(model.names, vals[:n])},
        'bending_mode': bending,
        'probe_gain': (rest[0] if rest is not None else float(vals[n])) if gain_seen
        else None,
        'probe_gain_ci95': (rest[1] if rest is not None else float(half[n])) if gain_seen
        else None,
        'probe_gain_from': None if not gain_seen else 'rest' if rest is not None else 'sweep',
        'probe_gain_axes': rest[2] if rest is not None else None,
        'model_probe_gain': cfg['sensors']['position.gain'],
        'delay_samples': delay if delay_stands else None, 'model_delay_samples': model.delay0,
        'delay_residuals': {str(d): r if math.isfinite(r) else None
                            for d, r in sorted(residuals.items())},
        'not_identifiable': unseen,
        'fit_percent': fit_percent(meas, S_fit), 'model_fit_percent': fit_percent(meas, S_model),
        'residual_rms': fit.residual_rms,
        'model_residual_rms': float(np.sqrt(np.mean(np.abs((S_model - meas) / meas) ** 2))),
        'evaluations': fit.nfev,
        'fit': [{'f_hz': f, 'measured': complex(a), 'identified': complex(b),
                 'model': complex(c)} for f, a, b, c in zip(fs, meas, S_fit, S_model)]}


def overlay_yaml(out):
    """The identified machine as a params overlay (for --config after the run's own): the
    bearing's magnet constant and gap, and the probes' gain and delay where the sweep saw
    them."""
    text = ('# amb-analyze identify %s: the %s identified from the sweep of %s\n'
            '# (ks %.6g N/m, ki %.6g N/A at the operating point; it explains %.1f %% of the\n'
            '# measured sensitivity); use it after the run\'s params:\n'
            '#   amb-analyze sensitivity --config %s/params.yaml --config THIS\n'
            '/**:\n  ros__parameters:\n    %s:\n      k: %.8g\n      gap: %.8g\n' % (
                out['run'], out['bearing'], out['axis'], out['ks_N_m'], out['ki_N_A'],
                out['fit_percent'], out['run'], out['bearing'], out['k'], out['gap_m']))
    if out.get('bending_mode'):
        text += '    shaft:\n      E: %.8g\n      modal_damping: %.8g\n' % (
            out['values']['shaft.E'], out['values']['shaft.modal_damping'])
    probes = []
    if out['probe_gain'] is not None:
        probes.append('      gain: %.8g\n' % out['probe_gain'])
    if out['delay_samples'] is not None:
        probes.append('      delay: %d\n' % out['delay_samples'])
    if probes:
        text += '/**/sensors:\n  ros__parameters:\n    position:\n' + ''.join(probes)
    return text


def merged_overlay(outs):
    """One overlay of several runs' identifications, a bearing each: every bearing's k
    and gap, the shaft and the probes from the first run that saw them."""
    bearings = ''.join('    %s:\n      k: %.8g\n      gap: %.8g\n' % (
        o['bearing'], o['k'], o['gap_m']) for o in outs)
    head = ''.join('# amb-analyze identify: the %s from the sweep of %s in %s (%.1f %% '
                   'explained)\n' % (o['bearing'], o['axis'], o['run'], o['fit_percent'])
                   for o in outs)
    text = head + '/**:\n  ros__parameters:\n' + bearings
    bend = next((o for o in outs if o.get('bending_mode')), None)
    if bend is not None:
        text += '    shaft:\n      E: %.8g\n      modal_damping: %.8g\n' % (
            bend['values']['shaft.E'], bend['values']['shaft.modal_damping'])
    gain = next((o['probe_gain'] for o in outs if o['probe_gain'] is not None), None)
    delay = next((o['delay_samples'] for o in outs if o['delay_samples'] is not None), None)
    probes = ([] if gain is None else ['      gain: %.8g\n' % gain]) + (
        [] if delay is None else ['      delay: %d\n' % delay])
    if probes:
        text += '/**/sensors:\n  ros__parameters:\n    position:\n' + ''.join(probes)
    return text


def cmd_identify(a):
    """amb-analyze identify RUN [RUN ...] [--out YAML] [--json]: each run's swept bearing
    (one run per bearing), in one overlay."""
    if not 0 <= a.max_delay <= 50:
        raise ParameterError('--max-delay', a.max_delay, '0 to 50 samples')
    runs = [a.run] if isinstance(a.run, str) else list(a.run)
    if len(runs) > 1 and a.bag:
        raise ParameterError('--bag', a.bag, 'only with one RUN (each run\'s own bag/ is read)')
    outs = [identify(r, a.bag, coherence_arg(a.coherence), max_delay=a.max_delay)
            for r in runs]
    seen = {}
    for o in outs:
        if o['bearing'] in seen:
            raise ParameterError('RUN', o['run'], 'one run per bearing: %s and %s both swept '
                                 'the %s' % (seen[o['bearing']], o['run'], o['bearing']))
        seen[o['bearing']] = o['run']
    path = a.out or os.path.join(runs[0], 'identified.yaml')
    with open(path + '.tmp', 'w') as f:
        f.write(overlay_yaml(outs[0]) if len(outs) == 1 else merged_overlay(outs))
    os.replace(path + '.tmp', path)
    if len(outs) == 1:
        outs[0]['overlay'] = path
        return outs[0], text
    return {'runs': outs, 'overlay': path}, lambda o: '\n\n'.join(
        [text(dict(x, overlay=o['overlay'])) for x in o['runs']])


def text(o):
    pct = lambda a, b: 100.0 * (a / b - 1.0)
    lines = ['identified from the sweep of %s in %s (%d points, coherence >= %g; relative '
             'residual %.2g, the model\'s %.2g)' % (
                 o['axis'], o['run'], o['points'], o['coherence_threshold'],
                 o['residual_rms'], o['model_residual_rms']),
             '              identified (95 %)              model         difference',
             'ks [N/m]   %12.5g +- %-10.3g  %12.5g    %+6.2f %%' % (
                 o['ks_N_m'], o['ks_ci95_N_m'], o['model_ks_N_m'],
                 pct(o['ks_N_m'], o['model_ks_N_m'])),
             'ki [N/A]   %12.5g +- %-10.3g  %12.5g    %+6.2f %%' % (
                 o['ki_N_A'], o['ki_ci95_N_A'], o['model_ki_N_A'],
                 pct(o['ki_N_A'], o['model_ki_N_A'])),
             '%s: k %.5g (model %.5g), gap %.5g m (model %.5g m)' % (
                 o['bearing'], o['k'], o['model_k'], o['gap_m'], o['model_gap_m'])]
    if o['probe_gain'] is not None:
        lines.append('probe gain %12.5g +- %-10.3g  %12.5g    %+6.2f %%  (%s)' % (
            o['probe_gain'], o['probe_gain_ci95'], o['model_probe_gain'],
            pct(o['probe_gain'], o['model_probe_gain']),
            'at rest on the backup bearing, axes %s' % ', '.join(o['probe_gain_axes'])
            if o['probe_gain_from'] == 'rest' else 'from the sweep'))
    if o['delay_samples'] is not None:
        lines.append('probe delay %d samples (the model: %d)' % (o['delay_samples'],
                                                               o['model_delay_samples']))
    b = o.get('bending_mode')
    if b:
        lines.append('first bending mode (free rotor): %.2f +- %.2f Hz (model %.2f, %+.2f %%), '
                     'modal damping %.4f +- %.4f (model %.4f)' % (
                         b['frequency_hz'], b['frequency_ci95_hz'], b['model_frequency_hz'],
                         pct(b['frequency_hz'], b['model_frequency_hz']), b['modal_damping'],
                         b['modal_damping_ci95'], b['model_modal_damping']))
    for u in o['not_identifiable']:
        lines.append('not identifiable from this sweep: %s (%s)' % (u['parameter'], u['why']))
    lines.append('fit quality: the identified loop explains %.1f %% of the measured '
                 'sensitivity of %s, the model %.1f %% (100 (1 - |S_m - S| / |S_m - mean|))' % (
                     o['fit_percent'], o['axis'], o['model_fit_percent']))
    for e in o['excluded']:
        lines.append('excluded %g Hz: %s' % (e['f_hz'], e['why']))
    lines.append('overlay: %s' % o['overlay'])
    if o.get('reused'):
        lines.append('(the identification kept in %s: the run, the arguments and amb_ros '
                     'unchanged since it was made)' % o['reused'])
    return '\n'.join(lines)
