#!/usr/bin/env python
"""Region-of-attraction map: vectorised RK4 over the whole grid vs solve_ivp one by one.

  python bench/roa_bench.py [--grid 400] [--sample 300]

The vectorised map integrates all grid**2 initial conditions of (2.8) at once
(amb_ros.analysis.voronkov_nonlinear.region_of_attraction). The reference integrates a
random sample of the same initial conditions one by one with
scipy.integrate.solve_ivp (RK45, rtol 1e-8) over the same horizon and
classifies them the same way; its time per trajectory is extrapolated to the
full grid. Prints both, their ratio and the agreement of the classifications.
"""
import argparse
import json
import time

import numpy as np
from scipy.integrate import solve_ivp

from amb_ros.analysis import voronkov as v

from amb_ros.analysis import voronkov_nonlinear as vn


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--grid', type=int, default=400)
    ap.add_argument('--sample', type=int, default=300)
    ap.add_argument('--beta0', type=float, default=10.0)
    a = ap.parse_args()
    lam = v.radial_eigenvalues(3.0, 0.4, 2.0)
    l1, l2 = lam[0].real, lam[1].real
    beta = v.proportional_beta(a.beta0, a.beta0, l1, l2)
    t0 = time.perf_counter()
    r = vn.region_of_attraction(l1, l2, beta, n=a.grid)
    t_vec = time.perf_counter() - t0

    G = v.gain_matrix(beta)
    t_end = v.roa_horizon(l1, l2, G)            # the same horizon as the map
    rng = np.random.default_rng(0)
    Y1, Y2 = np.meshgrid(r.y1, r.y2)
    idx = rng.choice(Y1.size, size=a.sample, replace=False)
    scale = np.array([2 / l1, 2 / l2])

    def f(t, y):
        return v.unstable_rhs(y[None, :], l1, l2, G)[0]

    def escaped(t, y):
        return 1e3 - np.max(np.abs(y) / scale)
    escaped.terminal = True
    agree = 0
    t0 = time.perf_counter()
    for k in idx:
        y0 = np.array([Y1.flat[k], Y2.flat[k]])
        sol = solve_ivp(f, (0, t_end), y0, rtol=1e-8, atol=1e-12, events=escaped)
        ok = np.max(np.abs(sol.y[:, -1]) / scale) < 1e-3
        agree += ok == r.attracted.flat[k]
    t_one = (time.perf_counter() - t0) / a.sample
    t_ivp = t_one * Y1.size
    res = {'grid': a.grid, 'trajectories': int(Y1.size), 'vectorised_s': round(t_vec, 2),
           'solve_ivp_s_extrapolated': round(t_ivp, 1), 'solve_ivp_ms_per_trajectory':
           round(1e3 * t_one, 2), 'speedup': round(t_ivp / t_vec, 1),
           'classification_agreement': agree / a.sample, 'area': r.area}
    print('vectorised map %dx%d: %.2f s; solve_ivp one by one: %.2f ms each -> %.0f s for '
          'the grid; speed-up %.0fx; same classification for %.1f %% of %d samples'
          % (a.grid, a.grid, t_vec, 1e3 * t_one, t_ivp, t_ivp / t_vec,
             100 * agree / a.sample, a.sample))
    print('RESULT ' + json.dumps(res))


if __name__ == '__main__':
    main()
