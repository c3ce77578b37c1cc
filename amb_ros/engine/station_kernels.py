"""The loop nodes' compiled steps: each station's step through the ``loop_kernel``
functions the core engine's compiled step is made of (``plant_block``, ``sense_in``,
``control_step``), on arrays the station keeps beside its Python objects.

A station switched to its compiled step (``use_compiled``) takes each step here while
the step is one the kernel covers; any other step (a trip, a halt, a non-finite
value, a fault acting on the plant, a law or probe the kernel has not) is the
station's own Python, the reference: the kernel first hands its state back
(``leave``), and takes it again (``enter``) at the next step it covers. What the
station's callers read (the plant's state and step, the controllers' saturated
steps) is kept up to date at every step; the rest (the laws' integrators, the trip
rules' counters, the keyphasor's marks, the noise not yet used) is the kernel's
while it steps and the objects' again once it has left.
"""
from __future__ import annotations


from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING
import numpy as np

from amb_ros.analysis.cascade import N_CONST, N_STATE
from amb_ros.control.lti import N_LG, LtiLaw
from amb_ros.control.protection import N_PROTECT, N_RULES
from amb_ros.engine import layout as ly
from amb_ros.engine import loop_kernel as lk
from amb_ros.engine import packing as pk
from amb_ros.model.flexible import FlexiblePlant

if TYPE_CHECKING:
    from amb_ros.engine.controller_station import ControllerStation
    from amb_ros.engine.plant_station import PlantStation
    from amb_ros.engine.sensor_station import SensorStation


def new_kernel(st: object, key: object, covered: Callable[[object], bool],
               make: Callable[[object], object]) -> object | None:
    """The station ``st``'s new kernel (``make(st)``) when ``covered(key)`` holds for what
    it steps (``key``: its model or its law), else None; asked once per key (a key
    found not covered is kept as ``st._uncovered``)."""
    if st._uncovered is key:
        return None
    if not covered(key):
        st._uncovered = key
        return None
    st._kernel = make(st)
    return st._kernel


class PlantKernel:
    """The compiled step of a PlantStation ``st`` whose model ``plant_covered`` says it
    covers (no faults, the amplifiers on: the station asks before each step)."""

    def __init__(self, st: PlantStation) -> None:
        self.model = st.model
        self.overcurrent = st.overcurrent
        self.PP = pk.constants(st.dt, int(round(st.dt * 1e9)), st)
        self.VL = pk.voltage_limits(st)
        self.modal = pk.modal(st)
        self.flexible = type(st.model) is FlexiblePlant
        self.S = np.array(st.s, dtype=float)
        self.V = np.zeros(10)
        self.OC = np.zeros(10)
        self.CI = np.zeros(ly.N_CI, dtype=np.int64)
        self.row = np.zeros(ly.N_OUT)
        self.n = len(st.outputs()[0])          # joints of the state topic
        self._s = None                         # the state last handed to the station
        self.entered = False

    def warm(self) -> None:
        """One throw-away call: the kernel compiled or loaded from numba's cache now, not
        inside the first steps of a run."""
        c, q, load, loaded = self.model._kernel_args()
        lk.plant_block(self.S.copy(), self.V.copy(), self.OC.copy(), self.CI.copy(), self.PP,
                       c, q, load, loaded, self.VL, *self.modal, self.row.copy())

    def enter(self, st: PlantStation) -> None:
        self.S[:] = st.s
        oc = self.overcurrent
        self.OC[:] = oc.count if oc is not None else 0.0
        self.CI[:ly.CI_NOISE_POS] = st.k, st.contacts, st.last_contact
        self._s = st.s
        self.entered = True

    def leave(self, st: PlantStation) -> None:
        """The over-current counts back into the station's OverCurrent."""
        if self.entered and self.overcurrent is not None:
            self.overcurrent.count = self.OC.tolist()
        self.entered = False

    def step(self, st: PlantStation) -> bool:
        """Step k -> k + 1 with the station's voltages; False when it is the station's
        (nothing changed)."""
        if not self.entered or st.s is not self._s:
            self.enter(st)
        self.V[:] = st.v
        c, q, load, loaded = st.model._kernel_args()
        if not lk.plant_block(self.S, self.V, self.OC, self.CI, self.PP, c, q, load, loaded,
                              self.VL, *self.modal, self.row):
            return False
        st.s = self._s = self.S.copy() if self.flexible else self.S.tolist()
        CI = self.CI.tolist()
        st.k, st.contacts = CI[ly.CI_K], CI[ly.CI_CONTACTS]
        st.last_contact = CI[ly.CI_LAST_CONTACT]
        r, n = self.row[:ly.O_CUR + 10].tolist(), self.n     # one conversion, then slices
        st._out = (r[ly.O_POS:ly.O_POS + n], r[ly.O_VEL:ly.O_VEL + n],
                   r[ly.O_CUR:ly.O_CUR + 10])
        st._out_k = CI[ly.CI_K]
        return True


