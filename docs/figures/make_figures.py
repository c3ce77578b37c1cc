"""The figures of docs/controllers.md and docs/faults.md, from the core loop (the node graph runs the same
loop: test_stack.py checks it to 1e-15): ``python docs/figures/make_figures.py``."""
import copy
import math
import os

import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from amb_ros import stack  # noqa: E402
from amb_ros.analysis.sensitivity import draw_zone_limits  # noqa: E402
from amb_ros.engine.simulate import run_loop  # noqa: E402
from amb_ros.analysis.synchronous import compensated_loop  # noqa: E402
from amb_ros.control.unbalance import CompensatedLaw  # noqa: E402
from amb_ros.model.sensors import Keyphasor  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', '..', 'config', 'default.yaml')


def fit_1x(theta, x):
    A = np.column_stack([np.ones_like(theta), np.cos(theta), np.sin(theta)])
    c, *_ = np.linalg.lstsq(A, x, rcond=None)
    return math.hypot(c[1], c[2])


def unbalance_runs():
    cfg = stack.load_stack(CONFIG)
    out = {}
    for mode in ('off', 'force_free', 'displacement_free'):
        c = copy.deepcopy(cfg)
        r = c['radial_controller']
        r['unbalance.mode'] = mode
        pl, s0 = stack.build_plant(c['plant'])
        law = stack.build_law(r, False)
        if mode != 'off':
            comp, _ = stack.build_compensator(r)
            mp = stack.axis_pair(r, False)
            law = CompensatedLaw(law, comp, mp.v_min, mp.v_max)
        n = int(round(c['plant']['duration'] / c['plant']['dt']))
        o = run_loop(pl, stack.build_sensors(c['sensors']),
                     stack.build_law(c['axial_controller'], True), law, s0, c['plant']['dt'], n,
                     1, theta_index=20, keyphasor=Keyphasor())
        win = 200
        t, orb, cur, hz = [], [], [], []
        for k in range(6000, n - win, win):
            s = slice(k, k + win)
            th = o['theta'][s]
            t.append(o['t'][k + win // 2])
            orb.append(max(fit_1x(th, o['positions'][s, j]) for j in range(1, 5)))
            cur.append(max(fit_1x(th, o['currents'][s, j]) for j in range(2, 10)))
            hz.append((th[-1] - th[0]) / (o['t'][k + win - 1] - o['t'][k]) / (2 * math.pi))
        out[mode] = (np.array(t), np.array(orb), np.array(cur), np.array(hz))
    return out


def main():
    runs = unbalance_runs()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for mode, style in (('off', 'k-'), ('force_free', 'b-'), ('displacement_free', 'r-')):
        t, orb, cur, hz = runs[mode]
        a1.semilogy(t, 1e6 * np.maximum(orb, 1e-10), style, label=mode)
        a2.semilogy(t, np.maximum(cur, 1e-6), style, label=mode)
    t, _, _, hz = runs['off']
    a1.axhline(5.0, color='gray', ls=':', label='eccentricity e = 5 um')
    ax3 = a1.twinx()
    ax3.plot(t, hz, color='gray', lw=0.8)
    ax3.set_ylabel('speed [Hz]', color='gray')
    a1.set_ylabel('1x orbit, largest axis [um]')
    a2.set_ylabel('1x coil current, largest coil [A]')
    a2.set_xlabel('t [s] (spin-up 0.6 -> 1.6 s to 250 Hz)')
    for a in (a1, a2):
        a.grid(alpha=0.3, which='both')
        a.legend(loc='lower right', fontsize=8)
    fig.suptitle('Unbalance control on the default rotor, 5 um unbalance (core loop)')
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, 'unbalance.png'), dpi=90)
    plt.close(fig)
    # the sensitivity at 250 Hz with each compensator in the loop
    cfg = stack.load_stack(CONFIG)
    f = np.geomspace(20, 4990, 600)
    fig, ax = plt.subplots(figsize=(9, 4))
    for mode, style in (('off', 'k-'), ('force_free', 'b-'), ('displacement_free', 'r-')):
        r = dict(cfg['radial_controller'], **{'unbalance.mode': mode})
        w = r['spin.speed']
        loop = stack.sensitivity_loops(None, r, speed=w, only='radial')['radial']
        if mode != 'off':
            _, sched = stack.build_compensator(r)
            loop = compensated_loop(loop, sched['table'](w), min(sched['mu'],
                                                                 sched['mu_limit'](w)), mode, w)
        ax.semilogx(f, 20 * np.log10(np.abs(loop.S(f)[:, 0, 0]) + 1e-12), style, label=mode)
    draw_zone_limits(ax, 22)
    ax.set_ylim(-30, 16)
    ax.set_xlabel('f [Hz]')
    ax.set_ylabel('|S| xa at 250 Hz [dB]')
    ax.grid(alpha=0.3, which='both')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, 'sensitivity_unbalance.png'), dpi=90)
    plt.close(fig)


