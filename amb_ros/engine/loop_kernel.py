"""The core engine's step compiled whole (numba, cached on disk like ``model.kernels``):
plant (the rigid rotor or the flexible one), probes, keyphasor, both laws (cascade, PID,
three-loop or lti) with their trip rules, the amplifiers' over-current watch, for a
block of steps at once (``loop_block``), made of one function per station:
``plant_outputs`` and ``plant_advance`` (``plant_block`` both), ``sense`` (``sense_in``),
``control`` (``control_step``). The loop nodes step their stations through those same functions
(``engine.station_kernels``), one station and one step per call.

It calls the very functions the Python stations it stands in for call
(``PlantStation.advance`` and ``outputs``, ``SensorStation.measure``,
``ControllerStation.step`` with ``PerAxisCascade`` or ``LtiLaw``, ``Protection.check``,
``OverCurrent.check``, ``Keyphasor.measure``: docs/architecture.md lists them), so the
Python run is the same source: the test runs both and compares the bags byte for byte.
It covers only the steps where nothing happens that a station reports: any step at which
a trip rule fires, a law gives a non-finite voltage, the state leaves its bounds or a
controller halts is left undone (every array as it was before the step) for the stations
to take. What it does not cover at all (faults after their onset, the contact model,
other laws, unbalance control, filtered or delayed probes) ``engine.fused.covers`` names, and
the stations run it.

Arrays (filled and read by ``engine.packing``): ``S`` the plant state (21), ``V`` the
coil voltages held (10), ``OC`` the over-current counts (10); the step's OUT row, the
constants PP, VL, BP, LG and the counters CI laid out in ``engine.layout``; the rows of
the stations' own objects, each the very row the Python station keeps and named where
it lives: KP the keyphasor's (``model.sensors.keyphasor_measure``), PR and RULES each
controller's trip rules (``control.protection.protect_check``; R_ACTIVE 0: none), AX and
GA each axis's state and constants (``analysis.cascade.ramp_next``,
``cascade_update``).
"""
from __future__ import annotations

import math

import numpy as np

from amb_ros.analysis.cascade import A_LAW_SATURATED, A_SATURATED, cascade_update
from amb_ros.control.injection import (GUARD_OK, IJ_CH, IJ_ON, injection_guard,
                                       injection_sample)
from amb_ros.control.lti import lti_update
from amb_ros.control.protection import (R_ACTIVE, TRIP_NONE, overcurrent_check,
                                        protect_check)
from amb_ros.engine.layout import (O_POS, O_VEL, O_CUR, O_KEY, O_MCUR, O_VOLT, O_MPOS, O_MVEL,
                                   O_INJ, O_INJ_ON,
                                   PP_DT, PP_DT_NS, PP_SUBSTEPS, PP_C_A, PP_C_R, PP_E, PP_CLAMP,
                                   PP_BOUND, PP_SPEED, PP_RATE, PP_SPIN_START, PP_OC_LIMIT,
                                   PP_OC_SAMPLES, PP_INTERP, PP_FA, PP_FB, CI_K, CI_CONTACTS,
                                   CI_LAST_CONTACT, CI_NOISE_POS, CI_NOISE_CUR, CI_SATURATED,
                                   B_POS, B_VEL, B_CUR, VL_LO, VL_HI)
from amb_ros.jit import cache_ready as jit_cache_ready
from amb_ros.jit import compiled
from amb_ros.model.kernels import flexible_at, flexible_project, flexible_rk4, rigid_rk4
from amb_ros.model.rigid import coil_currents, rigid_project
from amb_ros.model.rotor import spin_at
from amb_ros.model.sensors import (F_IDEAL, F_NOISE, channel_back, channel_front,
                                    keyphasor_measure, runout_at)

TWO_PI = 2.0 * math.pi
DONE, STOPPED = 0, 1          # the block ran to its end; a step was left to the stations


@compiled
def _bank(x, F, theta, noise, use_noise):
    """ChannelBank.apply of one channel without the probe's dynamics (F its effects)."""
    if F[F_IDEAL] != 0.0:
        return x
    return channel_back(channel_front(x, F, runout_at(F, theta)), F, noise, use_noise)


@compiled
def _view(S, nm, rows, velocity):
    """The bearing (rows = Pb) or probe (Ps) planes of a flexible rotor's state, or the
    rigid rotor's bearing planes (nm = 0)."""
    if nm == 0:
        o = 5 if velocity else 0
        return S[o:o + 5].copy()
    return flexible_at(S, rows, nm, velocity)


