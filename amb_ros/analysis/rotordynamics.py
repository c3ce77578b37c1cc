"""Rotordynamics of the finite-element rotor on its bearings, as a rotordynamics code
reports it: damped modes (wd, wn, damping ratio, log decrement) tracked across speed
by their shapes and labelled by whirl and family, forward and backward critical
speeds as roots of wd(speed) = speed (the synchronous response to unbalance:
``analysis.forced_response``).

Both planes are kept (q = [x plane, y plane] of model.shaft), so bearings may be
anisotropic and cross-coupled: per bearing kxx, kyy, kxy, kyx [N/m] and cxx, cyy,
cxy, cyx [N s/m], a force f = -K q - C q' on (x, y) of its node,

    M q'' + (C + Omega G) q' + K q = F,   G = [[0, Gp], [-Gp, 0]]   (model.shaft)

Modes: the roots lambda = -zeta wn +- i wd of the first-order form (scipy.linalg.eig);
log decrement delta = -2 pi Re(lambda) / Im(lambda); whirl from the orbit of the
shape at each node, forward when it turns with the spin (x to y), backward against
it. At speed 0 an isotropic rotor's two whirls are one double root; the shapes are
then taken at 1e-3 rad/s, where they are separate. Tracking: each speed's shapes are
assigned to the previous speed's by the modal assurance criterion MAC = |a^H b|^2 /
(a^H a b^H b) (an optimal assignment, scipy.optimize.linear_sum_assignment).
No ROS here.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from amb_ros.analysis.results import Result

if TYPE_CHECKING:
    from amb_ros.model.shaft import ShaftRotor

RPM = 60.0 / (2.0 * math.pi)          # rpm per rad/s
EPS_SPEED = 1e-3                       # [rad/s]: where the whirls of speed 0 are told apart


@dataclass(frozen=True)
class Bearing:
    """A linear bearing at a node.

    Stiffness [N/m] and damping [N s/m] matrices on (x, y):
    f = -[[kxx, kxy], [kyx, kyy]] (x, y) - [[cxx, cxy], [cyx, cyy]] (x', y'). Any finite
    values (an AMB's equivalent ones may be negative below its crossover; the YAML's
    bearings.* keep the direct terms >= 0).

    Attributes
    ----------
    node : int
        The rotor's node it acts at.
    kxx, kyy, kxy, kyx : float
        Direct and cross-coupled stiffness [N/m].
    cxx, cyy, cxy, cyx : float
        Direct and cross-coupled damping [N s/m].
    """
    node: int
    kxx: float
    kyy: float
    cxx: float = 0.0
    cyy: float = 0.0
    kxy: float = 0.0
    kyx: float = 0.0
    cxy: float = 0.0
    cyx: float = 0.0

    def __post_init__(self):
        from amb_ros.errors import require
        for name in ('kxx', 'kyy', 'cxx', 'cyy', 'kxy', 'kyx', 'cxy', 'cyx'):
            v = getattr(self, name)
            require('bearing %s' % name, v, isinstance(v, (int, float)) and math.isfinite(v)
                    and abs(v) <= 1e12, 'a finite number, |value| <= 1e12')

    @staticmethod
    def isotropic(node: int, k: float, c: float = 0.0) -> Bearing:
        """An isotropic bearing without cross-coupling.

        Parameters
        ----------
        node : int
            The rotor's node it acts at.
        k : float
            Stiffness [N/m] in x and y.
        c : float, optional
            Damping [N s/m] in x and y.

        Returns
        -------
        Bearing
        """
        return Bearing(node, k, k, c, c)


def assemble(rotor: ShaftRotor, bearings: Sequence[Bearing],
             shaft_damping: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(M, K, C, G) of both planes of the rotor on its bearings, (4 n_nodes)^2.

    Parameters
    ----------
    rotor : model.shaft.ShaftRotor
        The finite-element rotor.
    bearings : sequence of Bearing
        The bearings.
    shaft_damping : float, optional
        A stiffness-proportional damping of the shaft giving this damping ratio at its
        first free-free bending mode (0: none).

    Returns
    -------
    M, K, C, G : ndarray
    """
    M, K, C, G = rotor_matrices(rotor, shaft_damping)
    K, C = with_bearings(K, C, bearings)
    return M, K, C, G


