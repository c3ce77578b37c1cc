"""The cascade law of one bearing axis, dV = -(Kdd y'' + Kd y' + Kp y + Ki w), w' = y:
its gains (``CascadeGains``, and the paper's three loops expanded into them,
``three_loop_gains``) and its discrete update written once over two rows of named
fields (``ramp_next``, ``cascade_update``: what ``control.cascade_axis`` runs and the
compiled loop compiles), with the linear form derived from that update
(``cascade_linear``). Below the control layer that runs it; the linear loop it
closes with the plant is ``analysis.cascade_loop``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from amb_ros.errors import non_negative, positive
from amb_ros.jit import Row, jitable


@dataclass(frozen=True)
class CascadeGains:
    """The four gains of the cascade law dV = -(Kdd y'' + Kd y' + Kp y + Ki w), w' = y.

    Parameters
    ----------
    Kp : float
        Proportional gain [V/m], > 0.
    Ki : float
        Integral gain [V/(m s)], >= 0.
    Kd : float
        Derivative gain [V s/m], >= 0.
    Kdd : float
        Second-derivative gain [V s^2/m], >= 0.
    """
    Kp: float          # [V/m]
    Ki: float = 0.0    # [V/(m s)]
    Kd: float = 0.0    # [V s/m]
    Kdd: float = 0.0   # [V s^2/m]

    def __post_init__(self):
        positive('Kp', self.Kp)
        for k in ('Ki', 'Kd', 'Kdd'):
            non_negative(k, getattr(self, k))

    def with_(self, **kw: float) -> CascadeGains:
        """A copy with some gains changed.

        Parameters
        ----------
        **kw : float
            The gains to change, by name (Kp, Ki, Kd, Kdd).

        Returns
        -------
        CascadeGains
        """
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
    """The lift-off ramp's setpoint of this step (``control.cascade_axis.SetpointRamp``).

    From the first measurement ``x`` to G[G_TARGET] in G[G_RAMP_STEPS] steps, then the
    target.

    Parameters
    ----------
    A : Row
        The axis's state (its ramp fields ``A_RAMP_*``, ``A_SETPOINT`` move on).
    G : Row
        The axis's constants.
    x : float
        This step's measurement [m].

    Returns
    -------
    float
        The setpoint of this step [m].
    """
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
    """One control period of one axis, discrete as ``control.cascade_axis`` describes it.

    Parameters
    ----------
    A : Row
        The axis's state (``A_*``), moved on in place.
    G : Row
        The axis's constants (``G_*``: ``cascade_constants``).
    x : float
        This step's measurement [m].

    Returns
    -------
    tuple of float
        (v+, v-): the coil voltages [V], clamped to [G_V_MIN, G_V_MAX].
    """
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
    """G, the constants of one axis of ``cascade_update``.

    Parameters
    ----------
    gains : CascadeGains
        The law's gains.
    tau : float
        Time constant of the derivative filters [s].
    dt : float
        Control period [s].
    bias_voltage : float, optional
        U0, the voltage of both coils at dV = 0 [V].
    v_min, v_max : float, optional
        The amplifier's voltage range [V].
    pwm_step : float, optional
        Quantisation step of dV [V] (0: none).
    ramp_steps : int, optional
        Steps of the lift-off ramp (0: none).
    target : float, optional
        The setpoint the ramp ends at [m].

    Returns
    -------
    list of float
        G (``N_CONST`` fields ``G_*``).
    """
    G = [0.0] * N_CONST
    put_gains(G, gains)
    G[G_TAU], G[G_DT], G[G_U0], G[G_V_MIN], G[G_V_MAX] = tau, dt, bias_voltage, v_min, v_max
    G[G_PWM_STEP], G[G_RAMP_STEPS], G[G_TARGET] = pwm_step, float(ramp_steps), target
    return G


def put_gains(G: Row, gains: CascadeGains) -> None:
    """Write the gains' fields of the constants ``G`` (a live change writes only these).

    Parameters
    ----------
    G : Row
        The axis's constants, changed in place.
    gains : CascadeGains
        The new gains.
    """
    G[G_KP], G[G_KI], G[G_KD], G[G_KDD] = gains.Kp, gains.Ki, gains.Kd, gains.Kdd


@jitable
def retune(A: Row, G: Row, Kp: float, Ki: float, Kd: float, Kdd: float) -> None:
    """New gains in the loop without a bump in the integral term.

    The integral ``w`` is rescaled so that Ki w is unchanged where both the old and the
    new Ki are > 0 (a scheduled law, ``control.schedule``; a live set writes
    ``put_gains`` alone).

    Parameters
    ----------
    A : Row
        The axis's state (its integral is rescaled).
    G : Row
        The axis's constants (the gains are replaced).
    Kp, Ki, Kd, Kdd : float
        The new gains (``CascadeGains``' units).
    """
    if G[G_KI] > 0.0 and Ki > 0.0:
        A[A_W] = A[A_W] * (G[G_KI] / Ki)
    G[G_KP], G[G_KI], G[G_KD], G[G_KDD] = Kp, Ki, Kd, Kdd


LINEAR_STATE = (A_E_PREV, A_D1, A_D2, A_W)     # what the law carries from step to step


def cascade_linear(gains: CascadeGains, tau: float,
                   dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of ``cascade_update`` without saturation and quantisation.

    From the error e_k to dV_k, state z = (e_k-1, d1_k-1, d2_k-1, w_k-1): the update
    itself applied to the unit vectors (the sampled-loop analyses use it as it is, four
    states whatever the gains; the law's ``linear_form`` drops the unread ones,
    ``drop_unread_states``).

    Parameters
    ----------
    gains : CascadeGains
        The law's gains.
    tau : float
        Time constant of the derivative filters [s].
    dt : float
        Control period [s].

    Returns
    -------
    A, B, C, D : ndarray
        The discrete state space, shapes (4, 4), (4, 1), (1, 4), (1, 1).
    """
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
    """(A, B, C, D) without the states that no output and no other state reads.

    They are removed one at a time: one left out may have been the only reader of
    another. The integrator of a law with Ki = 0, a PD: kept, its pole at 1 would make
    the acceptance judge a stable loop marginal although nothing it does reaches the
    rotor.

    Parameters
    ----------
    A, B, C, D : ndarray
        A single-output state space.

    Returns
    -------
    A, B, C, D : ndarray
        The same system on the states that are read.
    """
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
    """SI cascade gains of Starikov & Kostyukov's three loops: with g = k_pwm U k_os k_pd,
    Kp = g k_p (1 + T_pd/T_i), Ki = g k_p/T_i, Kd = g (T_pd k_p + k_v), Kdd = g T_pd k_v.

    Parameters
    ----------
    k_pwm : float
        PWM gain (per unit), > 0.
    U : float
        Supply voltage [V], > 0.
    k_os : float
        Position sensor gain [V/m], > 0.
    k_pd : float
        Position loop's PD gain, > 0.
    T_pd : float
        Position loop's derivative time [s], >= 0.
    k_p : float
        Current-error gain, > 0.
    k_v : float
        Velocity gain [s], >= 0.
    T_i : float
        Integral time [s], > 0.

    Returns
    -------
    CascadeGains
    """
    for name, v in (('k_pwm', k_pwm), ('U', U), ('k_os', k_os), ('k_pd', k_pd),
                    ('k_p', k_p), ('T_i', T_i)):
        positive(name, v)
    non_negative('T_pd', T_pd)
    non_negative('k_v', k_v)
    g = k_pwm * U * k_os * k_pd
    return CascadeGains(Kp=g * k_p * (1.0 + T_pd / T_i), Ki=g * k_p / T_i,
                        Kd=g * (T_pd * k_p + k_v), Kdd=g * T_pd * k_v)
