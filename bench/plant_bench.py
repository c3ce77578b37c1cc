"""Cost of the plant model without ROS: one RK4 step of the rigid (21 states) and the
flexible plant, in Python (``plant.kernel: python``, the reference) and compiled
(numba), the whole physics of a loop step in Python (plant, currents, probes, both
laws), and ``step_batch`` over many trajectories.

  python bench/plant_bench.py
Prints a table and one line ``RESULT {...}``.
"""
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from amb_ros.stack import build_law, build_plant, build_sensors, load_stack  # noqa: E402

CFG = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'config',
                   'default.yaml')


def per_call(f, n):
    t = time.perf_counter()
    for k in range(n):
        f(k)
    return (time.perf_counter() - t) / n


def main():
    c = load_stack(CFG)
    res = {}
    for rotor, path in (('rigid', CFG), ('flexible', CFG.replace('default', 'flexible'))):
        for kernel in ('python', 'compiled'):
            one, _ = build_plant(dict(load_stack(path)['plant'], kernel=kernel))
            x0, v = one.state(), [2.0] * 10
            one.step(x0, 0.0, v, 1e-4, 1)          # a compile or a cache load, not timed
            n = 20000 if rotor == 'rigid' else 4000
            res['%s_%s_step_us' % (rotor, kernel)] = 1e6 * per_call(
                lambda k: one.step(x0, 1.0 + k * 1e-4, v, 1e-4, 1), n)
    pl, _ = build_plant(dict(c['plant'], kernel='python'))
    sens = build_sensors(c['sensors'])
    ax, rl = build_law(c['axial_controller'], True), build_law(c['radial_controller'], False)
    st = [pl.state()]

    def loop_step(k):
        x = st[0]
        pos, vel, cur = pl.positions(x), pl.velocities(x), pl.currents(x)
        mp, mv, mc = sens.measure(pos, vel, cur, x[20])
        u = ax.step(0.0, mp[:1], mv[:1], mc[:2]) + rl.step(0.0, mp[1:], mv[1:], mc[2:])
        st[0], _ = pl.step(x, k * 1e-4, u, 1e-4, 1)
    res['physics_per_loop_step_us'] = 1e6 * per_call(loop_step, 20000)
    for n in (1000, 100000):
        S = np.tile(np.array(pl.state()), (n, 1))
        S[:, 1] += np.linspace(-1e-4, 1e-4, n)
        V = np.full((n, 10), 2.0)
        box = [S]

        def batch(k):
            box[0], _ = pl.step_batch(box[0], 1.0 + k * 1e-4, V, 1e-4, 1)
        dt = per_call(batch, 20)
        res['batch_%d_traj_steps_per_s' % n] = n / dt
    for k, val in res.items():
        print('%-32s %14.1f' % (k, val))
    print('RESULT ' + json.dumps(res))


if __name__ == '__main__':
    main()
