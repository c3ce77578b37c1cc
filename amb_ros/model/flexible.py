"""The simulated AMB rotor with a flexible shaft: the reduced finite-element rotor
(model.shaft: rigid-body modes and the first bending modes per plane) with the same
nonlinear magnets, amplifiers and backup bearing as the rigid plant (model.plant).

State: [z, eta_x (n), eta_y (n), z', eta_x', eta_y', psi (10 fluxes), theta] with
the modal coordinates eta of each plane (mass-normalised: eta'' + C eta' + K eta = f).
Per plane,

    eta_x'' + C eta_x' + Omega G eta_y' + Omega' G eta_y + K eta_x = Pb^T F_x + f_g,x + f_u,x
    eta_y'' + C eta_y' - Omega G eta_x' - Omega' G eta_x + K eta_y = Pb^T F_y + f_g,y + f_u,y

with Pb the modal displacements at the magnet planes A, B (the magnets act there, the
backup bearing too), f_g = Phi^T M 1 g the gravity on every section and f_u the same
vector times e (Omega^2 cos, sin) of a uniform eccentricity e of every section (the
rigid rotor's eccentricity of the centre of mass, spread over the shaft). The axial
motion is the rigid one. ``FlexiblePlant`` has the interface of ``NonlinearPlant``:
positions and velocities at the bearing planes, and ``probe_positions`` at the probe
nodes (the sensors read those: non-collocation comes from the model).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable, Sequence

import numpy as np

from amb_ros.model.modal import modal_at, modal_derivative, modal_planes, modal_project
from amb_ros.model.plant import _NO_CONTACT, NonlinearPlant, PlantParams
from amb_ros.model.rigid import coil_currents


@dataclass(frozen=True)
class FlexibleRotor:
    """What the plant needs of a reduced finite-element rotor (stack.flexible_rotor)."""
    omega: tuple          # modal natural frequencies of the free rotor (rigid ones 0) [rad/s]
    damping: tuple        # modal damping ratios
    G: tuple              # projected gyroscopic matrix (rows)
    Pb: tuple             # modal displacements at the bearing nodes A, B (2 rows)
    Ps: tuple             # at the probe nodes A, B
    gvec: tuple           # Phi^T M 1: modal participation of a uniform translation
    n_rigid: int = 2

    @property
    def n(self) -> int:
        return len(self.omega)


class FlexiblePlant(NonlinearPlant):
    """``NonlinearPlant`` on the reduced flexible rotor (module docstring)."""
    probe_planes = True                # the probes read their own nodes of the shaft

    def __init__(self, p: PlantParams, fe: FlexibleRotor) -> None:
        super().__init__(p)
        self.fe = fe
        n = fe.n
        self.nm = n
        self.n_states = 2 + 4 * n + 11
        self.theta_index = self.n_states - 1
        w = np.asarray(fe.omega, float)
        self.K = np.diag(w * w)
        self.C = np.diag(2.0 * np.asarray(fe.damping) * w)
        self.Gm = np.asarray(fe.G, float)
        self.Pb = np.asarray(fe.Pb, float)
        self.Ps = np.asarray(fe.Ps, float)
        self.gv = np.asarray(fe.gvec, float)
        self.Pb_rigid_inv = np.linalg.inv(self.Pb[:, :fe.n_rigid])
        # slices of the state
        self.iz, self.ix, self.iy = 0, slice(1, 1 + n), slice(1 + n, 1 + 2 * n)
        o = 1 + 2 * n
        self.ivz, self.ivx, self.ivy = o, slice(o + 1, o + 1 + n), slice(o + 1 + n, o + 1 + 2 * n)
        self.ipsi = slice(2 + 4 * n, 12 + 4 * n)
        self.e_uniform = p.rotor.unbalance
        self._fargs = self._rows_py = None
        # the matrices as model.modal takes them: flat rows (arrays compiled, lists in Python)
        self.flat = {k: np.ascontiguousarray(a).ravel() for k, a in (
            ('Pb', self.Pb), ('Ps', self.Ps), ('Pinv', self.Pb_rigid_inv))}
        self._lists = {k: a.tolist() for k, a in self.flat.items()}

    # ------------------------------------------------------------ states
    def _at(self, rows, s, velocity):
        """(z, xa, ya, xb, yb) at the planes of ``rows`` ('Pb' or 'Ps'): displacements or
        velocities (``modal.modal_at``; compiled: model.kernels.flexible_at)."""
        if self.kernels is not None:
            return self.kernels.flexible_at(np.asarray(s, dtype=float), self.flat[rows],
                                            self.nm, velocity).tolist()
        out = [0.0] * 5
        modal_at(s, self._lists[rows], self.nm, velocity, out, 0)
        return out

    def positions(self, s: Sequence[float]) -> list[float]:
        return self._at('Pb', s, False)

    def velocities(self, s: Sequence[float]) -> list[float]:
        return self._at('Pb', s, True)

    def probe_positions(self, s: Sequence[float]) -> list[float]:
        return self._at('Ps', s, False)

    def probe_velocities(self, s: Sequence[float]) -> list[float]:
        return self._at('Ps', s, True)

    def _rigid(self, xa, xb):
        """Rigid modal coordinates with these bearing displacements (elastic ones 0)."""
        q = np.zeros(self.nm)
        q[:self.fe.n_rigid] = self.Pb_rigid_inv @ np.array([xa, xb])
        return q

    def state(self, positions: Sequence[float] = (0.0,) * 5,
              velocities: Sequence[float] = (0.0,) * 5, currents: Sequence[float] | None = None,
              theta: float = 0.0) -> list[float]:
        """A state from bearing-plane positions, velocities (the shaft straight) and
        coil currents (default: bias currents)."""
        if currents is None:
            currents = [self.ax.bias_current] * 2 + [self.rad.bias_current] * 8
        z, xa, ya, xb, yb = positions
        vz, vxa, vya, vxb, vyb = velocities
        psi = []
        for j, x in enumerate(positions):
            mp = self.ax if j == 0 else self.rad
            psi.extend(mp.flux(x, currents[2 * j], currents[2 * j + 1]))
        out = np.concatenate([[z], self._rigid(xa, xb), self._rigid(ya, yb), [vz],
                              self._rigid(vxa, vxb), self._rigid(vya, vyb), psi, [theta]])
        return [float(v) for v in out]

    def currents(self, s: Sequence[float]) -> list[float]:
        out = [0.0] * 10
        coil_currents(s, self.positions(s), self.ipsi.start, self._rows()[0], out, 0)
        return out

    def _bearing_view(self, s):
        """The 21-entry rigid-plant view (bearing positions, velocities, fluxes, theta)."""
        return self.positions(s) + self.velocities(s) + [float(x) for x in
                                                         s[self.ipsi]] + [float(s[-1])]

    # ------------------------------------------------------------ dynamics
    def derivative(self, s: Sequence[float], v: Sequence[float], om: float, dom: float,
                   cos: Callable = math.cos, sin: Callable = math.sin) -> list[float]:
        """ds/dt (``modal.modal_derivative``, with the backup bearing's contact forces of
        the contact model at the magnet planes' motion). ``cos``, ``sin``: the plants'
        common RK4 passes them (the rigid rotor's batch takes numpy's); one trajectory
        here, whose unbalance angle modal_derivative takes with math's."""
        c, q, load, loaded = self._rows()
        Pb, gv, G, Kd, Cd = self._modal_rows()
        pv = [0.0] * 10
        con, contacted = _NO_CONTACT, False
        if self.contact is not None:
            modal_planes(s, Pb, self.nm, pv)
            con = self.contact.forces(pv[1], pv[2], pv[6], pv[7], pv[3], pv[4], pv[8], pv[9],
                                      om)
            contacted = True
        d = [0.0] * self.n_states
        modal_derivative(s, v, om, dom, c, q, load, loaded, con, contacted, Pb, gv, G, Kd, Cd,
                         self.nm, pv, d)
        return d

    def _modal_rows(self):
        """``modal_args`` as lists (the Python steps')."""
        if self._rows_py is None:
            self._rows_py = tuple(a.tolist() for a in self.modal_args())
        return self._rows_py

    def modal_args(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(Pb, gvec, G, diag K, diag C): the modal matrices as model.modal takes them
        (Pb and G flat, row by row; made once)."""
        if self._fargs is None:
            self._fargs = (self.flat['Pb'], np.ascontiguousarray(self.gv),
                           np.ascontiguousarray(self.Gm).ravel(), np.diag(self.K).copy(),
                           np.diag(self.C).copy())
        return self._fargs

    def _step_compiled(self, s, t, v, dt, substeps):
        v = np.array(self.clip(v))
        h = dt / substeps
        s = np.array(s, dtype=float)
        c, q, load, loaded = self._kernel_args()
        Pb, gv, G, Kd, Cd = self.modal_args()
        rk4, project = self.kernels.flexible_rk4, self.kernels.flexible_project
        ca = cA = cB = False
        for j in range(substeps):
            s = rk4(s, v, h, self._spins(t + j * h, h), c, q, load, loaded, Pb, gv, G, Kd,
                    Cd, self.nm)
            c0, c1, c2 = project(s, self.nm, Pb, self.flat['Pinv'], self.c_a, self.c_r,
                                 self.e, self.clamp)
            for i in self.open_coils:      # an open circuit carries no current
                s[self.ipsi.start + i] = 0.0
            ca, cA, cB = ca or c0, cA or c1, cB or c2
        return [float(x) for x in s], (ca, cA, cB)

    def _project(self, s):
        """``NonlinearPlant._project`` at the magnet planes (``modal.modal_project``): a
        bearing plane outside is put back by moving the rigid-body modal coordinates."""
        Pb = self._modal_rows()[0]
        pinv = self._lists['Pinv']
        if self.contact is None:
            c, e = self.c_r, self.e
        else:
            c, e = self.c_hard, 0.0
        c0, c1, c2 = modal_project(s, self.nm, Pb, pinv, self.c_a, self.e, c, e, self.clamp,
                                   [0.0] * 10)
        for j in self.open_coils:          # an open circuit carries no current
            s[self.ipsi.start + j] = 0.0
        return self._touching(s, c0, c1, c2)

    def step_batch(self, S: np.ndarray, t: float, V: np.ndarray, dt: float,
                   substeps: int = 1) -> tuple[np.ndarray, np.ndarray]:
        S = np.asarray(S, float)
        V = np.broadcast_to(np.asarray(V, float), (S.shape[0], 10))
        out, contact = [], []
        for s, v in zip(S, V):
            s2, c = self.step(list(s), t, list(v), dt, substeps)
            out.append(s2)
            contact.append(c)
        return np.array(out), np.array(contact, dtype=bool)

    # ------------------------------------------------------------ linear analysis
    def accelerations(self, s: Sequence[float], v: Sequence[float]) -> np.ndarray:
        """Every second derivative of the positions (axial and modal) at rest, spin 0."""
        d = self.derivative(s, v, 0.0, 0.0)
        return np.concatenate([[d[self.ivz]], d[self.ivx], d[self.ivy]])

    def operating_point(self, setpoints: Sequence[float],
                        bias_voltages: Sequence[float]) -> tuple[list[float], list[float]]:
        """(state, voltages): levitated with the probes at ``setpoints`` (z, xa, ya, xb,
        yb), the shaft bent by its weight as it is, each pair at its bias voltage +/- the
        difference that carries the load (steady currents v/R)."""
        from scipy.optimize import root
        n = self.nm
        R = [self.ax.R] * 2 + [self.rad.R] * 8

        def build(x):
            z, qx, qy, dv = x[0], x[1:1 + n], x[1 + n:1 + 2 * n], x[1 + 2 * n:]
            v = []
            for j in range(5):
                v += [bias_voltages[j] + dv[j], bias_voltages[j] - dv[j]]
            cur = [max(a / r, 0.0) for a, r in zip(v, R)]
            s = np.zeros(self.n_states)
            s[0], s[self.ix], s[self.iy] = z, qx, qy
            pos = self.positions(s)
            psi = []
            for j, x_ in enumerate(pos):
                mp = self.ax if j == 0 else self.rad
                psi.extend(mp.flux(x_, cur[2 * j], cur[2 * j + 1]))
            s[self.ipsi] = psi
            return s, v

        def res(x):
            s, v = build(x)
            pr = self.probe_positions(s)
            scale_a = abs(self.mg[1]) / self.m + 1.0
            return np.concatenate([1e6 * (np.array(pr) - setpoints),
                                   self.accelerations(s, v) / scale_a])
        x0 = np.zeros(2 * n + 6)
        x0[1:1 + n] = self._rigid(setpoints[1], setpoints[3])
        x0[1 + n:1 + 2 * n] = self._rigid(setpoints[2], setpoints[4])
        sol = root(res, x0, method='hybr', options={'xtol': 1e-13})
        s, v = build(sol.x)
        acc = np.max(np.abs(self.accelerations(s, v)))
        if not acc < 1e-5:
            raise ValueError('no levitated equilibrium of the flexible rotor at the setpoints '
                             '%s: acceleration residual %.3g (can the bias currents carry the '
                             'load?)' % ([float('%.4g' % x) for x in setpoints], acc))
        return [float(x) for x in s], v

    def fd_scale(self, s0: Sequence[float]) -> np.ndarray:
        """Finite-difference steps per state (without theta) for the step map."""
        n = self.nm
        return np.array([1e-9] * (1 + 2 * n) + [1e-7] * (1 + 2 * n) +
                        [max(abs(x), 1e-6) * 1e-6 for x in s0[self.ipsi]])

    def loop_states(self, axial: bool) -> list[int]:
        n = self.nm
        if axial:
            return [0, self.ivz, self.ipsi.start, self.ipsi.start + 1]
        return (list(range(1, 1 + 2 * n)) + list(range(self.ivz + 1, self.ivz + 1 + 2 * n))
                + list(range(self.ipsi.start + 2, self.ipsi.stop)))

    @staticmethod
    def probe_setpoints(setpoints: Sequence[float],
                        sensor_interp: tuple[float, float] | None = None) -> np.ndarray:
        """The setpoints as they are: this plant's own probe planes read them (the
        rigid plant's ``sensor_interp`` does not apply)."""
        return np.asarray(setpoints, dtype=float)

    def probe_rows(self,
                   sensor_interp: tuple[float, float] | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """(Cp, Cv): the probe positions and velocities (z, xa, ya, xb, yb) as linear maps
        of the state without theta (at this plant's own probe planes)."""
        N = self.n_states - 1
        Cp, Cv = np.zeros((5, N)), np.zeros((5, N))
        Cp[0, 0] = Cv[0, self.ivz] = 1.0
        for r, (plane, b) in enumerate(((self.ix, 0), (self.iy, 0), (self.ix, 1), (self.iy, 1)),
                                       start=1):
            Cp[r, plane] = self.Ps[b]
            vpl = self.ivx if plane == self.ix else self.ivy
            Cv[r, vpl] = self.Ps[b]
        return Cp, Cv


def make_plant(p: PlantParams) -> NonlinearPlant:
    """The plant of PlantParams ``p``: flexible when ``p.flexible`` is given."""
    return FlexiblePlant(p, p.flexible) if p.flexible is not None else NonlinearPlant(p)
