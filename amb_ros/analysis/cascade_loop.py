"""The linear closed loop of one bearing axis under the cascade law, continuous and as
the law runs it, sampled (the law itself, its gains and its discrete update:
``analysis.cascade``).

Plant (the linearised axis: force gains ki2, ki4 of the + and - coils, stiffness
k_F, coils R, L, mutual L24 = L42, back-EMF k_E, as ``inverse_square_axis`` or
``starikov_loop.linear_axis_*`` give it):
    m y'' = ki2 i2 + ki4 i4 + k_F y
    +dV = R2 i2 + L2 i2' + L24 i4' + k_E2 y'
    -dV = R4 i4 + L4 i4' + L42 i2' - k_E4 y'
regulator dV = -(Kdd y'' + Kd y' + Kp y + Ki w), w' = y; states (y, y', i2, i4, w),
optionally with the law's derivative filters; and the sampled loop exactly as the
law runs it (``sampled_loop_matrix``); pole placement for both.
"""
from __future__ import annotations


from collections.abc import Sequence

from typing import TYPE_CHECKING
import numpy as np

from amb_ros.analysis.cascade import CascadeGains, cascade_linear

if TYPE_CHECKING:
    from amb_ros.model.magnet import MagnetPair


# ------------------------------------------------------------ the linearised axis's loop

def axis_plant(m: float, axis: dict) -> tuple[np.ndarray, np.ndarray]:
    """Open-loop (Ap, Bp) of one axis, from the module docstring's equations.

    Parameters
    ----------
    m : float
        Mass on the axis [kg].
    axis : dict
        The linearised axis (``inverse_square_axis``).

    Returns
    -------
    Ap : ndarray
        (4, 4), states (y, y', i2, i4).
    Bp : ndarray
        (4,), input dV (+dV on coil 2, -dV on coil 4).
    """
    ax = axis
    Li = np.linalg.inv(np.array([[ax['L2'], ax['L24']], [ax['L42'], ax['L4']]]))
    Ap = np.zeros((4, 4))
    Ap[0, 1] = 1.0
    Ap[1, 0], Ap[1, 2], Ap[1, 3] = ax['k_F'] / m, ax['ki2'] / m, ax['ki4'] / m
    coils = np.zeros((2, 4))
    coils[0, 1], coils[0, 2] = -ax['k_E2'], -ax['R2']
    coils[1, 1], coils[1, 3] = ax['k_E4'], -ax['R4']
    Ap[2:4] = Li @ coils
    Bp = np.zeros(4)
    Bp[2:4] = Li @ np.array([1.0, -1.0])
    return Ap, Bp


def cascade_state_space(m: float, axis: dict, gains: CascadeGains, tau: float = 0.0) -> np.ndarray:
    """Closed-loop A of one axis under the continuous cascade law.

    tau = 0: ideal derivatives, states (y, y', i2, i4, w). tau > 0: the law's
    derivatives s/(tau s + 1) applied twice, with the filter states f1 = y/(tau s + 1)
    and f2 = d1/(tau s + 1) (d1 = (y - f1)/tau, d2 = (d1 - f2)/tau) appended.

    Parameters
    ----------
    m : float
        Mass on the axis [kg].
    axis : dict
        The linearised axis (``inverse_square_axis``).
    gains : CascadeGains
        The law's gains.
    tau : float, optional
        Time constant of the derivative filters [s] (0: ideal derivatives).

    Returns
    -------
    ndarray
        (5, 5), or (7, 7) with tau > 0.
    """
    Ap, Bp = axis_plant(m, axis)
    n = 5 if tau <= 0 else 7
    A = np.zeros((n, n))
    A[:4, :4] = Ap
    A[4, 0] = 1.0
    dV = np.zeros(n)                       # dV as a row over the closed-loop state
    dV[0], dV[4] = -gains.Kp, -gains.Ki
    if tau <= 0:
        # y'' = Ap[1] x does not depend on dV, so the y'' term is a row over the state
        dV[1] -= gains.Kd
        dV[:4] -= gains.Kdd * Ap[1]
    else:
        d1 = np.zeros(n)
        d1[0], d1[5] = 1.0 / tau, -1.0 / tau
        d2 = d1.copy()
        d2[6] -= 1.0
        d2 /= tau
        A[5, 0], A[5, 5] = 1.0 / tau, -1.0 / tau
        A[6] = d1 / tau
        A[6, 6] -= 1.0 / tau
        dV -= gains.Kd * d1 + gains.Kdd * d2
    A[:4] += np.outer(Bp, dV)
    return A


