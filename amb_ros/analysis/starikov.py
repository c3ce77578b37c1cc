"""Starikov & Kostyukov (2023): rational offset of the magnetic centre, and the
three-loop control system's characteristic polynomial (17). Equation numbers are
the paper's.

Printed slips found and corrected (the corrected forms reproduce every printed
intermediate value):

* (7): the Cardano terms are printed ``2a^3/9`` and ``(b - a^3/3)^3``; the
  standard (and the paper's own (8), (9)) forms are ``2a^3/27`` and ``(b - a^2/3)^3``.
* (15): ``(5*10^-6)^2`` is printed for delta^2 = (0.5e-3 m)^2. Moreover (14) with
  the printed F = 127.2 N, I20 = 0.373 A, I40 = 0.248 A gives 4.097e-4 N m^2/A^2,
  0.6 % below the printed 4.121e-4 that all later numbers use.
* The printed coefficient a21 = 1.841e-5 s^3 of (17) does not follow from the
  paper's own formulas (they give 1.699e-5); it is reproduced by dropping the
  ``- T2*T4`` term of a2. The state-space model of the same loop confirms the
  formula, not the printed number (see ``closed_loop_state_space``).
* The example's mass is the per-axis mass of the 45-degree case, m = 12.728 kg,
  with every other value as printed: this reproduces a01, a11, a31 and a41.
"""
from dataclasses import dataclass, replace

import numpy as np

from amb_ros.analysis.cascade import cascade_state_space, inverse_square_axis, three_loop_gains
from amb_ros.errors import ParameterError, non_negative, positive, require
from amb_ros.model.magnet import force_of_currents

G_STD = 9.81   # the paper's g [m/s^2]


# ------------------------------------------------------------------ offset (2)-(16)

def k_em2_from_force(F, delta, I20, I40):
    """(14): k_em2 = F delta^2 / (I20^2 - I40^2) [N m^2/A^2], rotor at the centre."""
    positive('F', F)
    positive('delta', delta)
    require('I20', I20, abs(I20 ** 2 - I40 ** 2) > 0, '!= I40 in magnitude (|I20| != |I40|)')
    return F * delta ** 2 / (I20 ** 2 - I40 ** 2)


def quartic_coefficients(k_em2, U, R, m, delta, g=G_STD):
    """(4): y^4 + d1 y^2 + d2 y + d3 = 0 with d1 = -2 delta^2, d2 = -k U^2 delta/(R^2 m g)."""
    for name, val in (('k_em2', k_em2), ('U', U), ('R', R), ('m', m), ('delta', delta), ('g', g)):
        positive(name, val)
    return -2 * delta ** 2, -k_em2 * U ** 2 * delta / (R ** 2 * m * g), delta ** 4


@dataclass
class CardanoSolution:
    """The intermediate values of the Descartes-Euler / Cardano route (5)-(10)."""
    a: float
    b: float
    c: float
    Q: float
    A: float
    B: float
    v1: float
    v2: complex
    v3: complex
    y: float


def offset_cardano(k_em2, U, R, m, delta, g=G_STD):
    """(5)-(10): resolvent cubic (6), Cardano (7) with the corrected terms, y of (10)."""
    d1, d2, d3 = quartic_coefficients(k_em2, U, R, m, delta, g)
    a, b, c = d1 / 2, (d1 ** 2 - 4 * d3) / 16, -d2 ** 2 / 64
    q = 2 * a ** 3 / 27 - a * b / 3 + c          # printed 2a^3/9: slip
    p = b - a ** 2 / 3                            # printed b - a^3/3: slip
    Q = p ** 3 / 27 + q ** 2 / 4
    if Q < 0:
        raise ParameterError('Q', Q, '>= 0 (one real root of the cubic (6)); the '
                             'bearing cannot carry this weight with equal currents')
    A = np.cbrt(-q / 2 + np.sqrt(Q))
    B = np.cbrt(-q / 2 - np.sqrt(Q))
    v1 = A + B - a / 3
    v2 = complex(-(A + B) / 2 - a / 3, np.sqrt(3) / 2 * (A - B))
    v3 = v2.conjugate()
    y = (np.sqrt(v1) - np.sqrt(v2) - np.sqrt(v3)).real   # (10)
    return CardanoSolution(a, b, c, Q, float(A), float(B), float(v1), v2, v3, float(y))


