"""The stations' state and constants as ``loop_kernel``'s arrays, and back: one packing
for the core engine's compiled step (``engine.fused``) and the loop nodes' compiled
stations (``engine.station_kernels``). The layouts are ``loop_kernel``'s (its module
docstring); every ``*_row`` here has its ``*_restore``.
"""
from __future__ import annotations


from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from amb_ros.analysis.cascade import A_LAW_SATURATED
from amb_ros.control.injection import N_IG, N_IJ
from amb_ros.control.cascade_axis import CascadeAxis
from amb_ros.control.laws import PerAxisCascade
from amb_ros.control.lti import N_SOS, LtiLaw
from amb_ros.engine import layout as ly
from amb_ros.model.flexible import FlexiblePlant
from amb_ros.model.plant import NonlinearPlant
from amb_ros.model.sensors import N_EFFECTS, NOISE_BLOCK, SensorModel

if TYPE_CHECKING:
    from amb_ros.control.laws import Law
    from amb_ros.control.protection import Protection
    from amb_ros.engine.controller_station import ControllerStation
    from amb_ros.engine.plant_station import PlantStation
    from amb_ros.model.sensors import ChannelBank, Keyphasor


# ---------------------------------------------------------------------- what is covered
def plant_covered(pl: PlantStation) -> bool:
    """Whether the compiled step covers the PlantStation ``pl``'s model: the rigid or
    the flexible rotor on its compiled kernel, without the contact model or an open
    coil (its faults and trips are the caller's to judge)."""
    from amb_ros.model import kernels
    m = pl.model
    return kernels.available() and type(m) in (NonlinearPlant, FlexiblePlant) and \
        m.kernels is not None and m.contact is None and not m.open_coils


def banks_covered(sm: object) -> bool:
    """Whether the compiled step covers the probes of the SensorModel ``sm``: none with
    bandwidth or delay."""
    return type(sm) is SensorModel and all(b.ideal or not (b.fx.bandwidth or b.fx.delay)
                                           for b in (sm.pos, sm.vel, sm.cur))


def law_covered(law: Law) -> bool:
    """Whether the compiled step covers the law: the cascade (PID, three-loop) on its own
    axes, or an lti law with a filter per axis."""
    return type(law) is LtiLaw and len(law.filters) == law.n or \
        type(law) is PerAxisCascade and all(type(a) is CascadeAxis for a in law.axes)


# ---------------------------------------------------------------------- constants
def constants(dt: float, dt_ns: int, pl: PlantStation | None = None,
              sm: SensorModel | None = None) -> np.ndarray:
    """PP (loop_block's docstring): the plant's part from the PlantStation ``pl`` and the
    probes' interpolation from the SensorModel ``sm``, each left 0 when not given."""
    PP = np.zeros(ly.N_PP)
    PP[ly.PP_DT], PP[ly.PP_DT_NS], PP[ly.PP_SUBSTEPS] = dt, dt_ns, 1.0
    if pl is not None:
        m = pl.model
        sp = m.p.spin
        oc = pl.overcurrent
        PP[ly.PP_SUBSTEPS] = pl.substeps
        PP[ly.PP_C_A], PP[ly.PP_C_R], PP[ly.PP_E] = m.c_a, m.c_r, m.e
        PP[ly.PP_CLAMP], PP[ly.PP_BOUND] = float(m.clamp), pl.bound_velocity
        PP[ly.PP_SPEED], PP[ly.PP_RATE], PP[ly.PP_SPIN_START] = sp.speed, sp.rate, sp.start
        if oc is not None:
            PP[ly.PP_OC_LIMIT], PP[ly.PP_OC_SAMPLES] = oc.limit, oc.n
    if sm is not None and sm.interp is not None:
        PP[ly.PP_INTERP], PP[ly.PP_FA], PP[ly.PP_FB] = 1.0, sm.interp[0], sm.interp[1]
    return PP


def voltage_limits(pl: PlantStation) -> np.ndarray:
    """VL (2, 10): the amplifiers' lowest and highest voltages."""
    VL = np.zeros((2, 10))
    VL[ly.VL_LO], VL[ly.VL_HI] = pl.model.v_lo, pl.model.v_hi
    return VL


def modal(pl: PlantStation) -> tuple:
    """(nm, Pb, Ps, Pinv, gv, G, Kd, Cd) of a flexible rotor (FlexiblePlant.modal_args and
    .flat: model.modal's flat rows),
    or the rigid rotor's placeholders (nm = 0)."""
    m = pl.model
    if type(m) is FlexiblePlant:
        Pb, gv, G, Kd, Cd = m.modal_args()
        return (m.nm, Pb, m.flat['Ps'], m.flat['Pinv'], gv, G, Kd, Cd)
    z = np.zeros(2)
    return (0, z, z, np.zeros(4), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1))


def bank_effects(sm: SensorModel) -> np.ndarray:
    """BP (3, N_EFFECTS): the position, velocity and current banks' effects (``F``)."""
    BP = np.zeros((3, N_EFFECTS))
    BP[ly.B_POS], BP[ly.B_VEL], BP[ly.B_CUR] = sm.pos.F, sm.vel.F, sm.cur.F
    return BP