def rotor_matrices(rotor: ShaftRotor,
                   shaft_damping: float = 0.0
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(M, K, C, G) of both planes of the rotor alone (``assemble`` without bearings).

    Parameters
    ----------
    rotor : model.shaft.ShaftRotor
        The finite-element rotor.
    shaft_damping : float, optional
        As ``assemble``.

    Returns
    -------
    M, K, C, G : ndarray
    """
    from amb_ros.model.shaft import free_free_frequencies
    Mp, Kp, Gp = rotor.plane_matrices()
    Z = np.zeros_like(Mp)
    M = np.block([[Mp, Z], [Z, Mp]])
    K = np.block([[Kp, Z], [Z, Kp]])
    C = np.zeros_like(M)
    if shaft_damping > 0:
        w1 = 2 * math.pi * free_free_frequencies(rotor, 1)[0]
        C += (2 * shaft_damping / w1) * K
    G = np.block([[Z, Gp], [-Gp, Z]])
    return M, K, C, G


def with_bearings(K: np.ndarray, C: np.ndarray,
                  bearings: Sequence[Bearing]) -> tuple[np.ndarray, np.ndarray]:
    """Copies of the rotor's K and C with the bearings' springs and dampers added.

    Parameters
    ----------
    K, C : ndarray
        The rotor's stiffness and damping (``rotor_matrices``).
    bearings : sequence of Bearing
        The bearings.

    Returns
    -------
    K, C : ndarray
    """
    K, C = K.copy(), C.copy()
    n = K.shape[0] // 2
    for b in bearings:
        x, y = 2 * b.node, n + 2 * b.node
        for (i, j), kk, cc in (((x, x), b.kxx, b.cxx), ((y, y), b.kyy, b.cyy),
                               ((x, y), b.kxy, b.cxy), ((y, x), b.kyx, b.cyx)):
            K[i, j] += kk
            C[i, j] += cc
    return K, C


@dataclass
class Modes:
    """The damped modes at one speed, lowest wd first (``modes``).

    Attributes
    ----------
    speed : float
        Spin speed [rad/s].
    wd, wn : ndarray
        Damped and undamped natural frequencies [rad/s].
    zeta, log_dec : ndarray
        Damping ratio and logarithmic decrement.
    whirl : list of str
        'forward' | 'backward' | 'planar' per mode.
    shapes : ndarray
        Complex shapes, (n_modes, 2 n_nodes): x then y translation at the nodes.
    """
    speed: float
    wd: np.ndarray
    wn: np.ndarray
    zeta: np.ndarray
    log_dec: np.ndarray
    whirl: list
    shapes: np.ndarray


def _whirl(X, Y):
    """forward / backward / planar of a complex mode shape (x, y at the nodes): the sign
    of the area its orbits sweep, summed over the nodes (x = Re(X e^(i w t)))."""
    s = float(np.sum(np.imag(np.conj(X) * Y)))
    size = float(np.sum(np.abs(X) ** 2 + np.abs(Y) ** 2))
    if abs(s) < 1e-6 * size:
        return 'planar'
    return 'forward' if s < 0 else 'backward'


@functools.lru_cache(maxsize=8)
def _first_order(key):
    """(A without the speed's part, M^-1 G) of the first-order form of M, K, C, G (made
    once per set of matrices: M^-1 is the same at every speed)."""
    M, K, C, G = (np.frombuffer(b).reshape(n, n) for b, n in key)
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A0 = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    return A0, Minv @ G


def modes(M: np.ndarray, K: np.ndarray, C: np.ndarray, G: np.ndarray, speed: float,
          n_modes: int) -> Modes:
    """The damped modes of lowest wd > 0 at one speed.

    Parameters
    ----------
    M, K, C, G : ndarray
        The matrices of both planes (``assemble``).
    speed : float
        Spin speed [rad/s].
    n_modes : int
        Modes to keep.

    Returns
    -------
    Modes
    """
    from scipy.linalg import eig
    n = M.shape[0]
    A0, MG = _first_order(tuple((np.ascontiguousarray(X, dtype=float).tobytes(), n)
                                for X in (M, K, C, G)))
    A = A0.copy()
    A[n:, n:] -= speed * MG
    lam, V = eig(A, overwrite_a=True, check_finite=False)
    # oscillating roots only: a stiffness-proportional shaft damping overdamps the
    # highest element modes, whose real roots spin turns into pairs with wd << wn
    keep = np.nonzero((lam.imag > 1e-6) & (lam.imag > 1e-2 * np.abs(lam)))[0]
    keep = keep[np.argsort(lam.imag[keep])][:n_modes]
    lam, V = lam[keep], V[:n, keep]
    half = n // 2
    trans = list(range(0, half, 2)) + list(range(half, n, 2))
    shapes = V[trans, :].T
    shapes = shapes / np.linalg.norm(shapes, axis=1)[:, None]
    nn = half // 2
    whirl = [_whirl(s[:nn], s[nn:]) for s in shapes]
    wd, wn = lam.imag, np.abs(lam)
    return Modes(speed, wd, wn, -lam.real / wn, -2 * math.pi * lam.real / lam.imag, whirl,
                 shapes)


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion of two sets of complex shapes.

    Parameters
    ----------
    a, b : ndarray
        Shapes, one per row.

    Returns
    -------
    ndarray
        |a_i^H b_j|^2 / (a_i^H a_i b_j^H b_j), (len(a), len(b)).
    """
    num = np.abs(np.conj(a) @ b.T) ** 2
    return num / (np.sum(np.abs(a) ** 2, axis=1)[:, None] * np.sum(np.abs(b) ** 2, axis=1)[None])


def family(rotor: ShaftRotor, shape: np.ndarray) -> str:
    """The family of a complex shape: its mass-weighted share in the rigid translation and
    tilt about the centre of mass.

    Parameters
    ----------
    rotor : model.shaft.ShaftRotor
        The finite-element rotor.
    shape : ndarray
        Complex shape (x, y at the nodes).

    Returns
    -------
    str
        'cylindrical', 'conical' (the rigid-body motions on the bearings) or 'bending'.
    """
    z = rotor.nodes_z
    m = np.diag(rotor.plane_matrices()[0])[0::2]            # translational masses
    zc = float(np.sum(m * z) / np.sum(m))
    nn = len(z)
    share = []
    for part in (shape[:nn], shape[nn:]):
        basis = np.stack([np.ones(nn), z - zc])
        W = basis * m[None]
        coef = np.linalg.solve(W @ basis.T, W @ part)
        rigid = coef @ basis
        e_all = float(np.sum(m * np.abs(part) ** 2)) or 1e-300
        share.append((float(np.sum(m * np.abs(rigid) ** 2)) / e_all,
                      float(np.sum(m * np.abs(coef[0]) ** 2)),
                      float(np.sum(m * np.abs(coef[1] * (z - zc)) ** 2))))
    big = max(share, key=lambda s: s[1] + s[2])
    if big[0] < 0.9:
        return 'bending'
    return 'cylindrical' if big[1] >= big[2] else 'conical'


@dataclass
class Tracked(Result):
    """The modes followed across speed by their shapes (``track``).

    Attributes
    ----------
    speeds : ndarray
        Spin speeds [rad/s], (n_speeds,).
    wd, wn : ndarray
        Damped and undamped natural frequencies [rad/s], (n_speeds, n_modes).
    zeta, log_dec : ndarray
        Damping ratio and logarithmic decrement, (n_speeds, n_modes).
    whirl, family, label : list of str
        Per mode, from the first speed: 'forward' | 'backward' | 'planar';
        'cylindrical' | 'conical' | 'bending'; both with the bending mode's number.
    shapes : ndarray
        The last speed's complex shapes, (n_modes, 2 n_nodes).
    """
    speeds: np.ndarray
    wd: np.ndarray
    wn: np.ndarray
    zeta: np.ndarray
    log_dec: np.ndarray
    whirl: list
    family: list
    label: list
    shapes: np.ndarray


def track(rotor: ShaftRotor, M: np.ndarray, K: np.ndarray, C: np.ndarray, G: np.ndarray,
          speeds: ArrayLike, n_modes: int, spare: int = 4) -> Tracked:
    """The modes at every speed, followed by their shapes.

    Parameters
    ----------
    rotor : model.shaft.ShaftRotor
        The finite-element rotor.
    M, K, C, G : ndarray
        The matrices of both planes (``assemble``).
    speeds : array_like
        Spin speeds [rad/s], ascending.
    n_modes : int
        Modes to follow.
    spare : int, optional
        More roots solved, so that a mode that crosses another is not lost off the top.

    Returns
    -------
    Tracked
    """
    from scipy.optimize import linear_sum_assignment
    speeds = np.asarray(speeds, dtype=float)
    cols = {k: np.full((len(speeds), n_modes), np.nan) for k in ('wd', 'wn', 'zeta', 'log_dec')}
    prev = None
    whirl = fam = None
    for i, om in enumerate(speeds):
        md = modes(M, K, C, G, max(om, EPS_SPEED), n_modes + spare)
        if prev is None:
            order = list(range(min(n_modes, len(md.wd))))
            whirl = [md.whirl[j] for j in order]
            fam = [family(rotor, md.shapes[j]) for j in order]
        else:
            cost = 1.0 - mac(prev, md.shapes)
            r, c = linear_sum_assignment(cost)
            order = [int(c[list(r).index(j)]) for j in range(len(prev))]
        for j, k in enumerate(order):
            for key in cols:
                cols[key][i, j] = getattr(md, key)[k]
        prev = md.shapes[order]
    counts = {}
    labels = []
    for w, f in zip(whirl, fam):
        key = (f, w)
        counts[key] = counts.get(key, 0) + 1
        labels.append('%s%s %s' % (f, ' %d' % counts[key] if f == 'bending' else '', w))
    return Tracked(speeds=speeds, whirl=whirl, family=fam, label=labels, shapes=prev, **cols)


def critical_speeds(rotor: ShaftRotor, M: np.ndarray, K: np.ndarray, C: np.ndarray, G: np.ndarray,
                    tracked: Tracked, tol: float = 1e-06, steps: int = 8) -> list[dict]:
    """Where a tracked mode's wd equals the spin speed.

    Each crossing of the grid is followed in ``steps`` finer steps (the mode kept by its
    shape, step to step), then refined by brentq on wd(speed) - speed, the mode picked by
    its MAC with the shape at the bracket's start.

    Parameters
    ----------
    rotor : model.shaft.ShaftRotor
        The finite-element rotor.
    M, K, C, G : ndarray
        The matrices of both planes (``assemble``).
    tracked : Tracked
        The modes across speed (``track``).
    tol : float, optional
        brentq's tolerance [rad/s].
    steps : int, optional
        Finer steps per grid interval.

    Returns
    -------
    list of dict
        {'mode', 'label', 'whirl', 'speed_rad_s', 'speed_rpm'} per crossing.
    """
    from scipy.optimize import brentq
    sp = tracked.speeds
    n = tracked.wd.shape[1] + 4
    out = []

    def follow(shape, om):
        md = modes(M, K, C, G, max(om, EPS_SPEED), n)
        j = int(np.argmax(mac(shape, md.shapes)[0]))
        return md.wd[j], md.shapes[j:j + 1]
    for j in range(tracked.wd.shape[1]):
        d = tracked.wd[:, j] - sp
        for k in range(len(sp) - 1):
            if not (np.isfinite(d[k]) and np.isfinite(d[k + 1]) and d[k] * d[k + 1] < 0):
                continue
            ref = modes(M, K, C, G, max(sp[k], EPS_SPEED), n)
            jj = int(np.argmin(np.abs(ref.wd - tracked.wd[k, j])))
            shape = ref.shapes[jj:jj + 1]
            grid = np.linspace(max(sp[k], EPS_SPEED), sp[k + 1], steps + 1)
            w0, shape = follow(shape, grid[0])
            g0 = w0 - grid[0]
            root = None
            for a, b in zip(grid[:-1], grid[1:]):
                wb, shape_b = follow(shape, b)
                gb = wb - b
                if g0 * gb <= 0:
                    ref_shape = shape
                    root = brentq(lambda om: follow(ref_shape, om)[0] - om, a, b, xtol=tol,
                                  rtol=1e-12)
                    break
                shape, g0 = shape_b, gb
            if root is None:                 # the mode left the bracket: interpolate
                root = float(sp[k] - d[k] * (sp[k + 1] - sp[k]) / (d[k + 1] - d[k]))
            out.append({'mode': j, 'label': tracked.label[j], 'whirl': tracked.whirl[j],
                        'speed_rad_s': float(root), 'speed_rpm': float(root * RPM)})
    return sorted(out, key=lambda r: r['speed_rad_s'])