@compiled
def plant_outputs(S: np.ndarray, k: int, PP: np.ndarray, c: np.ndarray, nm: int, Pb: np.ndarray,
                  Ps: np.ndarray, row: np.ndarray) -> None:
    """PlantStation.outputs of step k into row[O_POS:O_CUR + 10]: the bearing planes, the
    shaft angle and speed, a flexible rotor's probe planes; the coil currents."""
    ns_ = S.shape[0]
    om = spin_at(k * PP[PP_DT], PP[PP_SPEED], PP[PP_RATE], PP[PP_SPIN_START])[0]
    pos, vel = _view(S, nm, Pb, False), _view(S, nm, Pb, True)
    for j in range(5):
        row[O_POS + j] = pos[j]
        row[O_VEL + j] = vel[j]
    row[O_POS + 5] = S[ns_ - 1] % TWO_PI
    row[O_VEL + 5] = om
    if nm:
        ppos, pvel = _view(S, nm, Ps, False), _view(S, nm, Ps, True)
        for j in range(1, 5):
            row[O_POS + 5 + j] = ppos[j]
            row[O_VEL + 5 + j] = pvel[j]
    coil_currents(S, pos, 2 + 4 * nm if nm else 10, c, row, O_CUR)


@compiled
def plant_advance(S: np.ndarray, V: np.ndarray, OC: np.ndarray, CI: np.ndarray, PP: np.ndarray,
                  c: np.ndarray, q: np.ndarray, load: np.ndarray, loaded: bool, VL: np.ndarray,
                  nm: int, Pb: np.ndarray, Pinv: np.ndarray, gv: np.ndarray, G: np.ndarray,
                  Kd: np.ndarray, Cd: np.ndarray) -> bool:
    """PlantStation.advance without faults, the amplifiers on: the voltages V held (clipped)
    over step k = CI[CI_K] -> k + 1, the contacts counted (CI_CONTACTS, CI_LAST_CONTACT),
    the over-current counts OC. False when the step is one the station must take (the
    state non-finite or beyond the velocity bound, an over-current trip): S, OC and CI are
    then changed, and the caller puts them back."""
    k = CI[CI_K]
    dt, substeps = PP[PP_DT], int(PP[PP_SUBSTEPS])
    h = dt / substeps
    bound = PP[PP_BOUND]
    ns_ = S.shape[0]
    vc = np.empty(10)
    w = np.empty(6)
    for j in range(10):
        lo, hi = VL[VL_LO, j], VL[VL_HI, j]
        x = V[j]
        vc[j] = lo if x < lo else hi if x > hi else x
    touched = False
    t0 = k * dt
    for j in range(substeps):
        tj = t0 + j * h
        w[0], w[1] = spin_at(tj, PP[PP_SPEED], PP[PP_RATE], PP[PP_SPIN_START])
        w[2], w[3] = spin_at(tj + 0.5 * h, PP[PP_SPEED], PP[PP_RATE], PP[PP_SPIN_START])
        w[4], w[5] = spin_at(tj + h, PP[PP_SPEED], PP[PP_RATE], PP[PP_SPIN_START])
        if nm:
            x = flexible_rk4(S, vc, h, w, c, q, load, loaded, Pb, gv, G, Kd, Cd, nm)
            c0, c1, c2 = flexible_project(x, nm, Pb, Pinv, PP[PP_C_A], PP[PP_C_R], PP[PP_E],
                                          PP[PP_CLAMP] != 0.0)
        else:
            x = rigid_rk4(S, vc, h, w, c, q, load, loaded)
            c0, c1, c2 = rigid_project(x, PP[PP_C_A], PP[PP_E], PP[PP_C_R], PP[PP_E],
                                       PP[PP_CLAMP] != 0.0)
        S[:] = x
        touched = touched or c0 or c1 or c2
    if touched:
        CI[CI_CONTACTS] += 1
        CI[CI_LAST_CONTACT] = k + 1
    CI[CI_K] = k + 1
    tot = 0.0
    for j in range(ns_):
        tot += S[j]
    vel = _view(S, nm, Pb, True)
    vmax, vmin = vel[0], vel[0]
    for j in range(1, 5):
        vmax, vmin = max(vmax, vel[j]), min(vmin, vel[j])
    if tot - tot != 0.0 or vmax > bound or vmin < -bound:
        return False
    ok = True
    if PP[PP_OC_LIMIT] > 0.0:
        cur = np.empty(10)
        coil_currents(S, _view(S, nm, Pb, False), 2 + 4 * nm if nm else 10, c, cur, 0)
        ok = overcurrent_check(OC, cur, PP[PP_OC_LIMIT], PP[PP_OC_SAMPLES]) < 0
    return ok


