"""The margin over the speed range: ISO 14839-3 judges the peak sensitivity over the
machine's operating range, and gyroscopics (and, on a flexible rotor, the backward
and forward bending modes) move the peak |S| with the spin speed. Per axis, the peak
|S|, its frequency and its zone at each speed, from the implemented sampled loop at
that speed (``analysis.sensitivity.loops``); the figure apart (``speed_map_plot``).
"""
from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from typing import TypedDict

import numpy as np
from numpy.typing import ArrayLike

from amb_ros.analysis.margins import AXIS_NAMES, ZONE_LIMITS, AxisMargin, margins

RPM = 60.0 / (2.0 * math.pi)          # rpm per rad/s


class SpeedRow(TypedDict):
    """The margins at one speed (``margins_over_speed``), as summary.json and
    ``amb-analyze sensitivity --json`` carry it.

    Attributes
    ----------
    speed_rad_s : float
        Spin speed [rad/s].
    axes : list of AxisMargin
        The margins of each axis there.
    """
    speed_rad_s: float
    axes: list[AxisMargin]


def speed_range(lo: float, hi: float, n: int, top: float) -> np.ndarray:
    """Spin speeds evenly over a range.

    Parameters
    ----------
    lo, hi : float
        The range [rad/s]; ``hi`` < 0 stands for ``top``.
    n : int
        Speeds.
    top : float
        The config's spin.speed [rad/s].

    Returns
    -------
    ndarray
        The speeds [rad/s]; one where the range is a point.
    """
    hi = top if hi < 0 else hi
    if hi <= lo or n <= 1:
        return np.array([float(lo)])
    return np.linspace(lo, hi, int(n))


def margins_over_speed(loops_at: Callable, speeds: ArrayLike,
                       limits: Sequence[float] = ZONE_LIMITS,
                       f: ArrayLike | None = None) -> list[SpeedRow]:
    """The margins of the loops at each speed.

    Parameters
    ----------
    loops_at : callable
        speed [rad/s] -> {'axial' | 'radial': analysis.sensitivity.Loop} at that speed
        (either may be missing).
    speeds : array_like
        Spin speeds [rad/s].
    limits : sequence of float, optional
        The zone limits of |S| (ratios).
    f : array_like, optional
        Frequencies [Hz] (``analysis.margins.margins``).

    Returns
    -------
    list of SpeedRow
        One per speed.
    """
    rows = []
    for w in speeds:
        lp = loops_at(float(w))
        ms = [m for key in ('axial', 'radial') if lp.get(key) is not None
              for m in margins(lp[key], limits, f)]
        rows.append({'speed_rad_s': float(w), 'axes': ms})
    return rows


def speed_map(rows: list[SpeedRow]) -> dict:
    """Per axis, the peak |S|, its frequency and zone at each speed.

    Parameters
    ----------
    rows : list of SpeedRow
        ``margins_over_speed``'s rows.

    Returns
    -------
    dict
        {axis: {'peak', 'f_peak_hz', 'zone'}: a list over the speeds}, the axes in z, xa,
        ya, xb, yb order; an unstable loop: peak inf, no frequency, zone 'unstable'.
    """
    out = {}
    for r in rows:
        for m in r['axes']:
            a = out.setdefault(m['axis'], {'peak': [], 'f_peak_hz': [], 'zone': []})
            a['peak'].append(m['peak'] if m['stable'] else math.inf)
            a['f_peak_hz'].append(m['f_peak_hz'] if m['stable'] else None)
            a['zone'].append(m['zone'] if m['stable'] else 'unstable')
    return {k: out[k] for k in AXIS_NAMES if k in out}


def worst(ms: list[AxisMargin]) -> AxisMargin:
    """The worst axis of margins: an unstable one, else the highest peak |S|.

    Parameters
    ----------
    ms : list of AxisMargin
        Margins per axis (``analysis.margins.margins``).

    Returns
    -------
    AxisMargin
    """
    return max(ms, key=lambda m: m['peak'] if m['stable'] else math.inf)


