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
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from amb_ros.errors import non_negative, positive
from amb_ros.jit import Row, jitable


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


# ------------------------------------------------------------ the law's discrete update
# One axis of the cascade as two rows of floats, each field named once here (the Python
# law keeps them, engine.loop_kernel steps them compiled): its state A, the setpoint
# ramp's fields first (an lti law's ramps have those alone), and its constants G.
A_RAMP_STARTED, A_RAMP_START, A_RAMP_K, A_SETPOINT = 0, 1, 2, 3
A_E_STARTED, A_E_PREV, A_D1, A_D2, A_W, A_SATURATED = 4, 5, 6, 7, 8, 9
A_LAW_SATURATED = 10           # an lti law's own saturated flag, on its first axis
N_STATE = 11
G_KP, G_KI, G_KD, G_KDD, G_TAU, G_DT, G_U0, G_V_MIN, G_V_MAX, G_PWM_STEP = range(10)
G_RAMP_STEPS, G_TARGET = 10, 11
N_CONST = 12


@jitable
def ramp_next(A: Row, G: Row, x: float) -> float:
    """The lift-off ramp's setpoint of this step (``control.cascade.SetpointRamp``): from
    the first measurement ``x`` to G[G_TARGET] in G[G_RAMP_STEPS] steps, then the target."""
    if A[A_RAMP_STARTED] == 0.0:
        A[A_RAMP_STARTED], A[A_RAMP_START] = 1.0, x
    k, n = A[A_RAMP_K], G[G_RAMP_STEPS]
    if k < n:
        A[A_SETPOINT] = A[A_RAMP_START] + k / n * (G[G_TARGET] - A[A_RAMP_START])
    else:
        A[A_SETPOINT] = G[G_TARGET]
    A[A_RAMP_K] = k + 1.0
    return A[A_SETPOINT]


@jitable
def cascade_update(A: Row, G: Row, x: float) -> tuple[float, float]:
    """One control period of one axis (the module's law, discrete as
    ``control.cascade`` describes it): (v+, v-) from the measurement ``x``, the state
    ``A`` moved on."""
    e = x - ramp_next(A, G, x)
    if A[A_E_STARTED] == 0.0:
        A[A_E_STARTED], A[A_E_PREV] = 1.0, e
    tau, dt = G[G_TAU], G[G_DT]
    a = tau + dt
    d1 = (tau * A[A_D1] + (e - A[A_E_PREV])) / a
    d2 = (tau * A[A_D2] + (d1 - A[A_D1])) / a
    A[A_E_PREV], A[A_D1], A[A_D2] = e, d1, d2
    w = A[A_W] + e * dt
    dv = -(G[G_KDD] * d2 + G[G_KD] * d1 + G[G_KP] * e + G[G_KI] * w)
    step = G[G_PWM_STEP]
    if step != 0.0:
        dv = step * round(dv / step)
    U0, lo, hi = G[G_U0], G[G_V_MIN], G[G_V_MAX]
    vp, vm = U0 + dv, U0 - dv
    sat = not (lo <= vp <= hi and lo <= vm <= hi)
    # conditional integration: hold the integral while it would deepen saturation
    if not sat or (e > 0) == (dv > 0):
        A[A_W] = w
    A[A_SATURATED] = 1.0 if sat else 0.0
    return (lo if vp < lo else hi if vp > hi else vp,
            lo if vm < lo else hi if vm > hi else vm)


def cascade_constants(gains: CascadeGains, tau: float, dt: float, bias_voltage: float = 0.0,
                      v_min: float = -np.inf, v_max: float = np.inf,
                      pwm_step: float = 0.0, ramp_steps: int = 0,
                      target: float = 0.0) -> list[float]:
    """G, the constants of one axis of ``cascade_update`` (a list)."""
    G = [0.0] * N_CONST
    put_gains(G, gains)
    G[G_TAU], G[G_DT], G[G_U0], G[G_V_MIN], G[G_V_MAX] = tau, dt, bias_voltage, v_min, v_max
    G[G_PWM_STEP], G[G_RAMP_STEPS], G[G_TARGET] = pwm_step, float(ramp_steps), target
    return G


