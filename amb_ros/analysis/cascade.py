"""Linear closed loop of one bearing axis under the cascade law (control.cascade).

Plant (the linearised axis: force gains ki2, ki4 of the + and - coils, stiffness
k_F, coils R, L, mutual L24 = L42, back-EMF k_E, as ``starikov.linear_axis_*``):
    m y'' = ki2 i2 + ki4 i4 + k_F y
    +dV = R2 i2 + L2 i2' + L24 i4' + k_E2 y'
    -dV = R4 i4 + L4 i4' + L42 i2' - k_E4 y'
regulator dV = -(Kdd y'' + Kd y' + Kp y + Ki w), w' = y; states (y, y', i2, i4, w),
optionally with the law's derivative filters; and the sampled loop exactly as the
law runs it (``sampled_loop_matrix``). The gains (``CascadeGains``) and the
paper's three-loop expansion live here, below the control layer that runs them.
"""
from dataclasses import dataclass, replace

import numpy as np

from amb_ros.errors import non_negative, positive


@dataclass(frozen=True)
class CascadeGains:
    Kp: float          # [V/m]
    Ki: float = 0.0    # [V/(m s)]
    Kd: float = 0.0    # [V s/m]
    Kdd: float = 0.0   # [V s^2/m]

    def __post_init__(self):
        positive('Kp', self.Kp)
        for k in ('Ki', 'Kd', 'Kdd'):
            non_negative(k, getattr(self, k))

    def with_(self, **kw):
        return replace(self, **kw)


def three_loop_gains(k_pwm, U, k_os, k_pd, T_pd, k_p, k_v, T_i):
    """SI cascade gains of the paper's three loops (expansion in the module docstring)."""
    for name, v in (('k_pwm', k_pwm), ('U', U), ('k_os', k_os), ('k_pd', k_pd),
                    ('k_p', k_p), ('T_i', T_i)):
        positive(name, v)
    non_negative('T_pd', T_pd)
    non_negative('k_v', k_v)
    g = k_pwm * U * k_os * k_pd
    return CascadeGains(Kp=g * k_p * (1.0 + T_pd / T_i), Ki=g * k_p / T_i,
                        Kd=g * (T_pd * k_p + k_v), Kdd=g * T_pd * k_v)


def axis_plant(m, axis):
    """Open-loop (Ap, Bp) of one axis: states (y, y', i2, i4), input dV (+dV on coil 2,
    -dV on coil 4), from the module docstring's equations."""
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


