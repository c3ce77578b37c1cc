"""Voronkov (1991): the saturated law as a nonlinear system (``analysis.voronkov`` has
its modal analysis, gains and equilibria).

The region of attraction of the unstable subsystem (2.8) (with exact early exits),
the gains that maximise it and the bound no admissible control exceeds; the full
closed loop (2.2) + (3.6) simulated from near the nodes, the experiment of section 5.
Equation numbers are the paper's.
"""
from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Callable, Sequence

import numpy as np

from amb_ros.analysis.voronkov import (c_star_closed_form, check_beta0, closed_loop_matrix,
                                       gain_matrix, is_stable_gain, proportional_beta,
                                       radial_eigenvalues, radial_modal, real_if_close,
                                       roa_horizon, sat, unstable_rhs)
from amb_ros.errors import positive
from amb_ros.model.linear import radial_plane_dimensionless


# ------------------------------------------------------------ region of attraction

def decided(lam1: float, lam2: float, G: np.ndarray, u_plus: float = 1.0,
            u_minus: float = 1.0) -> tuple[Callable, Callable]:
    """Two exact tests of (2.8) for early exits: attracted and diverged.

    Attracted: in a set the linear zone's closed loop (A = Lam - V G) never leaves and that
    lies where neither control saturates: for real eigenvalues the box of the modal
    coordinates |z_i| <= |z_i(t)|, else the largest Lyapunov ellipsoid (A^T P + P A = -I)
    there; the loop is linear inside, so the state converges. Diverged:
    |y_i| > 2 max(u+, u-)/lam_i: no admissible control can turn that mode back
    (y_i' = lam_i y_i -+ u1 -+ u2 keeps its sign). Both never change a classification the
    full horizon would give; they end the simulation early.

    Parameters
    ----------
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).
    G : ndarray
        The gain matrix.
    u_plus, u_minus : float, optional
        The saturation's limits, u in [-u_minus, u_plus].

    Returns
    -------
    attracted, diverged : callable
        Y (n, 2) -> bool array (n,).
    """
    from scipy.linalg import solve_continuous_lyapunov
    A = closed_loop_matrix(lam1, lam2, G)
    um = min(u_plus, u_minus)
    big = 2.0 * max(u_plus, u_minus) * 1.0001
    lim = np.array([big / lam1, big / lam2])
    ev, W = np.linalg.eig(A)
    if np.all(np.abs(ev.imag) < 1e-12):
        # a node: each modal coordinate z = W^-1 y decays on its own, so the box
        # |z_i| <= |z_i(t)| holds the future; inside the linear zone if for both rows
        # sum_i |(g^T W)_i| |z_i| <= u
        Wi, GW = np.linalg.inv(W.real), np.abs(G @ W.real)

        def attracted(Y):
            return np.all(np.abs(Y @ Wi.T) @ GW.T < 0.999 * um, axis=-1)
    else:
        P = solve_continuous_lyapunov(A.T, -np.eye(2))
        Pi = np.linalg.inv(P)
        c = 0.99 * min(um * um / float(g @ Pi @ g) for g in G)

        def attracted(Y):
            return np.einsum('ij,jk,ik->i', Y, P, Y) < c

    def diverged(Y):
        return np.any(np.abs(Y) > lim, axis=-1)
    return attracted, diverged


