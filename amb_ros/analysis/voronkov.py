"""Voronkov (1991), "Stabilization of a shaft in active magnetic bearings".

Modal analysis of the dimensionless radial model (2.2) and of its axial analogue,
the saturated-linear law on the unstable modal coordinates, its stability region,
the equilibria of the unstable subsystem and its region of attraction.
Equation numbers are the paper's.
"""
import itertools
from dataclasses import dataclass

import numpy as np

from amb_ros.errors import ParameterError, positive, require
from amb_ros.model.linear import (axial_dimensionless, char_poly_tilt,
                                  char_poly_translation, check_dimensionless,
                                  radial_plane_dimensionless)


def _sorted_roots(poly):
    """Roots of a cubic of (2.3): the positive real one first, then by real part."""
    r = np.roots(poly)
    return np.array(sorted(r, key=lambda z: (-z.real if abs(z.imag) < 1e-12 else 1e9,
                                             -z.real, z.imag)))


@dataclass(frozen=True)
class Modal:
    """Eigenvalues lam (lam[0] = lambda1, lam[1] = lambda2 for the radial plane)."""
    lam: np.ndarray     # ordered as the paper: odd j translation, even j tilt
    D: np.ndarray       # y = D x (2.4)
    v: np.ndarray       # -v = D B (2.6)


def radial_eigenvalues(kappa, h, T):
    """lambda_1..6 of (2.3) in the paper's order: 1,3,5 translation; 2,4,6 tilt."""
    tr = _sorted_roots(char_poly_translation(h, T))
    ti = _sorted_roots(char_poly_tilt(kappa, h, T))
    return np.array([tr[0], ti[0], tr[1], ti[1], tr[2], ti[2]])


def _row(lam, h, T):
    """(d_j1, d_j2, d_j3) of (2.4) for v = 1: a left eigenvector of (2.2)."""
    return np.array([(T * lam + 1) / lam, ((T * lam + 1) / lam - h) / lam, -T])


def radial_modal(kappa, h, T):
    """The transform D of (2.4) and v of (2.6) for the radial model (2.2)."""
    lam = radial_eigenvalues(kappa, h, T)
    v = np.array([[1.0, 1.0 if j % 2 == 0 else -1.0] for j in range(6)])
    D = np.zeros((6, 6), dtype=complex)
    for j in range(6):
        r = _row(lam[j], h, T)
        D[j, :3] = r * v[j, 0]
        D[j, 3:] = r * v[j, 1]
    return Modal(lam=lam, D=D, v=v)


def axial_modal(h, T):
    """The axial analogue: one unstable mode y1' = lambda1 y1 - u."""
    lam = _sorted_roots(char_poly_translation(h, T))
    D = np.array([_row(l_, h, T) for l_ in lam], dtype=complex)
    return Modal(lam=lam, D=D, v=np.ones((3, 1)))


def real_if_close(a, tol=1e-9):
    a = np.asarray(a)
    if np.iscomplexobj(a) and np.all(np.abs(a.imag) <= tol * (1 + np.abs(a.real))):
        return a.real.copy()
    return a


# ----------------------------------------------------------------- the law (2.7)-(3.6)

def check_beta0(beta0, minimum=0.5, name='beta0', why='stability region (3.5)'):
    require(name, beta0, isinstance(beta0, (int, float)) and beta0 > minimum,
            '> %g (%s)' % (minimum, why))
    return float(beta0)


def stability_margins(beta, lam1, lam2):
    """alpha_1 and a_0 of (3.2) for beta = (b11, b12, b21, b22) of (2.9); both > 0 = stable."""
    b11, b12, b21, b22 = beta
    a1 = b11 + b12 + b21 + b22 - lam1 - lam2
    a0 = (lam1 * lam2 + 2 * (b11 * b22 + b12 * b21) - lam1 * (b12 + b22)
          - lam2 * (b11 + b21))
    return a1, a0


def is_stable_gain(beta, lam1, lam2):
    a1, a0 = stability_margins(beta, lam1, lam2)
    return a1 > 0 and a0 > 0


def proportional_beta(beta1, beta2, lam1, lam2):
    """(3.3): b11 = beta1 l1, b12 = beta1 l2, b21 = beta2 l1, b22 = beta2 l2."""
    return (beta1 * lam1, beta1 * lam2, beta2 * lam1, beta2 * lam2)


