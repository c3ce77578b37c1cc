"""The simulated AMB rotor: 5-DOF rigid rotor, five magnet pairs, touchdown bearing.

State (21): positions (z, xa, ya, xb, yb) [m], their velocities [m/s], the flux
linkages of the ten coils (z+, z-, xa+, xa-, ..., yb-) [Wb] and the spin angle
theta [rad]. Inputs: the ten coil voltages [V], held over a control period (zero-
order hold) and clipped to the amplifier limits; with a bipolar voltage range
(v_min < 0) the amplifier is two-quadrant: a coil current decays to zero, never
below (the flux linkage is clamped at 0). Gravity is given in the machine
frame (X, Y horizontal/vertical across the shaft, Z along it) and projected on the
bearing axes, which are rotated by ``axes_angle`` from X (45 degrees puts each
magnet pair at 45 degrees to the vertical, as in Starikov & Kostyukov).

The derivative (``model.rigid.rigid_derivative``, the one the compiled kernels call
too) is plain arithmetic, so one code path serves two uses: Python floats (one
trajectory, about 4x faster than numpy on 21 states) and numpy arrays of shape (n,)
per state (n trajectories at once, for maps and sweeps: ``step_batch``).

``LinearVoronkovPlant`` is Voronkov's (2.2) and its axial analogue, exactly
discretised, with the same interface, for the 1991 experiment.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from amb_ros.errors import require
from amb_ros.model.linear import (RadialPlaneParams, axial_dimensionless,
                                  radial_plane_dimensionless)
from amb_ros.model.magnet import MagnetPair
from amb_ros.model.integrate import rk4_combine, rk4_point
from amb_ros.model.rigid import (Q_INV_JT, Q_INV_SPAN, Q_JP, Q_M, Q_ME, Q_MG_X, Q_MG_Y,
                                 Q_MG_Z, Q_PHASE, Q_SA, Q_SB, coil_currents, rigid_derivative,
                                 rigid_project)
from amb_ros.model.rotor import RotorParams, SpinProfile
from amb_ros.model.touchdown import (ContactModel, ContactState, TouchdownBearing,
                                     project_axial_array, project_radial_array)

G_STD = 9.80665
N_STATES = 21
POS, VEL = slice(0, 5), slice(5, 10)


_NO_SPIN = ((0.0, 0.0),) * 3        # (om, dom) at the three RK4 times, at rest
_NO_CONTACT = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PlantParams:
    rotor: RotorParams
    axial: MagnetPair
    radial: MagnetPair
    touchdown: TouchdownBearing
    gravity: tuple = (0.0, -G_STD, 0.0)   # machine frame (X, Y, Z) [m/s^2]
    axes_angle: float = math.pi / 4      # bearing x axis from machine X [rad]
    spin: SpinProfile = field(default_factory=SpinProfile)
    axial_force: float = 0.0             # constant external thrust along +z [N]
    contact: ContactModel = None         # None: the radial backup bearing is a projection
    flexible: object = None              # model.flexible.FlexibleRotor, None: rigid

    def __post_init__(self):
        require('gravity', self.gravity, len(self.gravity) == 3 and all(
            isinstance(g, (int, float)) and abs(g) < 1e3 for g in self.gravity),
            'three numbers (X, Y, Z), each |g| < 1000 m/s^2')
        self.touchdown.check_inside(self.radial.gap, self.axial.gap)

    @property
    def gravity_bearing_axes(self) -> tuple[float, float, float]:
        """(g_x, g_y, g_z) on the bearing axes [m/s^2]."""
        gX, gY, gZ = self.gravity
        c, s = math.cos(self.axes_angle), math.sin(self.axes_angle)
        return (gX * c + gY * s, -gX * s + gY * c, gZ)

    def radial_plane(self) -> RadialPlaneParams:
        """Voronkov's RadialPlaneParams of this machine (needs bearings at +-l/2)."""
        r = self.rotor
        require('rotor.s_a', r.s_a, r.symmetric, '= -s_b (bearings at +-l/2 for the model '
                '(2.1))')
        L, R = self.radial.differential_circuit
        return RadialPlaneParams(m=r.m, J=r.Jt, l=r.span, a=self.radial.ks, b=self.radial.ki,
                                 L=L, R=R, u_m=self.radial.max_voltage_difference)


