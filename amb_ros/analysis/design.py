"""Controller design from the model of the configured machine (python-control), for
the ``lti`` law (control.lti).

The model is the stack's own: the plant's sampled step map linearised at the
levitated operating point (analysis.sensitivity: RK4/ZOH, coils L/R, back-EMF,
the offset currents, the rigid rotor), restricted to one coordinate the law runs,
as a single-input single-output system from the coordinate's action u to its
position, reduced to its minimal realisation:
- axial: z from dV of the axial pair;
- radial, per plane (x and y alike at rest): the translation of the centre of mass
  from u_t (dV_a = dV_b = u_t) and the tilt from u_r (dV_a = s_a u_r, dV_b = s_b u_r),
  the law's ``coordinates: modes`` (exactly decoupled for a symmetric rotor; the
  acceptance then judges the design on the full coupled loop).

``lqg``: a discrete LQG regulator with integral action: the model augmented by
w_k+1 = w_k + y_k dt; state feedback from ``control.dlqr`` with Q = diag(q_pos
C'C / pos_scale^2, q_int / int_scale^2) and R = 1 / volt_scale^2; a predictor
Kalman filter from ``control.dlqe`` (process noise on the coil voltages, sensor
noise on the position). The compensator u = -C(z) e has no direct feedthrough.
``place``: the same structure with the state-feedback and observer poles placed
(``control.place``) at the continuous poles given, mapped by z = e^{s dt}.

The result is written in the law's own terms, as ``form: z_zpk``: the compensator's
zeros, poles and gain in z (exact; a polynomial in z would be ill-conditioned with
poles this close to 1 at 10 kHz).
"""
from __future__ import annotations



from collections.abc import Sequence

from typing import TYPE_CHECKING
import numpy as np

from amb_ros.analysis.sensitivity import AXIAL_COILS, RADIAL_COILS, plant_map
from amb_ros.model.plant import AXIAL_STATES, RADIAL_STATES

if TYPE_CHECKING:
    from amb_ros.model.plant import PlantParams
    import control


def coordinate_models(plant_params: PlantParams, setpoints: Sequence[float], bias: Sequence[float],
                      dt: float, substeps: int = 1, s_a: float | None = None,
                      s_b: float | None = None) -> dict:
    """The plant of each coordinate the law runs, as python-control systems.

    Parameters
    ----------
    plant_params : model.plant.PlantParams
        The plant's parameters.
    setpoints : sequence of float
        The five bearing-axis setpoints (z, xa, ya, xb, yb) [m].
    bias : sequence of float
        The ten coil voltages at the operating point [V].
    dt : float
        Control period [s].
    substeps : int, optional
        RK4 sub-steps per period.
    s_a, s_b : float, optional
        The bearings' positions from the centre of mass [m] (default: the plant's).

    Returns
    -------
    dict
        {'axial' | 'translation' | 'tilt': control.StateSpace (discrete, dt)}, from the
        coordinate's action [V] (tilt: [V/m of lever]) to its position [m] (tilt: [rad]),
        each minimal (``minimal``).
    """
    import control

    from amb_ros.model.plant import NonlinearPlant
    from amb_ros.model.rotor import SpinProfile
    from dataclasses import replace
    pp = replace(plant_params, rotor=plant_params.rotor.with_(unbalance=0.0),
                 spin=SpinProfile())
    plant = NonlinearPlant(pp)
    s0, v0 = plant.operating_point(setpoints, list(bias))
    Phi, Gam, _ = plant_map(plant, s0, v0, dt, substeps)
    out = {}
    ix = list(AXIAL_STATES)
    b = Gam[ix][:, AXIAL_COILS[0]] - Gam[ix][:, AXIAL_COILS[1]]
    c = np.zeros((1, len(ix)))
    c[0, ix.index(0)] = 1.0
    out['axial'] = control.ss(Phi[np.ix_(ix, ix)], b[:, None], c, [[0.0]], dt)
    ix = list(RADIAL_STATES)
    A = Phi[np.ix_(ix, ix)]
    G = Gam[np.ix_(ix, list(RADIAL_COILS))]
    s_a = pp.rotor.s_a if s_a is None else s_a
    s_b = pp.rotor.s_b if s_b is None else s_b
    span = s_b - s_a
    # radial coils: xa+, xa-, ya+, ya-, xb+, xb-, yb+, yb-; the x plane
    dv_a, dv_b = G[:, 0] - G[:, 1], G[:, 4] - G[:, 5]
    pos = {1: ix.index(1), 3: ix.index(3)}          # xa, xb in the state
    for name, bvec, crow in (
            ('translation', dv_a + dv_b, {1: s_b / span, 3: -s_a / span}),
            ('tilt', s_a * dv_a + s_b * dv_b, {1: -1.0 / span, 3: 1.0 / span})):
        c = np.zeros((1, len(ix)))
        for k, v in crow.items():
            c[0, pos[k]] = v
        out[name] = control.ss(A, bvec[:, None], c, [[0.0]], dt)
    return {k: minimal(v) for k, v in out.items()}


