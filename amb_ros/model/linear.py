"""Linear AMB models of Voronkov (1991): physical (2.1) and dimensionless (2.2).

Radial plane, bearings at +-l/2 from the centre of mass, per bearing the force
``f_i = a*eta_i - b*I_i`` (a: negative stiffness ks [N/m], b: force/current gain
ki [N/A], I_i: current difference of the opposite magnets) and the coil circuit
``-b*eta_i' + L*I_i' + R*I_i = u_i`` (the -b*eta' term is the back-EMF).

State (2.2): x = (eta1, eta1', I1, eta2, eta2', I2); axial analogue (one
bearing, Voronkov's ref. [5]): x = (z, z', I).

The printed element lists of A and B in (2.2) have OCR slips (a_44 and a_42 both
listed as zero, b_44/b_64 for a 6x2 B); A and B are therefore built here from the
equations of motion (2.1) and checked against the characteristic polynomial (2.3)
in the tests.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amb_ros.errors import positive, require


@dataclass(frozen=True)
class RadialPlaneParams:
    """Physical parameters of one radial plane of Voronkov's shaft (SI units)."""
    m: float        # rotor mass [kg]
    J: float        # transverse moment of inertia about the centre of mass [kg m^2]
    l: float        # distance between the two radial bearings [m]
    a: float        # negative stiffness of one bearing axis [N/m]
    b: float        # force/current gain of one bearing axis [N/A]
    L: float        # inductance of one bearing axis' circuit [H]
    R: float        # resistance of one bearing axis' circuit [Ohm]
    u_m: float = 1.0  # voltage scale (the saturation level) [V]

    def __post_init__(self):
        for k in ('m', 'J', 'l', 'a', 'b', 'L', 'R', 'u_m'):
            positive(k, getattr(self, k))

    @property
    def scales(self) -> dict:
        """Voronkov's scales (2.2): I_m = u_m/R, eta_m = b*I_m/a, t_m^2 = m/(2a)."""
        I_m = self.u_m / self.R
        return {'I_m': I_m, 'eta_m': self.b * I_m / self.a,
                't_m': np.sqrt(self.m / (2.0 * self.a)), 'u_m': self.u_m}

    @property
    def dimensionless(self) -> tuple[float, float, float]:
        """(kappa, h, T) of (2.2): kappa = m l^2/(4J), h = b^2/(a R t_m), T = L/(R t_m)."""
        t_m = self.scales['t_m']
        return (self.m * self.l ** 2 / (4.0 * self.J),
                self.b ** 2 / (self.a * self.R * t_m), self.L / (self.R * t_m))


def radial_plane_physical(p: RadialPlaneParams) -> tuple[np.ndarray, np.ndarray]:
    """A [6x6], B [6x2] of (2.1) in SI units, state (eta1, eta1', I1, eta2, eta2', I2)."""
    m, J, l, a, b, L, R = p.m, p.J, p.l, p.a, p.b, p.L, p.R
    # eta1'' = (1/m)(f1+f2) + (l^2/4J)(f1-f2): translation plus tilt seen at bearing 1
    cs, cd = 1.0 / m + l * l / (4.0 * J), 1.0 / m - l * l / (4.0 * J)
    A = np.zeros((6, 6))
    B = np.zeros((6, 2))
    for i, (o, oo) in enumerate(((0, 3), (3, 0))):
        A[o, o + 1] = 1.0
        A[o + 1, o], A[o + 1, o + 2] = cs * a, -cs * b
        A[o + 1, oo], A[o + 1, oo + 2] = cd * a, -cd * b
        A[o + 2, o + 1], A[o + 2, o + 2] = b / L, -R / L
        B[o + 2, i] = 1.0 / L
    return A, B


def radial_plane_dimensionless(kappa: float, h: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """A, B of (2.2) built from (2.1) with Voronkov's scales, as functions of kappa, h, T."""
    check_dimensionless(kappa, h, T)
    sp, sm = (1.0 + kappa) / 2.0, (1.0 - kappa) / 2.0
    A = np.zeros((6, 6))
    B = np.zeros((6, 2))
    for i, (o, oo) in enumerate(((0, 3), (3, 0))):
        A[o, o + 1] = 1.0
        A[o + 1, o], A[o + 1, o + 2] = sp, -sp
        A[o + 1, oo], A[o + 1, oo + 2] = sm, -sm
        A[o + 2, o + 1], A[o + 2, o + 2] = h / T, -1.0 / T
        B[o + 2, i] = 1.0 / T
    return A, B


def axial_dimensionless(h: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """The one-bearing analogue: x = (z, z', I), z'' = z - I, T I' = -I + h z' + u.

    Scales as for (2.2) with t_m^2 = m/a (the whole mass on one bearing).
    """
    check_dimensionless(1.0, h, T)
    A = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, -1.0], [0.0, h / T, -1.0 / T]])
    B = np.array([[0.0], [0.0], [1.0 / T]])
    return A, B


def nondimensionalize(A: np.ndarray, B: np.ndarray,
                      p: RadialPlaneParams) -> tuple[np.ndarray, np.ndarray]:
    """Scale the physical model of ``radial_plane_physical(p)`` to Voronkov's variables.

    x_phys = S x, t = t_m t', u_phys = u_m u  ->  A' = t_m S^-1 A S, B' = t_m u_m S^-1 B.
    """
    s = p.scales
    per = [s['eta_m'], s['eta_m'] / s['t_m'], s['I_m']]
    S = np.diag(per * (A.shape[0] // 3))
    Si = np.linalg.inv(S)
    return s['t_m'] * Si @ A @ S, s['t_m'] * s['u_m'] * Si @ B


def check_dimensionless(kappa: float, h: float, T: float) -> None:
    positive('kappa', kappa)
    require('h', h, isinstance(h, (int, float)) and h >= 0, '>= 0')
    positive('T', T)


def char_poly_translation(h: float, T: float) -> np.ndarray:
    """chi_10 of (2.3): (T l + 1)(l^2 - 1) + h l, coefficients highest power first."""
    return np.array([T, 1.0, h - T, -1.0])


def char_poly_tilt(kappa: float, h: float, T: float) -> np.ndarray:
    """chi_20 of (2.3): (T l + 1)(l^2 - kappa) + h kappa l."""
    return np.array([T, 1.0, h * kappa - T * kappa, -kappa])


__all__ = ['RadialPlaneParams', 'radial_plane_physical', 'radial_plane_dimensionless',
           'axial_dimensionless', 'nondimensionalize', 'char_poly_translation',
           'char_poly_tilt']
