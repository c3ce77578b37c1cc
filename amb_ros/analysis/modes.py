"""Natural frequencies, mode shapes and the Campbell diagram of the finite-element
rotor (model.shaft): free-free, pinned at the bearings, and on bearing springs
against spin speed with the 1x line and the critical speeds (where a forward whirl
frequency equals the speed)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from amb_ros.analysis.results import Result

from amb_ros.model.shaft import (free_free_frequencies, modal_reduction, pinned_frequencies,
                                 whirl_frequencies)

if TYPE_CHECKING:
    from amb_ros.model.shaft import ShaftRotor
    from matplotlib.axes import Axes


def on_bearings(rotor: ShaftRotor, bearing_nodes: Sequence[int], k_bearing: float,
                c_bearing: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The matrices of one plane of the rotor on isotropic bearings.

    Parameters
    ----------
    rotor : model.shaft.ShaftRotor
        The finite-element rotor.
    bearing_nodes : sequence of int
        The nodes the bearings act at.
    k_bearing : float
        Stiffness of each bearing [N/m].
    c_bearing : float, optional
        Damping of each bearing [N s/m].

    Returns
    -------
    M, K, C, Gp : ndarray
        Mass, stiffness, damping (the bearings' only) and the gyroscopic matrix per
        unit spin.
    """
    M, K, Gp = rotor.plane_matrices()
    C = np.zeros_like(M)
    for node in bearing_nodes:
        K[2 * node, 2 * node] += k_bearing
        C[2 * node, 2 * node] += c_bearing
    return M, K, C, Gp


@dataclass
class Campbell(Result):
    """Whirl frequencies against spin speed (``campbell``).

    Attributes
    ----------
    speeds : ndarray
        Spin speeds [rad/s], (n_speeds,).
    forward, backward : ndarray
        Forward and backward whirl frequencies [Hz], (n_speeds, n_modes); NaN where a
        speed has fewer modes.
    """
    speeds: np.ndarray
    forward: np.ndarray
    backward: np.ndarray


def campbell(rotor: ShaftRotor, bearing_nodes: Sequence[int], k_bearing: float, speeds: ArrayLike,
             n_modes: int = 6, reduced: int | None = None) -> Campbell:
    """The whirl frequencies of the rotor on isotropic bearing springs against speed.

    Parameters
    ----------
    rotor : model.shaft.ShaftRotor
        The finite-element rotor.
    bearing_nodes : sequence of int
        The nodes the bearings act at.
    k_bearing : float
        Stiffness of each bearing [N/m].
    speeds : array_like
        Spin speeds [rad/s].
    n_modes : int, optional
        Modes kept of each whirl direction.
    reduced : int, optional
        A number of bending modes: the modal model (``model.shaft.modal_reduction``)
        instead of the full one.

    Returns
    -------
    Campbell
    """
    M, K, _, Gp = on_bearings(rotor, bearing_nodes, k_bearing)
    if reduced is not None:
        P = modal_reduction(rotor, reduced, damping=0.0).Phi
        M, K, Gp = P.T @ M @ P, P.T @ K @ P, P.T @ Gp @ P
    fw, bw = [], []
    for om in speeds:
        f, b = whirl_frequencies(M, K, Gp, om)
        fw.append((list(f / (2 * math.pi)) + [math.nan] * n_modes)[:n_modes])
        bw.append((list(b / (2 * math.pi)) + [math.nan] * n_modes)[:n_modes])
    return Campbell(np.asarray(speeds, float), np.array(fw), np.array(bw))


def critical_speeds(camp: Campbell) -> list[float]:
    """Speeds where a forward whirl frequency crosses the 1x line.

    Parameters
    ----------
    camp : Campbell
        The whirl frequencies (``campbell``).

    Returns
    -------
    list of float
        The crossings [rad/s], linearly interpolated between the speeds, ascending.
    """
    sp = camp.speeds
    out = []
    for j in range(camp.forward.shape[1]):
        d = camp.forward[:, j] * 2 * math.pi - sp
        for k in range(len(sp) - 1):
            if np.isfinite(d[k]) and np.isfinite(d[k + 1]) and d[k] * d[k + 1] < 0:
                out.append(float(sp[k] - d[k] * (sp[k + 1] - sp[k]) / (d[k + 1] - d[k])))
    return sorted(out)