def cascade_state_space(m, axis, gains, tau=0.0):
    """Closed-loop A of one axis; ``gains`` a CascadeGains, ``tau`` the derivative filter.

    tau = 0: ideal derivatives, states (y, y', i2, i4, w). tau > 0: the law's
    derivatives s/(tau s + 1) applied twice, with the filter states f1 = y/(tau s + 1)
    and f2 = d1/(tau s + 1) (d1 = (y - f1)/tau, d2 = (d1 - f2)/tau) appended.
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


def cascade_roots(m, axis, gains, tau=0.0):
    return np.linalg.eigvals(cascade_state_space(m, axis, gains, tau))


def inverse_square_axis(k, gap, y, i_plus, i_minus, R, L_leak):
    """Linearisation of the force law k i^2/g^2 and its coils at offset y, currents i+/-.

    L_j = L_leak + 2 k/g_j, so dL/dy gives the force (Starikov & Kostyukov (1)) and
    the back-EMF k_E = i dL/dy; the + coil has the gap gap - y.
    """
    gp, gm = gap - y, gap + y
    return {'ki2': 2 * k * i_plus / gp ** 2, 'ki4': -2 * k * i_minus / gm ** 2,
            'k_F': 2 * k * (i_plus ** 2 / gp ** 3 + i_minus ** 2 / gm ** 3),
            'L2': L_leak + 2 * k / gp, 'L4': L_leak + 2 * k / gm, 'L24': 0.0, 'L42': 0.0,
            'k_E2': 2 * k * i_plus / gp ** 2, 'k_E4': 2 * k * i_minus / gm ** 2,
            'R2': R, 'R4': R}


def magnet_axis(pair, offset=0.0, i_plus=None, i_minus=None):
    """The linearised axis of a ``MagnetPair`` at an offset and currents (default bias)."""
    ip = pair.bias_current if i_plus is None else i_plus
    im = pair.bias_current if i_minus is None else i_minus
    return inverse_square_axis(pair.k, pair.gap, offset, ip, im, pair.R, pair.L_leak)


def sampled_loop_matrix(m, axis, gains, dt, tau):
    """The implemented sampled-data loop as one linear map z_k+1 = M z_k.

    Plant (y, y', i2, i4) discretised exactly with the voltage held over dt (ZOH);
    the law as ``control.cascade.CascadeAxis`` computes it (backward-Euler
    filtered derivatives, rectangular integral, output applied for the next
    period), without its saturation and quantisation. z = (plant, e_k-1, d1_k-1,
    d2_k-1, w_k-1). Stable when the spectral radius of M is below 1.
    """
    from scipy.linalg import expm
    Ap, Bp = axis_plant(m, axis)
    E = expm(np.block([[Ap * dt, Bp[:, None] * dt], [np.zeros((1, 5))]]))
    Phi, Gam = E[:4, :4], E[:4, 4]
    a = tau + dt

    def update(z):
        x, e_prev, d1p, d2p, wp = z[:4], z[4], z[5], z[6], z[7]
        e = x[0]
        d1 = (tau * d1p + e - e_prev) / a
        d2 = (tau * d2p + d1 - d1p) / a
        w = wp + e * dt
        dv = -(gains.Kdd * d2 + gains.Kd * d1 + gains.Kp * e + gains.Ki * w)
        return np.concatenate([Phi @ x + Gam * dv, [e, d1, d2, w]])
    return np.column_stack([update(col) for col in np.eye(8)])


def sampled_spectral_radius(m, axis, gains, dt, tau):
    return float(np.max(np.abs(np.linalg.eigvals(sampled_loop_matrix(m, axis, gains, dt, tau)))))


def place_cascade(m, axis, poles, tau=0.0):
    """Cascade gains (Kp, Ki, Kd, Kdd) that put four closed-loop poles at ``poles``.

    The characteristic polynomial of ``cascade_state_space`` is affine in the four
    gains (single input), so the gains solve a linear system in its coefficients;
    the fifth pole (the common-mode coil current, -R/L at the centre) is not moved
    by the law and is kept. With tau > 0 the two filter poles are kept as well
    (approximately: they are taken from the tau = 0 design). Returns CascadeGains.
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
        ZERO.with_(Kp=1e4 * axis['k_F'] / abs(axis['ki2'])), ZERO.with_(Kd=1e2), ZERO.with_(Kdd=1.0),
        ZERO.with_(Ki=1e5))]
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


def sampled_poles(m, axis, gains, dt, tau):
    """Equivalent continuous poles log(z)/dt [1/s] of the implemented sampled loop
    (``sampled_loop_matrix``: ZOH, filtered derivatives, rectangular integral)."""
    z = np.linalg.eigvals(sampled_loop_matrix(m, axis, gains, dt, tau))
    z = z[np.abs(z) > 1e-12]                # the law's pure delays (z = 0) have none
    return np.log(z.astype(complex)) / dt


def place_sampled(m, axis, poles, dt, tau):
    """Cascade gains (Kp, Ki, Kd, Kdd) that put four poles of the implemented sampled loop
    at ``poles`` (continuous [1/s], placed as z = exp(p dt)).

    The gains enter the loop as one row of ``sampled_loop_matrix`` (single input), so
    its characteristic polynomial is affine in them, and so is the remainder of its
    division by the wanted quartic: four linear equations in four gains. The other
    roots (the common-mode coil current, the derivative filters, the law's delay) are
    where the law puts them; ``sampled_poles`` lists all. ValueError if a gain comes
    out negative (the poles are not reachable with this law)."""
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
