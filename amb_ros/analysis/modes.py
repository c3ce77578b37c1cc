"""Natural frequencies, mode shapes and the Campbell diagram of the finite-element
rotor (model.shaft): free-free, pinned at the bearings, and on bearing springs
against spin speed with the 1x line and the critical speeds (where a forward whirl
frequency equals the speed)."""
import math

import numpy as np

from amb_ros.model.shaft import (free_free_frequencies, modal_reduction, pinned_frequencies,
                                 whirl_frequencies)


def on_bearings(rotor, bearing_nodes, k_bearing, c_bearing=0.0):
    """(M, K, C, Gp) of one plane with isotropic springs k_bearing [N/m] and dampers
    c_bearing [N s/m] at the bearing nodes (K and C: the bearings' only)."""
    M, K, Gp = rotor.plane_matrices()
    C = np.zeros_like(M)
    for node in bearing_nodes:
        K[2 * node, 2 * node] += k_bearing
        C[2 * node, 2 * node] += c_bearing
    return M, K, C, Gp


def campbell(rotor, bearing_nodes, k_bearing, speeds, n_modes=6, reduced=None):
    """{'speeds': [rad/s], 'forward': (n_speeds, n) [Hz], 'backward': (...)}: the whirl
    frequencies on isotropic bearing springs k_bearing [N/m]; ``reduced`` (a number of
    bending modes): the modal model (model.shaft.modal_reduction) instead of the full."""
    M, K, _, Gp = on_bearings(rotor, bearing_nodes, k_bearing)
    if reduced is not None:
        P = modal_reduction(rotor, reduced, damping=0.0).Phi
        M, K, Gp = P.T @ M @ P, P.T @ K @ P, P.T @ Gp @ P
    fw, bw = [], []
    for om in speeds:
        f, b = whirl_frequencies(M, K, Gp, om)
        fw.append((list(f / (2 * math.pi)) + [math.nan] * n_modes)[:n_modes])
        bw.append((list(b / (2 * math.pi)) + [math.nan] * n_modes)[:n_modes])
    return {'speeds': np.asarray(speeds, float), 'forward': np.array(fw),
            'backward': np.array(bw)}


def critical_speeds(camp):
    """Speeds [rad/s] where a forward whirl frequency crosses the 1x line."""
    sp = camp['speeds']
    out = []
    for j in range(camp['forward'].shape[1]):
        d = camp['forward'][:, j] * 2 * math.pi - sp
        for k in range(len(sp) - 1):
            if np.isfinite(d[k]) and np.isfinite(d[k + 1]) and d[k] * d[k + 1] < 0:
                out.append(float(sp[k] - d[k] * (sp[k + 1] - sp[k]) / (d[k + 1] - d[k])))
    return sorted(out)


def mode_table(rotor, bearing_nodes, n=4):
    """The free-free and pinned-at-the-bearings bending frequencies [Hz]."""
    return {'free_free_hz': free_free_frequencies(rotor, n).tolist(),
            'pinned_at_bearings_hz': pinned_frequencies(rotor, bearing_nodes, n).tolist()}


def unbalance_response(rotor, bearing_nodes, k_bearing, speeds, eccentricity, nodes,
                       damping=0.01, c_bearing=0.0):
    """Synchronous orbit radius [m] at ``nodes`` against speed, of the rotor on isotropic
    bearing springs k_bearing [N/m] and dampers c_bearing [N s/m] with a uniform
    eccentricity of every section: with p = u + i v,
    (K - W^2 M + i W C + W^2 Gp) P = e W^2 M 1, C the bearing dampers plus a
    stiffness-proportional shaft damping of ``damping`` at the first bending mode."""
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


def draw_campbell(ax, camp, critical=(), spin_speed=0.0):
    """The Campbell diagram on a matplotlib axes: forward (solid) and backward (dashed)
    whirl, the 1x line, the critical speeds and the running speed."""
    sp = camp['speeds']
    for j in range(camp['forward'].shape[1]):
        ax.plot(sp, camp['forward'][:, j], 'b-', lw=1, label='forward' if j == 0 else None)
        ax.plot(sp, camp['backward'][:, j], 'r--', lw=1, label='backward' if j == 0 else None)
    ax.plot(sp, sp / (2 * math.pi), 'k:', label='1x')
    for w in critical:
        ax.plot([w], [w / (2 * math.pi)], 'ko')
    if spin_speed > 0:
        ax.axvline(spin_speed, color='g', lw=0.8, label='spin.speed')
    ax.set_xlabel('spin speed [rad/s]')
    ax.set_ylabel('whirl frequency [Hz]')
    ax.grid(alpha=0.3)
