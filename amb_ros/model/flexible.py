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
import math
from dataclasses import dataclass

import numpy as np

from amb_ros.model.magnet import pair_from_flux
from amb_ros.model.plant import NonlinearPlant
from amb_ros.model.touchdown import project_axial, project_radial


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
    def n(self):
        return len(self.omega)


class FlexiblePlant(NonlinearPlant):
    """``NonlinearPlant`` on the reduced flexible rotor (module docstring)."""
    probe_planes = True                # the probes read their own nodes of the shaft

    def __init__(self, p, fe):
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
        self._fargs = None

    # ------------------------------------------------------------ states
    def _split(self, s):
        s = np.asarray(s, float)
        return s[self.ix], s[self.iy], s[self.ivx], s[self.ivy]

    def _at(self, rows, s, velocity):
        """(z, xa, ya, xb, yb) at the planes of ``rows`` (Pb or Ps): displacements or
        velocities (compiled: model.kernels.flexible_at)."""
        if self.kernels is not None:
            return self.kernels.flexible_at(np.asarray(s, dtype=float), rows, self.nm,
                                            velocity).tolist()
        qx, qy, vx, vy = self._split(s)
        a, b = (rows @ vx, rows @ vy) if velocity else (rows @ qx, rows @ qy)
        z = s[self.ivz] if velocity else s[0]
        return [float(z), float(a[0]), float(b[0]), float(a[1]), float(b[1])]

    def positions(self, s):
        return self._at(self.Pb, s, False)

    def velocities(self, s):
        return self._at(self.Pb, s, True)

    def probe_positions(self, s):
        return self._at(self.Ps, s, False)

    def probe_velocities(self, s):
        return self._at(self.Ps, s, True)

    def _rigid(self, xa, xb):
        """Rigid modal coordinates with these bearing displacements (elastic ones 0)."""
        q = np.zeros(self.nm)
        q[:self.fe.n_rigid] = self.Pb_rigid_inv @ np.array([xa, xb])
        return q

    def state(self, positions=(0.0,) * 5, velocities=(0.0,) * 5, currents=None, theta=0.0):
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

    def currents(self, s):
        return super().currents(self._bearing_view(s))

    def _bearing_view(self, s):
        """The 21-entry rigid-plant view (bearing positions, velocities, fluxes, theta)."""
        return self.positions(s) + self.velocities(s) + [float(x) for x in
                                                         np.asarray(s)[self.ipsi]] + \
            [float(s[-1])]

    # ------------------------------------------------------------ dynamics
    def derivative(self, s, v, om, dom, cos=math.cos, sin=math.sin):
        s = np.asarray(s, float)
        qx, qy, vx, vy = self._split(s)
        xa_, xb_ = self.Pb @ qx
        ya_, yb_ = self.Pb @ qy
        vxa, vxb = self.Pb @ vx
        vya, vyb = self.Pb @ vy
        # the magnet forces and flux derivatives of the rigid plant at these bearing-plane
        # motions (its derivative on a 21-entry view; the rigid accelerations are unused)
        view = [s[0], xa_, ya_, xb_, yb_, s[self.ivz], vxa, vya, vxb, vyb] + \
            list(s[self.ipsi]) + [s[-1]]
        F, dpsi = self._magnets(view, v)
        fz, fxa, fya, fxb, fyb = self.external(*F, xa_, ya_, vxa, vya, xb_, yb_, vxb, vyb, om)
        m = self.m
        gx, gy = self.mg[0] / m, self.mg[1] / m
        fx = self.Pb.T @ np.array([fxa, fxb]) + self.gv * gx
        fy = self.Pb.T @ np.array([fya, fyb]) + self.gv * gy
        if self.me:
            e = self.me / m
            th = s[-1] + self.phase
            c, sn = cos(th), sin(th)
            fx = fx + self.gv * e * (om * om * c + dom * sn)
            fy = fy + self.gv * e * (om * om * sn - dom * c)
        G, K, C = self.Gm, self.K, self.C
        ax = fx - C @ vx - K @ qx - G @ (om * vy + dom * qy)
        ay = fy - C @ vy - K @ qy + G @ (om * vx + dom * qx)
        return np.concatenate([[s[self.ivz]], vx, vy, [(fz + self.mg[2]) / m], ax, ay, dpsi,
                               [om]])

    def _magnets(self, view, v):
        """((fz, fxa, fya, fxb, fyb) [N], the ten flux rates [V]) of the five magnet pairs
        at the bearing-plane view (model.plant, eq. (1) and psi' = v - R i)."""
        kz, gz0, Lz, k2z, Rz, k, g0, Ll, k2, R = self._consts
        forces, rates = [], []
        for j in range(5):
            kk, gg, LL, KK, RR = (kz, gz0, Lz, k2z, Rz) if j == 0 else (k, g0, Ll, k2, R)
            f, i1, i2 = pair_from_flux(view[10 + 2 * j], view[11 + 2 * j], view[j], gg, LL, KK,
                                       kk)
            forces.append(f)
            rates += [v[2 * j] - RR * i1, v[2 * j + 1] - RR * i2]
        return forces, rates

    def modal_args(self):
        """(Pb, gvec, G, diag K, diag C): the modal matrices as the compiled kernels take
        them (made once)."""
        if self._fargs is None:
            self._fargs = (np.ascontiguousarray(self.Pb), np.ascontiguousarray(self.gv),
                           np.ascontiguousarray(self.Gm), np.diag(self.K).copy(),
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
            c0, c1, c2 = project(s, self.nm, Pb, self.Pb_rigid_inv, self.c_a, self.c_r,
                                 self.e, self.clamp)
            for i in self.open_coils:      # an open circuit carries no current
                s[self.ipsi.start + i] = 0.0
            ca, cA, cB = ca or c0, cA or c1, cB or c2
        return [float(x) for x in s], (ca, cA, cB)

    def step(self, s, t, v, dt, substeps=1):
        if self.kernels is not None and self.contact is None:
            return self._step_compiled(s, t, v, dt, substeps)
        v = self.clip(v)
        h = dt / substeps
        s = np.asarray(s, float)
        ca = cA = cB = False
        for j in range(substeps):
            (o0, d0), (o1, d1), (o2, d2) = self._spin_stages(t + j * h, h)
            f = self.derivative
            if self.contact is not None and self.contact.mounted:
                s = self.contact.rk4(f, s, h, ((v, o0, d0), (v, o1, d1), (v, o2, d2)))
            else:
                k1 = f(s, v, o0, d0)
                k2 = f(s + 0.5 * h * k1, v, o1, d1)
                k3 = f(s + 0.5 * h * k2, v, o1, d1)
                k4 = f(s + h * k3, v, o2, d2)
                s = s + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
            s, c0, c1, c2 = self._contact_flex(s)
            if self.contact is not None:
                self.contact.after_substep(self._bearing_view(s), o2, h)
            ca, cA, cB = ca or c0, cA or c1, cB or c2
        return [float(x) for x in s], (ca, cA, cB)

    def _contact_flex(self, s):
        """Coil clamps and open coils as the rigid plant; the backup bearing at the
        magnet planes: a bearing plane outside is put back by moving the rigid-body
        modal coordinates (the bending shape kept)."""
        ps = self.ipsi
        if self.clamp:
            s[ps] = np.maximum(s[ps], 0.0)
        for j in self.open_coils:
            s[ps.start + j] = 0.0
        s[0], s[self.ivz], c0 = project_axial(s[0], s[self.ivz], self.c_a, self.e)
        c = self.c_r if self.contact is None else self.c_hard
        e = self.e if self.contact is None else 0.0
        pos, vel = self.positions(s), self.velocities(s)
        hit = []
        new = list(pos), list(vel)
        for i, k in ((1, 2), (3, 4)):
            x, y, vx_, vy_, out = project_radial(pos[i], pos[k], vel[i], vel[k], c, e)
            if out:
                new[0][i], new[0][k], new[1][i], new[1][k] = x, y, vx_, vy_
            hit.append(out)
        if hit[0] or hit[1]:
            nr = self.fe.n_rigid
            for (ia, ib), (sl, vsl) in (((1, 3), (self.ix, self.ivx)),
                                        ((2, 4), (self.iy, self.ivy))):
                dq = self.Pb_rigid_inv @ np.array([new[0][ia] - pos[ia], new[0][ib] - pos[ib]])
                dv = self.Pb_rigid_inv @ np.array([new[1][ia] - vel[ia], new[1][ib] - vel[ib]])
                s[sl.start:sl.start + nr] += dq
                s[vsl.start:vsl.start + nr] += dv
            if self.contact is not None:
                self.hard_stops += hit[0] + hit[1]
        if self.contact is None:
            return s, c0, hit[0], hit[1]
        p2, touching = self.positions(s), self.contact.touching
        return s, c0, touching(0, p2[1], p2[2]) or hit[0], touching(1, p2[3], p2[4]) or hit[1]

    def step_batch(self, S, t, V, dt, substeps=1):
        S = np.asarray(S, float)
        V = np.broadcast_to(np.asarray(V, float), (S.shape[0], 10))
        out, contact = [], []
        for s, v in zip(S, V):
            s2, c = self.step(list(s), t, list(v), dt, substeps)
            out.append(s2)
            contact.append(c)
        return np.array(out), np.array(contact, dtype=bool)

    # ------------------------------------------------------------ linear analysis
    def accelerations(self, s, v):
        """Every second derivative of the positions (axial and modal) at rest, spin 0."""
        d = self.derivative(s, v, 0.0, 0.0)
        return np.concatenate([[d[self.ivz]], d[self.ivx], d[self.ivy]])

    def operating_point(self, setpoints, bias_voltages):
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

    def fd_scale(self, s0):
        """Finite-difference steps per state (without theta) for the step map."""
        n = self.nm
        return np.array([1e-9] * (1 + 2 * n) + [1e-7] * (1 + 2 * n) +
                        [max(abs(x), 1e-6) * 1e-6 for x in s0[self.ipsi]])

    def loop_states(self, axial):
        n = self.nm
        if axial:
            return [0, self.ivz, self.ipsi.start, self.ipsi.start + 1]
        return (list(range(1, 1 + 2 * n)) + list(range(self.ivz + 1, self.ivz + 1 + 2 * n))
                + list(range(self.ipsi.start + 2, self.ipsi.stop)))

    @staticmethod
    def probe_setpoints(setpoints, sensor_interp=None):
        """The setpoints as they are: this plant's own probe planes read them (the
        rigid plant's ``sensor_interp`` does not apply)."""
        return np.asarray(setpoints, dtype=float)

    def probe_rows(self, sensor_interp=None):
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


def make_plant(p):
    """The plant of PlantParams ``p``: flexible when ``p.flexible`` is given."""
    return FlexiblePlant(p, p.flexible) if p.flexible is not None else NonlinearPlant(p)
