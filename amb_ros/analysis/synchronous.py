"""Exact stability of the loop with its synchronous (unbalance) compensator at a
constant spin speed W (control.unbalance).

Written with the rotating coefficients c_k = C_k e^{j theta_k} = a_k + j b_k, the
compensator is linear and time-invariant at constant speed:
    c_k+1 = e^{j W dt} (c_k + 2 mu Phi r_k),   estimate or feed-forward = a_k,
so the loop (analysis.sensitivity.Loop: x+ = A x + B d + Bu u, w = C x + d) and the
compensator are one real LTI system:
- force_free: d = -a (the estimate taken out of the controller input), r = w;
- displacement_free: u = a (the feed-forward at the law's output), r = w.
Its spectral radius decides stability exactly, not only for slow adaptation: below
the speed where the magnets' negative stiffness needs the loop's own stiffness
(sqrt(ks/m)), a notch in the loop (force-free) destabilises it unless the
adaptation is slow, which the averaged rule Re(eig(Phi S)) > 0 does not see.
``mu_bound`` is the largest stable gain mu = dt / time_constant at one speed.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from amb_ros.analysis.sensitivity import Loop


def compensated_matrix(loop: Loop, phi: complex, mu: float, mode: str, speed: float) -> np.ndarray:
    """The closed-loop matrix of (loop state, a, b) at a constant spin speed.

    Parameters
    ----------
    loop : analysis.sensitivity.Loop
        The loop without the compensator.
    phi : complex
        The compensator's phase correction (its learning direction).
    mu : float
        The adaptation gain, dt / time constant.
    mode : str
        'force_free' or 'displacement_free'.
    speed : float
        Spin speed [rad/s].

    Returns
    -------
    ndarray
    """
    A, B, C, Bu = loop.A, loop.B, loop.C, loop.Bu
    nx, n = A.shape[0], C.shape[0]
    c, s = math.cos(speed * loop.dt), math.sin(speed * loop.dt)
    Pr, Pi = 2.0 * mu * phi.real, 2.0 * mu * phi.imag
    M = np.zeros((nx + 2 * n,) * 2)
    ia, ib = slice(nx, nx + n), slice(nx + n, nx + 2 * n)
    M[:nx, :nx] = A
    if mode == 'force_free':
        M[:nx, ia] = -B
        rx, ra = C, -np.eye(n)          # r = C x - a
    else:
        M[:nx, ia] = Bu
        rx, ra = C, np.zeros((n, n))    # r = C x
    # (a + Pr r, b + Pi r), then rotated by W dt
    ua_x, ua_a, ub_x, ub_a = Pr @ rx, np.eye(n) + Pr @ ra, Pi @ rx, Pi @ ra
    M[ia, :nx] = c * ua_x - s * ub_x
    M[ia, ia] = c * ua_a - s * ub_a
    M[ia, ib] = -s * np.eye(n)
    M[ib, :nx] = s * ua_x + c * ub_x
    M[ib, ia] = s * ua_a + c * ub_a
    M[ib, ib] = c * np.eye(n)
    return M


def compensated_radius(loop: Loop, phi: complex, mu: float, mode: str, speed: float) -> float:
    """The spectral radius of ``compensated_matrix`` (< 1: stable).

    Parameters
    ----------
    loop : analysis.sensitivity.Loop
        The loop without the compensator.
    phi : complex
        The compensator's phase correction (its learning direction).
    mu : float
        The adaptation gain, dt / time constant.
    mode : str
        'force_free' or 'displacement_free'.
    speed : float
        Spin speed [rad/s].

    Returns
    -------
    float
    """
    return float(np.max(np.abs(np.linalg.eigvals(compensated_matrix(loop, phi, mu, mode,
                                                                     speed)))))


def mu_bound(loop: Loop, phi: complex, mode: str, speed: float, hi: float = 2.0,
             tol: float = 0.001) -> float:
    """The largest mu in (0, hi] for which the compensated loop is stable.

    Bisection on a log scale to ``tol`` relative.

    Parameters
    ----------
    loop : analysis.sensitivity.Loop
        The loop without the compensator.
    phi : complex
        The compensator's phase correction.
    mode : str
        'force_free' or 'displacement_free'.
    speed : float
        Spin speed [rad/s].
    hi : float, optional
        The largest mu tried.
    tol : float, optional
        Relative tolerance.

    Returns
    -------
    float
        The bound; 0 if even 1e-7 is unstable.
    """
    def ok(mu):
        return compensated_radius(loop, phi, mu, mode, speed) < 1.0
    lo = 1e-7
    if not ok(lo):
        return 0.0
    if ok(hi):
        return hi
    while hi / lo > 1.0 + tol:
        mid = math.sqrt(lo * hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def sequential_sum(acc: ArrayLike, rows: np.ndarray) -> np.ndarray:
    """``acc`` plus every row of ``rows``, added one after the other as a loop of
    ``acc += row`` would (numpy's ``sum`` adds pairwise: another rounding).

    Parameters
    ----------
    acc : array_like
        The running sums, (n,).
    rows : ndarray
        The rows to add, (m, n).

    Returns
    -------
    ndarray
        (n,).
    """
    return np.cumsum(np.vstack([np.asarray(acc, dtype=float)[None, :], rows]), axis=0)[-1]


class SynchronousFit:
    """The 1x (once-per-revolution) part of n channels over a window.

    By least squares x = m + p cos(theta) + q sin(theta) on every sample (the mean fitted
    with it, so a window of any length does not leak the offset into 1x). The complex
    amplitude is X = p - j q (x = m + Re(X e^{j theta})).

    Parameters
    ----------
    n : int
        Channels.
    """

    def __init__(self, n):
        self.n = n
        self.reset()

    def reset(self) -> None:
        """Start a new window."""
        self.k = 0
        self.sc = self.ss = self.scc = self.sss = self.scs = 0.0
        self.sx = [0.0] * self.n
        self.sxc = [0.0] * self.n
        self.sxs = [0.0] * self.n
        self.turned = 0.0
        self.last = None

    def add(self, theta: float, values: Sequence[float]) -> None:
        """Add one sample.

        Parameters
        ----------
        theta : float
            The shaft's angle [rad].
        values : sequence of float
            The n channels' values.
        """
        c, s = math.cos(theta), math.sin(theta)
        self.k += 1
        self.sc += c
        self.ss += s
        self.scc += c * c
        self.sss += s * s
        self.scs += c * s
        sx, sxc, sxs = self.sx, self.sxc, self.sxs
        for j in range(self.n):
            v = values[j]
            sx[j] += v
            sxc[j] += v * c
            sxs[j] += v * s
        if self.last is not None:
            self.turned += math.remainder(theta - self.last, 2.0 * math.pi)
        self.last = theta

    def add_batch(self, theta: np.ndarray, values: np.ndarray) -> None:
        """``add`` for m samples at once.

        The same numbers as m calls of ``add``, bit for bit (the angles' cosines by the same
        libm, every sum in the same order), so that no figure depends on how the samples were
        grouped into batches.

        Parameters
        ----------
        theta : ndarray
            The shaft's angles [rad], (m,).
        values : ndarray
            The channels' values, (m, n).
        """
        if len(theta) == 0:
            return
        theta = [float(x) for x in theta]
        c = np.array([math.cos(x) for x in theta])
        s = np.array([math.sin(x) for x in theta])
        self.k += len(theta)
        X = np.asarray(values, dtype=float)
        cols = np.column_stack([c, s, c * c, s * s, c * s, X, X * c[:, None], X * s[:, None]])
        acc = np.concatenate(([self.sc, self.ss, self.scc, self.sss, self.scs], self.sx,
                              self.sxc, self.sxs))
        tot = sequential_sum(acc, cols).tolist()
        n = self.n
        self.sc, self.ss, self.scc, self.sss, self.scs = tot[:5]
        self.sx, self.sxc, self.sxs = tot[5:5 + n], tot[5 + n:5 + 2 * n], tot[5 + 2 * n:]
        last, turned, rem = self.last, self.turned, math.remainder
        for x in theta:
            if last is not None:
                turned += rem(x - last, 2.0 * math.pi)
            last = x
        self.turned, self.last = turned, last

    def result(self) -> list | None:
        """The window's 1x amplitude and phase per channel.

        Returns
        -------
        list of (float, float) or None
            (|X|, arg X [rad]) per channel; None when the window did not turn the shaft by
            half a revolution or has fewer than 8 samples (its normal equations singular).
        """
        if self.k < 8 or abs(self.turned) < math.pi:
            return None
        N = np.array([[self.k, self.sc, self.ss], [self.sc, self.scc, self.scs],
                      [self.ss, self.scs, self.sss]])
        if np.linalg.cond(N) > 1e10:
            return None
        rhs = np.array([self.sx, self.sxc, self.sxs])
        m, p, q = np.linalg.solve(N, rhs)
        X = p - 1j * q
        return [(float(abs(x)), float(np.angle(x))) for x in X]


def compensated_loop(loop: Loop, phi: complex, mu: float, mode: str, speed: float) -> Loop:
    """The loop with its compensator at a constant spin speed, as a Loop.

    The injection d added to the measured position before the compensator (as ISO 14839-3
    adds it to the sensor signal), the output that sum w = y + d (the compensator is part
    of the controller: S = 1/(1 + P K) with K the law and its compensator). Its S shows
    the compensator at 1x; ``analysis.margins.margins`` judges it like any loop.

    Parameters
    ----------
    loop : analysis.sensitivity.Loop
        The loop without the compensator.
    phi : complex
        The compensator's phase correction (its learning direction).
    mu : float
        The adaptation gain, dt / time constant.
    mode : str
        'force_free' or 'displacement_free'.
    speed : float
        Spin speed [rad/s].

    Returns
    -------
    analysis.sensitivity.Loop
    """
    from amb_ros.analysis.sensitivity import Loop
    M = compensated_matrix(loop, phi, mu, mode, speed)
    nx, n = loop.A.shape[0], loop.C.shape[0]
    c, s = math.cos(speed * loop.dt), math.sin(speed * loop.dt)
    Pr, Pi = 2.0 * mu * phi.real, 2.0 * mu * phi.imag
    B = np.zeros((nx + 2 * n, n))
    B[:nx] = loop.B                                  # d into the law's input
    # d reaches the compensator's residual r too (r = w = C x + d - a, or C x + d)
    B[nx:nx + n] = c * Pr - s * Pi
    B[nx + n:] = s * Pr + c * Pi
    C = np.zeros((n, nx + 2 * n))
    C[:, :nx] = loop.C                               # w = C x + d (the identity of Loop.S)
    return Loop(loop.axes, M, B, C, loop.dt, None)