def put_gains(G: Row, gains: CascadeGains) -> None:
    """The gains' fields of the constants ``G`` (a live change writes only these)."""
    G[G_KP], G[G_KI], G[G_KD], G[G_KDD] = gains.Kp, gains.Ki, gains.Kd, gains.Kdd


@jitable
def retune(A: Row, G: Row, Kp: float, Ki: float, Kd: float, Kdd: float) -> None:
    """New gains in the loop without a bump in the integral term: the integral ``w`` is
    rescaled so that Ki w is unchanged where both the old and the new Ki are > 0 (a
    scheduled law, ``control.schedule``; a live set writes ``put_gains`` alone)."""
    if G[G_KI] > 0.0 and Ki > 0.0:
        A[A_W] = A[A_W] * (G[G_KI] / Ki)
    G[G_KP], G[G_KI], G[G_KD], G[G_KDD] = Kp, Ki, Kd, Kdd


LINEAR_STATE = (A_E_PREV, A_D1, A_D2, A_W)     # what the law carries from step to step


def cascade_linear(gains: CascadeGains, tau: float,
                   dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of ``cascade_update`` without saturation and quantisation, from the
    error e_k to dV_k, state z = (e_k-1, d1_k-1, d2_k-1, w_k-1): the update itself
    applied to the unit vectors (the sampled-loop analyses use it as it is, four states
    whatever the gains; the law's ``linear_form`` drops the unread ones,
    ``drop_unread_states``)."""
    G = cascade_constants(gains, tau, dt)

    def update(z, e):
        A = [0.0] * N_STATE
        A[A_RAMP_STARTED] = A[A_E_STARTED] = 1.0
        for j, f in enumerate(LINEAR_STATE):
            A[f] = z[j]
        dv = cascade_update(A, G, e)[0]
        return np.array([A[f] for f in LINEAR_STATE]), dv
    cols = [update(col, 0.0) for col in np.eye(4)]
    zB, dD = update(np.zeros(4), 1.0)
    return (np.column_stack([c[0] for c in cols]), zB[:, None],
            np.array([[c[1] for c in cols]]), np.array([[dD]]))


def drop_unread_states(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) without the states that no output and no other state reads (removed
    one at a time: one left out may have been the only reader of another). The
    integrator of a law with Ki = 0, a PD: kept, its pole at 1 would make the
    acceptance judge a stable loop marginal although nothing it does reaches the
    rotor."""
    keep = list(range(A.shape[0]))
    while True:
        unread = [j for j in keep if C[0, j] == 0.0 and
                  all(A[i, j] == 0.0 for i in keep if i != j)]
        if not unread:
            break
        keep.remove(unread[0])
    ix = np.array(keep, dtype=int)
    return A[np.ix_(ix, ix)], B[ix], C[:, ix], D


def three_loop_gains(k_pwm: float, U: float, k_os: float, k_pd: float, T_pd: float, k_p: float,
                     k_v: float, T_i: float) -> CascadeGains:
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


def sampled_loop_matrix(m: float, axis: dict, gains: CascadeGains, dt: float,
                        tau: float) -> np.ndarray:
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
    Ac, Bc, Cc, Dc = cascade_linear(gains, tau, dt)
    # e_k = y_k (the first plant state); dV_k = Cc z + Dc e, z_k+1 = Ac z + Bc e
    e0 = np.zeros((1, 4))
    e0[0, 0] = 1.0
    return np.block([[Phi + Dc[0, 0] * np.outer(Gam, e0[0]), np.outer(Gam, Cc[0])],
                     [Bc @ e0, Ac]])


def sampled_spectral_radius(m: float, axis: dict, gains: CascadeGains, dt: float,
                            tau: float) -> float:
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
