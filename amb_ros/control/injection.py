"""The ISO 14839-3 stepped sine and its guard, written once for the controller station
(``engine.controller_station``) and the compiled loop (``engine.loop_kernel``).

A sweep is a row ``IJ`` of floats: which of the controller's axes gets the sine, when
the sweep starts, the dwell at each frequency, the guard's limits (the setpoints, the
largest orbit, the share of saturated steps allowed in one frequency's window), then
the amplitude of each frequency and the frequencies (``injection_row``). The guard's
state is a row ``IG``: the frequency of the window it counts, and the saturated steps
in it. The stations keep both as lists, the compiled loop as rows of its arrays.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

from amb_ros.jit import Row, jitable

# IJ, a sweep's row, each field named once
(IJ_ON, IJ_CH, IJ_START, IJ_DWELL, IJ_N, IJ_ORBIT, IJ_MAX_SAT, IJ_WINDOW,
 IJ_AXIAL) = range(9)
IJ_SP = 9                   # 4: the setpoints of the controller's axes (axial: 1) [m]
IJ_PLAN = 13                # n amplitudes [m], then the n frequencies [Hz]
N_IJ = IJ_PLAN              # the row's length without its plan
# IG, the guard's state: the frequency of the window it counts [Hz], its saturated steps
IG_F, IG_SAT = 0, 1
N_IG = 2
# what injection_guard returns first
GUARD_OK, GUARD_SATURATED, GUARD_ORBIT = range(3)


def injection_row(plan: tuple, setpoints: Sequence[float], max_orbit: float,
                  max_saturation: float, window: int, axial: bool) -> list[float]:
    """The row IJ of the sweep ``plan`` ((channel, amplitudes [m], frequencies [Hz],
    dwell [s], start [s]): stack.injection_plan, stack.safe_injection) guarded by
    ``max_orbit`` [m] from the ``setpoints`` and by ``max_saturation`` of the ``window``
    steps of each frequency."""
    j, amps, freqs, dwell, start = plan
    row = [0.0] * (IJ_PLAN + 2 * len(freqs))
    row[IJ_ON], row[IJ_CH], row[IJ_START], row[IJ_DWELL] = 1.0, float(j), start, dwell
    row[IJ_N], row[IJ_ORBIT], row[IJ_MAX_SAT] = float(len(freqs)), max_orbit, max_saturation
    row[IJ_WINDOW], row[IJ_AXIAL] = float(window), float(axial)
    row[IJ_SP:IJ_SP + len(setpoints)] = [float(s) for s in setpoints]
    row[IJ_PLAN:IJ_PLAN + len(freqs)] = [float(a) for a in amps]
    row[IJ_PLAN + len(freqs):] = [float(f) for f in freqs]
    return row


def guard_state() -> list[float]:
    """A guard's state row IG before its first step (no window yet)."""
    return [-1.0, 0.0]


@jitable
def injection_sample(IJ: Row, t: float) -> tuple[int, float, float]:
    """(i, d [m], f [Hz]) of the sweep IJ at time t [s]: the i-th frequency f and the
    sine d added to the measured position (ISO 14839-3); i = -1 outside the sweep."""
    n = int(IJ[IJ_N])
    dwell = IJ[IJ_DWELL]
    t = t - IJ[IJ_START]
    if 0.0 <= t < IJ[IJ_N] * dwell:
        i = min(int(t // dwell), n - 1)
        f = IJ[IJ_PLAN + n + i]
        return i, IJ[IJ_PLAN + i] * math.sin(2.0 * math.pi * f * (t - i * dwell)), f
    return -1, 0.0, 0.0


@jitable
def injection_guard(IJ: Row, IG: Row, measured: Row, a0: int, saturated: bool,
                    f: float) -> tuple[int, float]:
    """The sweep's own guard at a step of frequency f [Hz] whose law ``saturated``:
    (GUARD_OK, GUARD_SATURATED or GUARD_ORBIT, the window's saturated steps or the
    largest orbit [m]). ``measured``: the five axes' measured positions, the
    controller's from ``a0``. Too many saturated steps at one frequency, or a bearing
    beyond IJ_ORBIT from its setpoint, stop the sweep."""
    if f != IG[IG_F]:
        IG[IG_F] = f
        IG[IG_SAT] = 0.0
    if saturated:
        IG[IG_SAT] += 1.0
    if IG[IG_SAT] > IJ[IJ_MAX_SAT] * IJ[IJ_WINDOW]:
        return GUARD_SATURATED, IG[IG_SAT]
    if IJ[IJ_AXIAL] != 0.0:
        r = abs(measured[a0] - IJ[IJ_SP])
    else:
        r = 0.0
        for b in range(2):
            dx = measured[a0 + 2 * b] - IJ[IJ_SP + 2 * b]
            dy = measured[a0 + 2 * b + 1] - IJ[IJ_SP + 2 * b + 1]
            r = max(r, math.sqrt(dx * dx + dy * dy))
    if r > IJ[IJ_ORBIT]:
        return GUARD_ORBIT, r
    return GUARD_OK, r
