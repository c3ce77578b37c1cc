"""The core engine's compiled path: the stations' state handed to ``loop_kernel`` for
blocks of steps, and back.

``CoreStack`` steps its stations one at a time in Python (the reference). Where a
scenario is one the compiled step covers (``covers``: the rigid or flexible nonlinear
plant on its compiled kernel without the contact model, cascade, PID, three-loop or
lti laws, probes without bandwidth or delay, no unbalance control),
``FusedLoop`` copies the stations' state into arrays (``enter``), runs blocks of steps
in ``loop_kernel.loop_block``, records each block's messages in one go
(``cdr.JointStateCodec.encode_block``, ``bag.BagWriter.write_block``), and copies the
state back (``leave``) whenever a step must be the stations': one at which something
is reported (a trip, a non-finite value, a halted controller, a fault's onset) and
the run's last step.
Faults are covered until their onset: the stations take over a step before it.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from amb_ros.analysis.cascade import N_CONST, N_STATE
from amb_ros.control.lti import N_LG, LtiLaw
from amb_ros.control.protection import N_PROTECT, N_RULES
from amb_ros.engine import layout as ly
from amb_ros.engine import packing as pk

if TYPE_CHECKING:
    from amb_ros.engine.core import CoreStack

BLOCK = 1024                 # steps per kernel call (and per check of ``stop``)


def _onset(at, dt):
    """The last step the compiled path may take before a fault acting from ``at`` [s]
    (one step of margin: the fault's own test of the time decides)."""
    return int(math.floor(at / dt)) - 1 if at >= 0 else None


def covers(st: CoreStack) -> str | None:
    """None when the compiled step covers the stack ``st`` (a CoreStack) from its
    current step, else why not (the stations then step it)."""
    pl, se = st.plant, st.sensors
    if st.listeners:
        return 'the station of node %s takes the messages one step at a time' % (
            st.listeners[0][0])
    if not pk.plant_covered(pl):
        return ('the plant is not the rigid or the flexible rotor on its compiled kernel, '
                'or it has a contact model or an open coil')
    if pl.amps_off or pl.dead or st._pending:
        return 'a trip is in force'
    if not pk.banks_covered(se.model):
        return 'a probe with bandwidth or delay'
    for c in (st.axial, st.radial):
        if not pk.law_covered(c.law):
            return 'the %s runs a law other than the cascade or lti' % c.name
        if c.python_only:
            return 'the %s compensates, has tripped or halted' % c.name
    lim = fault_limit(st)
    if lim is not None and lim <= pl.k:
        return 'a fault acts from this step'
    return None


def fault_limit(st: CoreStack) -> int | None:
    """The first step the compiled path must leave to the stations of the CoreStack
    ``st`` because a configured fault may act at it (None: none configured)."""
    ats = [h.at for h in (st.plant.faults.hooks if st.plant.faults else ())]
    fa = st.sensors.faults
    ats += [f.at for f in (fa.probe, fa.cur_fault) if f is not None]
    ks = [_onset(a, st.dt) for a in ats if a >= 0]
    return min(ks) if ks else None


class FusedLoop:
    """The compiled path of a CoreStack ``st`` (see the module)."""

    def __init__(self, st: CoreStack) -> None:
        from amb_ros.engine import loop_kernel
        self.st = st
        self.kernel = loop_kernel.loop_block
        self.out = np.zeros((BLOCK, ly.N_OUT))
        self.cols = loop_kernel.columns(len(st.codecs['state'].names))
        self.active = False
        self.steps = 0                           # steps the kernel took
        pl = st.plant
        sm = st.sensors.model
        self.PP = pk.constants(st.dt, st.dt_ns, pl, sm)
        self.VL = pk.voltage_limits(pl)
        self.BP = pk.bank_effects(sm)
        self.RULES = np.zeros((2, N_RULES))
        self.GA = np.zeros((5, N_CONST))
        self.CTL = np.zeros(2)
        for ci, c in enumerate((st.axial, st.radial)):
            self.CTL[ci] = c.stop_at
            if c.protect is not None:
                self.RULES[ci] = pk.rules_row(c.protect)
        self.banks = [sm.pos, sm.cur]            # the banks that draw noise rows
        laws = [st.axial.law, st.radial.law]
        self.n_sec = max([1] + [pk.lti_sections(law) for law in laws])
        self.LAW = np.array([int(type(law) is LtiLaw) for law in laws], dtype=np.int64)
        self.LG = np.zeros((2, N_LG))
        self.SOS = np.zeros((2, self.n_sec, 6))
        self.FO = np.zeros((2, 5), dtype=np.int64)
        for ci, law in enumerate(laws):
            if type(law) is LtiLaw:
                self.LG[ci], self.SOS[ci], self.FO[ci] = pk.lti_arrays(law, self.n_sec)
        self.modal = pk.modal(pl)

    # ------------------------------------------------------------------ state
    def enter(self) -> None:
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
        self.KP = pk.keyphasor_row(st.sensors.keyphasor)
        self.PR = np.zeros((2, N_PROTECT))
        self.AX = np.zeros((5, N_STATE))
        self.LS = np.zeros((2, self.n_sec, 2))
        for ci, (a0, c) in enumerate(((0, st.axial), (1, st.radial))):
            if c.protect is not None:
                self.PR[ci] = pk.protect_row(c.protect)
            pk.law_enter(c.law, a0, ci, self.AX, self.GA, self.LS, self.n_sec)
        # noise rows in the order the banks would hand them out
        self.noise = [pk.noise_rows(b) for b in self.banks]
        ctl = [st.axial, st.radial]
        self.IJ, self.IG = pk.injection_rows(ctl), pk.guard_rows(ctl)
        self.c, self.q, self.load, self.loaded = pl.model._kernel_args()
        self.active = True

    def _rows(self, i, n):
        """Noise rows of bank i for n more steps (drawn as the bank draws them)."""
        rows = pk.noise_more(self.banks[i], self.noise[i][self.CI[ly.CI_NOISE_POS + i]:], n)
        self.noise[i] = rows
        self.CI[ly.CI_NOISE_POS + i] = 0
        return rows

    def leave(self) -> None:
        """The kernel's arrays back into the stations."""
        if not self.active:
            return
        self.active = False
        st = self.st
        pl = st.plant
        pl.s = self.S.tolist()
        pl.v[:] = self.V.tolist()
        pl.k, pl.contacts, pl.last_contact = (int(x) for x in self.CI[:ly.CI_NOISE_POS])
        pl._cur_k = pl._out_k = -1
        if pl.overcurrent is not None:
            pl.overcurrent.count = self.OC.tolist()
        sat = self.CI[ly.CI_SATURATED:].tolist()
        st.axial.saturated_steps, st.radial.saturated_steps = sat
        pk.keyphasor_restore(st.sensors.keyphasor, self.KP)
        for ci, (a0, c) in enumerate(((0, st.axial), (1, st.radial))):
            if c.protect is not None:
                pk.protect_restore(c.protect, self.PR[ci])
            pk.law_restore(c.law, a0, ci, self.AX, self.LS)
            pk.guard_restore(c, self.IG[ci])
        for i, b in enumerate(self.banks):
            pk.noise_restore(b, self.noise[i][self.CI[ly.CI_NOISE_POS + i]:])

    # ------------------------------------------------------------------ stepping
    def block(self, k_stop: int) -> bool:
        """Steps from the current one up to (not including) ``k_stop``, at most BLOCK,
        recorded. Returns True when it ran them all, False when the next step is the
        stations' (the caller leaves, steps it and may enter again)."""
        n = min(BLOCK, k_stop - int(self.CI[ly.CI_K]))
        if n <= 0:
            return False
        k0 = int(self.CI[ly.CI_K])
        NP, NC = self._rows(0, n), self._rows(1, n)
        done, why = self.kernel(n, self.S, self.V, self.OC, self.CI, self.KP, self.PR,
                                self.AX, self.out, self.PP, self.c, self.q, self.load,
                                self.loaded, self.VL, self.BP, NP, NC, self.RULES, self.GA,
                                self.CTL, self.LAW, self.LG, self.SOS, self.FO, self.LS,
                                self.IJ, self.IG, *self.modal)
        if done:
            self.steps += done
            self.st._record_block(k0, self.out[:done], self.cols)
        return why == 0 and done == n
