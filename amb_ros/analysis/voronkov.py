"""Voronkov (1991), "Stabilization of a shaft in active magnetic bearings".

Modal analysis of the dimensionless radial model (2.2) and of its axial analogue,
the saturated-linear law on the unstable modal coordinates, its stability region and
the equilibria of the unstable subsystem (its region of attraction and the full
closed loop's transients: ``analysis.voronkov_nonlinear``).
Equation numbers are the paper's.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from amb_ros.errors import ParameterError, require
from amb_ros.model.linear import (axial_dimensionless, char_poly_tilt,
                                  char_poly_translation, check_dimensionless)


def _sorted_roots(poly):
    """Roots of a cubic of (2.3): the positive real one first, then by real part."""
    r = np.roots(poly)
    return np.array(sorted(r, key=lambda z: (-z.real if abs(z.imag) < 1e-12 else 1e9,
                                             -z.real, z.imag)))


@dataclass(frozen=True)
class Modal:
    """The modal transform of a dimensionless model.

    Attributes
    ----------
    lam : ndarray
        Eigenvalues (lam[0] = lambda1, lam[1] = lambda2 for the radial plane).
    D : ndarray
        The transform of (2.4): the modal coordinates y = D x.
    v : ndarray
        The input's modal coefficients of (2.6).
    """
    lam: np.ndarray     # ordered as the paper: odd j translation, even j tilt
    D: np.ndarray       # y = D x (2.4)
    v: np.ndarray       # -v = D B (2.6)


def radial_eigenvalues(kappa: float, h: float, T: float) -> np.ndarray:
    """lambda_1..6 of (2.3) in the paper's order: 1, 3, 5 translation; 2, 4, 6 tilt.

    Parameters
    ----------
    kappa, h, T : float
        The dimensionless parameters of (2.2).

    Returns
    -------
    ndarray of complex
    """
    tr = _sorted_roots(char_poly_translation(h, T))
    ti = _sorted_roots(char_poly_tilt(kappa, h, T))
    return np.array([tr[0], ti[0], tr[1], ti[1], tr[2], ti[2]])


def _row(lam, h, T):
    """(d_j1, d_j2, d_j3) of (2.4) for v = 1: a left eigenvector of (2.2)."""
    return np.array([(T * lam + 1) / lam, ((T * lam + 1) / lam - h) / lam, -T])


def radial_modal(kappa: float, h: float, T: float) -> Modal:
    """The transform D of (2.4) and v of (2.6) for the radial model (2.2).

    Parameters
    ----------
    kappa, h, T : float
        The dimensionless parameters of (2.2).

    Returns
    -------
    Modal
    """
    lam = radial_eigenvalues(kappa, h, T)
    v = np.array([[1.0, 1.0 if j % 2 == 0 else -1.0] for j in range(6)])
    D = np.zeros((6, 6), dtype=complex)
    for j in range(6):
        r = _row(lam[j], h, T)
        D[j, :3] = r * v[j, 0]
        D[j, 3:] = r * v[j, 1]
    return Modal(lam=lam, D=D, v=v)


def axial_modal(h: float, T: float) -> Modal:
    """The axial analogue: one unstable mode y1' = lambda1 y1 - u.

    Parameters
    ----------
    h, T : float
        The dimensionless parameters.

    Returns
    -------
    Modal
    """
    lam = _sorted_roots(char_poly_translation(h, T))
    D = np.array([_row(l_, h, T) for l_ in lam], dtype=complex)
    return Modal(lam=lam, D=D, v=np.ones((3, 1)))


def real_if_close(a: ArrayLike, tol: float = 1e-09) -> np.ndarray:
    """``a`` as real when its imaginary parts are negligible.

    Parameters
    ----------
    a : array_like
    tol : float, optional
        Relative tolerance.

    Returns
    -------
    ndarray
    """
    a = np.asarray(a)
    if np.iscomplexobj(a) and np.all(np.abs(a.imag) <= tol * (1 + np.abs(a.real))):
        return a.real.copy()
    return a


# ----------------------------------------------------------------- the law (2.7)-(3.6)

def check_beta0(beta0: float, minimum: float = 0.5, name: str = 'beta0',
                why: str = 'stability region (3.5)') -> float:
    """beta0 checked against the stability region.

    Parameters
    ----------
    beta0 : float
        The law's gain.
    minimum : float, optional
        The gain must exceed it.
    name : str, optional
        The parameter's name in the error.
    why : str, optional
        The reason in the error.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        Naming ``name`` and the allowed range.
    """
    require(name, beta0, isinstance(beta0, (int, float)) and beta0 > minimum,
            '> %g (%s)' % (minimum, why))
    return float(beta0)


def stability_margins(beta: Sequence[float], lam1: float, lam2: float) -> np.ndarray:
    """alpha_1 and a_0 of (3.2) for beta = (b11, b12, b21, b22) of (2.9); both > 0: stable.

    Parameters
    ----------
    beta : sequence of float
        (b11, b12, b21, b22).
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).

    Returns
    -------
    ndarray
    """
    b11, b12, b21, b22 = beta
    a1 = b11 + b12 + b21 + b22 - lam1 - lam2
    a0 = (lam1 * lam2 + 2 * (b11 * b22 + b12 * b21) - lam1 * (b12 + b22)
          - lam2 * (b11 + b21))
    return a1, a0


def is_stable_gain(beta: Sequence[float], lam1: float, lam2: float) -> bool:
    """Whether the gains satisfy (3.2).

    Parameters
    ----------
    beta : sequence of float
        (b11, b12, b21, b22).
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).

    Returns
    -------
    bool
    """
    a1, a0 = stability_margins(beta, lam1, lam2)
    return a1 > 0 and a0 > 0


def proportional_beta(beta1: float, beta2: float, lam1: float, lam2: float) -> tuple[float, ...]:
    """(3.3): b11 = beta1 l1, b12 = beta1 l2, b21 = beta2 l1, b22 = beta2 l2.

    Parameters
    ----------
    beta1, beta2 : float
        The proportional gains.
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).

    Returns
    -------
    tuple of float
    """
    return (beta1 * lam1, beta1 * lam2, beta2 * lam1, beta2 * lam2)


# (2.8) in matrix form: y' = Lam y - V u
V_MODAL = np.array([[1.0, 1.0], [1.0, -1.0]])


def closed_loop_matrix(lam1: float, lam2: float, G: np.ndarray) -> np.ndarray:
    """The Jacobian of (2.8) in the linear zone of u = G y: Lam - V G.

    Parameters
    ----------
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).
    G : ndarray
        The gain matrix (``gain_matrix``).

    Returns
    -------
    ndarray
    """
    return np.diag([lam1, lam2]) - V_MODAL @ G


def roa_horizon(lam1: float, lam2: float, G: np.ndarray, rates: float = 30.0) -> float:
    """A simulated time long enough to settle: ``rates`` over the slowest open or closed rate.

    Parameters
    ----------
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).
    G : ndarray
        The gain matrix.
    rates : float, optional
        Time constants to simulate.

    Returns
    -------
    float
    """
    closed = np.linalg.eigvals(closed_loop_matrix(lam1, lam2, G))
    return rates / min(lam1, lam2, np.min(np.abs(closed.real)))


def gain_matrix(beta: Sequence[float]) -> np.ndarray:
    """beta of (2.9) restricted to (y1, y2): u = sat(G (y1, y2)).

    Parameters
    ----------
    beta : sequence of float
        (b11, b12, b21, b22).

    Returns
    -------
    ndarray
        (2, 2).
    """
    b11, b12, b21, b22 = beta
    return np.array([[b11, b12], [b21, -b22]])


def c_star_closed_form(kappa: float, h: float, T: float) -> np.ndarray:
    """C* of (3.6), as printed (rows for u1, u2; columns x1 .. x6).

    Parameters
    ----------
    kappa, h, T : float
        The dimensionless parameters of (2.2).

    Returns
    -------
    ndarray
        (2, 6).
    """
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


def c_star_modal(kappa: float, h: float, T: float) -> np.ndarray:
    """C* from the modal construction: rows l1 D_1 + l2 D_2 and l1 D_1 - l2 D_2.

    Parameters
    ----------
    kappa, h, T : float
        The dimensionless parameters of (2.2).

    Returns
    -------
    ndarray
        (2, 6).
    """
    md = radial_modal(kappa, h, T)
    l1, l2 = md.lam[0].real, md.lam[1].real
    D1, D2 = md.D[0].real, md.D[1].real
    return np.array([l1 * D1 + l2 * D2, l1 * D1 - l2 * D2])


def sat(x: ArrayLike, u_plus: float = 1.0, u_minus: float = 1.0) -> np.ndarray:
    """The saturation of (2.7).

    Parameters
    ----------
    x : array_like
    u_plus, u_minus : float, optional
        The saturation's limits, u in [-u_minus, u_plus].

    Returns
    -------
    ndarray
    """
    return np.clip(x, -u_minus, u_plus)


# ------------------------------------------------------- unstable subsystem (2.8)

def unstable_rhs(Y: np.ndarray, lam1: float, lam2: float, G: np.ndarray, u_plus: float = 1.0,
                 u_minus: float = 1.0) -> np.ndarray:
    """(2.8) with u = sat(G y).

    Parameters
    ----------
    Y : ndarray
        States, shape (..., 2).
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).
    G : ndarray
        The gain matrix.
    u_plus, u_minus : float, optional
        The saturation's limits, u in [-u_minus, u_plus].

    Returns
    -------
    ndarray
        dY/dt, the shape of Y.
    """
    u = sat(Y @ G.T, u_plus, u_minus)
    return np.stack([lam1 * Y[..., 0] - u[..., 0] - u[..., 1],
                     lam2 * Y[..., 1] - u[..., 0] + u[..., 1]], axis=-1)


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium of (2.8).

    Attributes
    ----------
    number : int
        The paper's numbering 0 .. 8 (0: the origin), or -1 if not listed.
    y : ndarray
        Where it is.
    u : tuple
        The controls there.
    kind : str
        'stable node', 'unstable node', 'saddle', ...
    """
    number: int          # the paper's numbering 0..8 (0 = origin), or -1 if not listed
    y: np.ndarray
    u: tuple
    kind: str            # 'stable node', 'unstable node', 'saddle', ...


