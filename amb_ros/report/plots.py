"""The run's plots: positions, coil currents and voltages over time, the orbits of
both bearings (the whole run, and the last 10 % about the setpoint), and the whirl
on the backup bearing (matplotlib, Agg)."""
import numpy as np


def plot(plots_dir, t, names, X, sp, cnames, I, tv, Va, Vr, c_r, linear):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from pathlib import Path
    d = Path(plots_dir)
    d.mkdir(parents=True, exist_ok=True)
    s = 1.0 if linear else 1e6
    unit = '' if linear else ' [um]'
    files = []

    def save(fig, name):
        f = d / name
        fig.tight_layout()
        fig.savefig(f, dpi=110)
        plt.close(fig)
        files.append(str(f))
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for j, a in enumerate(names[:5]):
        ax.plot(t, s * X[:, j], lw=0.8, label=a)
    ax.set_xlabel('t [s]')
    ax.set_ylabel('position' + unit)
    ax.legend(ncol=5)
    ax.grid(alpha=0.3)
    save(fig, 'positions.png')
    def channels(tt, Y, names, ylabel, name):
        fig, ax = plt.subplots(figsize=(9, 4.5))
        for j, c in enumerate(names[:Y.shape[1]]):
            ax.plot(tt[:len(Y)], Y[:, j], lw=0.7, label=c)
        ax.set_xlabel('t [s]')
        ax.set_ylabel(ylabel)
        ax.legend(ncol=5, fontsize=8)
        ax.grid(alpha=0.3)
        save(fig, name)
    if len(I):
        channels(t, I, cnames, 'coil current [A]', 'currents.png')
    if len(Va) and len(Vr):
        n = min(len(Va), len(Vr))
        channels(tv, np.hstack([Va[:n], Vr[:n]]), cnames, 'coil voltage [V]', 'voltages.png')
    fig, axs = plt.subplots(2, 2, figsize=(9, 9))
    th = np.linspace(0, 2 * np.pi, 361)
    tail = slice(max(0, len(t) - max(2, len(t) // 10)), None)     # the last 10 % of the run
    for col, (jx, jy, b) in enumerate(((1, 2, 'A'), (3, 4, 'B'))):
        ax = axs[0, col]
        ax.plot(s * X[:, jx], s * X[:, jy], lw=0.5)
        if not linear:
            ax.plot(s * c_r * np.cos(th), s * c_r * np.sin(th), 'k--', lw=0.8,
                    label='backup bearing')
            ax.plot(s * sp[jx], s * sp[jy], 'r+', ms=10, label='setpoint')
            ax.legend(fontsize=8)
        ax.set_title('bearing %s: the whole run' % b)
        zoom = axs[1, col]
        zoom.plot(s * (X[tail, jx] - sp[jx]), s * (X[tail, jy] - sp[jy]), lw=0.5)
        zoom.set_title('bearing %s: last 10 %%, about the setpoint' % b)
        for a in (ax, zoom):
            a.set_aspect('equal')
            a.set_xlabel(names[jx] + unit)
            a.set_ylabel(names[jy] + unit)
            a.grid(alpha=0.3)
    save(fig, 'orbit.png')
    return files


def plot_whirl(plots_dir, t, X, c_r):
    """``whirl.png``: the turns of each bearing's centre about the housing while it is on
    the backup bearing (r > 0.9 c_r): a falling line is backward whirl (against the spin,
    which turns positive), with the orbit of the contact period beside it."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from pathlib import Path
    d = Path(plots_dir)
    d.mkdir(parents=True, exist_ok=True)
    fig, (ax, orb) = plt.subplots(1, 2, figsize=(11, 4.5))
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
        a.legend(fontsize=8)
    f = d / 'whirl.png'
    fig.tight_layout()
    fig.savefig(f, dpi=110)
    plt.close(fig)
    return str(f)
