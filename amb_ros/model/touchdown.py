"""Touchdown (backup) bearing: the rotor never goes past its clearance.

Contact is handled by projection after every integration sub-step: a radial
bearing is a circle of radius c_r around the housing centre, the axial one the
interval |z| <= c_a. A displacement outside is put back on the boundary and the
outward normal velocity v_n is replaced by -e v_n (restitution e; 0 = the rotor
stays on the bearing). No interpenetration, no stiff contact spring, no NaN.
Friction on the backup bearing is not modelled (the rotor is lifted before it spins).

``ContactModel`` is the backup bearing that can be studied (``touchdown.model:
contact``): a penalty contact of stiffness k and damping c on the penetration
delta = r - c_r (normal force N = k delta + c delta', never pulling), Coulomb
friction mu N against the slip of the shaft surface on the race, and the race's
own inertia and drag (race_inertia 0: a fixed sleeve). The friction is what drives
a rotor dropped at speed into backward whirl (dry-friction whip: the shaft surface
slips forward on the race, the reaction pushes the centre the other way round).
Slip v_s = v_t + Omega R_s - omega_race R_race at the contact point; the friction
force is -mu N tanh(v_s / slip_velocity) along the tangent (regularised Coulomb).
The spin stays as prescribed (the drive holds it); the friction energy it spends is
counted. The axial backup bearing stays a projection.

The backup bearing's mount (``touchdown.mount_*``): the race sits in a housing of
mass m_h on a stiffness k_m and damping c_m (a tolerance ring, an elastomer or a
squeeze-film mount) instead of the frame itself. The housing's motion is then part of
the contact: the penetration and slip are those of the shaft relative to the housing,
and the housing obeys m_h u'' = -F - k_m u - c_m u' (F the contact force on the
shaft). On a rigid mount (k_m = 0) a dry-friction whip has no steady state: nothing
takes the friction's tangential force but the rotor's inertia, so the whirl speeds up
towards rolling until the hard stop (docs/faults.md). A damped mount takes it: the
whip settles on the orbit where the friction's power equals c_m's (Black 1968; Bartha
2000), and its frequency and force converge with the step (test_touchdown).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable, Sequence

import numpy as np

from amb_ros.errors import positive, require
from amb_ros.jit import jitable


@dataclass(frozen=True)
class TouchdownBearing:
    radial_clearance: float   # radius of the radial backup bearing c_r [m]
    axial_clearance: float    # axial play each side c_a [m]
    restitution: float = 0.0  # coefficient of restitution e in [0, 1]

    def __post_init__(self):
        positive('radial_clearance', self.radial_clearance)
        positive('axial_clearance', self.axial_clearance)
        require('restitution', self.restitution, 0.0 <= self.restitution <= 1.0, '[0, 1]')

    def check_inside(self, radial_gap: float, axial_gap: float) -> None:
        """The backup bearing must catch the rotor before a magnet does."""
        require('radial_clearance', self.radial_clearance, self.radial_clearance < radial_gap,
                '< the radial air gap %g m' % radial_gap)
        require('axial_clearance', self.axial_clearance, self.axial_clearance < axial_gap,
                '< the axial air gap %g m' % axial_gap)


@dataclass(frozen=True)
class ContactModel:
    """A radial backup bearing with stiffness, damping, friction and a race (module doc)."""
    clearance: float              # radial clearance c_r [m]
    stiffness: float = 1e8        # contact stiffness k [N/m]
    damping: float = 2e4          # contact damping c [N s/m]
    friction: float = 0.2         # Coulomb coefficient mu between shaft and race
    shaft_radius: float = 0.05    # journal radius at the backup bearing R_s [m]
    race_inertia: float = 0.0     # polar inertia of the inner race [kg m^2]; 0 = fixed sleeve
    race_drag: float = 0.0        # viscous drag torque of the race's rolling elements [N m s]
    slip_velocity: float = 0.1    # regularisation of the Coulomb law [m/s]
    mount_stiffness: float = 0.0  # radial stiffness of the housing's mount k_m [N/m]; 0 = rigid
    mount_damping: float = 0.0    # damping of the mount c_m [N s/m]
    mount_mass: float = 0.0       # mass of the housing on the mount m_h [kg]

    @property
    def mounted(self) -> bool:
        """True when the race sits in a housing on a mount of its own (module doc)."""
        return self.mount_stiffness > 0.0

    def __post_init__(self):
        positive('touchdown.radial_clearance', self.clearance)
        positive('touchdown.stiffness', self.stiffness)
        require('touchdown.damping', self.damping, 0.0 <= self.damping, '>= 0')
        require('touchdown.friction', self.friction, 0.0 <= self.friction <= 2.0, '[0, 2]')
        positive('touchdown.shaft_radius', self.shaft_radius)
        require('touchdown.race_inertia', self.race_inertia, self.race_inertia >= 0, '>= 0')
        require('touchdown.race_drag', self.race_drag, self.race_drag >= 0, '>= 0')
        positive('touchdown.slip_velocity', self.slip_velocity)
        require('touchdown.mount_stiffness', self.mount_stiffness, self.mount_stiffness >= 0,
                '>= 0 (0: a rigid mount)')
        # a damper or a mass without the mount's stiffness would be ignored: refused
        rigid = '0 with touchdown.mount_stiffness 0 (a rigid mount)'
        require('touchdown.mount_damping', self.mount_damping,
                self.mount_damping >= 0 if self.mounted else self.mount_damping == 0,
                '>= 0' if self.mounted else rigid)
        require('touchdown.mount_mass', self.mount_mass,
                self.mount_mass > 0 if self.mounted else self.mount_mass == 0,
                '> 0 with touchdown.mount_stiffness > 0' if self.mounted else rigid)

    def contact_frequency(self, rotor_mass: float) -> float:
        """The contact's own oscillation [rad/s]: sqrt(k / (m/2)) of half the rotor on
        one bearing, or of the rotor half and the housing in series on a mount."""
        inv = 2.0 / rotor_mass + (1.0 / self.mount_mass if self.mounted else 0.0)
        return math.sqrt(self.stiffness * inv)

    def force(self, x: float, y: float, vx: float, vy: float, om: float,
              race: float) -> tuple[float, float, float, float]:
        """(fx, fy, N, slip) on the shaft of one bearing plane; race: its speed [rad/s]."""
        r2 = x * x + y * y
        c = self.clearance
        if r2 <= c * c:
            return 0.0, 0.0, 0.0, 0.0
        r = math.sqrt(r2)
        nx, ny = x / r, y / r
        N = self.stiffness * (r - c) + self.damping * (vx * nx + vy * ny)
        if N <= 0.0:
            return 0.0, 0.0, 0.0, 0.0
        # tangent (-ny, nx): the direction of positive spin
        vs = -vx * ny + vy * nx + om * self.shaft_radius - race * (self.shaft_radius + c)
        f = -self.friction * N * math.tanh(vs / self.slip_velocity)
        return -N * nx - f * ny, -N * ny + f * nx, N, vs


MERGE_S = 0.005           # contacts of one bearing closer than this are one touchdown
MAX_EVENTS = 200          # touchdowns kept per run (the first ones)


class ContactState:
    """What a ``ContactModel`` keeps per radial bearing (A, B) during a run: the race
    speeds, and for the summary the peak normal force, the friction energy, the
    time in contact and the whirl angle turned while in contact; and per touchdown
    (contacts of one bearing less than ``MERGE_S`` apart) its severity: start and end,
    peak force, impulse, friction energy, time in backward whirl, whirl angle."""

    def __init__(self, model: ContactModel) -> None:
        self.model = model
        self.race = [0.0, 0.0]
        self.peak_force = [0.0, 0.0]
        self.energy = [0.0, 0.0]
        self.time = [0.0, 0.0]
        self.whirl = [0.0, 0.0]
        self._last = [None, None]
        self.t = 0.0
        self.events = []
        self._open = [None, None]
        # the housings on their mounts: (uxa, uya, uxb, uyb) and their velocities; zero
        # and at rest on a rigid mount. ``stage`` is the housing state RK4 evaluates at.
        self.mounted = model.mounted
        self.u = [0.0] * 8
        self.stage = self.u
        self.peak_mount = [0.0, 0.0]
        self._f = (0.0, 0.0, 0.0, 0.0)

    def relative(self, j: int, x: float, y: float, vx: float, vy: float,
                 u: Sequence[float] | None = None) -> tuple[float, float, float, float]:
        """The shaft's motion at bearing j relative to its race's housing."""
        if not self.mounted:
            return x, y, vx, vy
        u = self.stage if u is None else u
        return x - u[2 * j], y - u[2 * j + 1], vx - u[4 + 2 * j], vy - u[5 + 2 * j]

    def forces(self, xa: float, ya: float, vxa: float, vya: float, xb: float, yb: float,
               vxb: float, vyb: float, om: float) -> list[float]:
        m, r = self.model, self.race
        fa = m.force(*self.relative(0, xa, ya, vxa, vya), om, r[0])
        fb = m.force(*self.relative(1, xb, yb, vxb, vyb), om, r[1])
        self._f = (fa[0], fa[1], fb[0], fb[1])
        return self._f

    def mount_rate(self) -> list[float]:
        """d/dt of the housing state at ``stage``, with the contact forces of the last
        ``forces`` call: m_h u'' = -F - k_m u - c_m u' (module doc)."""
        m, u, f = self.model, self.stage, self._f
        k, c, im = m.mount_stiffness, m.mount_damping, 1.0 / m.mount_mass
        return [u[4], u[5], u[6], u[7]] + [(-f[j] - k * u[j] - c * u[4 + j]) * im
                                           for j in range(4)]

    def rk4(self, f: Callable, s: Sequence[float], h: float,
            stages: Sequence[tuple]) -> list[float]:
        """One RK4 sub-step (``model.integrate``) of the rotor's state s (a list; its
        derivative f(s, *stage)) together with the housings on their mounts; stages: the
        arguments at t0, t0 + h/2 and t0 + h. Returns the rotor's new state; the
        housings' is kept here."""
        from amb_ros.model.integrate import rk4_combine, rk4_point

        def g(y, u, a):
            self.stage = u
            d = f(y, *a)                      # forces() at this stage
            return d, self.mount_rate()
        u0 = self.u
        x, w = list(s), list(u0)
        d1, m1 = g(s, u0, stages[0])
        rk4_point(s, d1, 0.5 * h, x)
        rk4_point(u0, m1, 0.5 * h, w)
        d2, m2 = g(x, w, stages[1])
        x, w = list(s), list(u0)
        rk4_point(s, d2, 0.5 * h, x)
        rk4_point(u0, m2, 0.5 * h, w)
        d3, m3 = g(x, w, stages[1])
        x, w = list(s), list(u0)
        rk4_point(s, d3, h, x)
        rk4_point(u0, m3, h, w)
        d4, m4 = g(x, w, stages[2])
        u = list(u0)
        rk4_combine(u0, m1, m2, m3, m4, h, u)
        self.u = self.stage = u
        rk4_combine(s, d1, d2, d3, d4, h, x)
        return x

    def touching(self, j: int, x: float, y: float) -> bool:
        """True if the shaft at bearing j is past the clearance of its race."""
        if self.mounted:
            x, y = x - self.u[2 * j], y - self.u[2 * j + 1]
        c = self.model.clearance
        return x * x + y * y > c * c

    def after_substep(self, s: Sequence[float], om: float, h: float) -> None:
        """Book-keeping at the end of a sub-step of length h: race speeds (never past
        rolling: the sign of the slip is kept, the race sticks at the no-slip speed),
        peak force, friction energy, whirl angle."""
        m = self.model
        self.t += h
        for j, (ix, iy) in enumerate(((1, 2), (3, 4))):
            x, y, vx, vy = self.relative(j, s[ix], s[iy], s[ix + 5], s[iy + 5], self.u)
            if self.mounted:
                self.peak_mount[j] = max(self.peak_mount[j],
                                         math.hypot(self.u[2 * j], self.u[2 * j + 1]))
            _, _, N, vs = m.force(x, y, vx, vy, om, self.race[j])
            if N > 0.0:
                mu_n = m.friction * N * math.tanh(vs / m.slip_velocity)
                spent = abs(mu_n * vs) * h
                self.energy[j] += spent
                self.peak_force[j] = max(self.peak_force[j], N)
                self.time[j] += h
                last = self._last[j]
                turn = 0.0
                if last is not None:
                    turn = math.atan2(last[0] * y - last[1] * x, last[0] * x + last[1] * y)
                    self.whirl[j] += turn
                self._last[j] = (x, y)
                self._book(j, N, spent, turn, h, om)
            else:
                self._last[j] = None
            if m.race_inertia > 0.0:
                Rr = m.shaft_radius + m.clearance
                w = self.race[j]
                torque = (mu_n * Rr if N > 0.0 else 0.0) - m.race_drag * w
                w_new = w + h * torque / m.race_inertia
                if N > 0.0:
                    w_roll = (-vx * y / math.hypot(x, y) + vy * x / math.hypot(x, y)
                              + om * m.shaft_radius) / Rr
                    if (w_new - w_roll) * (w - w_roll) < 0.0:
                        w_new = w_roll          # it reached rolling: it sticks, no overshoot
                self.race[j] = w_new

    def _book(self, j, N, energy, turn, h, om):
        """The touchdown of bearing j this contact sub-step belongs to."""
        ev = self._open[j]
        if ev is None or self.t - ev['t_end_s'] > MERGE_S:
            if len(self.events) >= MAX_EVENTS:
                self._open[j] = None
                return
            ev = {'bearing': 'AB'[j], 't_start_s': self.t - h, 't_end_s': self.t,
                  'peak_force_N': 0.0, 'impulse_N_s': 0.0, 'friction_energy_J': 0.0,
                  'contact_s': 0.0, 'backward_whirl_s': 0.0, 'whirl_angle_rad': 0.0,
                  'spin_rad_s': om}
            self.events.append(ev)
            self._open[j] = ev
        ev['t_end_s'] = self.t
        ev['peak_force_N'] = max(ev['peak_force_N'], N)
        ev['impulse_N_s'] += N * h
        ev['friction_energy_J'] += energy
        ev['contact_s'] += h
        ev['whirl_angle_rad'] += turn
        if turn < 0.0:                  # against the spin (+z): backward
            ev['backward_whirl_s'] += h

    def touchdowns(self) -> list[dict]:
        """The touchdowns in order, each with its whirl frequency [Hz] over its contact
        time where the centre turned at least once round (None: it bounced or slid)."""
        out = []
        for ev in sorted(self.events, key=lambda e: e['t_start_s']):
            e = dict(ev)
            a = e['whirl_angle_rad']
            e['whirl_hz'] = a / (2 * math.pi * e['contact_s']) if abs(a) >= 2 * math.pi \
                and e['contact_s'] > 0 else None
            out.append(e)
        return out

    def whirl_hz(self) -> list[float]:
        """Mean whirl frequency of each bearing's centre while in contact [Hz]
        (negative: backward, against the spin)."""
        return [w / (2.0 * math.pi * t) if t > 0 else 0.0 for w, t in zip(self.whirl, self.time)]

    def summary(self) -> dict:
        return {'peak_contact_force_N': list(self.peak_force),
                'friction_energy_J': list(self.energy),
                'contact_time_s': list(self.time), 'whirl_hz': self.whirl_hz(),
                'race_speed_rad_s': list(self.race), 'mount_deflection_m': list(self.peak_mount),
                'touchdowns': self.touchdowns()}


