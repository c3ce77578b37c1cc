"""Voronkov (1991)'s saturated-linear modal law (2.7)/(3.6) as control-law objects.

Radial plane: x = (eta1, eta1', I1, eta2, eta2', I2) in Voronkov's units
(eta/eta_m, eta'/(eta_m/t_m), I/I_m), u = u_m sat(beta0 C* x) per bearing with C*
of (3.6) (``analysis.voronkov.c_star_closed_form``); the same law runs in the x and
y planes. Axial: u = u_m sat(beta0 lambda1 d1 x) (stable for beta0 > 1). The law
needs the full state: positions and velocities from the sensors, I = (i- - i+)/2
from the measured coil currents. u is the voltage difference of a pair, applied
as v+ = U0 - u/2, v- = U0 + u/2 (Voronkov's circuit with u = v- - v+).
"""
from __future__ import annotations


from collections.abc import Sequence
import numpy as np

from amb_ros.analysis.voronkov import (axial_law_gain, c_star_closed_form, check_beta0,
                                       radial_eigenvalues)
from amb_ros.control.laws import Law
from amb_ros.errors import positive


class _Scales:
    def __init__(self, eta_m=1.0, t_m=1.0, I_m=1.0, u_m=1.0):
        for k, v in (('eta_m', eta_m), ('t_m', t_m), ('I_m', I_m), ('u_m', u_m)):
            positive(k, v)
        self.per = (1.0 / eta_m, t_m / eta_m, 1.0 / I_m)
        self.u_m = u_m


def _sat(x, lim):
    return lim if x > lim else -lim if x < -lim else x


class VoronkovRadialLaw(Law):
    """Both radial planes: ``step(t, pos, vel, cur) -> 8 voltages`` (xa+, xa-, ..., yb-)."""

    def __init__(self, kappa: float, h: float, T: float, beta0: float, u_max: float = 1.0,
                 bias_voltage: float = 0.0, scales: _Scales | None = None) -> None:
        self.beta0 = check_beta0(beta0)
        positive('u_max', u_max)
        self.params = (kappa, h, T)
        self.C = c_star_closed_form(kappa, h, T)
        self.lam = radial_eigenvalues(kappa, h, T)[:2].real
        self.u_max, self.U0 = u_max, bias_voltage
        self.sc = _Scales(**(scales or {}))
        self.saturated = False

    def reset(self) -> None:
        """Stateless: the modal law needs no reset after a restart."""

    def set_beta0(self, beta0: float) -> None:
        self.beta0 = check_beta0(beta0)

    def step(self, t: float, pos: Sequence[float], vel: Sequence[float],
             cur: Sequence[float]) -> list[float]:
        px, pv, pi = self.sc.per
        out = [0.0] * 8
        sat = False
        G, um, U0 = self.beta0 * self.C, self.sc.u_m, self.U0
        for plane in (0, 1):               # x: (xa, xb) = channels 0, 2; y: 1, 3
            a, b = plane, plane + 2
            x = (pos[a] * px, vel[a] * pv, 0.5 * (cur[2 * a + 1] - cur[2 * a]) * pi,
                 pos[b] * px, vel[b] * pv, 0.5 * (cur[2 * b + 1] - cur[2 * b]) * pi)
            for row, ch in ((0, a), (1, b)):
                s = sum(G[row, j] * x[j] for j in range(6))
                u = _sat(s, self.u_max)
                sat = sat or u != s
                out[2 * ch], out[2 * ch + 1] = U0 - 0.5 * um * u, U0 + 0.5 * um * u
        self.saturated = sat
        return out


class VoronkovAxialLaw(Law):
    """The axial analogue: ``step(t, [z], [z'], [i+, i-]) -> (v+, v-)``."""

    def __init__(self, h: float, T: float, beta0: float, u_max: float = 1.0,
                 bias_voltage: float = 0.0, scales: _Scales | None = None) -> None:
        self.params = (h, T)
        self.c = axial_law_gain(h, T, beta0)
        self.beta0 = float(beta0)
        positive('u_max', u_max)
        self.u_max, self.U0 = u_max, bias_voltage
        self.sc = _Scales(**(scales or {}))
        self.saturated = False

    def reset(self) -> None:
        """Stateless: the modal law needs no reset after a restart."""

    def set_beta0(self, beta0: float) -> None:
        self.c = axial_law_gain(*self.params, beta0)
        self.beta0 = float(beta0)

    def step(self, t: float, pos: Sequence[float], vel: Sequence[float],
             cur: Sequence[float]) -> list[float]:
        px, pv, pi = self.sc.per
        x = (pos[0] * px, vel[0] * pv, 0.5 * (cur[1] - cur[0]) * pi)
        s = self.beta0 * float(np.dot(self.c, x))
        u = _sat(s, self.u_max)
        self.saturated = u != s
        um = self.sc.u_m
        return [self.U0 - 0.5 * um * u, self.U0 + 0.5 * um * u]