def cascade_roots(m: float, axis: dict, gains: CascadeGains, tau: float = 0.0) -> np.ndarray:
    """The closed-loop poles of ``cascade_state_space``.

    Parameters
    ----------
    m : float
        Mass on the axis [kg].
    axis : dict
        The linearised axis (``inverse_square_axis``).
    gains : CascadeGains
        The law's gains.
    tau : float, optional
        Time constant of the derivative filters [s].

    Returns
    -------
    ndarray of complex
        The eigenvalues [1/s].
    """
    return np.linalg.eigvals(cascade_state_space(m, axis, gains, tau))


def inverse_square_axis(k: float, gap: float, y: float, i_plus: float, i_minus: float, R: float,
                        L_leak: float) -> dict:
    """Linearisation of the force law k i^2/g^2 and its coils at offset y, currents i+/-.

    L_j = L_leak + 2 k/g_j, so dL/dy gives the force (Starikov & Kostyukov (1)) and the
    back-EMF k_E = i dL/dy; the + coil has the gap gap - y.

    Parameters
    ----------
    k : float
        Force constant [N m^2/A^2].
    gap : float
        Nominal air gap [m].
    y : float
        Offset from the centre [m].
    i_plus, i_minus : float
        Currents of the + and - coils [A].
    R : float
        Coil resistance [Ohm].
    L_leak : float
        Leakage inductance [H].

    Returns
    -------
    dict
        ki2, ki4 [N/A], k_F [N/m], L2, L4, L24, L42 [H], k_E2, k_E4 [V s/m], R2, R4 [Ohm].
    """
    gp, gm = gap - y, gap + y
    return {'ki2': 2 * k * i_plus / gp ** 2, 'ki4': -2 * k * i_minus / gm ** 2,
            'k_F': 2 * k * (i_plus ** 2 / gp ** 3 + i_minus ** 2 / gm ** 3),
            'L2': L_leak + 2 * k / gp, 'L4': L_leak + 2 * k / gm, 'L24': 0.0, 'L42': 0.0,
            'k_E2': 2 * k * i_plus / gp ** 2, 'k_E4': 2 * k * i_minus / gm ** 2,
            'R2': R, 'R4': R}


def magnet_axis(pair: MagnetPair, offset: float = 0.0, i_plus: float | None = None,
                i_minus: float | None = None) -> dict:
    """The linearised axis of a ``MagnetPair`` at an offset and currents.

    Parameters
    ----------
    pair : model.magnet.MagnetPair
        The magnet pair.
    offset : float, optional
        Offset from the centre [m].
    i_plus, i_minus : float, optional
        Coil currents [A] (default: the bias current).

    Returns
    -------
    dict
        As ``inverse_square_axis``.
    """
    ip = pair.bias_current if i_plus is None else i_plus
    im = pair.bias_current if i_minus is None else i_minus
    return inverse_square_axis(pair.k, pair.gap, offset, ip, im, pair.R, pair.L_leak)


