"""The synchronous (forced) response of the finite-element rotor to unbalance, as a
rotordynamics code reports it: amplitude and phase of x and y at every node, the
orbit's axes and the bearing forces; and an AMB as a frequency-dependent bearing
(its equivalent stiffness and damping from the law as implemented). The rotor, its
bearings and its modes: ``analysis.rotordynamics``.

Unbalance: a mass m at radius e and angle phi at a node gives the rotating force
m e Omega^2 (cos(Omega t + phi), sin(Omega t + phi)), solved as
(K - Omega^2 M + i Omega (C + Omega G)) Q = F with x = Re(Q_x e^(i Omega t)).
No ROS here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from amb_ros.analysis.results import Result
from amb_ros.analysis.rotordynamics import Bearing, EPS_SPEED, rotor_matrices, with_bearings

if TYPE_CHECKING:
    from amb_ros.analysis.sensitivity import Discrete
    from amb_ros.model.magnet import MagnetPair
    from amb_ros.model.shaft import ShaftRotor


@dataclass(frozen=True)
class Unbalance:
    """A point unbalance.

    Attributes
    ----------
    node : int
        The rotor's node it is at.
    amount : float
        m e [kg m].
    phase : float
        Its angle from x towards y at t = 0 [rad].
    """
    node: int
    amount: float
    phase: float = 0.0


@dataclass
class UnbalanceResponse(Result):
    """The synchronous response to unbalance at every node and speed
    (``unbalance_response``); x(t) = Re(x e^(i Omega t)): |x| is the amplitude, angle(x)
    the phase lead.

    Attributes
    ----------
    speeds : ndarray
        Spin speeds [rad/s], (n_speeds,).
    x, y : ndarray
        Complex amplitudes [m], (n_speeds, n_nodes).
    major, minor : ndarray
        The orbit's semi-axes [m], (n_speeds, n_nodes).
    bearing_forces : dict
        {node: complex (n_speeds, 2) array of (fx, fy) [N]} of each bearing.
    """
    speeds: np.ndarray
    x: np.ndarray
    y: np.ndarray
    major: np.ndarray
    minor: np.ndarray
    bearing_forces: dict


def unbalance_response(rotor: ShaftRotor, bearings: Sequence, speeds: ArrayLike,
                       unbalances: Sequence[Unbalance] = (), shaft_damping: float = 0.0,
                       eccentricity: float | None = None) -> UnbalanceResponse:
    """The synchronous response to unbalance at every node and speed.

    Point unbalances and, with ``eccentricity``, a uniform eccentricity of every section
    (e Omega^2 M along x), solved as (K - Omega^2 M + i Omega (C + Omega G)) Q = F.

    Parameters
    ----------
    rotor : model.shaft.ShaftRotor
        The finite-element rotor.
    bearings : sequence of Bearing or callable
        The bearings, or a function of the speed [rad/s] giving them (a bearing whose
        coefficients depend on frequency, such as an AMB: ``amb_bearings``; in steady
        state the response at Omega sees them at Omega, exactly).
    speeds : array_like
        Spin speeds [rad/s].
    unbalances : sequence of Unbalance, optional
        The point unbalances.
    shaft_damping : float, optional
        As ``assemble``.
    eccentricity : float, optional
        A uniform mass eccentricity of every section [m].

    Returns
    -------
    UnbalanceResponse
    """
    speeds = np.asarray(speeds, dtype=float)
    # the rotor's matrices once; the bearings' part per speed only where it varies
    M, K0, C0, G = rotor_matrices(rotor, shaft_damping)
    fixed = None if callable(bearings) else (bearings,) + with_bearings(K0, C0, bearings)
    n = M.shape[0]
    half = n // 2
    nn = half // 2
    X = np.zeros((len(speeds), nn), dtype=complex)
    Y = np.zeros_like(X)
    uniform = np.zeros(n, dtype=complex)
    if eccentricity:
        one = rotor.translation()
        uniform[:half] = eccentricity * (M[:half, :half] @ one)
        uniform[half:] = -1j * uniform[:half]
    forces = {}
    for i, om in enumerate(speeds):
        if fixed is None:
            bs = bearings(om)
            K, C = with_bearings(K0, C0, bs)
        else:
            bs, K, C = fixed
        F = uniform * om * om
        for u in unbalances:
            f = u.amount * om * om * np.exp(1j * u.phase)
            F[2 * u.node] += f
            F[half + 2 * u.node] += -1j * f
        A = K - om * om * M + 1j * om * (C + om * G)
        Q = np.linalg.solve(A, F)
        X[i], Y[i] = Q[0:half:2], Q[half::2]
        for b in bs:
            x, y = X[i, b.node], Y[i, b.node]
            fx = (b.kxx + 1j * om * b.cxx) * x + (b.kxy + 1j * om * b.cxy) * y
            fy = (b.kyx + 1j * om * b.cyx) * x + (b.kyy + 1j * om * b.cyy) * y
            forces.setdefault(b.node, np.zeros((len(speeds), 2), dtype=complex))[i] = (fx, fy)
    major, minor = orbit_axes(X, Y)
    return UnbalanceResponse(speeds, X, Y, major, minor, forces)


def amb_bearings(law_form: Discrete, pair: MagnetPair, dt: float,
                 nodes: Sequence[int]) -> Callable:
    """The AMBs at ``nodes`` as frequency-dependent bearings for ``unbalance_response``.

    Parameters
    ----------
    law_form : analysis.sensitivity.Discrete
        The law's discrete form from the measured positions to the coil voltages
        (``law.linear_form()``).
    pair : model.magnet.MagnetPair
        The radial magnet pair.
    dt : float
        Control period [s].
    nodes : sequence of int
        The bearings' nodes.

    Returns
    -------
    callable
        speed [rad/s] -> list of isotropic Bearing of the AMB's equivalent stiffness and
        damping at that frequency (``amb_equivalent``).
    """
    def at(om):
        k, c = amb_equivalent(law_form, pair, dt, [max(om, EPS_SPEED) / (2 * math.pi)])
        # below its crossover an AMB's equivalent stiffness or damping may be negative
        return [Bearing(n, float(k[0]), float(k[0]), float(c[0]), float(c[0])) for n in nodes]
    return at


def orbit_axes(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The semi-axes of the ellipse x = Re(X e^(it)), y = Re(Y e^(it)).

    The forward and backward circles' radii r+- = |X -+ iY|/2 give a = r+ + r-,
    b = |r+ - r-|.

    Parameters
    ----------
    X, Y : ndarray
        Complex amplitudes [m].

    Returns
    -------
    major, minor : ndarray
        The semi-axes [m].
    """
    rp = np.abs(X + 1j * Y) / 2.0      # the forward circle (turning with e^(i t))
    rm = np.abs(X - 1j * Y) / 2.0      # the backward circle
    return rp + rm, np.abs(rp - rm)