def classify(J: np.ndarray) -> str:
    """The type of an equilibrium from its Jacobian.

    Parameters
    ----------
    J : ndarray
        The Jacobian there.

    Returns
    -------
    str
        'stable node' | 'stable focus' | 'unstable node' | 'unstable focus' | 'saddle'.
    """
    ev = np.linalg.eigvals(J)
    re = ev.real
    if np.all(re < 0):
        return 'stable node' if np.all(np.abs(ev.imag) < 1e-12) else 'stable focus'
    if np.all(re > 0):
        return 'unstable node' if np.all(np.abs(ev.imag) < 1e-12) else 'unstable focus'
    return 'saddle'


def equilibria(lam1: float, lam2: float, beta: Sequence[float], u_plus: float = 1.0,
               u_minus: float = 1.0) -> list[Equilibrium]:
    """All equilibria of (2.8) under (2.7), (2.9), with their type from the Jacobian.

    Each control is either saturated (+u_plus or -u_minus) or linear; every combination is
    solved and kept if consistent. Numbered as the paper (u+ = u-).

    Parameters
    ----------
    lam1, lam2 : float
        The unstable eigenvalues lambda1 (translation) and lambda2 (tilt).
    beta : sequence of float
        (b11, b12, b21, b22).
    u_plus, u_minus : float, optional
        The saturation's limits, u in [-u_minus, u_plus].

    Returns
    -------
    list of Equilibrium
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


# ------------------------------------------------------------------- axial analogue

def axial_law_gain(h: float, T: float, beta0: float) -> np.ndarray:
    """The axial analogue of (3.6): u = sat(beta0 lambda1 y1), stable for beta0 > 1.

    With one input, y1' = l1 y1 - u and u = beta0 l1 y1 give y1' = (1 - beta0) l1 y1: the
    stability condition is beta0 > 1 (the radial pair shares the work: 0.5).

    Parameters
    ----------
    h, T : float
        The dimensionless parameters.
    beta0 : float
        The law's gain.

    Returns
    -------
    ndarray
        The row c with sigma = c x, u = sat(beta0 sigma).
    """
    check_beta0(beta0, 1.0, why='the axial law: one input')
    md = axial_modal(h, T)
    return md.lam[0].real * md.D[0].real


def axial_region_extent(h: float, T: float, u: float = 1.0) -> float:
    """The axial region of attraction in y1: |y1| < u/lambda1 (the saturated equilibrium).

    Parameters
    ----------
    h, T : float
        The dimensionless parameters.
    u : float, optional
        The saturation's limit.

    Returns
    -------
    float
    """
    lam1 = axial_modal(h, T).lam[0].real
    return u / lam1


__all__ = ['radial_eigenvalues', 'radial_modal', 'axial_modal', 'c_star_closed_form',
           'c_star_modal', 'stability_margins', 'is_stable_gain', 'proportional_beta',
           'equilibria', 'axial_law_gain',
           'axial_region_extent', 'ParameterError', 'check_dimensionless',
           'axial_dimensionless']