def first_lost(rows: list[SpeedRow], limit: float) -> tuple[float, AxisMargin] | None:
    """The lowest speed where an axis is unstable or its peak |S| reaches ``limit``.

    Parameters
    ----------
    rows : list of SpeedRow
        ``margins_over_speed``'s rows.
    limit : float
        The peak |S| (ratio) that counts as lost.

    Returns
    -------
    tuple or None
        (speed [rad/s], the worst axis's margins there); None where the margin holds at
        every speed.
    """
    for r in rows:
        bad = [m for m in r['axes'] if not m['stable'] or m['peak'] >= limit]
        if bad:
            return r['speed_rad_s'], worst(bad)
    return None


def speed_map_plot(path: str | os.PathLike, rows: list[SpeedRow],
                   limits: Sequence[float] = ZONE_LIMITS, title: str | None = None,
                   others: dict | None = None) -> str:
    """The speed map as a PNG: each axis's peak |S| over the speed [rpm] on the ISO 14839-3
    zone bands (A green, B yellow, C orange, D red); an unstable loop as a cross at the top.

    Parameters
    ----------
    path : str or os.PathLike
        The PNG to write.
    rows : list of SpeedRow
        ``margins_over_speed``'s rows.
    limits : sequence of float, optional
        The zone limits of |S| (ratios).
    title : str, optional
        The figure's title.
    others : dict, optional
        {label: rows} at the same speeds: each one's worst axis, dashed (a scheduled law's
        own gains at every speed).

    Returns
    -------
    str
        ``path``.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    m = speed_map(rows)
    rpm = np.array([r['speed_rad_s'] for r in rows]) * RPM
    extra = {label: np.array([worst(r['axes'])['peak'] if worst(r['axes'])['stable']
                              else math.inf for r in rs], dtype=float)
             for label, rs in (others or {}).items()}
    finite = [p for a in m.values() for p in a['peak'] if math.isfinite(p)]
    finite += [p for e in extra.values() for p in e if math.isfinite(p)]
    # up to twice the zone D boundary: a peak beyond runs off the top, as it leaves zone D
    top = min(max([limits[2] * 1.2] + [1.1 * p for p in finite]), 2.0 * limits[2])
    fig, ax = plt.subplots(figsize=(9, 4.5))
    edges = [1.0] + list(limits) + [top]
    for z, lo, hi, c in zip('ABCD', edges[:-1], edges[1:],
                            ('#c8e6c9', '#fff9c4', '#ffe0b2', '#ffcdd2')):
        ax.axhspan(lo, hi, color=c, lw=0)
        ax.text(rpm[0], math.sqrt(lo * hi) if z != 'D' else lo, ' zone %s' % z, va='center',
                fontsize=8)
    for j, (axis, a) in enumerate(m.items()):
        p = np.array(a['peak'], dtype=float)
        ok = np.isfinite(p)
        ax.plot(rpm[ok], p[ok], 'o-', ms=3, lw=1, color='C%d' % j, label=axis)
        if (~ok).any():
            ax.plot(rpm[~ok], np.full((~ok).sum(), top * 0.97), 'x', ms=8, color='C%d' % j)
    for j, (label, p) in enumerate(extra.items()):
        ok = np.isfinite(p)
        ax.plot(rpm[ok], p[ok], '--', lw=1.5, color='k', alpha=0.7 - 0.2 * j,
                label=label + ' (worst axis)')
        if (~ok).any():
            ax.plot(rpm[~ok], np.full((~ok).sum(), top * 0.97), 'x', ms=8, color='k')
    ax.set_ylim(1.0, top)
    ax.set_xlabel('spin speed [rpm]')
    ax.set_ylabel('peak |S| (x: unstable)')
    ax.set_title(title or 'peak sensitivity over the speed range (ISO 14839-3)')
    ax.grid(alpha=0.3)
    ax.legend(ncol=3, fontsize=8, loc='upper left')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
