"""The run's plots: positions, coil currents and voltages over time, the orbits of
both bearings (the whole run, and the last 10 % about the setpoint), and the whirl
on the backup bearing (matplotlib, Agg). The time plots draw the band of each pixel
column's extremes (``envelope``) and the orbits each distinct segment once
(``trace``, drawn as one path by ``strokes``): the picture of every sample, at a cost
that does not grow with the run. Each figure is one function of ``jobs``, drawn here
(``draw``) or in a worker beside the run (``report.painter``)."""
import numpy as np

WIDTH = 1000      # the time plots' columns of pixels (9 in at 110 dpi): points drawn


def envelope(t, Y, width=WIDTH):
    """(t, lo, hi) of (t, Y) decimated to what ``width`` pixel columns show: per column
    of samples its mean time and each channel's smallest and largest value (None, None
    for lo, hi: (t, Y) as it is, when it has no more than two samples a column)."""
    n = len(t)
    if n <= 2 * width:
        return t, None, None
    per = n // width
    m = per * width
    cols = Y[:m].reshape(width, per, Y.shape[1])
    return t[:m].reshape(width, per).mean(axis=1), cols.min(axis=1), cols.max(axis=1)


def decimated(t, Y, width=WIDTH):
    """What a time plot draws of (t, Y): (t, Y, None) as it is where it has no more than
    two samples a pixel column, else ``envelope``'s (t, lo, hi): a few thousand numbers
    a channel however long the run (the painter is handed these, not the run)."""
    te, lo, hi = envelope(t, Y, width)
    return (t, Y, None) if lo is None else (te, lo, hi)


def lines(ax, series, labels, lw=0.8):
    """Each channel of ``decimated``'s (t, Y, None): a line; or of its (t, lo, hi): the
    band between each pixel column's extremes (the picture every sample would give,
    drawn as one polygon per channel instead of thousands of strokes)."""
    t, lo, hi = series
    for j, label in enumerate(labels):
        if hi is None:
            ax.plot(t, lo[:, j], lw=lw, label=label)
        else:
            ax.fill_between(t, lo[:, j], hi[:, j], lw=lw / 2, label=label,
                            color='C%d' % j, edgecolor='C%d' % j)