def sampled_loop_matrix(m: float, axis: dict, gains: CascadeGains, dt: float,
                        tau: float) -> np.ndarray:
    """The implemented sampled-data loop as one linear map z_k+1 = M z_k.

    Plant (y, y', i2, i4) discretised exactly with the voltage held over dt (ZOH); the law
    as ``control.cascade_axis.CascadeAxis`` computes it (backward-Euler filtered derivatives,
    rectangular integral, output applied for the next period), without its saturation and
    quantisation. z = (plant, e_k-1, d1_k-1, d2_k-1, w_k-1). Stable when the spectral
    radius of M is below 1.

    Parameters
    ----------
    m : float
        Mass on the axis [kg].
    axis : dict
        The linearised axis (``inverse_square_axis``).
    gains : CascadeGains
        The law's gains.
    dt : float
        Control period [s].
    tau : float
        Time constant of the derivative filters [s].

    Returns
    -------
    ndarray
        M, (8, 8).
    """
    from scipy.linalg import expm
    Ap, Bp = axis_plant(m, axis)
    E = expm(np.block([[Ap * dt, Bp[:, None] * dt], [np.zeros((1, 5))]]))
    Phi, Gam = E[:4, :4], E[:4, 4]
    Ac, Bc, Cc, Dc = cascade_linear(gains, tau, dt)
    # e_k = y_k (the first plant state); dV_k = Cc z + Dc e, z_k+1 = Ac z + Bc e
    e0 = np.zeros((1, 4))
    e0[0, 0] = 1.0
    return np.block([[Phi + Dc[0, 0] * np.outer(Gam, e0[0]), np.outer(Gam, Cc[0])],
                     [Bc @ e0, Ac]])


def sampled_spectral_radius(m: float, axis: dict, gains: CascadeGains, dt: float,
                            tau: float) -> float:
    """The spectral radius of ``sampled_loop_matrix`` (< 1: stable).

    Parameters
    ----------
    m : float
        Mass on the axis [kg].
    axis : dict
        The linearised axis (``inverse_square_axis``).
    gains : CascadeGains
        The law's gains.
    dt : float
        Control period [s].
    tau : float
        Time constant of the derivative filters [s].

    Returns
    -------
    float
    """
    return float(np.max(np.abs(np.linalg.eigvals(sampled_loop_matrix(m, axis, gains, dt, tau)))))


def place_cascade(m: float, axis: dict, poles: Sequence[complex],
                  tau: float = 0.0) -> CascadeGains:
    """Cascade gains that put four closed-loop poles at ``poles``.

    The characteristic polynomial of ``cascade_state_space`` is affine in the four gains
    (single input), so the gains solve a linear system in its coefficients; the fifth pole
    (the common-mode coil current, -R/L at the centre) is not moved by the law and is
    kept. With tau > 0 the two filter poles are kept as well (approximately: they are
    taken from the tau = 0 design).

    Parameters
    ----------
    m : float
        Mass on the axis [kg].
    axis : dict
        The linearised axis (``inverse_square_axis``).
    poles : sequence of complex
        Four poles [1/s].
    tau : float, optional
        Time constant of the derivative filters [s].

    Returns
    -------
    CascadeGains
    """
    ZERO = CascadeGains(Kp=1e-300)

    def coeffs(g):
        return np.real(np.poly(cascade_state_space(m, axis, g)))
    c0 = coeffs(ZERO)
    basis = [ZERO.with_(Kp=1.0), ZERO.with_(Ki=1.0), ZERO.with_(Kd=1.0), ZERO.with_(Kdd=1.0)]
    M = np.column_stack([coeffs(b) - c0 for b in basis])
    # the uncontrolled (common-mode) pole: the open-loop root no gain moves
    r_open = np.linalg.eigvals(cascade_state_space(m, axis, ZERO))
    moved = [np.linalg.eigvals(cascade_state_space(m, axis, g)) for g in (
        ZERO.with_(Kp=1e4 * axis['k_F'] / abs(axis['ki2'])), ZERO.with_(Kd=1e2),
        ZERO.with_(Kdd=1.0), ZERO.with_(Ki=1e5))]
    fixed = min(r_open, key=lambda r: sum(np.min(np.abs(rm - r)) for rm in moved))
    want = np.real(np.poly(np.append(np.asarray(poles, dtype=complex), fixed)))
    want = want / want[0] * c0[0]
    # rows span many decades (s^5 ... s^0): scale each equation, then the columns
    w = 1.0 / (np.abs(want) + np.abs(c0) + 1e-300)
    Ms = M * w[:, None]
    cs = np.linalg.norm(Ms, axis=0)
    sol, *_ = np.linalg.lstsq(Ms / cs, (want - c0) * w, rcond=None)
    sol = sol / cs
    Kp, Ki, Kd, Kdd = (float(v) for v in sol)
    return CascadeGains(Kp=Kp, Ki=max(Ki, 0.0), Kd=max(Kd, 0.0), Kdd=max(Kdd, 0.0))