def weight_balance(y, k_em2, U, R, m, delta, g=G_STD):
    """(2): net force at offset y with equal currents U/(2R), minus the weight [N]."""
    i = U / (2 * R)
    return force_of_currents(k_em2, delta, y, i, i) - m * g


def offset_physical_root(k_em2, U, R, m, delta, g=G_STD, max_offset=None):
    """The offset by the physics: the root of (2) inside the gap, force upwards.

    The net magnet force of (2) grows monotonically from 0 at y = 0 to infinity at
    y -> delta, so exactly one root lies in (0, delta): bracketed and solved.
    ``max_offset`` (default: the gap) is the largest offset the design allows,
    e.g. the touchdown clearance: no root below it is an error.
    """
    quartic_coefficients(k_em2, U, R, m, delta, g)       # validates the inputs
    lim = delta if max_offset is None else max_offset
    require('max_offset', lim, 0 < lim <= delta, '(0, delta]')
    lo, hi = 0.0, lim * (1 - 1e-12)
    if weight_balance(hi, k_em2, U, R, m, delta, g) <= 0:
        raise ParameterError('U', U, 'large enough to carry the weight with an offset '
                             'below %.6g m (no root of (2) there)' % lim)
    from scipy.optimize import brentq
    return brentq(weight_balance, lo, hi, args=(k_em2, U, R, m, delta, g), xtol=1e-15,
                  rtol=1e-14)


def offset_polynomial_roots(k_em2, U, R, m, delta, g=G_STD):
    """All roots of (4) and the one chosen by the physics (real, 0 < y < delta)."""
    d1, d2, d3 = quartic_coefficients(k_em2, U, R, m, delta, g)
    roots = np.roots([1.0, 0.0, d1, d2, d3])
    inside = [r.real for r in roots if abs(r.imag) < 1e-9 * delta and 0 < r.real < delta]
    if len(inside) != 1:
        raise ParameterError('offset', inside, 'exactly one real root of (4) in (0, delta)')
    return roots, inside[0]


def offset_simple(m, k_F, g=G_STD):
    """(12): y = m g / k_F, from the differential-law model (11)."""
    positive('m', m)
    positive('k_F', k_F)
    return m * g / k_F


def per_axis_mass(m_bearing, angle_deg):
    """Weight share of one axis when the axes are rotated by angle_deg from vertical.

    The paper's 45-degree case: m / sqrt(2) = 12.728 kg for 18 kg per bearing.
    """
    require('angle_deg', angle_deg, -90 < angle_deg < 90, '(-90, 90) degrees')
    return m_bearing * np.cos(np.radians(angle_deg))


def offset_report(m, U, R, delta, k_F, k_em2=None, F=None, I20=None, I40=None,
                  angle_deg=0.0, g=G_STD):
    """Everything of the offset section for one bearing, as a plain dict (SI units)."""
    if k_em2 is None:
        if F is None or I20 is None or I40 is None:
            raise ParameterError('k_em2', None, 'a value > 0, or F, I20 and I40 for (14)')
        k_em2 = k_em2_from_force(F, delta, I20, I40)
    m_axis = per_axis_mass(m, angle_deg)
    card = offset_cardano(k_em2, U, R, m_axis, delta, g)
    roots, y_poly = offset_polynomial_roots(k_em2, U, R, m_axis, delta, g)
    y_root = offset_physical_root(k_em2, U, R, m_axis, delta, g)
    y12 = offset_simple(m_axis, k_F, g)
    return {'m_axis': m_axis, 'k_em2': k_em2, 'angle_deg': angle_deg,
            'cardano': {'a': card.a, 'b': card.b, 'c': card.c, 'Q': card.Q, 'A': card.A,
                        'B': card.B, 'v1': card.v1, 'v2': [card.v2.real, card.v2.imag],
                        'v3': [card.v3.real, card.v3.imag]},
            'y_cardano': card.y, 'y_polynomial': y_poly, 'y_bracketing': y_root,
            'quartic_roots': [[r.real, r.imag] for r in roots],
            'y_simple': y12, 'difference_percent': 100 * (card.y - y12) / card.y,
            'bias_current': U / (2 * R)}