@dataclass
class ModeTable(Result):
    """The rotor's bending frequencies (``mode_table``).

    Attributes
    ----------
    free_free_hz : list of float
        Free-free [Hz].
    pinned_at_bearings_hz : list of float
        Pinned at the bearing nodes [Hz].
    """
    free_free_hz: list
    pinned_at_bearings_hz: list


def mode_table(rotor: ShaftRotor, bearing_nodes: Sequence[int], n: int = 4) -> ModeTable:
    """The free-free and pinned-at-the-bearings bending frequencies.

    Parameters
    ----------
    rotor : model.shaft.ShaftRotor
        The finite-element rotor.
    bearing_nodes : sequence of int
        The nodes the bearings act at.
    n : int, optional
        Frequencies of each.

    Returns
    -------
    ModeTable
    """
    return ModeTable(free_free_frequencies(rotor, n).tolist(),
                     pinned_frequencies(rotor, bearing_nodes, n).tolist())


def unbalance_response(rotor: ShaftRotor, bearing_nodes: Sequence[int], k_bearing: float,
                       speeds: ArrayLike, eccentricity: float, nodes: Sequence[int],
                       damping: float = 0.01, c_bearing: float = 0.0) -> np.ndarray:
    """Synchronous orbit radius at ``nodes`` against speed, a uniform eccentricity.

    The rotor on isotropic bearing springs and dampers with a uniform eccentricity of
    every section: with p = u + i v, (K - W^2 M + i W C + W^2 Gp) P = e W^2 M 1, C the
    bearing dampers plus a stiffness-proportional shaft damping of ``damping`` at the
    first bending mode.

    Parameters
    ----------
    rotor : model.shaft.ShaftRotor
        The finite-element rotor.
    bearing_nodes : sequence of int
        The nodes the bearings act at.
    k_bearing : float
        Stiffness of each bearing [N/m].
    speeds : array_like
        Spin speeds [rad/s].
    eccentricity : float
        Mass eccentricity of every section [m].
    nodes : sequence of int
        The nodes whose orbits are returned.
    damping : float, optional
        Shaft damping ratio at the first free-free bending mode.
    c_bearing : float, optional
        Damping of each bearing [N s/m].

    Returns
    -------
    ndarray
        Orbit radii [m], (n_speeds, n_nodes).
    """
    _, K_shaft, _ = rotor.plane_matrices()
    M, K, Cb, Gp = on_bearings(rotor, bearing_nodes, k_bearing, c_bearing)
    # stiffness-proportional damping that gives ``damping`` at the first bending mode
    w1 = 2 * math.pi * free_free_frequencies(rotor, 1)[0]
    C = (2 * damping / w1) * K_shaft + Cb
    F = M @ rotor.translation()
    out = []
    for W in speeds:
        A = K - W * W * M + 1j * W * C + W * W * Gp
        P = np.linalg.solve(A, eccentricity * W * W * F)
        out.append([abs(P[2 * n]) for n in nodes])
    return np.array(out)


def draw_campbell(ax: Axes, camp: Campbell, critical: Sequence[float] = (),
                  spin_speed: float = 0.0) -> None:
    """The Campbell diagram on a matplotlib axes.

    Forward (solid) and backward (dashed) whirl, the 1x line, the critical speeds and
    the running speed.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    camp : Campbell
        The whirl frequencies (``campbell``).
    critical : sequence of float, optional
        Critical speeds to mark [rad/s].
    spin_speed : float, optional
        The running speed [rad/s] (0: not drawn).
    """
    sp = camp.speeds
    for j in range(camp.forward.shape[1]):
        ax.plot(sp, camp.forward[:, j], 'b-', lw=1, label='forward' if j == 0 else None)
        ax.plot(sp, camp.backward[:, j], 'r--', lw=1, label='backward' if j == 0 else None)
    ax.plot(sp, sp / (2 * math.pi), 'k:', label='1x')
    for w in critical:
        ax.plot([w], [w / (2 * math.pi)], 'ko')
    if spin_speed > 0:
        ax.axvline(spin_speed, color='g', lw=0.8, label='spin.speed')
    ax.set_xlabel('spin speed [rad/s]')
    ax.set_ylabel('whirl frequency [Hz]')
    ax.grid(alpha=0.3)
