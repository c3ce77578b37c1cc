"""A flexible rotor from Timoshenko beam elements, rigid disks and bearing springs.

The lateral motion in two planes: in the x-z plane each node has the displacement u
and the section rotation a (about +y, a = u' without shear), in the y-z plane v and
b (b = v'). The global vector is q = [u0, a0, u1, a1, ..., v0, b0, v1, b1, ...]:
both planes have the same beam matrices, and spin couples them only through the
gyroscopic matrix,

    M q'' + (C + Omega G) q' + K q = F,   G = [[0, Gp], [-Gp, 0]],

the sign that makes a disk obey It a'' + Ip Omega b' = M_a, It b'' - Ip Omega a' = M_b
(the rigid plant's tilt equations, model.plant). Element matrices: the Timoshenko
beam with shear parameter Phi = 12 E I / (kappa G A L^2) (Przemieniecki 1968;
Friswell, Penny, Garvey & Lees, Dynamics of Rotating Machines, 2010, section 5.4):
translational and rotary mass, stiffness, and the gyroscopic matrix = (Ip/I) x the
rotary mass (2 x for a circular section). kappa: Cowper (1966) for a hollow circle.
Written here rather than taken from ROSS: ROSS is the reference for these matrices,
but it pulls in a large dependency tree (plotly, pandas, numba) for four 4x4 matrices;
the tests check them against the closed forms instead.

``modal_reduction`` keeps the rigid-body modes and the first N bending modes of the
free-free rotor per plane, mass-normalised, with modal damping on the bending modes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from collections.abc import Sequence

import numpy as np

from amb_ros.errors import ParameterError, positive, require


@dataclass(frozen=True)
class Material:
    E: float = 2.1e11          # Young's modulus [Pa]
    nu: float = 0.3            # Poisson's ratio
    rho: float = 7850.0        # density [kg/m^3]

    def __post_init__(self):
        positive('shaft.E', self.E)
        require('shaft.nu', self.nu, 0.0 <= self.nu < 0.5, '[0, 0.5)')
        positive('shaft.density', self.rho)

    @property
    def G(self) -> float:
        return self.E / (2.0 * (1.0 + self.nu))


@dataclass(frozen=True)
class Element:
    """A uniform shaft element: length, outer and inner diameter [m]."""
    length: float
    od: float
    id: float = 0.0

    def __post_init__(self):
        positive('shaft.lengths', self.length)
        positive('shaft.outer_diameters', self.od)
        require('shaft.inner_diameters', self.id, 0.0 <= self.id < self.od,
                '[0, the outer diameter %g m)' % self.od)

    @property
    def area(self) -> float:
        return math.pi * (self.od ** 2 - self.id ** 2) / 4.0

    @property
    def inertia(self) -> float:
        """Second moment of area I [m^4]."""
        return math.pi * (self.od ** 4 - self.id ** 4) / 64.0

    def shear_factor(self, nu: float) -> float:
        """Cowper's kappa of a hollow circular section."""
        m = self.id / self.od
        a = (1.0 + m * m) ** 2
        return 6.0 * (1.0 + nu) * a / ((7.0 + 6.0 * nu) * a + (20.0 + 12.0 * nu) * m * m)

    def matrices(self, mat: Material, shear: bool = True,
                 rotary: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, K, Gp) of one plane, 4x4 on (u_i, a_i, u_j, a_j); ``shear`` False: no
        shear deformation (Rayleigh); ``rotary`` False too: no rotary inertia and no
        gyroscopic term of the section either (Euler-Bernoulli)."""
        L, A, I = self.length, self.area, self.inertia
        phi = 12.0 * mat.E * I / (self.shear_factor(mat.nu) * mat.G * A * L * L) if shear \
            else 0.0
        k = mat.E * I / ((1.0 + phi) * L ** 3)
        K = k * np.array([[12.0, 6 * L, -12.0, 6 * L],
                          [6 * L, (4 + phi) * L * L, -6 * L, (2 - phi) * L * L],
                          [-12.0, -6 * L, 12.0, -6 * L],
                          [6 * L, (2 - phi) * L * L, -6 * L, (4 + phi) * L * L]])
        p = phi
        m1 = 13 / 35 + 7 * p / 10 + p * p / 3
        m2 = 11 / 210 + 11 * p / 120 + p * p / 24
        m3 = 9 / 70 + 3 * p / 10 + p * p / 6
        m4 = 13 / 420 + 3 * p / 40 + p * p / 24
        m5 = 1 / 105 + p / 60 + p * p / 120
        m6 = 1 / 140 + p / 60 + p * p / 120
        Mt = mat.rho * A * L / (1 + p) ** 2 * np.array([
            [m1, m2 * L, m3, -m4 * L], [m2 * L, m5 * L * L, m4 * L, -m6 * L * L],
            [m3, m4 * L, m1, -m2 * L], [-m4 * L, -m6 * L * L, -m2 * L, m5 * L * L]])
        r1, r2 = 6 / 5, 1 / 10 - p / 2
        r3, r4 = 2 / 15 + p / 6 + p * p / 3, 1 / 30 + p / 6 - p * p / 6
        Mr = mat.rho * I / ((1 + p) ** 2 * L) * np.array([
            [r1, r2 * L, -r1, r2 * L], [r2 * L, r3 * L * L, -r2 * L, -r4 * L * L],
            [-r1, -r2 * L, r1, -r2 * L], [r2 * L, -r4 * L * L, -r2 * L, r3 * L * L]])
        if not rotary:
            return Mt, K, np.zeros_like(Mt)
        return Mt + Mr, K, 2.0 * Mr


@dataclass(frozen=True)
class Disk:
    node: int
    mass: float                # [kg]
    Ip: float                  # polar inertia [kg m^2]
    It: float                  # transverse inertia about its centre [kg m^2]

    def __post_init__(self):
        require('disks.masses', self.mass, self.mass >= 0, '>= 0')
        require('disks.Ip', self.Ip, self.Ip >= 0, '>= 0')
        require('disks.It', self.It, self.It >= 0, '>= 0')


@dataclass
class ShaftRotor:
    """Elements from z = 0 along the shaft, disks at nodes, a material."""
    elements: list
    material: Material = field(default_factory=Material)
    disks: list = field(default_factory=list)
    shear: bool = True
    rotary: bool = True           # False with shear False: Euler-Bernoulli

    def __post_init__(self):
        require('shaft.lengths', len(self.elements), 1 <= len(self.elements) <= 400,
                '1 to 400 elements')
        for d in self.disks:
            require('disks.nodes', d.node, 0 <= d.node <= len(self.elements),
                    'a node of the shaft: 0 to %d' % len(self.elements))

    @property
    def n_nodes(self) -> int:
        return len(self.elements) + 1

    @property
    def nodes_z(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum([e.length for e in self.elements])])

    def plane_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, K, Gp) of one plane, (2 n_nodes)^2, disks included."""
        n = 2 * self.n_nodes
        M, K, G = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
        for j, e in enumerate(self.elements):
            m, k, g = e.matrices(self.material, self.shear, self.rotary)
            s = slice(2 * j, 2 * j + 4)
            M[s, s] += m
            K[s, s] += k
            G[s, s] += g
        for d in self.disks:
            M[2 * d.node, 2 * d.node] += d.mass
            M[2 * d.node + 1, 2 * d.node + 1] += d.It
            G[2 * d.node + 1, 2 * d.node + 1] += d.Ip
        return M, K, G

    def translation(self) -> np.ndarray:
        """One plane's DOF vector of a unit rigid translation (u = 1, a = 0)."""
        one = np.zeros(2 * self.n_nodes)
        one[0::2] = 1.0
        return one

    def rigid_properties(self) -> tuple[float, float, float, float]:
        """(mass, z of the centre of mass, Jt about it, Jp) of the whole rotor."""
        M, _, G = self.plane_matrices()
        T = np.zeros((2 * self.n_nodes, 2))    # rigid translation and rotation about z=0
        T[:, 0] = self.translation()
        T[0::2, 1] = self.nodes_z
        T[1::2, 1] = 1.0
        Mr = T.T @ M @ T
        m = Mr[0, 0]
        zc = Mr[0, 1] / m
        Jt = Mr[1, 1] - m * zc * zc
        Jp = (T.T @ G @ T)[1, 1]
        return m, zc, Jt, Jp