# ------------------------------------------------------- three-loop system (17)

@dataclass(frozen=True)
class ThreeLoopParams:
    """One bearing axis with the three-loop controller of the paper (SI units)."""
    m: float = 12.728          # mass carried by the axis [kg] (45-degree case)
    U: float = 60.0            # PWM supply voltage [V]
    R2: float = 96.6           # coil resistances [Ohm]
    R4: float = 96.6
    L2: float = 2.92           # self inductances at the offset centre [H]
    L4: float = 2.25
    L24: float = 0.003         # mutual inductances [H]
    L42: float = 0.003
    k_E2: float = 1623.0       # back-EMF coefficients [V s/m]
    k_E4: float = 1465.0
    k_em: float = 1144.0       # force coefficient of (11) [N]
    k_F: float = 1407100.0     # position stiffness of (11) [N/m]
    I20: float = 0.311         # operating currents [A]
    I40: float = 0.311
    k_pwm: float = 0.0001221   # 12-bit PWM gain [1/count]
    k_os: float = 1e7          # position sensor gain k_on [counts/m]
    k_pd: float = 2.0          # PD regulator gain
    T_pd: float = 0.079        # PD regulator time constant [s]
    k_p: float = 2.0           # P regulator gain
    k_v: float = 0.0008        # derivative (velocity) term k_occ [s]
    T_i: float = 0.008         # integral regulator time constant T_u [s]

    def __post_init__(self):
        for k in ('m', 'U', 'R2', 'R4', 'L2', 'L4', 'k_em', 'k_F', 'k_pwm', 'k_os',
                  'k_pd', 'T_pd', 'k_p', 'T_i'):
            positive(k, getattr(self, k))
        for k in ('L24', 'L42', 'k_E2', 'k_E4', 'k_v'):
            non_negative(k, getattr(self, k))
        for k in ('I20', 'I40'):
            positive(k, getattr(self, k))
        require('L24', self.L24, self.L24 * self.L42 < self.L2 * self.L4,
                'L24*L42 < L2*L4 (a passive coupled pair)')

    def with_(self, **kw):
        return replace(self, **kw)


def plant_coefficients(p):
    """k_oy, b0, a0..a3 of the paper: W_o(p) = k_oy (b0 p + 1)/(a0 p^4 + ... + a3 p - 1)."""
    T2, T4 = p.L2 / p.R2, p.L4 / p.R4
    S2 = (p.I20 + p.I40) ** 2
    den = p.k_F * p.R2 * p.R4 * S2
    k_oy = p.k_pwm * p.k_em * p.U * (p.I20 * p.R2 + p.I40 * p.R4) / den
    b0 = (p.I20 * (p.R2 * T2 + p.L42) + p.I40 * (p.R4 * T4 + p.L24)) / (p.I20 * p.R2 + p.I40 * p.R4)
    a0 = p.m / p.k_F * (T2 * T4 - p.L24 * p.L42 / (p.R2 * p.R4))
    a1 = p.m * (T2 + T4) / p.k_F
    a2 = (p.m / p.k_F + p.k_em * (p.I20 * (p.k_E4 * p.R2 * T2 + p.k_E2 * p.L42)
                                  + p.I40 * (p.k_E2 * p.R4 * T4 + p.k_E4 * p.L24)) / den
          + p.L24 * p.L42 / (p.R2 * p.R4) - T2 * T4)
    a3 = p.k_em * (p.I20 * p.k_E4 * p.R2 + p.I40 * p.k_E2 * p.R4) / den - (T2 + T4)
    return {'k_oy': k_oy, 'b0': b0, 'a0': a0, 'a1': a1, 'a2': a2, 'a3': a3, 'T2': T2, 'T4': T4}