# (2.8) in matrix form: y' = Lam y - V u
V_MODAL = np.array([[1.0, 1.0], [1.0, -1.0]])


def closed_loop_matrix(lam1, lam2, G):
    """Jacobian of (2.8) in the linear zone of u = G y: Lam - V G."""
    return np.diag([lam1, lam2]) - V_MODAL @ G


def roa_horizon(lam1, lam2, G, rates=30.0):
    """Simulated time long enough to settle: ``rates`` over the slowest open/closed rate."""
    closed = np.linalg.eigvals(closed_loop_matrix(lam1, lam2, G))
    return rates / min(lam1, lam2, np.min(np.abs(closed.real)))


def gain_matrix(beta):
    """beta of (2.9) restricted to (y1, y2): u = sat(G @ (y1, y2))."""
    b11, b12, b21, b22 = beta
    return np.array([[b11, b12], [b21, -b22]])


def c_star_closed_form(kappa, h, T):
    """C* of (3.6), as printed (rows for u1, u2; columns x1..x6)."""
    lam = radial_eigenvalues(kappa, h, T)
    l1, l2 = lam[0].real, lam[1].real
    s, d, p = l1 + l2, l1 - l2, l1 * l2
    c11 = 2 + T * s
    c12 = 2 * (T - h) + s / p
    c13 = -T * s
    c14 = T * d
    c15 = -d / p
    c16 = -c14
    return np.array([[c11, c12, c13, c14, c15, c16],
                     [c14, c15, c16, c11, c12, c13]])


def c_star_modal(kappa, h, T):
    """C* from the modal construction: rows l1 D_1 + l2 D_2 and l1 D_1 - l2 D_2."""
    md = radial_modal(kappa, h, T)
    l1, l2 = md.lam[0].real, md.lam[1].real
    D1, D2 = md.D[0].real, md.D[1].real
    return np.array([l1 * D1 + l2 * D2, l1 * D1 - l2 * D2])


def sat(x, u_plus=1.0, u_minus=1.0):
    return np.clip(x, -u_minus, u_plus)


# ------------------------------------------------------- unstable subsystem (2.8)

def unstable_rhs(Y, lam1, lam2, G, u_plus=1.0, u_minus=1.0):
    """(2.8) with u = sat(G y): Y has shape (..., 2)."""
    u = sat(Y @ G.T, u_plus, u_minus)
    return np.stack([lam1 * Y[..., 0] - u[..., 0] - u[..., 1],
                     lam2 * Y[..., 1] - u[..., 0] + u[..., 1]], axis=-1)


@dataclass(frozen=True)
class Equilibrium:
    number: int          # the paper's numbering 0..8 (0 = origin), or -1 if not listed
    y: np.ndarray
    u: tuple
    kind: str            # 'stable node', 'unstable node', 'saddle', ...


def classify(J):
    ev = np.linalg.eigvals(J)
    re = ev.real
    if np.all(re < 0):
        return 'stable node' if np.all(np.abs(ev.imag) < 1e-12) else 'stable focus'
    if np.all(re > 0):
        return 'unstable node' if np.all(np.abs(ev.imag) < 1e-12) else 'unstable focus'
    return 'saddle'


def equilibria(lam1, lam2, beta, u_plus=1.0, u_minus=1.0):
    """All equilibria of (2.8) under (2.7), (2.9), with their type from the Jacobian.

    Each control is either saturated (+u_plus or -u_minus) or linear; every
    combination is solved and kept if consistent. Numbered as the paper (u+ = u-).
    """
    G = gain_matrix(beta)
    Lam = np.diag([lam1, lam2])
    V = V_MODAL
    out = []
    for mode in itertools.product(('lin', '+', '-'), repeat=2):
        # unknowns y (2); u_i = G_i y if linear else the fixed limit
        Mat = Lam.copy()
        rhs = np.zeros(2)
        for i, md in enumerate(mode):
            if md == 'lin':
                Mat = Mat - np.outer(V[:, i], G[i])
            else:
                rhs += V[:, i] * (u_plus if md == '+' else -u_minus)
        try:
            y = np.linalg.solve(Mat, rhs)
        except np.linalg.LinAlgError:
            continue
        u = G @ y
        ok = all((md == 'lin' and -u_minus - 1e-12 <= u[i] <= u_plus + 1e-12)
                 or (md == '+' and u[i] >= u_plus - 1e-12)
                 or (md == '-' and u[i] <= -u_minus + 1e-12) for i, md in enumerate(mode))
        if not ok:
            continue
        uu = tuple(float(u[i]) if md == 'lin' else (u_plus if md == '+' else -u_minus)
                   for i, md in enumerate(mode))
        # Mat is the Jacobian there
        out.append(Equilibrium(_paper_number(mode), y, uu, classify(Mat)))
    return sorted(out, key=lambda e: e.number)