class SensorKernel:
    """The compiled measurement of a SensorStation ``st`` whose probes ``banks_covered``
    says it covers (its faults stay the station's, applied after)."""

    def __init__(self, st: SensorStation) -> None:
        sm = self.model = st.model
        self.keyphasor = st.keyphasor
        self.PP = pk.constants(0.0, 0, sm=sm)    # sense reads only the probes' part
        self.BP = pk.bank_effects(sm)
        self.nm = 1 if st.flexible else 0
        self.row = np.zeros(ly.N_OUT)
        self.CI = np.zeros(ly.N_CI, dtype=np.int64)
        self.n_in, self.IN = 0, None               # the inputs' length, and their array
        self.entered = False

    def warm(self) -> None:
        """One throw-away call (see PlantKernel.warm)."""
        lk.sense_in(np.zeros(22), 6, self.row.copy(), 0.0, self.PP, self.BP, np.zeros((1, 5)),
                    np.zeros((1, 10)), self.CI.copy(), np.zeros(9), self.nm)

    def enter(self) -> None:
        self.KP = pk.keyphasor_row(self.keyphasor)
        self.NP, self.NC = pk.noise_rows(self.model.pos), pk.noise_rows(self.model.cur)
        self.CI[ly.CI_NOISE_POS] = self.CI[ly.CI_NOISE_CUR] = 0
        self.entered = True

    def leave(self) -> None:
        """The keyphasor's marks and the unused noise back into their objects."""
        if self.entered:
            pk.keyphasor_restore(self.keyphasor, self.KP)
            pk.noise_restore(self.model.pos, self.NP[self.CI[ly.CI_NOISE_POS]:])
            pk.noise_restore(self.model.cur, self.NC[self.CI[ly.CI_NOISE_CUR]:])
        self.entered = False

    def measure(self, t: float, p: Sequence[float], v: Sequence[float],
                cur: Sequence[float]
               ) -> tuple[list[float], list[float], list[float], tuple[float, float]]:
        """(position, velocity, current, keyphasor) at time t [s] from the state topic's
        ``p``, ``v`` and the coil currents ``cur`` (SensorStation.measure's)."""
        if not self.entered:
            self.enter()
        CI, row = self.CI, self.row
        ip, ic = ly.CI_NOISE_POS, ly.CI_NOISE_CUR
        if CI[ip] >= len(self.NP):
            self.NP, CI[ip] = pk.noise_more(self.model.pos, self.NP[CI[ip]:], 1), 0
        if CI[ic] >= len(self.NC):
            self.NC, CI[ic] = pk.noise_more(self.model.cur, self.NC[CI[ic]:], 1), 0
        n = len(p)
        if n != self.n_in:
            self.n_in, self.IN = n, np.zeros(2 * n + 10)
        self.IN[:] = [*p, *v, *cur]                # one conversion of the three
        lk.sense_in(self.IN, n, row, t, self.PP, self.BP, self.NP, self.NC, CI, self.KP,
                    self.nm)
        r = row[ly.O_KEY:ly.O_MVEL + 5].tolist()   # one conversion, then slices
        o = ly.O_KEY
        return (r[ly.O_MPOS - o:ly.O_MPOS - o + 5], r[ly.O_MVEL - o:ly.O_MVEL - o + 5],
                r[ly.O_MCUR - o:ly.O_MCUR - o + 10], (r[0], r[1]))