def simulate_unstable(Y0: np.ndarray, lam1: float, lam2: float, G: np.ndarray, t_end: float,
                      dt: float, u_plus: float = 1.0, u_minus: float = 1.0,
                      settle: tuple | None = None, check_every: int = 25,
                      exact: tuple | None = None) -> np.ndarray:
    """Vectorised RK4 of (2.8) from many starts.

    Parameters
    ----------
    Y0 : ndarray
        The starts, (n, 2).
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).
    G : ndarray
        The gain matrix.
    t_end : float
        Simulated time.
    dt : float
        Step.
    u_plus, u_minus : float, optional
        The saturation's limits, u in [-u_minus, u_plus].
    settle : tuple, optional
        (scale, tol, escape): a trajectory leaves the batch once it is within tol*scale
        of the origin (kept as converged) or beyond escape*scale (diverged), so the cost
        follows the slow trajectories only.
    check_every : int, optional
        Steps between those checks.
    exact : tuple, optional
        ``decided``'s pair of tests: a trajectory leaves as soon as its fate is certain
        (an attracted one returned as 0, a diverged one as it was).

    Returns
    -------
    ndarray
        Y(t_end), (n, 2).
    """
    Y = np.array(Y0, dtype=float)
    out = Y.copy()
    active = np.arange(len(Y))
    n = int(np.ceil(t_end / dt))
    f = unstable_rhs
    for k in range(n):
        k1 = f(Y, lam1, lam2, G, u_plus, u_minus)
        k2 = f(Y + 0.5 * dt * k1, lam1, lam2, G, u_plus, u_minus)
        k3 = f(Y + 0.5 * dt * k2, lam1, lam2, G, u_plus, u_minus)
        k4 = f(Y + dt * k3, lam1, lam2, G, u_plus, u_minus)
        Y = Y + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        np.clip(Y, -1e6, 1e6, out=Y)     # diverged ones stay finite
        if settle is not None and k % check_every == check_every - 1:
            scale, tol, escape = settle
            r = np.max(np.abs(Y) / scale, axis=-1)
            done = (r < 0.1 * tol) | (r > escape)
            if exact is not None:
                inn, out_ = exact[0](Y), exact[1](Y)
                Y[inn] = 0.0
                done |= inn | out_
                Y[out_] = np.sign(Y[out_]) * escape * 2 * scale
            if done.any():
                out[active[done]] = Y[done]
                keep = ~done
                Y, active = Y[keep], active[keep]
                if not len(active):
                    break
    out[active] = Y
    return out


@dataclass
class RegionOfAttraction:
    """The region of attraction of (2.8) on a grid (``region_of_attraction``).

    Attributes
    ----------
    y1, y2 : ndarray
        The grid's axes.
    attracted : ndarray of bool
        (len(y2), len(y1)).
    area : float
        The attracted area.
    extent_y1, extent_y2 : float
        The largest |y1|, |y2| attracted on each axis.
    rhombus_area : float
        8 u^2/(l1 l2): the region bounded by nodes 1-4 (3.3)-(3.5).
    """
    y1: np.ndarray          # grid axes
    y2: np.ndarray
    attracted: np.ndarray   # bool (len(y2), len(y1))
    area: float
    extent_y1: float        # largest |y1| attracted on the y1 axis
    extent_y2: float
    rhombus_area: float     # 8 u^2/(l1 l2): the region bounded by nodes 1-4 (3.3)-(3.5)