def rules_row(pr: Protection) -> np.ndarray:
    """A RULES row of a Protection (its ``R``)."""
    return np.array(pr.R)


# ---------------------------------------------------------------------- state
def protect_row(pr: Protection) -> np.ndarray:
    """A PR row of a Protection's state (its ``P``)."""
    return np.array(pr.P)


def protect_restore(pr: Protection, P: np.ndarray) -> None:
    pr.P[:] = P.tolist()


def keyphasor_row(kp: Keyphasor) -> np.ndarray:
    """KP: a Keyphasor's state row."""
    return np.array(kp.K)


def keyphasor_restore(kp: Keyphasor, KP: np.ndarray) -> None:
    kp.K[:] = KP.tolist()


def noise_rows(b: ChannelBank) -> np.ndarray:
    """A bank's noise rows still to hand out, in the order it hands them out."""
    return np.array(b.noise[::-1], dtype=float).reshape(-1, b.n)


def noise_more(b: ChannelBank, rows: np.ndarray, n: int) -> np.ndarray:
    """``rows`` grown to at least n rows, drawn as the bank draws them (None: a bank
    without noise, which needs a row of zeros)."""
    if b.ideal or not b.fx.noise:
        return np.zeros((1, b.n))
    while len(rows) < n:
        rows = np.concatenate([rows, b.rng.normal(0.0, b.fx.noise, (NOISE_BLOCK, b.n))])
    return rows


def noise_restore(b: ChannelBank, rows: np.ndarray) -> None:
    if not b.ideal and b.fx.noise:
        b.noise = rows[::-1].tolist()


def injection_rows(stations: Sequence[ControllerStation]) -> np.ndarray:
    """IJ (one row per ControllerStation): each one's sweep (its ``IJ``, control.injection)
    padded to the longest, zeros (IJ_ON 0) for one without a sweep in progress (its IJ is
    None: none configured, or stopped by its guard)."""
    rows = [c.IJ or [] for c in stations]
    IJ = np.zeros((len(stations), max([N_IJ] + [len(r) for r in rows])))
    for i, r in enumerate(rows):
        IJ[i, :len(r)] = r
    return IJ


def guard_rows(stations: Sequence[ControllerStation]) -> np.ndarray:
    """IG (one row per ControllerStation): each sweep's guard state (its ``IG``)."""
    IG = np.zeros((len(stations), N_IG))
    for i, c in enumerate(stations):
        if c.IG is not None:
            IG[i] = c.IG
    return IG


def guard_restore(c: ControllerStation, IG: np.ndarray) -> None:
    """A guard state row back into the ControllerStation ``c`` (while it sweeps)."""
    if c.IG is not None:
        c.IG[:] = IG.tolist()


def lti_arrays(law: LtiLaw, n_sections: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(LG, SOS, FO) of an LtiLaw (its rows), its sections padded to ``n_sections``."""
    SOS = np.zeros((n_sections, N_SOS))
    SOS[:len(law.SOS)] = law.SOS
    FO = np.zeros(5, dtype=np.int64)
    FO[:len(law.FO)] = law.FO
    return np.array(law.LG), SOS, FO


def lti_sections(law: Law) -> int:
    """The second-order sections of a law (0 for a cascade)."""
    return len(law.SOS) if type(law) is LtiLaw else 0


def lti_state(law: LtiLaw, n_sections: int) -> np.ndarray:
    """The sections' states of an LtiLaw (LS), padded to ``n_sections``."""
    LS = np.zeros((n_sections, 2))
    LS[:len(law.LS)] = law.LS
    return LS


def lti_restore(law: LtiLaw, LS: np.ndarray) -> None:
    """LS back into the LtiLaw's states (the lists its filters share)."""
    for row, new in zip(law.LS, LS.tolist()):
        row[0], row[1] = new


def law_axes(law: Law, a0: int) -> list[tuple[int, object]]:
    """(axis row, the CascadeAxis or an LtiLaw's SetpointRamp) of a law whose first axis
    is row a0."""
    items = law.ramps if type(law) is LtiLaw else law.axes
    return [(a0 + j, x) for j, x in enumerate(items)]


def law_enter(law: Law, a0: int, ci: int, AX: np.ndarray, GA: np.ndarray, LS: np.ndarray,
              n_sections: int) -> None:
    """A law's state and gains into AX, GA (its rows from a0) and LS[ci]: each axis's
    (a CascadeAxis's or an lti law's SetpointRamp's) rows ``A``, ``G`` as they are."""
    for a, ax in law_axes(law, a0):
        AX[a], GA[a] = ax.A, ax.G
    if type(law) is LtiLaw:
        LS[ci] = lti_state(law, n_sections)
        AX[a0, A_LAW_SATURATED] = float(law.saturated)


def law_restore(law: Law, a0: int, ci: int, AX: np.ndarray, LS: np.ndarray) -> None:
    """AX (its rows from a0) and LS[ci] back into the law."""
    for a, ax in law_axes(law, a0):
        ax.A[:] = AX[a].tolist()
    if type(law) is LtiLaw:
        lti_restore(law, LS[ci])
        law.saturated = bool(AX[a0, A_LAW_SATURATED])
    else:
        law.saturated = any(a.saturated for a in law.axes)