@compiled
def plant_block(S: np.ndarray, V: np.ndarray, OC: np.ndarray, CI: np.ndarray, PP: np.ndarray,
                c: np.ndarray, q: np.ndarray, load: np.ndarray, loaded: bool, VL: np.ndarray,
                nm: int, Pb: np.ndarray, Ps: np.ndarray, Pinv: np.ndarray, gv: np.ndarray,
                G: np.ndarray, Kd: np.ndarray, Cd: np.ndarray, row: np.ndarray) -> bool:
    """``plant_advance`` and, when it went through, ``plant_outputs`` of the new step into
    ``row``: the plant station's compiled step (engine.station_kernels). False, with S,
    OC and CI as they were, when the step is the station's."""
    S0, OC0, CI0 = S.copy(), OC.copy(), CI.copy()
    if not plant_advance(S, V, OC, CI, PP, c, q, load, loaded, VL, nm, Pb, Pinv, gv, G,
                         Kd, Cd):
        S[:], OC[:], CI[:] = S0, OC0, CI0
        return False
    plant_outputs(S, CI[CI_K], PP, c, nm, Pb, Ps, row)
    return True


@compiled
def sense(row: np.ndarray, t: float, PP: np.ndarray, BP: np.ndarray, NP: np.ndarray,
          NC: np.ndarray, CI: np.ndarray, KP: np.ndarray, nm: int) -> None:
    """SensorStation.measure of the state and coil currents in ``row`` (plant_outputs) at
    time t: the probes' truth (a flexible rotor's own probe planes), the planes, the
    banks with the noise rows NP[CI[CI_NOISE_POS]], NC[CI[CI_NOISE_CUR]] (the counters
    moved on), the keyphasor (KP), into row's measured blocks and O_KEY."""
    vals = np.empty(20)
    src = 5 if nm else 0                 # joints 6..9, or the bearing planes 1..4
    vals[0], vals[10] = row[O_POS], row[O_VEL]
    for j in range(1, 5):
        vals[j], vals[10 + j] = row[O_POS + src + j], row[O_VEL + src + j]
    if PP[PP_INTERP] != 0.0:
        fa, fb = PP[PP_FA], PP[PP_FB]
        for d in (0, 10):
            xa, ya, xb, yb = vals[d + 1], vals[d + 2], vals[d + 3], vals[d + 4]
            vals[d + 1], vals[d + 2] = xa + fa * (xb - xa), ya + fa * (yb - ya)
            vals[d + 3], vals[d + 4] = xa + fb * (xb - xa), ya + fb * (yb - ya)
    theta = row[O_POS + 5]
    noisy_p = BP[B_POS, F_NOISE] != 0.0 and BP[B_POS, F_IDEAL] == 0.0
    noisy_c = BP[B_CUR, F_NOISE] != 0.0 and BP[B_CUR, F_IDEAL] == 0.0
    rp, rc = CI[CI_NOISE_POS], CI[CI_NOISE_CUR]
    for j in range(5):
        row[O_MPOS + j] = _bank(vals[j], BP[B_POS], theta, NP[rp, j] if noisy_p else 0.0,
                                noisy_p)
        row[O_MVEL + j] = _bank(vals[10 + j], BP[B_VEL], 0.0, 0.0, False)
    for j in range(10):
        row[O_MCUR + j] = _bank(row[O_CUR + j], BP[B_CUR], 0.0, NC[rc, j] if noisy_c else 0.0,
                                noisy_c)
    if noisy_p:
        CI[CI_NOISE_POS] = rp + 1
    if noisy_c:
        CI[CI_NOISE_CUR] = rc + 1
    row[O_KEY], row[O_KEY + 1] = keyphasor_measure(KP, t, theta)


@compiled
def sense_in(IN: np.ndarray, n: int, row: np.ndarray, t: float, PP: np.ndarray, BP: np.ndarray,
             NP: np.ndarray, NC: np.ndarray, CI: np.ndarray, KP: np.ndarray, nm: int) -> None:
    """``sense`` of the state topic's n positions, n velocities and the ten coil currents
    in ``IN`` (one array: the sensor station's compiled step, engine.station_kernels)."""
    for j in range(n):
        row[O_POS + j] = IN[j]
        row[O_VEL + j] = IN[n + j]
    for j in range(10):
        row[O_CUR + j] = IN[2 * n + j]
    sense(row, t, PP, BP, NP, NC, CI, KP, nm)