class ControllerKernel:
    """The compiled step of a ControllerStation ``st`` whose law ``law_covered`` says it
    covers (halted, tripped or keyed steps are the station's: it asks). ``injected``:
    the sweep's (d, f, e) of the last step it took, or None."""

    def __init__(self, st: ControllerStation) -> None:
        self.law, self.protect = st.law, st.protect
        self.ci, self.a0 = (0, 0) if st.axial else (1, 1)
        self.n = 2 if st.axial else 8
        law, ci = st.law, self.ci
        self.n_sec = max(1, pk.lti_sections(law))
        self.CTL = np.full(2, -1.0)
        self.CTL[ci] = st.stop_at
        self.RULES = np.zeros((2, N_RULES))
        if st.protect is not None:
            self.RULES[ci] = pk.rules_row(st.protect)
        self.LAW = np.zeros(2, dtype=np.int64)
        self.LG = np.zeros((2, N_LG))
        self.SOS = np.zeros((2, self.n_sec, 6))
        self.FO = np.zeros((2, 5), dtype=np.int64)
        if type(law) is LtiLaw:
            self.LAW[ci] = 1
            self.LG[ci], self.SOS[ci], self.FO[ci] = pk.lti_arrays(law, self.n_sec)
        self.PR = np.zeros((2, N_PROTECT))
        self.AX = np.zeros((5, N_STATE))
        self.GA = np.zeros((5, N_CONST))
        self.LS = np.zeros((2, self.n_sec, 2))
        self.CI = np.zeros(ly.N_CI, dtype=np.int64)
        self.row = np.zeros(ly.N_OUT)
        self.IJ, self.IG = self._sweep(st)
        self.injected = None
        self.entered = False

    def _sweep(self, st: ControllerStation) -> tuple[np.ndarray, np.ndarray]:
        """(IJ, IG): the station's sweep and its guard's state in row ci, zeros (no sweep)
        in the other."""
        ij, ig = pk.injection_rows([st])[0], pk.guard_rows([st])[0]
        IJ, IG = np.zeros((2, len(ij))), np.zeros((2, len(ig)))
        IJ[self.ci], IG[self.ci] = ij, ig
        return IJ, IG

    def warm(self, st: ControllerStation) -> None:
        """One throw-away call (see PlantKernel.warm) on the station's state packed."""
        self.enter(st)
        self.entered = False
        lk.control_step(self.ci, self.row.copy(), -1.0, self.CTL, self.PR.copy(), self.RULES,
                        self.AX.copy(), self.GA.copy(), self.LAW, self.LG, self.SOS, self.FO,
                        self.LS.copy(), self.CI.copy(), self.IJ, self.IG.copy())

    def enter(self, st: ControllerStation) -> None:
        if self.protect is not None:
            self.PR[self.ci] = pk.protect_row(self.protect)
        pk.law_enter(self.law, self.a0, self.ci, self.AX, self.GA, self.LS, self.n_sec)
        self.CI[ly.CI_SATURATED + self.ci] = st.saturated_steps
        self.IJ, self.IG = self._sweep(st)      # a sweep stopped by the station has none
        self.st = st
        self.entered = True

    def leave(self) -> None:
        """The law's and the trip rules' state back into their objects."""
        if self.entered:
            if self.protect is not None:
                pk.protect_restore(self.protect, self.PR[self.ci])
            pk.law_restore(self.law, self.a0, self.ci, self.AX, self.LS)
            pk.guard_restore(self.st, self.IG[self.ci])
        self.entered = False

    def step(self, st: ControllerStation, t: float,
             positions: Sequence[float]) -> list[float] | None:
        """The voltages at time t [s] from the measured ``positions`` (five axes), or None
        when the step is the station's (nothing changed)."""
        if not self.entered:
            self.enter(st)
        row = self.row
        row[ly.O_MPOS:ly.O_MPOS + 5] = positions[:5]
        self.CTL[self.ci] = st.stop_at          # a live fault.stop_at sets it on the station
        if not lk.control_step(self.ci, row, t, self.CTL, self.PR, self.RULES, self.AX,
                               self.GA, self.LAW, self.LG, self.SOS, self.FO, self.LS,
                               self.CI, self.IJ, self.IG):
            return None
        st.saturated_steps = int(self.CI[ly.CI_SATURATED + self.ci])
        self.injected = tuple(row[ly.O_INJ:ly.O_INJ + 3].tolist()) \
            if row[ly.O_INJ_ON] != 0.0 else None
        o = ly.O_VOLT + 2 * self.a0
        return row[o:o + self.n].tolist()
