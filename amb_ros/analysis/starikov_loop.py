"""Starikov & Kostyukov (2023): one bearing axis under the paper's three-loop controller
(``analysis.starikov`` has the offset section).

The plant W_o(p) and the characteristic equation (17) by the paper's formulas
(with the reading that reproduces its printed a21), the same closed loop built from
the physics as a state space (``analysis.cascade``), its roots, and the roots of the
loop tuned for the centre against the magnetic-centre offset.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from amb_ros.analysis.cascade import three_loop_gains
from amb_ros.analysis.cascade_loop import cascade_state_space, inverse_square_axis
from amb_ros.analysis.results import Result
from amb_ros.analysis.starikov import G_STD
from amb_ros.errors import non_negative, positive, require

if TYPE_CHECKING:
    from amb_ros.analysis.cascade import CascadeGains


# ------------------------------------------------------- three-loop system (17)

@dataclass(frozen=True)
class ThreeLoopParams:
    """One bearing axis with the three-loop controller of the paper (SI units).

    Attributes
    ----------
    m : float
        Mass carried by the axis [kg] (45-degree case).
    U : float
        PWM supply voltage [V].
    R2, R4 : float
        Coil resistances [Ohm].
    L2, L4 : float
        Self inductances at the offset centre [H].
    L24, L42 : float
        Mutual inductances [H].
    k_E2, k_E4 : float
        Back-EMF coefficients [V s/m].
    k_em : float
        Force coefficient of (11) [N].
    k_F : float
        Position stiffness of (11) [N/m].
    I20, I40 : float
        Operating currents [A].
    k_pwm : float
        12-bit PWM gain [1/count].
    k_os : float
        Position sensor gain k_on [counts/m].
    k_pd, T_pd : float
        PD regulator gain and time constant [s].
    k_p : float
        P regulator gain.
    k_v : float
        Derivative (velocity) term k_occ [s].
    T_i : float
        Integral regulator time constant T_u [s].
    """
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

    def with_(self, **kw: float) -> ThreeLoopParams:
        """A copy with some fields changed.

        Parameters
        ----------
        **kw
            The fields to change, by name.

        Returns
        -------
        ThreeLoopParams
        """
        return replace(self, **kw)


def plant_coefficients(p: ThreeLoopParams) -> dict:
    """The paper's plant W_o(p) = k_oy (b0 p + 1)/(a0 p^4 + a1 p^3 + a2 p^2 + a3 p - 1).

    Parameters
    ----------
    p : ThreeLoopParams
        The axis and its controller.

    Returns
    -------
    dict
        k_oy, b0, a0, a1, a2, a3 and the coils' time constants T2, T4 [s].
    """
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


def characteristic_coefficients(p: ThreeLoopParams,
                                printed_a21_reading: bool = False) -> tuple[np.ndarray, dict]:
    """a01 .. a41 of (17) from the paper's formulas; k1 = k_pd k_oy k_v k_os,
    k2 = k_p k_pd k_oy k_os.

    Parameters
    ----------
    p : ThreeLoopParams
        The axis and its controller.
    printed_a21_reading : bool, optional
        Drop the -T2*T4 term of a2 in a21 only: the reading that reproduces the printed
        a21 = 1.841e-5.

    Returns
    -------
    coefficients : ndarray
        a01 .. a41.
    parts : dict
        The intermediate terms.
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


def characteristic_roots(p: ThreeLoopParams, printed_a21_reading: bool = False) -> np.ndarray:
    """The roots of (17) by the formulas, sorted (``sort_roots``).

    Parameters
    ----------
    p : ThreeLoopParams
        The axis and its controller.
    printed_a21_reading : bool, optional
        As ``characteristic_coefficients``.

    Returns
    -------
    ndarray of complex
        [1/s].
    """
    coeffs, _ = characteristic_coefficients(p, printed_a21_reading)
    return sort_roots(np.roots(np.append(coeffs, 1.0)))