def region_of_attraction(lam1: float, lam2: float, beta: Sequence[float], u_plus: float = 1.0,
                         u_minus: float = 1.0, n: int = 201, span: float = 1.3,
                         t_end: float | None = None, dt: float = 0.01, tol: float = 0.001,
                         exact: bool = True) -> RegionOfAttraction:
    """The region of attraction of the origin of (2.8) on an n x n grid.

    The grid covers +-span times the node coordinates (2u/l1, 2u/l2). A point is attracted
    when |y| < tol (relative to the node scale) after t_end.

    Parameters
    ----------
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).
    beta : sequence of float
        (b11, b12, b21, b22).
    u_plus, u_minus : float, optional
        The saturation's limits, u in [-u_minus, u_plus].
    n : int, optional
        Grid points per axis.
    span : float, optional
        The grid's half-width in node coordinates.
    t_end : float, optional
        Simulated time (default ``roa_horizon``).
    dt : float, optional
        Step.
    tol : float, optional
        Attracted below this, relative to the node scale.
    exact : bool, optional
        End each trajectory as soon as ``decided`` knows its fate (the same map, faster).

    Returns
    -------
    RegionOfAttraction
    """
    positive('n', n)
    G = gain_matrix(beta)
    e1, e2 = 2 * u_plus / lam1, 2 * u_plus / lam2
    y1 = np.linspace(-span * e1, span * e1, n)
    y2 = np.linspace(-span * e2, span * e2, n)
    Y1, Y2 = np.meshgrid(y1, y2)
    Y0 = np.stack([Y1.ravel(), Y2.ravel()], axis=-1)
    if t_end is None:
        t_end = roa_horizon(lam1, lam2, G)
    scale = np.array([e1, e2])
    Yf = simulate_unstable(Y0, lam1, lam2, G, t_end, dt, u_plus, u_minus,
                           settle=(scale, tol, 1e3),
                           exact=decided(lam1, lam2, G, u_plus, u_minus) if exact else None)
    att = (np.max(np.abs(Yf) / scale, axis=-1) < tol).reshape(Y1.shape)
    cell = (y1[1] - y1[0]) * (y2[1] - y2[0])
    mid1, mid2 = n // 2, n // 2
    ext1 = np.max(np.abs(y1[att[mid2, :]])) if att[mid2, :].any() else 0.0
    ext2 = np.max(np.abs(y2[att[:, mid1]])) if att[:, mid1].any() else 0.0
    return RegionOfAttraction(y1, y2, att, float(att.sum() * cell), float(ext1),
                              float(ext2), 8 * u_plus * u_plus / (lam1 * lam2))


def optimize_gains(lam1: float, lam2: float, u_plus: float = 1.0, n: int = 81, iters: int = 60,
                   seed: int = 0) -> tuple[tuple[float, ...], float]:
    """Search the admissible gains (3.2) for the largest region of attraction.

    Nelder-Mead over log-gains from the proportional choice beta1 = beta2 = 1, the area by
    ``region_of_attraction`` on an n x n grid; unstable gains score 0.

    Parameters
    ----------
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).
    u_plus : float, optional
        The saturation's limit.
    n : int, optional
        Grid points per axis.
    iters : int, optional
        Nelder-Mead iterations.
    seed : int, optional
        Unused (Nelder-Mead is deterministic).

    Returns
    -------
    beta : tuple of float
    area : float
    """
    from scipy.optimize import minimize

    def area(logb):
        beta = tuple(np.exp(logb))
        if not is_stable_gain(beta, lam1, lam2):
            return 0.0
        return -region_of_attraction(lam1, lam2, beta, u_plus, u_plus, n=n).area

    x0 = np.log(proportional_beta(1.0, 1.0, lam1, lam2))
    res = minimize(area, x0, method='Nelder-Mead',
                   options={'maxfev': iters, 'xatol': 1e-3, 'fatol': 1e-6,
                            'initial_simplex': x0 + np.vstack([np.zeros(4), 0.4 * np.eye(4)])})
    best = tuple(np.exp(res.x))
    return best, -res.fun


