"""amb-analyze identify RUN: the swept bearing's ks and ki fitted to the sensitivity
measured in a run (analysis.identify), against the model's, with a params overlay
of the identified machine for redoing the analyses on it."""
import os

import numpy as np

from amb_ros.cli.analyze.sensitivity import COHERENCE, coherence_arg
from amb_ros.config import ConfigError

AXES = ('z', 'xa', 'ya', 'xb', 'yb')


def sweep_of(run, bag=None, coherence=COHERENCE, sweep=None):
    """(cfg, controller key, axis, {f: (S, coherence)} trusted, excluded [(f, why)]) of
    a recorded sweep: the run folder's params.yaml and its bag's amb/injection
    (``sweep``: what ``recorded_sweep`` read of them already)."""
    from amb_ros.cli.analyze.sensitivity import recorded_sweep, synchronous_lines
    cfg, key, axis, meas = sweep or recorded_sweep(run, bag)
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
    """S of the swept axis for a candidate magnet constant and gap of the swept bearing
    pair, everything else the model's (the controllers' parameters: what the run's laws
    were designed on), the laws as run."""

    def __init__(self, cfg, key, axis, speed):
        from amb_ros.stack import build_law, build_sensors, setpoints_of
        self.axial = key == 'axial_controller'
        self.pair = 'axial_bearing' if self.axial else 'radial_bearing'
        self.p = dict(cfg[key])                       # the model's shared values
        self.sm = build_sensors(cfg['sensors'])       # the model's probes, not the truth
        self.law = build_law(cfg[key], self.axial)
        self.sp = setpoints_of(cfg['axial_controller'], cfg['radial_controller'])
        self.j = AXES.index(axis)
        self.speed = speed
        self.substeps = cfg['plant']['substeps']

    def params(self, k, gap):
        from amb_ros.stack import plant_params
        return plant_params(dict(self.p, **{self.pair + '.k': k, self.pair + '.gap': gap}))

    def _bias(self, pp):
        return [pp.axial.bias_voltage] + [pp.radial.bias_voltage] * 4

    def S(self, values, freqs):
        from amb_ros.analysis.sensitivity import loops
        pp = self.params(*values)
        L = loops(pp, self.sm, self.law if self.axial else None,
                  None if self.axial else self.law, self.sp, self._bias(pp), self.p['dt'],
                  self.substeps, self.speed, self.sm.interp)['axial' if self.axial else 'radial']
        i = L.axes.index(self.j)
        return L.S(freqs)[:, i, i]

    def stiffness(self, values):
        """(ks, ki) of the swept axis at the operating point of this machine."""
        from amb_ros.analysis.identify import stiffness_at
        from amb_ros.analysis.sensitivity import _constant_spin
        from amb_ros.model.flexible import make_plant
        pp = self.params(*values)
        plant = make_plant(_constant_spin(pp, self.speed))
        s0, _ = plant.operating_point(plant.probe_setpoints(self.sp, self.sm.interp),
                                      self._bias(pp))
        cur = plant.currents(s0)
        pair = pp.axial if self.axial else pp.radial
        return np.array(stiffness_at(pair, s0[self.j], cur[2 * self.j], cur[2 * self.j + 1]))


def identify(run, bag=None, coherence=COHERENCE, speed=None, sweep=None):
    """The identification of ``run``'s swept bearing as a dict (see ``cmd_identify``);
    ``sweep``: what ``recorded_sweep`` read of the run already."""
    from amb_ros.analysis.identify import fit_sensitivity
    cfg, key, axis, good, excluded = sweep_of(run, bag, coherence, sweep)
    if len(good) < 3:
        raise ConfigError('%s: %d trusted sweep points (coherence >= %g): at least 3 are needed '
                          'to fit two parameters' % (run, len(good), coherence))
    speed = cfg['plant']['spin.speed'] if speed is None else speed
    model = BearingModel(cfg, key, axis, speed)
    fs = sorted(good)
    meas = np.array([good[f][0] for f in fs])
    mp = cfg[key]
    x0 = (mp[model.pair + '.k'], mp[model.pair + '.gap'])
    fit = fit_sensitivity(fs, meas, model.S, x0, ('k', 'gap'))
    (ks, ki), (dks, dki) = fit.derived(model.stiffness)
    ks0, ki0 = model.stiffness(x0)
    (k, g), (dk, dg) = fit.derived(lambda v: v)
    S_fit, S_model = model.S(fit.values, fs), model.S(x0, fs)
    return {
        'run': run, 'axis': axis, 'bearing': model.pair, 'speed_rad_s': speed,
        'coherence_threshold': coherence, 'points': len(fs),
        'excluded': [{'f_hz': f, 'why': why} for f, why in excluded],
        'ks_N_m': ks, 'ks_ci95_N_m': dks, 'ki_N_A': ki, 'ki_ci95_N_A': dki,
        'model_ks_N_m': ks0, 'model_ki_N_A': ki0,
        'k': k, 'k_ci95': dk, 'gap_m': g, 'gap_ci95_m': dg,
        'model_k': x0[0], 'model_gap_m': x0[1],
        'residual_rms': fit.residual_rms,
        'model_residual_rms': float(np.sqrt(np.mean(np.abs((S_model - meas) / meas) ** 2))),
        'evaluations': fit.nfev,
        'fit': [{'f_hz': f, 'measured': complex(a), 'identified': complex(b),
                 'model': complex(c)} for f, a, b, c in zip(fs, meas, S_fit, S_model)]}


def overlay_yaml(out):
    """The identified machine as a params overlay (for --config after the run's own)."""
    return ('# amb-analyze identify %s: the %s identified from the sweep of %s\n'
            '# (ks %.6g N/m, ki %.6g N/A at the operating point); use it after the run\'s\n'
            '# params: amb-analyze sensitivity --config %s/params.yaml --config THIS\n'
            '/**:\n  ros__parameters:\n    %s:\n      k: %.8g\n      gap: %.8g\n' % (
                out['run'], out['bearing'], out['axis'], out['ks_N_m'], out['ki_N_A'],
                out['run'], out['bearing'], out['k'], out['gap_m']))


def cmd_identify(a):
    """amb-analyze identify RUN [--out YAML] [--json]."""
    out = identify(a.run, a.bag, coherence_arg(a.coherence))
    path = a.out or os.path.join(a.run, 'identified.yaml')
    with open(path + '.tmp', 'w') as f:
        f.write(overlay_yaml(out))
    os.replace(path + '.tmp', path)
    out['overlay'] = path
    return out, text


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
    for e in o['excluded']:
        lines.append('excluded %g Hz: %s' % (e['f_hz'], e['why']))
    lines.append('overlay: %s' % o['overlay'])
    return '\n'.join(lines)
