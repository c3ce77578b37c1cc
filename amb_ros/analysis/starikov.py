"""Starikov & Kostyukov (2023): rational offset of the magnetic centre (the three-loop
control system's characteristic polynomial (17): ``analysis.starikov_loop``). Equation
numbers are the paper's.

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
  formula, not the printed number (see ``starikov_loop.closed_loop_state_space``).
* The example's mass is the per-axis mass of the 45-degree case, m = 12.728 kg,
  with every other value as printed: this reproduces a01, a11, a31 and a41.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amb_ros.analysis.results import Result
from amb_ros.errors import ParameterError, positive, require
from amb_ros.model.magnet import force_of_currents

G_STD = 9.81   # the paper's g [m/s^2]


# ------------------------------------------------------------------ offset (2)-(16)

def k_em2_from_force(F: float, delta: float, I20: float, I40: float) -> float:
    """(14): k_em2 = F delta^2 / (I20^2 - I40^2), the rotor at the centre.

    Parameters
    ----------
    F : float
        Measured force [N].
    delta : float
        Nominal gap [m].
    I20, I40 : float
        The coils' currents [A] (|I20| != |I40|).

    Returns
    -------
    float
        k_em2 [N m^2/A^2].
    """
    positive('F', F)
    positive('delta', delta)
    require('I20', I20, abs(I20 ** 2 - I40 ** 2) > 0, '!= I40 in magnitude (|I20| != |I40|)')
    return F * delta ** 2 / (I20 ** 2 - I40 ** 2)


def quartic_coefficients(k_em2: float, U: float, R: float, m: float, delta: float,
                         g: float = G_STD) -> tuple[float, float, float]:
    """(4): y^4 + d1 y^2 + d2 y + d3 = 0 with d1 = -2 delta^2, d2 = -k U^2 delta/(R^2 m g).

    Parameters
    ----------
    k_em2 : float
        Force constant of (1) [N m^2/A^2].
    U : float
        Supply voltage [V].
    R : float
        Coil resistance [Ohm].
    m : float
        Mass on the axis [kg].
    delta : float
        Nominal gap [m].
    g : float, optional
        Gravity [m/s^2] (the paper's 9.81).

    Returns
    -------
    d1, d2, d3 : float
    """
    for name, val in (('k_em2', k_em2), ('U', U), ('R', R), ('m', m), ('delta', delta), ('g', g)):
        positive(name, val)
    return -2 * delta ** 2, -k_em2 * U ** 2 * delta / (R ** 2 * m * g), delta ** 4


@dataclass
class CardanoSolution(Result):
    """The intermediate values of the Descartes-Euler / Cardano route (5)-(10).

    Attributes
    ----------
    a, b, c : float
        The resolvent cubic's coefficients (6).
    Q, A, B : float
        Cardano's terms (7).
    v1 : float
        The cubic's real root.
    v2, v3 : complex
        Its complex roots.
    y : float
        The offset (10) [m].
    """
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


def offset_cardano(k_em2: float, U: float, R: float, m: float, delta: float,
                   g: float = G_STD) -> CardanoSolution:
    """(5)-(10): the resolvent cubic (6), Cardano (7) with the corrected terms, y of (10).

    Parameters
    ----------
    k_em2 : float
        Force constant of (1) [N m^2/A^2].
    U : float
        Supply voltage [V].
    R : float
        Coil resistance [Ohm].
    m : float
        Mass on the axis [kg].
    delta : float
        Nominal gap [m].
    g : float, optional
        Gravity [m/s^2] (the paper's 9.81).

    Returns
    -------
    CardanoSolution
    """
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


def weight_balance(y: float, k_em2: float, U: float, R: float, m: float, delta: float,
                   g: float = G_STD) -> float:
    """(2): the net force at offset y with equal currents U/(2R), minus the weight.

    Parameters
    ----------
    y : float
        Offset [m].
    k_em2 : float
        Force constant of (1) [N m^2/A^2].
    U : float
        Supply voltage [V].
    R : float
        Coil resistance [Ohm].
    m : float
        Mass on the axis [kg].
    delta : float
        Nominal gap [m].
    g : float, optional
        Gravity [m/s^2] (the paper's 9.81).

    Returns
    -------
    float
        [N].
    """
    i = U / (2 * R)
    return force_of_currents(k_em2, delta, y, i, i) - m * g


def offset_physical_root(k_em2: float, U: float, R: float, m: float, delta: float,
                         g: float = G_STD, max_offset: float | None = None) -> float:
    """The offset by the physics: the root of (2) inside the gap, force upwards.

    The net magnet force of (2) grows monotonically from 0 at y = 0 to infinity at
    y -> delta, so exactly one root lies in (0, delta): bracketed and solved.

    Parameters
    ----------
    k_em2 : float
        Force constant of (1) [N m^2/A^2].
    U : float
        Supply voltage [V].
    R : float
        Coil resistance [Ohm].
    m : float
        Mass on the axis [kg].
    delta : float
        Nominal gap [m].
    g : float, optional
        Gravity [m/s^2] (the paper's 9.81).
    max_offset : float, optional
        The largest offset the design allows (default: the gap), e.g. the touchdown
        clearance: no root below it is an error.

    Returns
    -------
    float
        The offset [m].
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


def offset_polynomial_roots(k_em2: float, U: float, R: float, m: float, delta: float,
                            g: float = G_STD) -> tuple[np.ndarray, float]:
    """All roots of (4) and the one chosen by the physics (real, 0 < y < delta).

    Parameters
    ----------
    k_em2 : float
        Force constant of (1) [N m^2/A^2].
    U : float
        Supply voltage [V].
    R : float
        Coil resistance [Ohm].
    m : float
        Mass on the axis [kg].
    delta : float
        Nominal gap [m].
    g : float, optional
        Gravity [m/s^2] (the paper's 9.81).

    Returns
    -------
    roots : ndarray of complex
    y : float
        The physical root [m].
    """
    d1, d2, d3 = quartic_coefficients(k_em2, U, R, m, delta, g)
    roots = np.roots([1.0, 0.0, d1, d2, d3])
    inside = [r.real for r in roots if abs(r.imag) < 1e-9 * delta and 0 < r.real < delta]
    if len(inside) != 1:
        raise ParameterError('offset', inside, 'exactly one real root of (4) in (0, delta)')
    return roots, inside[0]


def offset_simple(m: float, k_F: float, g: float = G_STD) -> float:
    """(12): y = m g / k_F, from the differential-law model (11).

    Parameters
    ----------
    m : float
        Mass on the axis [kg].
    k_F : float
        Position stiffness [N/m].
    g : float, optional
        Gravity [m/s^2].

    Returns
    -------
    float
        [m].
    """
    positive('m', m)
    positive('k_F', k_F)
    return m * g / k_F


def per_axis_mass(m_bearing: float, angle_deg: float) -> float:
    """The weight share of one axis when the axes are rotated by angle_deg from vertical.

    The paper's 45-degree case: m / sqrt(2) = 12.728 kg for 18 kg per bearing.

    Parameters
    ----------
    m_bearing : float
        Mass per bearing [kg].
    angle_deg : float
        The axes' angle from vertical [deg].

    Returns
    -------
    float
        [kg].
    """
    require('angle_deg', angle_deg, -90 < angle_deg < 90, '(-90, 90) degrees')
    return m_bearing * np.cos(np.radians(angle_deg))


@dataclass
class OffsetReport(Result):
    """The offset section of the paper for one bearing (``offset_report``; SI units).

    Attributes
    ----------
    m_axis : float
        Mass on the axis [kg].
    k_em2 : float
        Force constant [N m^2/A^2].
    angle_deg : float
        The axes' angle from vertical [deg].
    cardano : CardanoSolution
        The intermediate values of (5)-(10).
    y_cardano, y_polynomial, y_bracketing : float
        The offset [m] by (10), by the roots of (4) and by bracketing (2).
    quartic_roots : list of complex
        Every root of (4) [m].
    y_simple : float
        The estimate (12) m g/k_F [m].
    difference_percent : float
        (y_cardano - y_simple) / y_cardano [%].
    bias_current : float
        U / (2 R) [A].
    """
    m_axis: float
    k_em2: float
    angle_deg: float
    cardano: CardanoSolution
    y_cardano: float
    y_polynomial: float
    y_bracketing: float
    quartic_roots: list
    y_simple: float
    difference_percent: float
    bias_current: float


def offset_report(m: float, U: float, R: float, delta: float, k_F: float,
                  k_em2: float | None = None, F: float | None = None, I20: float | None = None,
                  I40: float | None = None, angle_deg: float = 0.0,
                  g: float = G_STD) -> OffsetReport:
    """Everything of the paper's offset section for one bearing.

    Parameters
    ----------
    m : float
        Mass per bearing [kg].
    U : float
        Supply voltage [V].
    R : float
        Coil resistance [Ohm].
    delta : float
        Nominal gap [m].
    k_F : float
        Position stiffness [N/m].
    k_em2 : float, optional
        Force constant [N m^2/A^2]; without it, from F, I20, I40 by (14).
    F : float, optional
        Measured force [N].
    I20, I40 : float, optional
        The currents of the force measurement [A].
    angle_deg : float, optional
        The axes' angle from vertical [deg].
    g : float, optional
        Gravity [m/s^2].

    Returns
    -------
    OffsetReport
    """
    if k_em2 is None:
        if F is None or I20 is None or I40 is None:
            raise ParameterError('k_em2', None, 'a value > 0, or F, I20 and I40 for (14)')
        k_em2 = k_em2_from_force(F, delta, I20, I40)
    m_axis = per_axis_mass(m, angle_deg)
    card = offset_cardano(k_em2, U, R, m_axis, delta, g)
    roots, y_poly = offset_polynomial_roots(k_em2, U, R, m_axis, delta, g)
    y_root = offset_physical_root(k_em2, U, R, m_axis, delta, g)
    y12 = offset_simple(m_axis, k_F, g)
    return OffsetReport(m_axis, k_em2, angle_deg, card, card.y, y_poly, y_root,
                        [complex(r) for r in roots], y12, 100 * (card.y - y12) / card.y,
                        U / (2 * R))


__all__ = ['k_em2_from_force', 'offset_cardano', 'offset_polynomial_roots',
           'offset_physical_root', 'offset_simple', 'per_axis_mass', 'offset_report',
           'OffsetReport', 'CardanoSolution']