@compiled
def control(ci: int, row: np.ndarray, t: float, CTL: np.ndarray, PR: np.ndarray, RULES: np.ndarray,
            AX: np.ndarray, GA: np.ndarray, LAW: np.ndarray, LG: np.ndarray, SOS: np.ndarray,
            FO: np.ndarray, LS: np.ndarray, CI: np.ndarray, IJ: np.ndarray,
            IG: np.ndarray) -> bool:
    """ControllerStation.step of controller ci (0 the axial, 1 the radial) at time t from
    the measured positions in ``row``: the trip rules, the sweep's sine added at the law's
    input (IJ[ci], control.injection; row's O_INJ block), the law, the voltages into row's
    O_VOLT block, the saturated steps (CI[CI_SATURATED + ci]) counted, the sweep's guard
    (IG[ci]). False when the step is one the station must take (halted, a rule trips,
    non-finite voltages, the guard stops the sweep): the arrays are then changed, and
    the caller puts them back."""
    if 0.0 <= CTL[ci] <= t:
        return False
    mp = row[O_MPOS:O_MPOS + 5]
    if RULES[ci, R_ACTIVE] != 0.0 and protect_check(PR[ci], RULES[ci], mp)[0] != TRIP_NONE:
        return False
    sat = False
    a0, na = (0, 1) if ci == 0 else (1, 4)
    IJc = IJ[ci]
    f = 0.0
    injected = False
    law_in = mp
    if IJc[IJ_ON] != 0.0:
        i, d, f = injection_sample(IJc, t)
        if i >= 0:
            injected = True
            law_in = mp.copy()
            j = a0 + int(IJc[IJ_CH])
            law_in[j] += d
            row[O_INJ], row[O_INJ + 1], row[O_INJ + 2] = d, f, law_in[j]
            row[O_INJ_ON] = 1.0
    if LAW[ci] == 1:
        LSc = LS[ci]
        sat = lti_update(AX, GA, a0, na, law_in, LG[ci], SOS[ci], FO[ci], LSc,
                         np.empty((5, 4)), np.empty_like(LSc), np.empty_like(LSc), row,
                         O_VOLT + 2 * a0)
        AX[a0, A_LAW_SATURATED] = 1.0 if sat else 0.0
    else:
        for a in range(a0, a0 + na):
            vp, vm = cascade_update(AX[a], GA[a], law_in[a])
            sat = sat or AX[a, A_SATURATED] != 0.0
            row[O_VOLT + 2 * a], row[O_VOLT + 1 + 2 * a] = vp, vm
    if ci == 0:
        if not (math.isfinite(row[O_VOLT]) and math.isfinite(row[O_VOLT + 1])):
            return False
    else:
        x = 0.0
        for j in range(O_VOLT + 2, O_VOLT + 10):
            x += row[j]
        if x - x != 0.0:
            return False
    if sat:
        CI[CI_SATURATED + ci] += 1
    if injected and injection_guard(IJc, IG[ci], mp, a0, sat, f)[0] != GUARD_OK:
        return False
    return True


@compiled
def control_step(ci: int, row: np.ndarray, t: float, CTL: np.ndarray, PR: np.ndarray,
                 RULES: np.ndarray, AX: np.ndarray, GA: np.ndarray, LAW: np.ndarray,
                 LG: np.ndarray, SOS: np.ndarray, FO: np.ndarray, LS: np.ndarray,
                 CI: np.ndarray, IJ: np.ndarray, IG: np.ndarray) -> bool:
    """``control``: a controller station's compiled step (engine.station_kernels). False,
    with every array as it was, when the step is the station's."""
    PR0, AX0, LS0, CI0, IG0 = PR.copy(), AX.copy(), LS.copy(), CI.copy(), IG.copy()
    row[O_INJ_ON] = 0.0
    if control(ci, row, t, CTL, PR, RULES, AX, GA, LAW, LG, SOS, FO, LS, CI, IJ, IG):
        return True
    PR[:], AX[:], LS[:], CI[:], IG[:] = PR0, AX0, LS0, CI0, IG0
    return False