def sort_roots(r: ArrayLike) -> np.ndarray:
    """Roots sorted by real part, then imaginary part.

    Parameters
    ----------
    r : array_like of complex
        Roots.

    Returns
    -------
    ndarray of complex
    """
    return np.array(sorted(r, key=lambda z: (z.real, -z.imag)))


def linear_axis_from_formulas(p: ThreeLoopParams) -> dict:
    """The linearised axis of the paper's model (11): force gains, stiffness, coils.

    Parameters
    ----------
    p : ThreeLoopParams
        The axis and its controller.

    Returns
    -------
    dict
        As ``analysis.cascade_loop.inverse_square_axis``.
    """
    S2 = (p.I20 + p.I40) ** 2
    return {'ki2': p.k_em * p.I40 / S2, 'ki4': -p.k_em * p.I20 / S2, 'k_F': p.k_F,
            'L2': p.L2, 'L4': p.L4, 'L24': p.L24, 'L42': p.L42, 'k_E2': p.k_E2,
            'k_E4': p.k_E4, 'R2': p.R2, 'R4': p.R4}


def closed_loop_state_space(p: ThreeLoopParams,
                            axis: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The same closed loop built from the physics, independently of the paper's formulas.

    Coil circuits with mutual inductance and back-EMF,
        dU2 =  k_pwm U N = R2 i2 + L2 i2' + L24 i4' + k_E2 y'
        dU4 = -k_pwm U N = R4 i4 + L4 i4' + L42 i2' - k_E4 y'
        m y'' = ki2 i2 + ki4 i4 + k_F y,
    (for (11): ki2 = k_em I40/(I20+I40)^2, ki4 = -k_em I20/(I20+I40)^2), the sensor k_os
    and the regulator (the reading that gives (17)):
        N = -k_pd (T_pd s + 1) (k_v s + k_p + k_p/(T_i s)) k_os y,
    i.e. the cascade of ``control.cascade_axis`` with ``three_loop_gains``, realised with the
    states (y, y', i2, i4, integral of y).

    Parameters
    ----------
    p : ThreeLoopParams
        The axis and its controller.
    axis : dict, optional
        The linearised axis (force gains ki2, ki4, stiffness k_F, coils; default the
        model (11) at I20, I40: ``linear_axis_from_formulas``).

    Returns
    -------
    A : ndarray
        The closed loop's matrix.
    poly : ndarray
        Its characteristic polynomial normalised to constant 1, highest power first.
    """
    ax = linear_axis_from_formulas(p) if axis is None else axis
    A = cascade_state_space(p.m, ax, loop_gains(p))
    poly = np.poly(A)
    return A, poly / poly[-1]


def loop_gains(p: ThreeLoopParams) -> CascadeGains:
    """The SI cascade gains of the paper's three loops.

    Parameters
    ----------
    p : ThreeLoopParams
        The axis and its controller.

    Returns
    -------
    analysis.cascade.CascadeGains
    """
    return three_loop_gains(p.k_pwm, p.U, p.k_os, p.k_pd, p.T_pd, p.k_p, p.k_v, p.T_i)


def linear_axis_inverse_square(k_em2: float, delta: float, y: float, I2: float, I4: float,
                               R: float, L_leak: float) -> dict:
    """The linearisation of the force law (1) and its coils at offset y, currents I2, I4.

    Parameters
    ----------
    k_em2 : float
        Force constant [N m^2/A^2].
    delta : float
        Nominal gap [m].
    y : float
        Offset [m].
    I2, I4 : float
        Coil currents [A].
    R : float
        Coil resistance [Ohm].
    L_leak : float
        Leakage inductance [H].

    Returns
    -------
    dict
        As ``analysis.cascade_loop.inverse_square_axis``.
    """
    return inverse_square_axis(k_em2, delta, y, I2, I4, R, L_leak)


def offset_sweep(p: ThreeLoopParams, k_em2: float, delta: float, fractions: Sequence[float],
                 L_leak: float = 0.9, g: float = G_STD) -> list[dict]:
    """The roots of the loop tuned for the centre, against the magnetic-centre offset.

    For each offset y = fraction * delta the bearing (force law (1), coil inductance
    L_leak + 2 k_em2/gap) carries the weight m g with the currents of a differential PWM:
    I2 = I0 (1 + d), I4 = I0 (1 - d), I0 = U/(2 R2), d solving the force balance (d = 0 at
    the rational offset). The regulator is the paper's, unchanged.

    Parameters
    ----------
    p : ThreeLoopParams
        The axis and its controller.
    k_em2 : float
        Force constant [N m^2/A^2].
    delta : float
        Nominal gap [m].
    fractions : sequence of float
        Offsets as fractions of the gap.
    L_leak : float, optional
        Leakage inductance [H].
    g : float, optional
        Gravity [m/s^2].

    Returns
    -------
    list of dict
        Per offset: 'fraction', 'offset' [m], 'I2', 'I4' [A], 'max_real' (the largest real
        part of the roots [1/s]) and 'stable'; or 'fraction' and 'error' where the weight
        cannot be carried.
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


@dataclass
class RootsReport(Result):
    """The characteristic equation (17) by the paper's formulas and by the state-space
    model (``roots_report``).

    Attributes
    ----------
    coefficients, coefficients_printed_a21_reading : dict
        a01 .. a41 by the formulas, and with the reading of the printed a21.
    parts : dict
        The intermediate terms of the formulas.
    roots, roots_printed_a21_reading : list of complex
        The roots of (17) [1/s] of each.
    stable, stable_printed_a21_reading : bool
        Every root in the left half-plane.
    state_space_coefficients : list of float
        (17)'s coefficients from the state-space model.
    state_space_roots : list of complex
        Its eigenvalues [1/s].
    offset_sweep : list of dict
        ``offset_sweep``'s rows (empty without a sweep).
    """
    coefficients: dict
    coefficients_printed_a21_reading: dict
    parts: dict
    roots: list
    roots_printed_a21_reading: list
    stable: bool
    stable_printed_a21_reading: bool
    state_space_coefficients: list
    state_space_roots: list
    offset_sweep: list


def roots_report(p: ThreeLoopParams, sweep: dict | None = None) -> RootsReport:
    """The coefficients and roots of (17) by the formulas and by the state-space model.

    Parameters
    ----------
    p : ThreeLoopParams
        The axis and its controller.
    sweep : dict, optional
        ``offset_sweep``'s arguments (k_em2, delta, fractions, L_leak).

    Returns
    -------
    RootsReport
    """
    coeffs, parts = characteristic_coefficients(p)
    printed, _ = characteristic_coefficients(p, printed_a21_reading=True)
    A, poly = closed_loop_state_space(p)
    r = characteristic_roots(p)
    r_printed = characteristic_roots(p, printed_a21_reading=True)
    names = ['a01', 'a11', 'a21', 'a31', 'a41']
    return RootsReport(dict(zip(names, coeffs.tolist())), dict(zip(names, printed.tolist())),
                       {k: float(v) for k, v in parts.items()}, [complex(z) for z in r],
                       [complex(z) for z in r_printed], bool(np.all(r.real < 0)),
                       bool(np.all(r_printed.real < 0)), poly[:-1].tolist(),
                       [complex(z) for z in sort_roots(np.linalg.eigvals(A))],
                       offset_sweep(p, **sweep) if sweep is not None else [])


__all__ = ['ThreeLoopParams', 'plant_coefficients', 'characteristic_coefficients',
           'characteristic_roots', 'closed_loop_state_space', 'roots_report', 'offset_sweep',
           'RootsReport', 'loop_gains', 'sort_roots', 'linear_axis_from_formulas']
