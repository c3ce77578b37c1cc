"""The core engine's compiled path: the stations' state handed to ``loop_kernel`` for
blocks of steps, and back.

``CoreStack`` steps its stations one at a time in Python (the reference). Where a
scenario is one the compiled step covers (``covers``: the rigid or flexible nonlinear
plant on its compiled kernel without the contact model, cascade, PID, three-loop or
lti laws, probes without bandwidth or delay, no injection or unbalance control),
``FusedLoop`` copies the stations' state into arrays (``enter``), runs blocks of steps
in ``loop_kernel.loop_block``, records each block's messages in one go
(``cdr.JointStateCodec.encode_block``, ``bag.BagWriter.write_block``), and copies the
state back (``leave``) whenever a step must be the stations': one at which something
is reported (a trip, a non-finite value, a halted controller, a fault's onset) and
the run's last step.
Faults are covered until their onset: the stations take over a step before it.
"""
import math

import numpy as np

from amb_ros.control.cascade import CascadeAxis
from amb_ros.control.laws import PerAxisCascade
from amb_ros.control.lti import LtiLaw
from amb_ros.control.protection import ARM_S, JUMP_ZONE
from amb_ros.model.flexible import FlexiblePlant
from amb_ros.model.plant import NonlinearPlant
from amb_ros.model.sensors import NOISE_BLOCK

BLOCK = 1024                 # steps per kernel call (and per check of ``stop``)


def _onset(at, dt):
    """The last step the compiled path may take before a fault acting from ``at`` [s]
    (one step of margin: the fault's own test of the time decides)."""
    return int(math.floor(at / dt)) - 1 if at >= 0 else None


def covers(st):
    """None when the compiled step covers the stack ``st`` (a CoreStack) from its
    current step, else why not (the stations then step it)."""
    from amb_ros.model import kernels
    pl, se = st.plant, st.sensors
    m = pl.model
    if not kernels.available() or type(m) not in (NonlinearPlant, FlexiblePlant) or \
            m.kernels is None:
        return 'the plant is not the rigid or the flexible rotor on its compiled kernel'
    if m.contact is not None or m.open_coils:
        return 'the backup bearing has a contact model, or a coil is open'
    if pl.amps_off or pl.dead or st._pending:
        return 'a trip is in force'
    for b in (se.model.pos, se.model.vel, se.model.cur):
        if not b.ideal and (b.fx.bandwidth or b.fx.delay):
            return 'a probe with bandwidth or delay'
    for c in (st.axial, st.radial):
        law = c.law
        if not (type(law) is LtiLaw and len(law.filters) == law.n or
                type(law) is PerAxisCascade and all(type(a) is CascadeAxis for a in law.axes)):
            return 'the %s runs a law other than the cascade or lti' % c.name
        if c.injection is not None or c.needs_key or c.trip is not None or c.stopped:
            return 'the %s injects, compensates, has tripped or halted' % c.name
    lim = fault_limit(st)
    if lim is not None and lim <= pl.k:
        return 'a fault acts from this step'
    return None


def fault_limit(st):
    """The first step the compiled path must leave to the stations of the CoreStack
    ``st`` because a configured fault may act at it (None: none configured)."""
    ats = [h.at for h in (st.plant.faults.hooks if st.plant.faults else ())]
    fa = st.sensors.faults
    ats += [f.at for f in (fa.probe, fa.cur_fault) if f is not None]
    ks = [_onset(a, st.dt) for a in ats if a >= 0]
    return min(ks) if ks else None


def _ramp_row(r):
    return [float(r.start is not None), r.start or 0.0, r.k, r.setpoint]


def _ramp_restore(r, A):
    r.start = A[1] if A[0] else None
    r.k, r.setpoint = int(A[2]), A[3]


def axis_arrays(ax):
    """(state, gains) of a CascadeAxis as loop_kernel's AX and GA rows."""
    r = ax.ramp
    A = _ramp_row(r) + [float(ax.e_prev is not None), ax.e_prev or 0.0, ax.d1, ax.d2, ax.w,
                        float(ax.saturated), 0.0]
    G = list(ax._g) + [ax.tau, ax.dt, ax.U0, ax.v_min, ax.v_max, ax.pwm_step, r.k_ramp,
                       r.target]
    return np.array(A), np.array(G)


def axis_restore(ax, A):
    """A loop_kernel AX row back into its CascadeAxis."""
    A = A.tolist()
    _ramp_restore(ax.ramp, A)
    ax.e_prev = A[5] if A[4] else None
    ax.d1, ax.d2, ax.w, ax.saturated = A[6], A[7], A[8], bool(A[9])


def lti_arrays(law, n_sections):
    """(LG, SOS, FO) of an LtiLaw as loop_kernel._lti takes them, its sections padded
    to ``n_sections``."""
    T = np.zeros((4, 4))
    Ti = np.zeros((4, 4))
    n = law.n
    T[:n, :n], Ti[:n, :n] = law._Tl, law._TiL
    LG = np.concatenate([[float(law.identity), law.U0, law.v_min, law.v_max], T.ravel(),
                         Ti.ravel()])
    SOS = np.zeros((n_sections, 6))
    FO = np.zeros(5, dtype=np.int64)
    j = 0
    for i, f in enumerate(law.filters):
        for m, c in enumerate(f._c):
            SOS[j] = list(c) + [float(m in f.integrating)]
            j += 1
        FO[i + 1] = j
    return LG, SOS, FO