def drop_figure():
    """whirl_drop_250hz.png (and _no_friction): the whirl.png amb-run draws for the drops
    of config/faults/drop_at_speed.yaml and drop_at_speed_no_friction.yaml, run in the
    core engine."""
    import glob
    import subprocess
    import sys
    import tempfile
    faults = os.path.join(HERE, '..', '..', 'config', 'faults')
    for case, name in (('drop_at_speed', 'whirl_drop_250hz.png'),
                       ('drop_at_speed_no_friction', 'whirl_drop_250hz_no_friction.png')):
        with tempfile.TemporaryDirectory() as out:
            subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', CONFIG,
                            '--config', os.path.join(faults, case + '.yaml'), '--engine',
                            'core', '--quiet', '--out', out], check=False)
            (png,) = glob.glob(os.path.join(out, '*', 'plots', 'whirl.png'))
            os.replace(png, os.path.join(HERE, name))
        print(name)


def flexible_figures():
    """flexible_campbell.png and flexible_sensitivity.png: config/flexible.yaml's rotor on
    its bearings, and the computed |S| of bearing A's x axis with the notched lti law and
    with the cascade alone (unstable: its curve is the formal frequency response, the
    bending mode's peak where the loop has no margin left)."""
    from amb_ros.analysis.modes import campbell, critical_speeds, draw_campbell
    from amb_ros.analysis.sensitivity import frequency_grid, resonances
    flex = os.path.join(HERE, '..', '..', 'config', 'flexible.yaml')
    cfg = stack.load_stack(flex)
    p = cfg['plant']
    rotor, bn, _ = stack.shaft_rotor(p)
    k = abs(stack.axis_pair(p, False).ks)
    sp = np.linspace(0.0, 3141.6, 81)
    camp = campbell(rotor, bn, k, sp, 4)
    fig, ax = plt.subplots(figsize=(8, 5.5))
    draw_campbell(ax, camp, critical_speeds(camp))
    ax.axhspan(365 - 75, 365 + 75, color='g', alpha=0.15, label='the notch (365 Hz, 150 Hz)')
    ax.set_title('config/flexible.yaml on bearing springs %.3g N/m' % k)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, 'flexible_campbell.png'), dpi=90)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    r = cfg['radial_controller']
    for law, lab, st in ((r, 'lti with the notch (zone A)', 'b-'),
                         (dict(r, law='cascade'), 'cascade alone (unstable)', 'r-')):
        loop = stack.sensitivity_loops(None, law, only='radial')['radial']
        f = np.union1d(frequency_grid(p['dt'], 10.0, 600), resonances(loop, 0.9))
        S = np.abs(loop.S(f)[:, 0, 0])
        ax.semilogx(f, 20 * np.log10(S), st, lw=1,
                    label='%s: spectral radius %.4f' % (lab, loop.spectral_radius))
    draw_zone_limits(ax, 12)
    ax.set_xlabel('frequency [Hz]')
    ax.set_ylabel('|S| of xa [dB]')
    ax.set_title('config/flexible.yaml: the computed sensitivity at rest')
    ax.grid(alpha=0.3, which='both')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, 'flexible_sensitivity.png'), dpi=90)
    plt.close(fig)


def flight_figure():
    """flight_capture.png: the flight recorder's capture of the orbit trip that
    config/faults/amplifier_open.yaml sets off, on the node graph."""
    import glob
    import subprocess
    import sys
    import tempfile
    case = os.path.join(HERE, '..', '..', 'config', 'faults', 'amplifier_open.yaml')
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', CONFIG,
                        '--config', case, '--no-plots', '--quiet', '--out', out], check=False)
        (png,) = glob.glob(os.path.join(out, '*', 'trips', '*_orbit.png'))
        os.replace(png, os.path.join(HERE, 'flight_capture.png'))
    print('flight_capture.png')


if __name__ == '__main__':
    main()
    drop_figure()
    flexible_figures()
    flight_figure()
