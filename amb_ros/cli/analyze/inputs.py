"""What the amb-analyze commands share: the papers' parameter schemas, a config
section, the Starikov stack and the default configs."""

import numpy as np

from amb_ros.config import Schema, load_params_file, params_for
from amb_ros.errors import ParameterError

_pos = (lambda v: v > 0, '> 0')
_nonneg = (lambda v: v >= 0, '>= 0')

VORONKOV = Schema()
for _k, _d, _desc, _c in (
        ('kappa', 3.0, 'm l^2/(4J): 3 for a cylinder', _pos),
        ('h', 0.4, 'back-EMF damping b^2/(a R t_m)', _nonneg),
        ('T', 2.0, 'coil time constant L/(R t_m)', _pos),
        ('u_max', 1.0, 'symmetric saturation u+ = u- (dimensionless)', _pos),
        ('beta0', 10.0, 'amplifier gain of (3.5)', (lambda v: v > 0.5, '> 0.5')),
        ('grid', 201, 'region-of-attraction grid points per axis', (lambda v: 11 <= v <= 2001,
                                                                  '11..2001')),
        ('dt', 0.001, 'integration step of the transients (dimensionless)',
         (lambda v: 0 < v <= 0.05, '(0, 0.05]'))):
    VORONKOV.add('voronkov.' + _k, _d, _desc, _c[0], _c[1])

STARIKOV = Schema()
for _k, _d, _c in (('m', 18.0, _pos), ('U', 60.0, _pos), ('R', 96.6, _pos),
                   ('delta', 0.5e-3, _pos), ('k_F', 1424000.0, _pos),
                   ('k_em2', 4.121e-4, _pos), ('angle_deg', 0.0,
                                                (lambda v: -90 < v < 90, '(-90, 90)')),
                   ('F', 0.0, _nonneg), ('I20', 0.0, _nonneg), ('I40', 0.0, _nonneg)):
    STARIKOV.add('starikov.offset.' + _k, _d, 'offset section input [SI]', _c[0], _c[1])


def _loop_schema():
    from dataclasses import fields

    from amb_ros.analysis.starikov_loop import ThreeLoopParams
    for f in fields(ThreeLoopParams):
        STARIKOV.add('starikov.loop.' + f.name, float(f.default),
                     'three-loop system input [SI]', None, 'see ThreeLoopParams')
    STARIKOV.add('starikov.sweep_fractions', [0.0, 0.1, 0.2, 0.4, 0.6, 0.8],
                 'offsets / delta for the stability sweep', lambda v: all(
                     isinstance(x, (int, float)) and 0 <= x < 1 for x in v), 'numbers in [0, 1)',
                 typ=list)
    STARIKOV.add('starikov.leakage_inductance', 0.9, 'coil inductance not through the gap [H]',
                 lambda v: v >= 0, '>= 0')


_loop_schema()


def section(path, schema, prefix):
    sections = load_params_file(path)
    merged = {}
    for name in sections:
        merged.update({k: v for k, v in params_for(sections, name).items()
                       if k.startswith(prefix)})
    vals = schema.validate(merged, where=path, prefix=prefix)
    return {k[len(prefix):]: v for k, v in vals.items()}


# -------------------------------------------------------------------- commands


def starikov_stack(path):
    """The stack of Starikov & Kostyukov's BTK-E bearing from a starikov_2023.yaml:
    the default stack with the paper's magnets (k_em2 (15), gap delta, R, the
    leakage inductance, bias U/2R, a PWM of 0..U), its 36 kg rotor on 45-degree axes,
    and the three-loop law with the paper's gains on every axis (derivative filter
    dt/2, the README's finding)."""
    from amb_ros import stack
    off = section(path, STARIKOV, 'starikov.offset.')
    lp = section(path, STARIKOV, 'starikov.loop.')
    leak = section(path, STARIKOV, 'starikov.')['leakage_inductance']
    cfg = stack.load_stack(default_config('default.yaml'), check_gains=False)
    for p in cfg.values():
        for b in ('radial_bearing', 'axial_bearing'):
            p.update({b + '.k': off['k_em2'], b + '.gap': off['delta'], b + '.R': off['R'],
                      b + '.L_leak': leak, b + '.bias_current': 0.5 * off['U'] / off['R'],
                      b + '.v_max': off['U'], b + '.v_min': 0.0})
        p.update({'rotor.mass': 2 * off['m'], 'axes_angle_deg': off['angle_deg'],
                  'rotor.unbalance': 0.0})
    for key in ('axial_controller', 'radial_controller'):
        c = cfg[key]
        c['law'] = 'three_loop'
        c['derivative_filter'] = 0.5 * c['dt']
        for g in ('k_pwm', 'U', 'k_os', 'k_pd', 'T_pd', 'k_p', 'k_v', 'T_i'):
            c['three_loop.' + g] = lp[g]
    return cfg


def _is_starikov(path):
    sections = load_params_file(path)
    return any(k.startswith('starikov.') for v in sections.values() for k in v)


def analysed_stack(config):
    """The stack an analysis reads from ``--config``: Starikov & Kostyukov's bearing
    for a starikov_2023.yaml (``starikov_stack``), else the stack's own params (the
    gains not judged: judging them is the analysis's job)."""
    from amb_ros import stack
    if isinstance(config, str) and _is_starikov(config):
        return starikov_stack(config)
    return stack.load_stack(config, check_gains=False)


def default_config(name):
    import os
    here = os.path.dirname(os.path.abspath(__file__))
    for cand in (os.path.join(here, '..', '..', '..', 'config', name),
                 os.path.join(here, '..', '..', '..', '..', '..', '..', 'share', 'amb_ros',
                              'config', name)):
        if os.path.exists(cand):
            return os.path.normpath(cand)
    return os.path.join('config', name)


def speed_grid(text, flag, unit_max, per_rad_s=1.0):
    """LO:HI:N of ``flag`` as speeds [rad/s] (``per_rad_s``: the flag's unit per rad/s)."""
    try:
        lo, hi, n = text.split(':')
        lo, hi, n = float(lo), float(hi), int(n)
        if not (0 <= lo < hi <= unit_max and 2 <= n <= 2001):
            raise ValueError
    except ValueError:
        raise ParameterError(flag, text, 'LO:HI:N, 0 <= LO < HI <= %g, N in 2..2001'
                             % unit_max) from None
    return np.linspace(lo, hi, n) / per_rad_s