def characteristic_coefficients(p, printed_a21_reading=False):
    """a01..a41 of (17) from the paper's formulas; k1 = k_pd k_oy k_v k_os,
    k2 = k_p k_pd k_oy k_os.

    ``printed_a21_reading=True`` drops the -T2*T4 term of a2 in a21 only: the reading
    that reproduces the printed a21 = 1.841e-5.
    """
    c = plant_coefficients(p)
    b0, a0, a1, a2 = c['b0'], c['a0'], c['a1'], c['a2']
    if printed_a21_reading:
        a2 = a2 + c['T2'] * c['T4']
    k1 = p.k_pd * c['k_oy'] * p.k_v * p.k_os
    k2 = p.k_p * p.k_pd * c['k_oy'] * p.k_os
    Tu, Tpd = p.T_i, p.T_pd
    a01 = a0 * Tu / k2
    a11 = (a1 + k1 * b0 * Tpd) * Tu / k2
    a21 = (a2 + k1 * (b0 + Tpd) + k2 * b0 * Tpd) * Tu / k2
    a31 = (c['a3'] + k1 + k2 * (b0 + Tpd)) * Tu / k2 + b0 * Tpd
    a41 = (k2 - 1) * Tu / k2 + b0 + Tpd
    return np.array([a01, a11, a21, a31, a41]), {**c, 'k1': k1, 'k2': k2}


def characteristic_roots(p, printed_a21_reading=False):
    coeffs, _ = characteristic_coefficients(p, printed_a21_reading)
    return sort_roots(np.roots(np.append(coeffs, 1.0)))


def sort_roots(r):
    return np.array(sorted(r, key=lambda z: (z.real, -z.imag)))


def linear_axis_from_formulas(p):
    """Linearised axis of the paper's model (11): force gains, stiffness, coils."""
    S2 = (p.I20 + p.I40) ** 2
    return {'ki2': p.k_em * p.I40 / S2, 'ki4': -p.k_em * p.I20 / S2, 'k_F': p.k_F,
            'L2': p.L2, 'L4': p.L4, 'L24': p.L24, 'L42': p.L42, 'k_E2': p.k_E2,
            'k_E4': p.k_E4, 'R2': p.R2, 'R4': p.R4}


def closed_loop_state_space(p, axis=None):
    """The same closed loop built from the physics, independently of the paper's formulas.

    Linearised axis (``axis``: force gains ki2, ki4, stiffness k_F, coils; default
    the model (11) at I20, I40): coil circuits with mutual inductance and back-EMF,
        dU2 =  k_pwm U N = R2 i2 + L2 i2' + L24 i4' + k_E2 y'
        dU4 = -k_pwm U N = R4 i4 + L4 i4' + L42 i2' - k_E4 y'
        m y'' = ki2 i2 + ki4 i4 + k_F y,
    (for (11): ki2 = k_em I40/(I20+I40)^2, ki4 = -k_em I20/(I20+I40)^2), the sensor
    k_os and the regulator (the reading that gives (17)):
        N = -k_pd (T_pd s + 1) (k_v s + k_p + k_p/(T_i s)) k_os y,
    i.e. the cascade of ``control.cascade`` with ``three_loop_gains``, realised with
    the states (y, y', i2, i4, integral of y). Returns (A, closed-loop
    characteristic polynomial normalised to constant 1, highest power first).
    """
    ax = linear_axis_from_formulas(p) if axis is None else axis
    A = cascade_state_space(p.m, ax, loop_gains(p))
    poly = np.poly(A)
    return A, poly / poly[-1]