def amb_equivalent(law_form: Discrete, pair: MagnetPair, dt: float, freqs: ArrayLike,
                   axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The AMB as the field quotes it: its equivalent stiffness and damping per frequency.

    F = -(k_eq + i w c_eq) x for a motion x of one axis, from the law's discrete form, the
    zero-order hold and the coil pair at the centre (its differential circuit
    -ki x' + 2 L0 I' + 2 R I = u, u = v- - v+, and f = ks x - ki I).

    Parameters
    ----------
    law_form : analysis.sensitivity.Discrete
        The law's discrete form from the measured positions to the coil voltages
        (``law.linear_form()``).
    pair : model.magnet.MagnetPair
        The magnet pair of the axis.
    dt : float
        Control period [s].
    freqs : array_like
        Frequencies [Hz].
    axis : int, optional
        The law's input and output axis.

    Returns
    -------
    k_eq : ndarray
        Equivalent stiffness [N/m].
    c_eq : ndarray
        Equivalent damping [N s/m].
    """
    f = np.atleast_1d(np.asarray(freqs, dtype=float))
    w = 2 * math.pi * f
    z = np.exp(1j * w * dt)
    A, B, Cm, D = law_form.A, law_form.B, law_form.C, law_form.D
    n = A.shape[0]
    H = np.empty((len(f), D.shape[0]), dtype=complex)
    for i, zi in enumerate(z):
        H[i] = (Cm @ np.linalg.solve(zi * np.eye(n) - A, B[:, axis]) if n else 0.0) + \
            D[:, axis]
    zoh = np.where(w > 0, (1 - np.exp(-1j * w * dt)) / (1j * w * dt + 1e-300), 1.0)
    # the law's voltages for a measured +x (the error the law sees is that motion)
    Cu = (H[:, 2 * axis + 1] - H[:, 2 * axis]) * zoh
    L, R = pair.differential_circuit
    I = (Cu + pair.ki * 1j * w) / (L * 1j * w + R)
    G = pair.ks - pair.ki * I                   # force per metre
    return -G.real, np.where(w > 0, -G.imag / np.where(w > 0, w, 1.0), 0.0)
