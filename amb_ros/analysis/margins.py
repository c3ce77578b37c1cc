"""The ISO 14839-3 margins of a closed sampled loop (an ``analysis.sensitivity.Loop``):
per axis, the peak of |S| on a log frequency grid refined at the loop's lightly
damped poles, its zone (A/B 3 = 9.5 dB, B/C 4 = 12 dB, C/D 5 = 14 dB by default;
parameters), and the gain margins (up and down) and phase margin of L = 1/S - 1.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, TypedDict

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from amb_ros.analysis.sensitivity import Loop
    from matplotlib.axes import Axes


# ------------------------------------------------------------------ margins

ZONE_LIMITS = (3.0, 4.0, 5.0)      # ISO 14839-3 peak |S| at the A/B, B/C, C/D boundaries
AXIS_NAMES = ('z', 'xa', 'ya', 'xb', 'yb')


class AxisMargin(TypedDict, total=False):
    """One axis's margins (``margins``): a typed record, the very row summary.json,
    /diagnostics and the speed map carry (so no conversion stands between the analysis
    and what it is printed as). An unstable loop's row has ``axis``, ``stable`` (False)
    and ``spectral_radius`` alone.

    Attributes
    ----------
    axis : str
        'z', 'xa', 'ya', 'xb' or 'yb'.
    stable : bool
        The loop's spectral radius below 1.
    peak : float
        Peak |S| (a ratio).
    peak_db : float
        20 log10 of it [dB].
    f_peak_hz : float
        Its frequency [Hz].
    gain_margin_db : float or None
        The gain increase to instability [dB] (None: no phase crossing above 1).
    gain_reduction_margin_db : float or None
        The gain decrease to instability [dB] (None: none below 1).
    phase_margin_deg : float or None
        [deg] (None: no gain crossing).
    zone : str
        ISO 14839-3 zone of the peak ('A' .. 'D').
    spectral_radius : float
        max |eig| of the closed loop.
    """
    axis: str
    stable: bool
    peak: float
    peak_db: float
    f_peak_hz: float
    gain_margin_db: float | None
    gain_reduction_margin_db: float | None
    phase_margin_deg: float | None
    zone: str
    spectral_radius: float


def zone(peak: float, limits: Sequence[float] = ZONE_LIMITS) -> str:
    """ISO 14839-3 zone of a peak sensitivity.

    Parameters
    ----------
    peak : float
        Peak |S| as a ratio.
    limits : sequence of float, optional
        The A/B, B/C and C/D limits of |S| (ratios).

    Returns
    -------
    str
        'A', 'B', 'C' or 'D'.
    """
    for z, lim in zip('ABC', limits):
        if peak < lim:
            return z
    return 'D'


def draw_zone_limits(ax: Axes, x: float, limits: Sequence[float] = ZONE_LIMITS) -> None:
    """The ISO 14839-3 zone boundaries of |S| [dB] on a matplotlib axes.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    x : float
        Abscissa of the labels (A/B, B/C, C/D).
    limits : sequence of float, optional
        The zone limits of |S| (ratios).
    """
    for z, lim in zip('ABC', limits):
        ax.axhline(20 * math.log10(lim), ls='--', lw=0.8, color='k')
        ax.text(x, 20 * math.log10(lim), ' zone %s/%s' % (z, chr(ord(z) + 1)), va='bottom',
                fontsize=8)


def frequency_grid(dt: float, f_min: float = 1.0, n: int = 160) -> np.ndarray:
    """The log frequency grid the margins are judged on.

    Parameters
    ----------
    dt : float
        Sample period [s]: the grid ends just below Nyquist.
    f_min : float, optional
        Its first frequency [Hz].
    n : int, optional
        Points.

    Returns
    -------
    ndarray
        Frequencies [Hz].
    """
    return np.geomspace(f_min, 0.5 / dt * 0.999, n)


def resonances(loop: Loop, radius: float = 0.98) -> np.ndarray:
    """Frequencies at and around the loop's lightly damped poles.

    A bending mode's peak of |S| is narrower than the log grid's 5 % spacing, so the grid
    gets these points (each pole's frequency and +-0.05 .. 1 % of it).

    Parameters
    ----------
    loop : Loop
        The loop.
    radius : float, optional
        Poles with |z| above it count.

    Returns
    -------
    ndarray
        Frequencies [Hz].
    """
    p = getattr(loop, 'poles', np.zeros(0))
    ang = np.angle(p[(np.abs(p) > radius) & (p.imag > 0)])
    f0 = ang / (2 * math.pi * loop.dt)
    f0 = f0[(f0 > 0.5) & (f0 < 0.4995 / loop.dt)]
    rel = np.array([-0.01, -0.003, -0.001, -0.0005, 0.0, 0.0005, 0.001, 0.003, 0.01])
    return (f0[:, None] * (1.0 + rel[None, :])).ravel() if len(f0) else np.zeros(0)


def margins(loop: Loop, limits: Sequence[float] = ZONE_LIMITS,
            f: ArrayLike | None = None) -> list[AxisMargin]:
    """Per axis: peak |S|, its frequency, the gain and phase margins of L = 1/S - 1, the zone.

    Parameters
    ----------
    loop : Loop
        The loop.
    limits : sequence of float, optional
        The zone limits of |S| (ratios).
    f : array_like, optional
        Frequencies [Hz] to judge on (default ``frequency_grid``; the loop's
        ``resonances`` are added).

    Returns
    -------
    list of AxisMargin
        One per axis of the loop.
    """
    f = frequency_grid(loop.dt) if f is None else f
    f = np.union1d(f, resonances(loop))
    out = []
    if not loop.stable:
        return [{'axis': AXIS_NAMES[a], 'stable': False,
                 'spectral_radius': loop.spectral_radius} for a in loop.axes]
    S = loop.S(f)
    # each axis's peak refined between the grid's neighbours, all axes in one sweep
    fine = []
    for i in range(len(loop.axes)):
        k = int(np.argmax(np.abs(S[:, i, i])))
        fine.append(np.linspace(f[max(k - 1, 0)], f[min(k + 1, len(f) - 1)], 61))
    Sf = loop.S(np.concatenate(fine))
    for i, a in enumerate(loop.axes):
        s = S[:, i, i]
        sf = Sf[61 * i:61 * (i + 1), i, i]
        kk = int(np.argmax(np.abs(sf)))
        peak, f_peak = float(np.abs(sf[kk])), float(fine[i][kk])
        L = 1.0 / s - 1.0
        gm_up = gm_down = pm = None
        ph = np.angle(L)
        for j in range(len(f) - 1):
            # phase crossing of -180 deg (the sign of Im L changes with Re L < 0)
            if L[j].imag * L[j + 1].imag < 0 and (L[j].real + L[j + 1].real) < 0:
                t = L[j].imag / (L[j].imag - L[j + 1].imag)
                mag = abs(L[j] + t * (L[j + 1] - L[j]))
                gm = 1.0 / mag
                if gm > 1 and (gm_up is None or gm < gm_up):
                    gm_up = gm
                if gm < 1 and (gm_down is None or gm > gm_down):
                    gm_down = gm
            if (abs(L[j]) - 1.0) * (abs(L[j + 1]) - 1.0) < 0:
                t = (abs(L[j]) - 1.0) / (abs(L[j]) - abs(L[j + 1]))
                p = math.degrees(abs(math.remainder(ph[j] + t * (ph[j + 1] - ph[j]) - math.pi,
                                                    2 * math.pi)))
                pm = p if pm is None else min(pm, p)
        out.append({'axis': AXIS_NAMES[a], 'stable': True, 'peak': peak,
                    'peak_db': 20 * math.log10(peak), 'f_peak_hz': f_peak,
                    'gain_margin_db': 20 * math.log10(gm_up) if gm_up else None,
                    'gain_reduction_margin_db': -20 * math.log10(gm_down) if gm_down else None,
                    'phase_margin_deg': pm, 'zone': zone(peak, limits),
                    'spectral_radius': loop.spectral_radius})
    return out