def loop_gains(p):
    """The SI cascade gains of the paper's three loops for ThreeLoopParams p."""
    return three_loop_gains(p.k_pwm, p.U, p.k_os, p.k_pd, p.T_pd, p.k_p, p.k_v, p.T_i)


def linear_axis_inverse_square(k_em2, delta, y, I2, I4, R, L_leak):
    """Linearisation of the force law (1) and its coils at offset y, currents I2, I4."""
    return inverse_square_axis(k_em2, delta, y, I2, I4, R, L_leak)


def offset_sweep(p, k_em2, delta, fractions, L_leak=0.9, g=G_STD):
    """Roots of the loop tuned for the centre, versus the magnetic-centre offset.

    For each offset y = fraction * delta the bearing (force law (1), coil
    inductance L_leak + 2 k_em2/gap) carries the weight m g with the currents of
    a differential PWM: I2 = I0 (1 + d), I4 = I0 (1 - d), I0 = U/(2 R2), d solving
    the force balance (d = 0 at the rational offset). The regulator is the
    paper's, unchanged. Returns per offset the currents, the largest real part of
    the roots and whether the loop is stable.
    """
    I0 = p.U / (2 * p.R2)
    out = []
    for fr in fractions:
        y = fr * delta

        def net(d):
            i2, i4 = I0 * (1 + d), I0 * (1 - d)
            return k_em2 * (i2 ** 2 / (delta - y) ** 2 - i4 ** 2 / (delta + y) ** 2) - p.m * g
        if net(-1.0) * net(1.0) > 0:
            out.append({'fraction': float(fr), 'error': 'the weight cannot be carried'})
            continue
        from scipy.optimize import brentq
        d = brentq(net, -1.0, 1.0, xtol=1e-14)
        ax = linear_axis_inverse_square(k_em2, delta, y, I0 * (1 + d), I0 * (1 - d), p.R2,
                                        L_leak)
        A, _ = closed_loop_state_space(p, ax)
        r = np.linalg.eigvals(A)
        out.append({'fraction': float(fr), 'offset': y, 'I2': I0 * (1 + d),
                    'I4': I0 * (1 - d), 'max_real': float(np.max(r.real)),
                    'roots': [[z.real, z.imag] for z in sort_roots(r)],
                    'stable': bool(np.all(r.real < 0))})
    return out


def roots_report(p, sweep=None):
    """Coefficients and roots of (17) by the formulas and by the state-space model."""
    coeffs, parts = characteristic_coefficients(p)
    printed, _ = characteristic_coefficients(p, printed_a21_reading=True)
    A, poly = closed_loop_state_space(p)
    r = characteristic_roots(p)
    r_printed = characteristic_roots(p, printed_a21_reading=True)
    rep = {'coefficients': dict(zip(['a01', 'a11', 'a21', 'a31', 'a41'], coeffs.tolist())),
           'coefficients_printed_a21_reading': dict(zip(['a01', 'a11', 'a21', 'a31', 'a41'],
                                                        printed.tolist())),
           'parts': {k: float(v) for k, v in parts.items()},
           'roots': [[z.real, z.imag] for z in r],
           'roots_printed_a21_reading': [[z.real, z.imag] for z in r_printed],
           'stable': bool(np.all(r.real < 0)),
           'stable_printed_a21_reading': bool(np.all(r_printed.real < 0)),
           'state_space_coefficients': poly[:-1].tolist(),
           'state_space_roots': [[z.real, z.imag] for z in sort_roots(np.linalg.eigvals(A))]}
    if sweep is not None:           # dict(k_em2=..., delta=..., fractions=[...])
        rep['offset_sweep'] = offset_sweep(p, **sweep)
    return rep


__all__ = ['k_em2_from_force', 'offset_cardano', 'offset_polynomial_roots',
           'offset_physical_root', 'offset_simple', 'per_axis_mass', 'offset_report',
           'ThreeLoopParams', 'plant_coefficients', 'characteristic_coefficients',
           'characteristic_roots', 'closed_loop_state_space', 'roots_report', 'offset_sweep']