@compiled
def loop_block(n: int, S: np.ndarray, V: np.ndarray, OC: np.ndarray, CI: np.ndarray,
               KP: np.ndarray, PR: np.ndarray, AX: np.ndarray, OUT: np.ndarray, PP: np.ndarray,
               c: np.ndarray, q: np.ndarray, load: np.ndarray, loaded: bool, VL: np.ndarray,
               BP: np.ndarray, NP: np.ndarray, NC: np.ndarray, RULES: np.ndarray, GA: np.ndarray,
               CTL: np.ndarray, LAW: np.ndarray, LG: np.ndarray, SOS: np.ndarray, FO: np.ndarray,
               LS: np.ndarray, IJ: np.ndarray, IG: np.ndarray, nm: int, Pb: np.ndarray,
               Ps: np.ndarray, Pinv: np.ndarray, gv: np.ndarray, G: np.ndarray, Kd: np.ndarray,
               Cd: np.ndarray) -> tuple[int, int]:
    """Up to ``n`` steps from step CI[CI_K]; returns (steps done, DONE or STOPPED).

    PP, VL, BP: the plant's and probes' constants, the amplifiers' limits and the banks'
    effects (``engine.layout``); c, q, load, loaded: the plant kernels'
    (model.kernels); NP, NC the banks' noise rows (position, current) from rows
    CI[CI_NOISE_POS], CI[CI_NOISE_CUR]; RULES the two controllers' trip rules; GA the
    axes' constants; CTL: each controller's stop_at (axial, radial). LAW: each
    controller's law (0 the cascade, 1 lti: LG, SOS, FO, LS its rows, see
    ``control.lti.lti_update``; LS is state). IJ, IG: each controller's sweep and its
    guard's state (control.injection; IJ_ON 0: none). A flexible rotor of ``nm`` modes:
    Pb, Ps its bearing and probe rows, Pinv the rigid columns of Pb inverted, gv, G, Kd, Cd
    (FlexiblePlant.modal_args; flat rows, model.modal); nm = 0: the rigid rotor (those unused)."""
    dt_ns = np.int64(PP[PP_DT_NS])
    for i in range(n):
        k = CI[CI_K]
        S0, V0, OC0, CI0 = S.copy(), V.copy(), OC.copy(), CI.copy()
        KP0, PR0, AX0, LS0 = KP.copy(), PR.copy(), AX.copy(), LS.copy()
        IG0 = IG.copy()
        ns = k * dt_ns
        t = ns * 1e-9
        row = OUT[i]
        plant_outputs(S, k, PP, c, nm, Pb, Ps, row)
        sense(row, t, PP, BP, NP, NC, CI, KP, nm)
        row[O_INJ_ON] = 0.0
        undo = False
        for ci in range(2):
            if not control(ci, row, t, CTL, PR, RULES, AX, GA, LAW, LG, SOS, FO, LS, CI, IJ,
                           IG):
                undo = True
                break
        if not undo:
            for j in range(10):
                V[j] = row[O_VOLT + j]
            undo = not plant_advance(S, V, OC, CI, PP, c, q, load, loaded, VL, nm, Pb, Pinv,
                                     gv, G, Kd, Cd)
        if undo:
            S[:], V[:], OC[:], CI[:] = S0, V0, OC0, CI0
            KP[:], PR[:], AX[:], LS[:], IG[:] = KP0, PR0, AX0, LS0, IG0
            return i, STOPPED
    return n, DONE


def cache_ready() -> bool:
    """False when ``loop_block`` or one of the stations' steps (``plant_block``,
    ``sense_in``, ``control_step``) has no up-to-date entry in numba's disk cache yet
    (its first call then compiles it: about a minute on a small machine, once). Asked as
    numba asks when it loads: the index's source stamp (numba's hash of this file, not
    its modification time, which a checkout changes alone) against this file's
    (``jit.cache_ready``)."""
    return jit_cache_ready((loop_block, plant_block, sense_in, control_step))


def columns(n_joints: int) -> dict:
    """{topic key: (position, velocity, effort)} column spans of an OUT row, each
    (start, end) or None, as ``engine.core.CoreStack`` records them; ``n_joints``: the
    state topic's joints."""
    return {'state': ((O_POS, O_POS + n_joints), (O_VEL, O_VEL + n_joints), None),
            'coil_current': (None, None, (O_CUR, O_CUR + 10)),
            'keyphasor': ((O_KEY, O_KEY + 1), (O_KEY + 1, O_KEY + 2), None),
            'sensor_current': (None, None, (O_MCUR, O_MCUR + 10)),
            'sensor_position': ((O_MPOS, O_MPOS + 5), (O_MVEL, O_MVEL + 5), None),
            'axial_voltage': (None, None, (O_VOLT, O_VOLT + 2)),
            'radial_voltage': (None, None, (O_VOLT + 2, O_VOLT + 10))}