def _krylov_basis(A, b, tol):
    """Orthonormal basis of span{b, A b, A^2 b, ...} (Arnoldi, re-orthogonalised)."""
    n = A.shape[0]
    V = []
    v = b / np.linalg.norm(b)
    scale = np.linalg.norm(A, 2)
    for _ in range(n):
        V.append(v)
        w = A @ v
        for _ in range(2):
            for u in V:
                w = w - (u @ w) * u
        if np.linalg.norm(w) <= tol * scale:
            break
        v = w / np.linalg.norm(w)
    return np.column_stack(V)


def minimal(sys: control.StateSpace, tol: float = 1e-09) -> control.StateSpace:
    """The controllable and observable part of a SISO StateSpace.

    Orthogonal projections on the Krylov subspaces, after scipy's balancing of A: what
    python-control's ``minreal`` does with slycot, which has no wheel here.

    Parameters
    ----------
    sys : control.StateSpace
        A single-input single-output system.
    tol : float, optional
        Relative tolerance of the Krylov bases' rank.

    Returns
    -------
    control.StateSpace
    """
    import control
    from scipy.linalg import matrix_balance
    A, B, C = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C))
    _, (sc, _) = matrix_balance(A, permute=False, separate=True)
    A, B, C = A * (1 / sc)[:, None] * sc[None, :], B / sc[:, None], C * sc[None, :]
    V = _krylov_basis(A, B[:, 0], tol)                      # controllable
    A1, B1, C1 = V.T @ A @ V, V.T @ B, C @ V
    W = _krylov_basis(A1.T, C1[0], tol)                     # observable part of it
    return control.ss(W.T @ A1 @ W, W.T @ B1, C1 @ W, np.asarray(sys.D, float), sys.dt)


def _augmented(sys):
    """(A, B, C) of the model with the integral w+ = w + y dt of the position."""
    A, B, C = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C))
    n = A.shape[0]
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n] = A
    Aa[n, :n] = C[0] * sys.dt
    Aa[n, n] = 1.0
    Ba = np.vstack([B, [[0.0]]])
    return Aa, Ba, C