def trace(x, y, pixels=500, fine=4):
    """The segments of the path (x, y) that a ``pixels``-wide panel shows, (k, 2, 2):
    its vertices on a grid ``fine`` times finer than the pixels over the path's extent,
    each distinct segment once (an orbit that goes round the same circle a thousand
    times is drawn round once, as it looks)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 2:
        return np.zeros((0, 2, 2))
    span = max(np.ptp(x), np.ptp(y)) or 1.0
    step = span / (pixels * fine)
    q = np.round(np.stack([x, y], axis=1) / step).astype(np.int64)
    seg = np.concatenate([q[:-1], q[1:]], axis=1)
    seg = seg[np.any(seg[:, :2] != seg[:, 2:], axis=1)]
    if not len(seg):                               # a point: one dot's worth of line
        seg = np.concatenate([q[:1], q[:1]], axis=1)
    seg = np.unique(seg, axis=0)
    return seg.reshape(-1, 2, 2) * step


def strokes(seg):
    """(x, y) of segments (k, 2, 2) as one polyline broken by NaN between them: one
    path for the renderer (a LineCollection builds a path object per segment)."""
    k = len(seg)
    xy = np.full((k, 3, 2), np.nan)
    xy[:, :2] = seg
    xy = xy.reshape(-1, 2)
    return xy[:, 0], xy[:, 1]


def jobs(plots_dir, t, names, X, sp, cnames, I, tv, Va, Vr, c_r, linear, whirl=False):
    """The run's figures as (function name in this module, arguments) pairs, each one
    PNG: drawn in this process by ``draw`` or beside it by ``report.painter.Painters``
    (the same functions either way). The arguments are what the figures draw (the time
    series ``decimated``, the orbits' distinct segments), bounded whatever the run's
    length, but for the whirl of a run with the contact model."""
    d = str(plots_dir)
    s = 1.0 if linear else 1e6
    out = [('positions', (d, decimated(t, s * X[:, :5]), names[:5], linear))]
    if len(I):
        out.append(('channels', (d, decimated(t[:len(I)], I), cnames, 'coil current [A]',
                                 'currents.png')))
    if len(Va) and len(Vr):
        n = min(len(Va), len(Vr))
        out.append(('channels', (d, decimated(tv[:n], np.hstack([Va[:n], Vr[:n]])), cnames,
                                 'coil voltage [V]', 'voltages.png')))
    tail = slice(max(0, len(t) - max(2, len(t) // 10)), None)     # the last 10 % of the run
    paths = [(trace(s * X[:, jx], s * X[:, jy]),
              trace(s * (X[tail, jx] - sp[jx]), s * (X[tail, jy] - sp[jy])))
             for jx, jy in ((1, 2), (3, 4))]
    out.append(('orbits', (d, names, paths, sp, c_r, linear)))
    if whirl:                      # the turns are counted through the whole run
        out.append(('plot_whirl', (d, t, X, c_r)))
    return out


def draw(todo):
    """Each job of ``jobs`` drawn here, in order: the PNG files written."""
    import sys
    here = sys.modules[__name__]
    return [getattr(here, name)(*args) for name, args in todo]


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _save(fig, plots_dir, name, fixed=False):
    """``name`` written: the margins as tight_layout finds them, or ``fixed`` ones for a
    time plot of one axes (tight_layout draws the figure once more: a third of its
    cost)."""
    from pathlib import Path
    plt = _pyplot()
    d = Path(plots_dir)
    d.mkdir(parents=True, exist_ok=True)
    f = d / name
    if fixed:
        fig.subplots_adjust(left=0.085, right=0.985, bottom=0.11, top=0.97)
    else:
        fig.tight_layout()
    fig.savefig(f, dpi=110)
    plt.close(fig)
    return str(f)


def positions(plots_dir, series, names, linear):
    """``positions.png``: the five bearing axes over time (um, or as simulated for the
    linear model), ``series`` as ``decimated`` gives them."""
    fig, ax = _pyplot().subplots(figsize=(9, 4.5))
    lines(ax, series, names)
    ax.set_xlabel('t [s]')
    ax.set_ylabel('position' + ('' if linear else ' [um]'))
    ax.legend(ncol=5, loc='upper right')
    ax.grid(alpha=0.3)
    return _save(fig, plots_dir, 'positions.png', fixed=True)


def channels(plots_dir, series, names, ylabel, name):
    """``name``: each coil's current or voltage over time (``decimated``)."""
    fig, ax = _pyplot().subplots(figsize=(9, 4.5))
    lines(ax, series, names[:series[1].shape[1]], lw=0.7)
    ax.set_xlabel('t [s]')
    ax.set_ylabel(ylabel)
    ax.legend(ncol=5, fontsize=8, loc='upper right')
    ax.grid(alpha=0.3)
    return _save(fig, plots_dir, name, fixed=True)


def orbits(plots_dir, names, paths, sp, c_r, linear):
    """``orbit.png``: each radial bearing's orbit over the whole run (with the backup
    bearing's clearance and the setpoint) and over its last 10 % about the setpoint;
    ``paths``: per bearing the two ``trace`` segment sets."""
    s = 1.0 if linear else 1e6
    unit = '' if linear else ' [um]'
    fig, axs = _pyplot().subplots(2, 2, figsize=(9, 9))
    th = np.linspace(0, 2 * np.pi, 361)
    for col, ((jx, jy, b), (whole, last)) in enumerate(zip(((1, 2, 'A'), (3, 4, 'B')),
                                                           paths)):
        ax = axs[0, col]
        ax.plot(*strokes(whole), lw=0.5, color='C0')
        if not linear:
            ax.plot(s * c_r * np.cos(th), s * c_r * np.sin(th), 'k--', lw=0.8,
                    label='backup bearing')
            ax.plot(s * sp[jx], s * sp[jy], 'r+', ms=10, label='setpoint')
            ax.legend(fontsize=8, loc='upper right')
        ax.set_title('bearing %s: the whole run' % b)
        zoom = axs[1, col]
        zoom.plot(*strokes(last), lw=0.5, color='C0')
        zoom.set_title('bearing %s: last 10 %%, about the setpoint' % b)
        for a in (ax, zoom):
            a.set_aspect('equal')
            a.set_xlabel(names[jx] + unit)
            a.set_ylabel(names[jy] + unit)
            a.grid(alpha=0.3)
    return _save(fig, plots_dir, 'orbit.png')


def plot_whirl(plots_dir, t, X, c_r):
    """``whirl.png``: the turns of each bearing's centre about the housing while it is on
    the backup bearing (r > 0.9 c_r): a falling line is backward whirl (against the spin,
    which turns positive), with the orbit of the contact period beside it."""
    fig, (ax, orb) = _pyplot().subplots(1, 2, figsize=(11, 4.5))
    th = np.linspace(0, 2 * np.pi, 361)
    for jx, jy, b in ((1, 2, 'A'), (3, 4, 'B')):
        r = np.hypot(X[:, jx], X[:, jy])
        on = r > 0.9 * c_r
        if not on.any():
            continue
        turns = np.unwrap(np.arctan2(X[:, jy], X[:, jx])) / (2 * np.pi)
        ax.plot(t[on], turns[on] - turns[on][0], '.', ms=1, label='bearing %s' % b)
        orb.plot(1e6 * X[on, jx], 1e6 * X[on, jy], lw=0.3, label='bearing %s' % b)
    orb.plot(1e6 * c_r * np.cos(th), 1e6 * c_r * np.sin(th), 'k--', lw=0.8,
             label='clearance')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('whirl of the centre [turns] (spin is +)')
    ax.set_title('on the backup bearing: falling = backward whirl')
    orb.set_aspect('equal')
    orb.set_xlabel('x [um]')
    orb.set_ylabel('y [um]')
    for a in (ax, orb):
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc='upper right')
    return _save(fig, plots_dir, 'whirl.png')