def _paper_number(mode):
    # node 1: u1 = u+, u2 = u+ in the paper's list means y1 = 2u/l1 (both push y1):
    # with y' = l1 y1 - u1 - u2 that needs u1 = u2 = +u; node 2 (y2 = 2u/l2) needs
    # u1 = +u, u2 = -u. The printed list mixes u^- and -u^+; this mapping follows (2.8).
    m = {('+', '+'): 1, ('+', '-'): 2, ('-', '-'): 3, ('-', '+'): 4,
         ('+', 'lin'): 5, ('lin', '-'): 6, ('-', 'lin'): 7, ('lin', '+'): 8,
         ('lin', 'lin'): 0}
    return m.get(tuple(mode), -1)


# ------------------------------------------------------------ region of attraction

def decided(lam1, lam2, G, u_plus=1.0, u_minus=1.0):
    """(attracted(Y), diverged(Y)): two exact tests of (2.8) for early exits.

    Attracted: in a set the linear zone's closed loop (A = Lam - V G) never leaves
    and that lies where neither control saturates: for real eigenvalues the box of
    the modal coordinates |z_i| <= |z_i(t)|, else the largest Lyapunov ellipsoid
    (A^T P + P A = -I) there; the loop is linear inside, so the state converges. Diverged: |y_i| >
    2 max(u+, u-)/lam_i: no admissible control can turn
    that mode back (y_i' = lam_i y_i -+ u1 -+ u2 keeps its sign). Both never change
    a classification the full horizon would give; they end the simulation early."""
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


def simulate_unstable(Y0, lam1, lam2, G, t_end, dt, u_plus=1.0, u_minus=1.0,
                      settle=None, check_every=25, exact=None):
    """Vectorised RK4 of (2.8) from Y0 (n, 2); returns Y(t_end).

    With ``settle=(scale, tol, escape)`` a trajectory leaves the batch once it is
    within tol*scale of the origin (kept as converged) or beyond escape*scale
    (diverged), so the cost follows the slow trajectories only. With ``exact``
    (``decided``'s pair of tests) a trajectory leaves as soon as its fate is certain:
    an attracted one is returned as 0, a diverged one as it was.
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
    y1: np.ndarray          # grid axes
    y2: np.ndarray
    attracted: np.ndarray   # bool (len(y2), len(y1))
    area: float
    extent_y1: float        # largest |y1| attracted on the y1 axis
    extent_y2: float
    rhombus_area: float     # 8 u^2/(l1 l2): the region bounded by nodes 1-4 (3.3)-(3.5)


def region_of_attraction(lam1, lam2, beta, u_plus=1.0, u_minus=1.0, n=201, span=1.3,
                         t_end=None, dt=0.01, tol=1e-3, exact=True):
    """Region of attraction of the origin of (2.8) on an n x n grid.

    The grid covers +-span times the node coordinates (2u/l1, 2u/l2). A point is
    attracted when |y| < tol (relative to the node scale) after t_end; ``exact``
    ends each trajectory as soon as ``decided`` knows its fate (the same map, faster).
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