# the rigid plant's states of each loop (z, vz, psi_z+, psi_z-; the radial rest)
AXIAL_STATES = (0, 5, 10, 11)
RADIAL_STATES = (1, 2, 3, 4, 6, 7, 8, 9, 12, 13, 14, 15, 16, 17, 18, 19)


class NonlinearPlant:
    """The 5-DOF rotor with the 1/gap^2 magnets (Starikov & Kostyukov (1)) and backup bearing."""

    n_states = N_STATES
    theta_index = 20
    probe_planes = False               # capability: probes apart from the bearings' planes

    def __init__(self, p: PlantParams) -> None:
        self.p = p
        r = p.rotor
        self.m, self.Jp = r.m, r.Jp
        self.sa, self.sb = r.s_a, r.s_b
        self.g = p.gravity_bearing_axes
        self.me = r.m * r.unbalance
        self.phase = r.unbalance_phase
        self.ax, self.rad = p.axial, p.radial
        # external load on each axis (z, xa, ya, xb, yb) [N], e.g. a weight step
        self._load = [0.0] * 5
        self.loaded = False
        ax, rd = p.axial, p.radial
        self._consts = (ax.k, ax.gap, ax.L_leak, 2.0 * ax.k, ax.R,
                        rd.k, rd.gap, rd.L_leak, 2.0 * rd.k, rd.R)
        self.mg = (r.m * self.g[0], r.m * self.g[1], r.m * self.g[2] + p.axial_force)
        self.inv_span, self.inv_Jt = 1.0 / r.span, 1.0 / r.Jt
        self.v_lo = [p.axial.v_min] * 2 + [p.radial.v_min] * 8
        self.v_hi = [p.axial.v_max] * 2 + [p.radial.v_max] * 8
        # a two-quadrant amplifier cannot drive a coil current below zero
        self.clamp = p.axial.v_min < 0 or p.radial.v_min < 0
        td = p.touchdown
        self.c_r, self.c_a, self.e = td.radial_clearance, td.axial_clearance, td.restitution
        # the contact model (touchdown.model: contact): forces in the derivative; a hard
        # stop half-way to the magnets catches what its stiffness did not
        self.contact = ContactState(p.contact) if p.contact is not None else None
        self.c_hard = 0.5 * (self.c_r + p.radial.gap)
        self.hard_stops = 0
        self.open_coils = ()               # coils whose circuit is open (a fault): i = 0
        self.kernels = None                # model.kernels once compiled (use_kernels)
        self._kargs = None

    # ------------------------------------------------------------ compiled steps
    def use_kernels(self) -> bool:
        """Step with the compiled RK4 (model.kernels) where it applies (no contact
        model); False when numba is not installed (the plant then steps in Python)."""
        from amb_ros.model import kernels
        if not kernels.available():
            return False
        self.kernels = kernels
        if self.contact is None:
            # load them now (from numba's disk cache: about 0.5 s, once per process), not
            # in the middle of the first steps of a run
            hard_stops = self.hard_stops
            self.step(self.state(), 0.0, [0.0] * 10, 1e-4)
            self.hard_stops = hard_stops
        return True

    def _rows(self):
        """The derivative's constants (c, q, load, loaded) as lists (the Python steps'),
        made again when the load or the unbalance changes."""
        if self._kargs is None:
            r = self
            q = [0.0] * 11
            q[Q_M], q[Q_SA], q[Q_SB], q[Q_INV_SPAN] = r.m, r.sa, r.sb, r.inv_span
            q[Q_MG_X], q[Q_MG_Y], q[Q_MG_Z] = r.mg
            q[Q_ME], q[Q_PHASE], q[Q_JP], q[Q_INV_JT] = r.me, r.phase, r.Jp, r.inv_Jt
            rows = ([float(x) for x in self._consts], q, list(self._load), self.loaded)
            self._kargs = (rows, (np.array(rows[0]), np.array(q), np.array(rows[2]),
                                  self.loaded))
        return self._kargs[0]

    def _kernel_args(self):
        """The same constants as numpy arrays (the compiled kernels')."""
        self._rows()
        return self._kargs[1]

    def _spin_stages(self, t0, h):
        """The spin (om, dom) at an RK4 sub-step's three times: t0, t0 + h/2, t0 + h."""
        if self.p.spin.speed > 0.0:
            at = self.p.spin.at
            return at(t0), at(t0 + 0.5 * h), at(t0 + h)
        return _NO_SPIN

    def _spins(self, t0, h):
        """``_spin_stages`` as one array of six (the compiled kernels' argument)."""
        (o0, d0), (o1, d1), (o2, d2) = self._spin_stages(t0, h)
        return np.array([o0, d0, o1, d1, o2, d2])

    def _step_compiled(self, s, t, v, dt, substeps):
        v = np.array(self.clip(v))
        h = dt / substeps
        c, q, load, loaded = self._kernel_args()
        rk4 = self.kernels.rigid_rk4
        ca = cA = cB = False
        for j in range(substeps):
            x = rk4(np.array(s, dtype=float), v, h, self._spins(t + j * h, h), c, q, load,
                    loaded)
            s, c0, c1, c2 = self._project(x.tolist())
            ca, cA, cB = ca or c0, cA or c1, cB or c2
        return s, (ca, cA, cB)

    def add_unbalance(self, eccentricity: float, phase: float) -> None:
        """A sudden unbalance (blade loss): m e_new e^(i phase_new) = m e e^(i phase) +
        m eccentricity e^(i phase), from now on."""
        m = self.m
        zx = self.me * math.cos(self.phase) + m * eccentricity * math.cos(phase)
        zy = self.me * math.sin(self.phase) + m * eccentricity * math.sin(phase)
        self.me, self.phase = math.hypot(zx, zy), math.atan2(zy, zx)
        self._kargs = None

    @property
    def load(self) -> list[float]:
        return self._load

    @load.setter
    def load(self, forces: Sequence[float]) -> None:
        """External forces on (z, xa, ya, xb, yb) [N] from now on (e.g. a weight step)."""
        new = [float(f) for f in forces]
        if new != self._load:
            self._load = new
            self.loaded = any(new)
            self._kargs = None

    # ------------------------------------------------------------ states
    def state(self, positions: Sequence[float] = (0.0,) * 5,
              velocities: Sequence[float] = (0.0,) * 5, currents: Sequence[float] | None = None,
              theta: float = 0.0) -> list[float]:
        """A state from positions, velocities and coil currents (default: bias currents)."""
        if currents is None:
            currents = [self.ax.bias_current] * 2 + [self.rad.bias_current] * 8
        psi = []
        for j, x in enumerate(positions):
            mp = self.ax if j == 0 else self.rad
            psi.extend(mp.flux(x, currents[2 * j], currents[2 * j + 1]))
        return [float(v) for v in (*positions, *velocities, *psi, theta)]

    def resting_state(self) -> list[float]:
        """At rest on the backup bearing along gravity, coils off (the lift-off start)."""
        gx, gy, gz = self.g
        gr = math.hypot(gx, gy)
        ux, uy = (gx / gr, gy / gr) if gr > 0 else (0.0, 0.0)
        z = math.copysign(self.c_a, gz) if gz != 0 else 0.0
        pos = (z, self.c_r * ux, self.c_r * uy, self.c_r * ux, self.c_r * uy)
        return self.state(pos, currents=[0.0] * 10)

    def positions(self, s: Sequence[float]) -> list[float]:
        return list(s[POS])

    def velocities(self, s: Sequence[float]) -> list[float]:
        return list(s[VEL])

    # ---------------------------------------------------------- the loop's view
    # (the same four methods as model.flexible.FlexiblePlant: analysis.sensitivity.loops)
    def probe_map(self, sensor_interp: tuple[float, float] | None = None) -> np.ndarray:
        """P (5 x 5): the probes' readings (z, xa, ya, xb, yb) from the bearing
        coordinates, the radial probes at fractions ``sensor_interp`` = (fa, fb) of the
        way from bearing A to B (model.sensors); the identity without."""
        P = np.eye(5)
        if sensor_interp is not None:
            fa, fb = sensor_interp
            for row, f in ((1, fa), (3, fb)):
                P[row, 1], P[row, 3] = 1 - f, f
                P[row + 1, 2], P[row + 1, 4] = 1 - f, f
        return P

    def probe_setpoints(self, setpoints: Sequence[float],
                        sensor_interp: tuple[float, float] | None = None) -> np.ndarray:
        """The bearing positions at which the probes read ``setpoints``."""
        return np.linalg.solve(self.probe_map(sensor_interp), np.asarray(setpoints, float))

    def probe_rows(self,
                   sensor_interp: tuple[float, float] | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """(Cp, Cv): the probe positions and velocities as linear maps of the state
        without theta."""
        P, eye = self.probe_map(sensor_interp), np.eye(self.n_states - 1)
        return P @ eye[:5], P @ eye[5:10]

    @staticmethod
    def loop_states(axial: bool) -> list[int]:
        """The states of the axial or the radial loop (the rest do not couple)."""
        return list(AXIAL_STATES if axial else RADIAL_STATES)

    def operating_point(self, positions: Sequence[float],
                        bias_voltages: Sequence[float]) -> tuple[list[float], list[float]]:
        """(state, voltages): levitated at ``positions`` (bearing axes), each pair at its
        bias voltage +/- the difference that carries the load (steady currents v/R)."""
        from scipy.optimize import root
        R = [self.ax.R] * 2 + [self.rad.R] * 8
        positions = [float(x) for x in positions]

        def state(dv):
            v = []
            for j in range(5):
                v += [bias_voltages[j] + dv[j], bias_voltages[j] - dv[j]]
            cur = [max(x / r, 0.0) for x, r in zip(v, R)]
            return self.state(positions, (0.0,) * 5, cur), v

        def acc(dv):
            s, v = state(dv)
            return self.derivative(s, v, 0.0, 0.0)[5:10]
        scale = np.array([abs(self.mg[2]) + 1.0] + [abs(self.m * 9.81) + 1.0] * 4)
        sol = root(lambda x: np.asarray(acc(x)) / scale, np.zeros(5), method='hybr',
                   options={'xtol': 1e-12})
        s, v = state(sol.x)
        res = np.max(np.abs(np.asarray(acc(sol.x))))
        if not res < 1e-6:
            raise ValueError('no levitated equilibrium at the setpoints %s: acceleration '
                             'residual %.3g m/s^2 (can the bias currents carry the load?)' % (
                                 [float('%.4g' % x) for x in positions], res))
        return s, v

    def fd_scale(self, s0: Sequence[float]) -> np.ndarray:
        """Finite-difference steps per state (without theta) for the step map
        (analysis.sensitivity.plant_map): positions, velocities, flux linkages."""
        return np.array([1e-9] * 5 + [1e-7] * 5 + [max(abs(x), 1e-6) * 1e-6 for x in s0[10:20]])

    def currents(self, s: Sequence[float]) -> list[float]:
        """Coil currents (z+, z-, xa+, ..., yb-) [A] (``rigid.coil_currents``)."""
        out = [0.0] * 10
        coil_currents(s, s, 10, self._rows()[0], out, 0)
        return out

    def clip(self, v: Sequence[float]) -> list[float]:
        """The amplifier: each coil voltage within its limits [V]."""
        return [lo if x < lo else hi if x > hi else float(x)
                for x, lo, hi in zip(v, self.v_lo, self.v_hi)]

    # ------------------------------------------------------------ dynamics
    def derivative(self, s: Sequence[float], v: Sequence[float], om: float, dom: float,
                   cos: Callable = math.cos, sin: Callable = math.sin) -> list[float]:
        """ds/dt for voltages v (10), spin speed om and acceleration dom
        (``rigid_derivative``, with the backup bearing's contact forces of the contact
        model at this motion; ``cos``, ``sin``: numpy's for ``step_batch``)."""
        c, q, load, loaded = self._rows()
        cs = sn = 0.0
        if self.me:
            th = s[20] + self.phase
            cs, sn = cos(th), sin(th)
        con, contacted = _NO_CONTACT, False
        if self.contact is not None:
            con = self.contact.forces(s[1], s[2], s[6], s[7], s[3], s[4], s[8], s[9], om)
            contacted = True
        d = [0.0] * N_STATES
        rigid_derivative(s, v, om, dom, cs, sn, c, q, load, loaded, con, contacted, d)
        return d

    def external(self, fz: float, fxa: float, fya: float, fxb: float, fyb: float, xa: float,
                 ya: float, vxa: float, vya: float, xb: float, yb: float, vxb: float, vyb: float,
                 om: float) -> tuple[float, float, float, float, float]:
        """The bearing-plane forces plus the external load and the backup bearing's
        contact forces (at the bearing-plane motion; spin om)."""
        if self.loaded:
            ld = self.load
            fz, fxa, fya, fxb, fyb = (fz + ld[0], fxa + ld[1], fya + ld[2], fxb + ld[3],
                                      fyb + ld[4])
        if self.contact is not None:
            ca, cya, cb, cyb = self.contact.forces(xa, ya, vxa, vya, xb, yb, vxb, vyb, om)
            fxa, fya, fxb, fyb = fxa + ca, fya + cya, fxb + cb, fyb + cyb
        return fz, fxa, fya, fxb, fyb

    def _rk4(self, s, v, t0, h, cos, sin):
        """One RK4 sub-step of length h from t0 (``model.integrate``; lists of floats or
        of arrays)."""
        f = self.derivative
        (om0, dom0), (om1, dom1), (om2, dom2) = self._spin_stages(t0, h)
        x = list(s)
        k1 = f(s, v, om0, dom0, cos, sin)
        rk4_point(s, k1, 0.5 * h, x)
        k2 = f(x, v, om1, dom1, cos, sin)
        rk4_point(s, k2, 0.5 * h, x)
        k3 = f(x, v, om1, dom1, cos, sin)
        rk4_point(s, k3, h, x)
        k4 = f(x, v, om2, dom2, cos, sin)
        rk4_combine(s, k1, k2, k3, k4, h, x)
        return x

    def _rk4_mounted(self, s, v, t0, h):
        """``_rk4`` with the backup bearings' housings on their mounts integrated along
        (model.touchdown.ContactState.rk4)."""
        stages = [(v, om, dom, math.cos, math.sin) for om, dom in self._spin_stages(t0, h)]
        return self.contact.rk4(self.derivative, list(s), h, stages)

    def step(self, s: Sequence[float], t: float, v: Sequence[float], dt: float,
             substeps: int = 1) -> tuple[list[float], tuple[bool, bool, bool]]:
        """Advance one control period with voltages v held (ZOH); RK4 sub-steps.

        Returns (state, contact) with contact = (axial, bearing A, bearing B) true if
        the rotor touched the backup bearing during the period.
        """
        if self.kernels is not None and self.contact is None:
            return self._step_compiled(s, t, v, dt, substeps)
        v = self.clip(v)
        h = dt / substeps
        s = [float(x) for x in s]
        ca = cA = cB = False
        mounted = self.contact is not None and self.contact.mounted
        for j in range(substeps):
            x = self._rk4_mounted(s, v, t + j * h, h) if mounted else \
                self._rk4(s, v, t + j * h, h, math.cos, math.sin)
            s, c0, c1, c2 = self._project(x)
            if self.contact is not None:
                om = self.p.spin.at(t + (j + 1) * h)[0] if self.p.spin.speed > 0 else 0.0
                self.contact.after_substep(self._bearing_view(s), om, h)
            ca, cA, cB = ca or c0, cA or c1, cB or c2
        return s, (ca, cA, cB)

    def _bearing_view(self, s):
        """The 21-entry rigid-rotor view of a state (what the contact model reads)."""
        return s

    def _project(self, s):
        """The backup bearing on the state after a sub-step, the open coils' fluxes
        zeroed: (s, axial, A, B contact). Without the contact model the projection
        with the configured restitution; with it, the hard stops (restitution 0) and
        the contact model's own touching."""
        if self.contact is None:
            c0, c1, c2 = rigid_project(s, self.c_a, self.e, self.c_r, self.e, self.clamp)
        else:
            c0, c1, c2 = rigid_project(s, self.c_a, self.e, self.c_hard, 0.0, self.clamp)
        for j in self.open_coils:
            s[10 + j] = 0.0                # an open circuit carries no current
        return self._touching(s, c0, c1, c2)

    def _touching(self, s, c0, c1, c2):
        """(s, axial, A, B contact): the hard stops counted and the contact model's own
        touching at the bearing planes (as they are without the contact model)."""
        if self.contact is None:
            return s, c0, c1, c2
        self.hard_stops += c1 + c2
        p, touching = self.positions(s), self.contact.touching
        return s, c0, touching(0, p[1], p[2]) or c1, touching(1, p[3], p[4]) or c2

    def step_batch(self, S: np.ndarray, t: float, V: np.ndarray, dt: float,
                   substeps: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """``step`` for many trajectories: S (n, 21), V (n, 10) or (10,). Returns (S, contact (n,
        3)).
        The backup bearing is the projection here (maps and sweeps), whatever the
        contact model of the plant node."""
        if self.contact is not None:
            saved, self.contact = self.contact, None
            try:
                return self.step_batch(S, t, V, dt, substeps)
            finally:
                self.contact = saved
        S = np.asarray(S, dtype=float)
        V = np.clip(np.broadcast_to(np.asarray(V, dtype=float), (S.shape[0], 10)),
                    self.v_lo, self.v_hi)
        s = [S[:, j].copy() for j in range(N_STATES)]
        v = [V[:, j] for j in range(10)]
        h = dt / substeps
        contact = np.zeros((S.shape[0], 3), dtype=bool)
        for j in range(substeps):
            s = self._rk4(s, v, t + j * h, h, np.cos, np.sin)
            # entries that do not depend on the state (theta' = Omega) come back scalar
            s = [np.broadcast_to(a, S[:, 0].shape).astype(float) for a in s]
            if self.clamp:
                s[10:20] = [np.maximum(a, 0.0) for a in s[10:20]]
            s[0], s[5], c0 = project_axial_array(s[0], s[5], self.c_a, self.e)
            s[1], s[2], s[6], s[7], c1 = project_radial_array(s[1], s[2], s[6], s[7],
                                                              self.c_r, self.e)
            s[3], s[4], s[8], s[9], c2 = project_radial_array(s[3], s[4], s[8], s[9],
                                                              self.c_r, self.e)
            contact |= np.stack([c0, c1, c2], axis=1)
        return np.stack(s, axis=1), contact


class LinearVoronkovPlant:
    """Voronkov's dimensionless (2.2) in both radial planes and the axial analogue.

    State (15): plane x (xa, xa', I_xa, xb, xb', I_xb), plane y (same for ya, yb),
    axial (z, z', I_z); I is the current difference (i- - i+)/2 and u = v- - v+ the
    voltage difference of a pair, both in Voronkov's units. Coil currents are
    reported as i+/- = bias -/+ I. Exact zero-order-hold discretisation.
    """
    theta_index = None                 # no shaft angle, no probe planes, no backup bearing
    probe_planes = False
    contact = None
    hard_stops = 0

    n_states = 15

    def __init__(self, kappa: float, h: float, T: float, axial_h: float | None = None,
                 axial_T: float | None = None, bias: float = 0.0) -> None:
        self.A_r, self.B_r = radial_plane_dimensionless(kappa, h, T)
        self.A_z, self.B_z = axial_dimensionless(h if axial_h is None else axial_h,
                                                 T if axial_T is None else axial_T)
        A = np.zeros((15, 15))
        B = np.zeros((15, 5))
        A[:6, :6] = A[6:12, 6:12] = self.A_r
        A[12:, 12:] = self.A_z
        B[:6, 0:2] = B[6:12, 2:4] = self.B_r
        B[12:, 4:5] = self.B_z
        self.A, self.B = A, B
        self.bias = bias
        self._disc = {}
        # u = v- - v+ is not limited by the model (Voronkov's law saturates it)
        self.v_lo, self.v_hi = [-math.inf] * 10, [math.inf] * 10

    # index of (position, velocity, I) per axis z, xa, ya, xb, yb
    _IDX = ((12, 13, 14), (0, 1, 2), (6, 7, 8), (3, 4, 5), (9, 10, 11))
    # column of B per axis (plane x: xa, xb; plane y: ya, yb; axial)
    _U = (4, 0, 2, 1, 3)

    def state(self, positions: Sequence[float] = (0.0,) * 5,
              velocities: Sequence[float] = (0.0,) * 5,
              I: Sequence[float] = (0.0,) * 5) -> list[float]:
        s = [0.0] * 15
        for j, (ip, iv, ii) in enumerate(self._IDX):
            s[ip], s[iv], s[ii] = float(positions[j]), float(velocities[j]), float(I[j])
        return s

    def state_from_planes(self, x_plane: Sequence[float] = (0.0,) * 6,
                          y_plane: Sequence[float] = (0.0,) * 6,
                          axial: Sequence[float] = (0.0,) * 3) -> list[float]:
        return [float(v) for v in (*x_plane, *y_plane, *axial)]

    def positions(self, s: Sequence[float]) -> list[float]:
        return [s[i[0]] for i in self._IDX]

    def velocities(self, s: Sequence[float]) -> list[float]:
        return [s[i[1]] for i in self._IDX]

    def currents(self, s: Sequence[float]) -> list[float]:
        out = []
        for i in self._IDX:
            out += [self.bias - s[i[2]], self.bias + s[i[2]]]
        return out

    def clip(self, v: Sequence[float]) -> list[float]:
        return [float(x) for x in v]

    def discretised(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(Ad, Bd) of the exact ZOH discretisation, cached per dt."""
        if dt not in self._disc:
            M = np.zeros((20, 20))
            M[:15, :15], M[:15, 15:] = self.A * dt, self.B * dt
            from scipy.linalg import expm
            E = expm(M)
            self._disc[dt] = (E[:15, :15], E[:15, 15:])
        return self._disc[dt]

    def step(self, s: Sequence[float], t: float, v: Sequence[float], dt: float,
             substeps: int = 1) -> tuple[list[float], tuple[bool, bool, bool]]:
        Ad, Bd = self.discretised(dt)
        u = np.empty(5)
        for j, c in enumerate(self._U):
            u[c] = v[2 * j + 1] - v[2 * j]
        return (Ad @ np.asarray(s) + Bd @ u).tolist(), (False, False, False)