def unstable_region_bound(lam1: float, lam2: float, u_plus: float = 1.0, n: int = 2000) -> float:
    """The area of the null-controllable region of (2.8) with |u_i| <= u_plus.

    Any admissible control, linear or not, has its region of attraction inside this set:
    the convex set with support function h(c) = integral_0^inf max_{|u|<=1} c . e^{-Lam t}
    V u dt. Computed from h sampled on n directions (area = 1/2 integral (h^2 - h'^2)
    dtheta).

    Parameters
    ----------
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).
    u_plus : float, optional
        The controls' limit.
    n : int, optional
        Directions.

    Returns
    -------
    float
    """
    th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    c = np.stack([np.cos(th), np.sin(th)], axis=-1)
    t = np.linspace(0.0, 40.0 / min(lam1, lam2), 20001)
    e1, e2 = np.exp(-lam1 * t), np.exp(-lam2 * t)
    # max over the square |u_i| <= u of c . e^{-Lam t} V u = u (|a+b| + |a-b|), a, b below
    a = np.outer(c[:, 0], e1)
    b = np.outer(c[:, 1], e2)
    integrand = u_plus * (np.abs(a + b) + np.abs(a - b))
    h = np.trapezoid(integrand, t, axis=1)
    # the boundary point in direction theta: x = h c + h' c_perp
    dh = (np.roll(h, -1) - np.roll(h, 1)) / (2 * (th[1] - th[0]))
    x = h * c[:, 0] - dh * c[:, 1]
    y = h * c[:, 1] + dh * c[:, 0]
    return float(0.5 * np.abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


# ----------------------------------------------------- full-state simulation (2.2)

def closed_loop_rhs(kappa: float, h: float, T: float, beta0: float, u_plus: float = 1.0,
                    u_minus: float = 1.0) -> Callable:
    """x' = A x + B sat(beta0 C* x) of (2.2), (3.6), vectorised over rows of X.

    Parameters
    ----------
    kappa, h, T : float
        The dimensionless parameters of (2.2).
    beta0 : float
        The law's gain.
    u_plus, u_minus : float, optional
        The saturation's limits, u in [-u_minus, u_plus].

    Returns
    -------
    callable
        X (n, 6) -> X'.
    """
    A, B = radial_plane_dimensionless(kappa, h, T)
    C = c_star_closed_form(kappa, h, T)

    def rhs(X):
        U = sat(beta0 * (X @ C.T), u_plus, u_minus)
        return X @ A.T + U @ B.T
    return rhs


def simulate_full(X0: np.ndarray, kappa: float, h: float, T: float, beta0: float, t_end: float,
                  dt: float = 0.001, u_plus: float = 1.0,
                  u_minus: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RK4 of the closed loop (2.2) + (3.6).

    Parameters
    ----------
    X0 : ndarray
        Starts, (n, 6).
    kappa, h, T : float
        The dimensionless parameters of (2.2).
    beta0 : float
        The law's gain.
    t_end : float
        Simulated time.
    dt : float, optional
        Step.
    u_plus, u_minus : float, optional
        The saturation's limits, u in [-u_minus, u_plus].

    Returns
    -------
    t : ndarray
        (steps,).
    X : ndarray
        (steps, n, 6).
    U : ndarray
        (steps, n, 2).
    """
    rhs = closed_loop_rhs(kappa, h, T, beta0, u_plus, u_minus)
    C = c_star_closed_form(kappa, h, T)
    X = np.atleast_2d(np.array(X0, dtype=float))
    n = int(round(t_end / dt))
    Xs = np.empty((n + 1,) + X.shape)
    Xs[0] = X
    for k in range(n):
        k1 = rhs(X)
        k2 = rhs(X + 0.5 * dt * k1)
        k3 = rhs(X + 0.5 * dt * k2)
        k4 = rhs(X + dt * k3)
        X = X + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        Xs[k + 1] = X
    U = sat(beta0 * (Xs @ C.T), u_plus, u_minus)
    return np.arange(n + 1) * dt, Xs, U


def state_from_modal(y_unstable: Sequence[float], kappa: float, h: float, T: float) -> np.ndarray:
    """The state x with unstable modal coordinates (y1, y2) and all stable ones zero.

    Parameters
    ----------
    y_unstable : sequence of float
        (y1, y2).
    kappa, h, T : float
        The dimensionless parameters of (2.2).

    Returns
    -------
    ndarray
        (6,).
    """
    md = radial_modal(kappa, h, T)
    y = np.zeros(6, dtype=complex)
    y[:2] = y_unstable
    return real_if_close(np.linalg.solve(md.D, y))


def node_starts(kappa: float, h: float, T: float, u: float,
                factor: float) -> tuple[float, float, list]:
    """Initial states at ``factor`` times nodes 1 (translation) and 2 (tilt), the stable part 0.

    Parameters
    ----------
    kappa, h, T : float
        The dimensionless parameters of (2.2).
    u : float
        The saturation's limit.
    factor : float
        The start as a multiple of the node.

    Returns
    -------
    l1, l2 : float
        lambda1 and lambda2.
    starts : list of (str, ndarray)
        ('translation', x0) and ('tilt', x0).
    """
    lam = radial_eigenvalues(kappa, h, T)
    l1, l2 = lam[0].real, lam[1].real
    starts = [(name, state_from_modal(y0, kappa, h, T))
              for name, y0 in (('translation', (factor * 2 * u / l1, 0.0)),
                               ('tilt', (0.0, factor * 2 * u / l2)))]
    return l1, l2, starts


def section5_transients(kappa: float = 3.0, h: float = 0.4, T: float = 2.0, beta0: float = 10.0,
                        u: float = 1.0, inside: float = 0.95, t_end: float | None = None,
                        dt: float = 0.001) -> dict:
    """The experiment of section 5: transients from near nodes 1 and 2.

    Parameters
    ----------
    kappa, h, T : float
        The dimensionless parameters of (2.2).
    beta0 : float, optional
        The law's gain.
    u : float, optional
        The saturation's limit.
    inside : float, optional
        The starts as multiples of the nodes.
    t_end : float, optional
        Simulated time.
    dt : float, optional
        Step.

    Returns
    -------
    dict
        Per case ('translation' from near node 1, 'tilt' from near node 2): t, x, u and the
        measured properties the paper states.
    """
    check_beta0(beta0)
    l1, l2, starts = node_starts(kappa, h, T, u, inside)
    if t_end is None:
        t_end = 20.0 / l1
    out = {}
    for name, x0 in starts:
        t, X, U = simulate_full(x0, kappa, h, T, beta0, t_end, dt, u, u)
        x, uu = X[:, 0, :], U[:, 0, :]
        sat_time = dt * np.count_nonzero(np.abs(uu[:, 0]) >= u * (1 - 1e-9))
        eta1, eta2 = x[:, 0], x[:, 3]
        peak = np.max(np.abs(eta1))
        # aperiodic: after the peak the displacement never crosses zero by more than 1 %
        k_pk = int(np.argmax(np.abs(eta1)))
        tail = eta1[k_pk:] * np.sign(eta1[k_pk])
        overshoot = float(max(0.0, -tail.min()) / peak)
        out[name] = {'t': t, 'x': x, 'u': uu, 'x0': x0, 'saturated_time': sat_time,
                     'overshoot': overshoot,
                     'phase_error': float(np.max(np.abs(eta1 - (eta2 if name == 'translation'
                                                                 else -eta2))) / peak),
                     'final_norm': float(np.max(np.abs(x[-1])))}
    out['duration_ratio'] = out['translation']['saturated_time'] / out['tilt']['saturated_time']
    out['lambda1'], out['lambda2'] = l1, l2
    return out


def diverging_outside(kappa: float = 3.0, h: float = 0.4, T: float = 2.0, beta0: float = 10.0,
                      u: float = 1.0, outside: float = 1.05, t_end: float | None = None,
                      dt: float = 0.001) -> dict:
    """The final max |x| from just outside nodes 1 and 2 (the paper: these diverge).

    Parameters
    ----------
    kappa, h, T : float
        The dimensionless parameters of (2.2).
    beta0 : float, optional
        The law's gain.
    u : float, optional
        The saturation's limit.
    outside : float, optional
        The starts as multiples of the nodes.
    t_end : float, optional
        Simulated time.
    dt : float, optional
        Step.

    Returns
    -------
    dict
        {'translation': float, 'tilt': float}: the final max |x1| over the start's max |x|.
    """
    check_beta0(beta0)
    l1, _, starts = node_starts(kappa, h, T, u, outside)
    if t_end is None:
        t_end = 12.0 / l1
    res = {}
    for name, x0 in starts:
        _, X, _ = simulate_full(x0, kappa, h, T, beta0, t_end, dt, u, u)
        res[name] = float(np.max(np.abs(X[-1, 0])) / np.max(np.abs(x0)))
    return res