def whirl_frequencies(M: np.ndarray, K: np.ndarray, Gp: np.ndarray, speed: float,
                      C: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(forward, backward) whirl frequencies [rad/s], lowest first, of an isotropic rotor
    from one plane's matrices: with p = u + i v the two planes are one complex equation
    M p'' + (C - i speed Gp) p' + K p = 0, whose solutions p = P e^(i w t) turn with the
    spin for w > 0 (forward) and against it for w < 0 (backward). Damped: w is the
    imaginary part of the root."""
    n = M.shape[0]
    Cm = (C if C is not None else np.zeros_like(M)) - 1j * speed * Gp
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K),
                                                  -np.linalg.solve(M, Cm)]])
    from scipy.linalg import eig
    w = eig(A, right=False).imag
    return np.sort(w[w > 1e-9]), np.sort(-w[w < -1e-9])


@dataclass
class ModalModel:
    """The reduced rotor: q = Phi eta per plane; M_r = I, K_r = diag(w^2), modal
    damping on the bending modes, the gyroscopic coupling projected."""
    Phi: np.ndarray            # (2 n_nodes, n_modes) of one plane, mass-normalised
    omega: np.ndarray          # natural frequencies of the free-free rotor [rad/s]
    G: np.ndarray              # projected Gp (n_modes x n_modes)
    damping: float
    n_rigid: int

    def at_nodes(self, nodes: Sequence[int]) -> np.ndarray:
        """Rows of Phi giving the displacement u at these nodes (one plane)."""
        return self.Phi[[2 * n for n in nodes], :]


def modal_reduction(rotor: ShaftRotor, n_bending: int, damping: float = 0.01) -> ModalModel:
    """The free-free rotor's 2 rigid-body modes per plane (translation, rotation) and
    its first ``n_bending`` bending modes, mass-normalised."""
    M, K, Gp = rotor.plane_matrices()
    n_dof = M.shape[0]
    if not 0 <= n_bending <= n_dof - 2:
        raise ParameterError('bending_modes', n_bending,
                             '0 to %d for this shaft (2 per node less the 2 rigid-body '
                             'modes)' % (n_dof - 2))
    from scipy.linalg import eigh
    w2, V = eigh(K, M)
    keep = 2 + n_bending
    w2 = np.where(np.abs(w2) < 1e-9 * max(np.max(np.abs(w2)), 1.0), 0.0, w2)
    Phi = V[:, :keep]
    omega = np.sqrt(np.maximum(w2[:keep], 0.0))
    omega[:2] = 0.0
    return ModalModel(Phi, omega, Phi.T @ Gp @ Phi, damping, 2)


def free_free_frequencies(rotor: ShaftRotor, n: int = 6) -> np.ndarray:
    """The first n bending natural frequencies of the free rotor [Hz]."""
    M, K, _ = rotor.plane_matrices()
    from scipy.linalg import eigh
    w2 = eigh(K, M, eigvals_only=True)
    return np.sqrt(np.maximum(w2[2:2 + n], 0.0)) / (2 * math.pi)


def pinned_frequencies(rotor: ShaftRotor, nodes: Sequence[int], n: int = 6) -> np.ndarray:
    """The first n natural frequencies [Hz] with u = 0 at these nodes (one plane)."""
    M, K, _ = rotor.plane_matrices()
    keep = [j for j in range(M.shape[0]) if not (j % 2 == 0 and j // 2 in nodes)]
    from scipy.linalg import eigh
    w2 = eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)
    return np.sqrt(np.maximum(w2[:n], 0.0)) / (2 * math.pi)