def lqg(sys: control.StateSpace, pos_scale: float = 1e-06, volt_scale: float = 1.0,
        int_time: float = 0.01, q_int: float = 1.0, noise_volt: float = 1.0,
        noise_pos: float = 1e-08) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A discrete LQG compensator with integral action (the module docstring).

    Parameters
    ----------
    sys : control.StateSpace
        A coordinate's discrete plant (``coordinate_models``).
    pos_scale : float, optional
        Position scale of the state weight [m].
    volt_scale : float, optional
        Voltage scale of the input weight [V].
    int_time : float, optional
        Time scale of the integral's weight [s].
    q_int : float, optional
        Weight of the integral.
    noise_volt : float, optional
        Process noise on the coil voltage [V].
    noise_pos : float, optional
        Sensor noise on the position [m].

    Returns
    -------
    A, B, C, D : ndarray
        The compensator in z, the map e -> -u from e = y - r (the law's C: u = -C(z) e).
    """
    import control
    Aa, Ba, C = _augmented(sys)
    n = Aa.shape[0] - 1
    Q = np.zeros((n + 1, n + 1))
    Q[:n, :n] = C.T @ C / pos_scale ** 2
    Q[n, n] = q_int / (pos_scale * int_time) ** 2
    R = np.array([[1.0 / volt_scale ** 2]])
    K, _, _ = control.dlqr(Aa, Ba, Q, R)
    A, B = np.asarray(sys.A, float), np.asarray(sys.B, float)
    L, _, _ = control.dlqe(A, B, C, np.array([[noise_volt ** 2]]), np.array([[noise_pos ** 2]]))
    return _compensator(A, B, C, np.asarray(K, float), np.asarray(L, float), sys.dt)


def place(sys: control.StateSpace, poles: Sequence[complex],
          observer_poles: Sequence[complex]
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The same compensator as ``lqg`` with its poles placed.

    Parameters
    ----------
    sys : control.StateSpace
        A coordinate's discrete plant (``coordinate_models``).
    poles : sequence of complex
        State-feedback poles (n + 1, continuous [1/s], the integral's included).
    observer_poles : sequence of complex
        Observer poles (n, continuous [1/s]).

    Returns
    -------
    A, B, C, D : ndarray
        As ``lqg``.
    """
    import control
    Aa, Ba, C = _augmented(sys)
    dt = sys.dt
    K = control.place(Aa, Ba, np.exp(np.asarray(poles) * dt))
    A, B = np.asarray(sys.A, float), np.asarray(sys.B, float)
    Lt = control.place(A.T, C.T, np.exp(np.asarray(observer_poles) * dt))
    return _compensator(A, B, C, np.asarray(K, float), np.asarray(Lt, float).T, dt)


def _compensator(A, B, C, K, L, dt):
    """x^+ = A x^ + B u + L (e - C x^), w+ = w + e dt, u = -Kx x^ - Kw w:
    the law's C(z) = -u/e as (Ac, Bc, Cc, Dc)."""
    n = A.shape[0]
    Kx, Kw = K[:, :n], K[:, n:]
    Ac = np.zeros((n + 1, n + 1))
    Ac[:n, :n] = A - B @ Kx - L @ C
    Ac[:n, n:] = -B @ Kw
    Ac[n, n] = 1.0
    Bc = np.vstack([L, [[dt]]])
    Cc = np.hstack([Kx, Kw])               # -u = Kx x^ + Kw w
    Dc = np.zeros((1, 1))
    return Ac, Bc, Cc, Dc


def as_zpk(Ac: np.ndarray, Bc: np.ndarray, Cc: np.ndarray,
           Dc: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(zeros, poles, gain) in z of a discrete controller (the law's ``z_zpk``).

    Parameters
    ----------
    Ac, Bc, Cc, Dc : ndarray
        The controller's state space.

    Returns
    -------
    zeros, poles : ndarray of complex
    gain : float
    """
    import warnings

    from scipy import signal
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', signal.BadCoefficients)
        z, p, k = signal.ss2zpk(Ac, Bc, Cc, Dc)
    z = [x for x in np.atleast_1d(z) if np.isfinite(x)]
    return z, list(np.atleast_1d(p)), float(k)


def pairs(roots: Sequence[complex]) -> list:
    """The law's zpk form of roots: one of each conjugate pair (im > 0), and the reals.

    Parameters
    ----------
    roots : sequence of complex
        Roots closed under conjugation.

    Returns
    -------
    list of [float, float]
        (re, im) pairs.
    """
    out = []
    for r in roots:
        r = complex(r)
        if abs(r.imag) <= 1e-9 * max(1.0, abs(r)):
            out += [float(r.real), 0.0]
        elif r.imag > 0:
            out += [float(r.real), float(r.imag)]
    return out