def optimize_gains(lam1, lam2, u_plus=1.0, n=81, iters=60, seed=0):
    """Search the admissible gains (3.2) for the largest region of attraction.

    Nelder-Mead over log-gains from the proportional choice beta1 = beta2 = 1,
    area by ``region_of_attraction`` on an n x n grid; unstable gains score 0.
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


def unstable_region_bound(lam1, lam2, u_plus=1.0, n=2000):
    """Area of the null-controllable region of (2.8) with |u_i| <= u_plus.

    Any admissible control, linear or not, has its region of attraction inside
    this set: the convex set with support function
    h(c) = integral_0^inf max_{|u|<=1} c . e^{-Lam t} V u dt. Computed from h
    sampled on n directions (area = 1/2 * integral (h^2 - h'^2) dtheta).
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

def closed_loop_rhs(kappa, h, T, beta0, u_plus=1.0, u_minus=1.0):
    """x' = A x + B sat(beta0 C* x) of (2.2), (3.6), vectorised over rows of X."""
    A, B = radial_plane_dimensionless(kappa, h, T)
    C = c_star_closed_form(kappa, h, T)

    def rhs(X):
        U = sat(beta0 * (X @ C.T), u_plus, u_minus)
        return X @ A.T + U @ B.T
    return rhs


def simulate_full(X0, kappa, h, T, beta0, t_end, dt=1e-3, u_plus=1.0, u_minus=1.0):
    """RK4 of the closed loop (2.2)+(3.6); returns t, X (steps, n, 6), U (steps, n, 2)."""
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


def state_from_modal(y_unstable, kappa, h, T):
    """x with unstable modal coordinates (y1, y2) and all stable ones zero."""
    md = radial_modal(kappa, h, T)
    y = np.zeros(6, dtype=complex)
    y[:2] = y_unstable
    return real_if_close(np.linalg.solve(md.D, y))


def node_starts(kappa, h, T, u, factor):
    """Initial states at ``factor`` times nodes 1 (translation) and 2 (tilt), stable part 0."""
    lam = radial_eigenvalues(kappa, h, T)
    l1, l2 = lam[0].real, lam[1].real
    starts = [(name, state_from_modal(y0, kappa, h, T))
              for name, y0 in (('translation', (factor * 2 * u / l1, 0.0)),
                               ('tilt', (0.0, factor * 2 * u / l2)))]
    return l1, l2, starts


def section5_transients(kappa=3.0, h=0.4, T=2.0, beta0=10.0, u=1.0, inside=0.95,
                        t_end=None, dt=1e-3):
    """The experiment of section 5: transients from near nodes 1 and 2.

    Returns a dict per case ('translation' from near node 1, 'tilt' from near node 2)
    with t, x, u and the measured properties the paper states.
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


def diverging_outside(kappa=3.0, h=0.4, T=2.0, beta0=10.0, u=1.0, outside=1.05,
                      t_end=None, dt=1e-3):
    """Final max |x| from just outside nodes 1 and 2 (the paper: these diverge)."""
    check_beta0(beta0)
    l1, _, starts = node_starts(kappa, h, T, u, outside)
    if t_end is None:
        t_end = 12.0 / l1
    res = {}
    for name, x0 in starts:
        _, X, _ = simulate_full(x0, kappa, h, T, beta0, t_end, dt, u, u)
        res[name] = float(np.max(np.abs(X[-1, 0])) / np.max(np.abs(x0)))
    return res


# ------------------------------------------------------------------- axial analogue

def axial_law_gain(h, T, beta0):
    """Axial analogue of (3.6): u = sat(beta0 * lambda1 * y1), stable for beta0 > 1.

    With one input, y1' = l1 y1 - u and u = beta0 l1 y1 give y1' = (1 - beta0) l1 y1:
    the stability condition is beta0 > 1 (the radial pair shares the work: 0.5).
    Returns the row c with sigma = c x, u = sat(beta0 * sigma).
    """
    check_beta0(beta0, 1.0, why='the axial law: one input')
    md = axial_modal(h, T)
    return md.lam[0].real * md.D[0].real


def axial_region_extent(h, T, u=1.0):
    """The axial region of attraction in y1: |y1| < u/lambda1 (the saturated equilibrium)."""
    lam1 = axial_modal(h, T).lam[0].real
    return u / lam1


__all__ = ['radial_eigenvalues', 'radial_modal', 'axial_modal', 'c_star_closed_form',
           'c_star_modal', 'stability_margins', 'is_stable_gain', 'proportional_beta',
           'equilibria', 'region_of_attraction', 'optimize_gains', 'unstable_region_bound',
           'section5_transients', 'diverging_outside', 'axial_law_gain',
           'axial_region_extent', 'ParameterError', 'check_dimensionless',
           'axial_dimensionless']