def sampled_poles(m: float, axis: dict, gains: CascadeGains, dt: float, tau: float) -> np.ndarray:
    """Equivalent continuous poles log(z)/dt of the implemented sampled loop.

    Parameters
    ----------
    m : float
        Mass on the axis [kg].
    axis : dict
        The linearised axis (``inverse_square_axis``).
    gains : CascadeGains
        The law's gains.
    dt : float
        Control period [s].
    tau : float
        Time constant of the derivative filters [s].

    Returns
    -------
    ndarray of complex
        The poles [1/s]; the law's pure delays (z = 0) have none.
    """
    z = np.linalg.eigvals(sampled_loop_matrix(m, axis, gains, dt, tau))
    z = z[np.abs(z) > 1e-12]                # the law's pure delays (z = 0) have none
    return np.log(z.astype(complex)) / dt


def place_sampled(m: float, axis: dict, poles: Sequence[complex], dt: float,
                  tau: float) -> CascadeGains:
    """Cascade gains that put four poles of the implemented sampled loop at ``poles``.

    The gains enter the loop as one row of ``sampled_loop_matrix`` (single input), so its
    characteristic polynomial is affine in them, and so is the remainder of its division by
    the wanted quartic: four linear equations in four gains. The other roots (the
    common-mode coil current, the derivative filters, the law's delay) are where the law
    puts them; ``sampled_poles`` lists all.

    Parameters
    ----------
    m : float
        Mass on the axis [kg].
    axis : dict
        The linearised axis (``inverse_square_axis``).
    poles : sequence of complex
        Four continuous poles [1/s], placed as z = exp(p dt).
    dt : float
        Control period [s].
    tau : float
        Time constant of the derivative filters [s].

    Returns
    -------
    CascadeGains

    Raises
    ------
    ValueError
        If a gain comes out negative (the poles are not reachable with this law).
    """
    want = np.real(np.poly(np.exp(np.asarray(poles, dtype=complex) * dt)))

    def rem(Kp, Ki, Kd, Kdd):
        g = CascadeGains(Kp=max(Kp, 1e-300), Ki=Ki, Kd=Kd, Kdd=Kdd)   # Kp > 0, as ZERO above
        c = np.real(np.poly(sampled_loop_matrix(m, axis, g, dt, tau)))
        _, r = np.polydiv(c, want)
        return np.concatenate([np.zeros(len(want) - 1 - len(r)), r])
    r0 = rem(0.0, 0.0, 0.0, 0.0)
    scale = (1e6, 1e8, 1e3, 1.0)           # typical magnitudes: a well-conditioned system
    M = np.column_stack([(rem(*[scale[i] if i == j else 0.0 for i in range(4)]) - r0)
                         for j in range(4)])
    x = np.linalg.solve(M, -r0) * np.array(scale)
    if np.any(x < 0):
        raise ValueError('the poles %s need a negative gain on the sampled loop (Kp, Ki, Kd, '
                         'Kdd = %s): not reachable with the cascade law' % (
                             list(poles), ', '.join('%.4g' % v for v in x)))
    return CascadeGains(Kp=float(x[0]), Ki=float(x[1]), Kd=float(x[2]), Kdd=float(x[3]))