def lti_state(law, n_sections):
    """The sections' states of an LtiLaw (LS), padded to ``n_sections``."""
    LS = np.zeros((n_sections, 2))
    rows = [s for f in law.filters for s in f.s]
    LS[:len(rows)] = rows
    return LS


def lti_restore(law, LS):
    """LS back into the LtiLaw's filters."""
    rows = LS.tolist()
    j = 0
    for f in law.filters:
        f.s = rows[j:j + len(f._c)]
        j += len(f._c)


class FusedLoop:
    """The compiled path of a CoreStack ``st`` (see the module)."""

    def __init__(self, st):
        from amb_ros.engine import loop_kernel
        self.st = st
        self.kernel = loop_kernel.loop_block
        self.out = np.zeros((BLOCK, loop_kernel.N_OUT))
        self.cols = loop_kernel.columns(len(st.codecs['state'].names))
        self.active = False
        self.steps = 0                           # steps the kernel took
        pl = st.plant
        m = pl.model
        sp = m.p.spin
        oc = pl.overcurrent
        sm = st.sensors.model
        interp = sm.interp or (0.0, 0.0)
        self.PP = np.array([st.dt, st.dt_ns, pl.substeps, m.c_a, m.c_r, m.e, float(m.clamp),
                            pl.bound_velocity, sp.speed, sp.rate, sp.start,
                            oc.limit if oc is not None else 0.0,
                            oc.n if oc is not None else 0.0,
                            float(sm.interp is not None), interp[0], interp[1]])
        self.VL = np.array([m.v_lo, m.v_hi], dtype=float)
        self.BP = np.array([[b.fx.gain, b.fx.offset, b.fx.runout, b.fx.runout_phase,
                             b.fx.noise, b.q, float(b.ideal)]
                            for b in (sm.pos, sm.vel, sm.cur)])
        self.RULES = np.zeros((2, 22))
        self.GA = np.zeros((5, 12))
        self.CTL = np.zeros(2)
        for ci, c in enumerate((st.axial, st.radial)):
            self.CTL[ci] = c.stop_at
            pr = c.protect
            if pr is not None:
                r = pr.rules
                self.RULES[ci] = ([r.orbit_limit, r.orbit_time / pr.dt, r.sensor_range,
                                   r.sensor_jump, r.frozen_samples, r.arm_zone, ARM_S, pr.dt]
                                  + list(pr.clear)
                                  + [math.nan if x is None else x for x in pr.sp]
                                  + [float(any(n == g for g, _ in pr.groups))
                                     for n in ('z', 'A', 'B')] + [JUMP_ZONE])
        self.banks = [sm.pos, sm.cur]            # the banks that draw noise rows
        laws = [st.axial.law, st.radial.law]
        self.n_sec = max([1] + [sum(len(f._c) for f in law.filters) for law in laws
                                if type(law) is LtiLaw])
        self.LAW = np.array([int(type(law) is LtiLaw) for law in laws], dtype=np.int64)
        self.LG = np.zeros((2, 36))
        self.SOS = np.zeros((2, self.n_sec, 6))
        self.FO = np.zeros((2, 5), dtype=np.int64)
        for ci, law in enumerate(laws):
            if type(law) is LtiLaw:
                self.LG[ci], self.SOS[ci], self.FO[ci] = lti_arrays(law, self.n_sec)
        if type(m) is FlexiblePlant:
            Pb, gv, G, Kd, Cd = m.modal_args()
            self.modal = (m.nm, Pb, np.ascontiguousarray(m.Ps), m.Pb_rigid_inv, gv, G, Kd, Cd)
        else:
            z = np.zeros((2, 1))
            self.modal = (0, z, z, np.zeros((2, 2)), np.zeros(1), np.zeros((1, 1)),
                          np.zeros(1), np.zeros(1))

    # ------------------------------------------------------------------ state
    def _axes(self):
        """(axis row, the CascadeAxis or an LtiLaw's SetpointRamp) of the five axes."""
        out = []
        for a0, law in ((0, self.st.axial.law), (1, self.st.radial.law)):
            items = law.ramps if type(law) is LtiLaw else law.axes
            out += [(a0 + j, x) for j, x in enumerate(items)]
        return out

    def enter(self):
        """The stations' state into the kernel's arrays."""
        st = self.st
        pl = st.plant
        self.S = np.array(pl.s, dtype=float)
        self.V = np.array(pl.v, dtype=float)
        oc = pl.overcurrent
        self.OC = np.array(oc.count if oc is not None else [0] * 10, dtype=float)
        self.CI = np.array([pl.k, pl.contacts, pl.last_contact, 0, 0,
                            st.axial.saturated_steps, st.radial.saturated_steps],
                           dtype=np.int64)
        kp = st.sensors.keyphasor
        marks = list(kp.marks) + [0.0] * (3 - len(kp.marks))
        self.KP = np.array([float(kp.a_prev is not None), kp.t_prev or 0.0, kp.a_prev or 0.0,
                            len(kp.marks)] + marks + [kp.w, kp.acc])
        self.PR = np.zeros((2, 24))
        for ci, c in enumerate((st.axial, st.radial)):
            pr = c.protect
            if pr is None:
                continue
            h = pr.hist or ([0.0] * 5, [0.0] * 5)
            self.PR[ci] = ([1.0, float(pr.armed), pr.arm_count] + list(pr.orbit_count)
                           + [0.0, 0.0] + list(pr.frozen) + [float(pr.hist is not None)]
                           + list(h[0]) + list(h[1]))
        self.AX = np.zeros((5, 11))
        for a, ax in self._axes():
            if type(ax) is CascadeAxis:
                self.AX[a], self.GA[a] = axis_arrays(ax)
            else:                                # an lti law's ramp
                self.AX[a, :4] = _ramp_row(ax)
                self.GA[a, 10:12] = ax.k_ramp, ax.target
        self.LS = np.zeros((2, self.n_sec, 2))
        for ci, c in enumerate((st.axial, st.radial)):
            if type(c.law) is LtiLaw:
                self.LS[ci] = lti_state(c.law, self.n_sec)
                self.AX[0 if ci == 0 else 1, 10] = float(c.law.saturated)
        # noise rows in the order the banks would hand them out
        self.noise = [np.array(b.noise[::-1], dtype=float).reshape(-1, b.n)
                      for b in self.banks]
        self.c, self.q, self.load, self.loaded = pl.model._kernel_args()
        self.active = True

    def _rows(self, i, n):
        """Noise rows of bank i for n more steps (drawn as the bank draws them)."""
        b = self.banks[i]
        if b.ideal or not b.fx.noise:
            return np.zeros((1, b.n))
        rows = self.noise[i][self.CI[3 + i]:]
        while len(rows) < n:
            rows = np.concatenate([rows, b.rng.normal(0.0, b.fx.noise, (NOISE_BLOCK, b.n))])
        self.noise[i] = rows
        self.CI[3 + i] = 0
        return rows

    def leave(self):
        """The kernel's arrays back into the stations."""
        if not self.active:
            return
        self.active = False
        st = self.st
        pl = st.plant
        pl.s = self.S.tolist()
        pl.v[:] = self.V.tolist()
        pl.k, pl.contacts, pl.last_contact = (int(x) for x in self.CI[:3])
        pl._cur_k = -1
        if pl.overcurrent is not None:
            pl.overcurrent.count = [int(x) for x in self.OC]
        st.axial.saturated_steps, st.radial.saturated_steps = (int(x) for x in self.CI[5:7])
        kp = st.sensors.keyphasor
        K = self.KP.tolist()
        kp.t_prev, kp.a_prev = (K[1], K[2]) if K[0] else (None, None)
        kp.marks = K[4:4 + int(K[3])]
        kp.w, kp.acc = K[7], K[8]
        for ci, c in enumerate((st.axial, st.radial)):
            pr = c.protect
            if pr is None:
                continue
            P = self.PR[ci].tolist()
            pr.armed, pr.arm_count = bool(P[1]), int(P[2])
            pr.orbit_count = P[3:6]
            pr.frozen = [int(x) for x in P[8:13]]
            pr.hist = (P[14:19], P[19:24]) if P[13] else None
        for a, ax in self._axes():
            if type(ax) is CascadeAxis:
                axis_restore(ax, self.AX[a])
            else:
                _ramp_restore(ax, self.AX[a].tolist())
        for ci, c in enumerate((st.axial, st.radial)):
            if type(c.law) is LtiLaw:
                lti_restore(c.law, self.LS[ci])
                c.law.saturated = bool(self.AX[0 if ci == 0 else 1, 10])
            else:
                c.law.saturated = any(a.saturated for a in c.law.axes)
        for i, b in enumerate(self.banks):
            if not b.ideal and b.fx.noise:
                b.noise = self.noise[i][self.CI[3 + i]:][::-1].tolist()

    # ------------------------------------------------------------------ stepping
    def block(self, k_stop):
        """Steps from the current one up to (not including) ``k_stop``, at most BLOCK,
        recorded. Returns True when it ran them all, False when the next step is the
        stations' (the caller leaves, steps it and may enter again)."""
        n = min(BLOCK, k_stop - int(self.CI[0]))
        if n <= 0:
            return False
        k0 = int(self.CI[0])
        NP, NC = self._rows(0, n), self._rows(1, n)
        done, why = self.kernel(n, self.S, self.V, self.OC, self.CI, self.KP, self.PR,
                                self.AX, self.out, self.PP, self.c, self.q, self.load,
                                self.loaded, self.VL, self.BP, NP, NC, self.RULES, self.GA,
                                self.CTL, self.LAW, self.LG, self.SOS, self.FO, self.LS,
                                *self.modal)
        if done:
            self.steps += done
            self.st._record_block(k0, self.out[:done], self.cols)
        return why == 0 and done == n