@jitable
def project_radial(x: float, y: float, vx: float, vy: float, c: float,
                   e: float) -> tuple[float, float, float, float, bool]:
    """Scalar contact of one radial bearing: (x, y, vx, vy, in_contact)."""
    r2 = x * x + y * y
    if r2 <= c * c:
        return x, y, vx, vy, False
    r = math.sqrt(r2)
    nx, ny = x / r, y / r
    vn = vx * nx + vy * ny
    if vn > 0.0:
        k = (1.0 + e) * vn
        vx, vy = vx - k * nx, vy - k * ny
    return c * nx, c * ny, vx, vy, True


@jitable
def project_axial(z: float, vz: float, c: float, e: float) -> tuple[float, float, bool]:
    if -c <= z <= c:
        return z, vz, False
    side = 1.0 if z > 0 else -1.0
    if vz * side > 0.0:
        vz = -e * vz
    return side * c, vz, True


def project_radial_array(x: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray, c: float,
                         e: float
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The same on arrays (one row per trajectory)."""
    r = np.sqrt(x * x + y * y)
    out = r > c
    rs = np.where(out, r, 1.0)
    nx, ny = np.where(out, x / rs, 0.0), np.where(out, y / rs, 0.0)
    vn = vx * nx + vy * ny
    k = np.where(out & (vn > 0), (1.0 + e) * vn, 0.0)
    return (np.where(out, c * nx, x), np.where(out, c * ny, y), vx - k * nx, vy - k * ny, out)


def project_axial_array(z: np.ndarray, vz: np.ndarray, c: float,
                        e: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    out = np.abs(z) > c
    side = np.sign(z)
    vz = np.where(out & (vz * side > 0), -e * vz, vz)
    return np.where(out, side * c, z), vz, out
