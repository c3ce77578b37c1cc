"""The run summary's figures as pure functions of the recorded series (numpy, no ROS,
no bag): each takes arrays and the machine's numbers and returns a figure.

``X``: positions per step (z, xa, ya, xb, yb) [m]; ``t``: the steps' times [s];
``sp``: the five setpoints [m]; ``c_a``, ``c_r``: the backup bearing's axial and
radial clearance [m].
"""
import math

import numpy as np

from amb_ros.analysis.iso14839 import iso_zone

SETTLE_S = 0.1      # the orbit is judged from this long after reaching the setpoint
AT_SETPOINT = 0.05  # at the setpoint: every axis within this fraction of its clearance


def inside(X, c_a, c_r, margin):
    """Per step: every bearing within ``margin`` times its clearance (levitating)."""
    X = np.atleast_2d(X)
    return (np.abs(X[:, 0]) < margin * c_a) & (np.hypot(X[:, 1], X[:, 2]) < margin * c_r) & \
        (np.hypot(X[:, 3], X[:, 4]) < margin * c_r)


def in_contact(X, c_a, c_r):
    """Per step: some bearing at its clearance (on the backup bearing)."""
    return (np.abs(X[:, 0]) >= c_a * (1 - 1e-9)) | \
        (np.hypot(X[:, 1], X[:, 2]) >= c_r * (1 - 1e-9)) | \
        (np.hypot(X[:, 3], X[:, 4]) >= c_r * (1 - 1e-9))


def lift_off_and_settled(t, X, sp, c_a, c_r, levitating, contact):
    """(lift-off time, at-the-setpoint time) [s], or (None, None) when the run does not
    end levitating. Lift-off: the step after the last contact; at the setpoint: from
    then on every axis within AT_SETPOINT of its clearance of its setpoint."""
    if not levitating[-1]:
        return None, None
    bad = np.nonzero(contact)[0]
    lift = float(t[0 if len(bad) == 0 else min(bad[-1] + 1, len(t) - 1)])
    far = np.nonzero(np.any(np.abs(X - sp) > AT_SETPOINT * np.array([c_a] + [c_r] * 4),
                            axis=1))[0]
    settled = float(t[0 if len(far) == 0 else min(far[-1] + 1, len(t) - 1)])
    return lift, settled


def whole_turns(theta, n):
    """How many of the last ``n`` steps to average over: all of them, or, when the shaft
    turned at least once in them, the last ones that span a whole number of revolutions
    (the shaft angle ``theta`` per step, wrapped), so that no part of the 1x is left in
    a mean."""
    if theta is None or n < 3:
        return n
    th = np.unwrap(np.asarray(theta[-n:], dtype=float))
    ahead = np.abs(th[-1] - th[:-1])           # the advance from each step to the last
    turns = math.floor(ahead[0] / (2.0 * math.pi) + 1e-9)
    if turns < 1:
        return n
    j = int(np.argmin(np.abs(ahead - turns * 2.0 * math.pi)))
    return n - 1 - j


def peak_orbit(t, X, sp, settled, c_a, c_r, limits):
    """The largest distance from the setpoint from SETTLE_S after reaching it:
    ({'A', 'B', 'z': [m]}, worst fraction of the clearance, ISO 14839-2 zone); NaN and
    '-' when the run never settled."""
    k = np.searchsorted(t, settled + SETTLE_S) if settled is not None else len(t)
    dev = X[k:] - sp
    if not len(dev):
        return {'A': math.nan, 'B': math.nan, 'z': math.nan}, math.nan, '-'
    pk = {'A': float(np.max(np.hypot(dev[:, 1], dev[:, 2]))),
          'B': float(np.max(np.hypot(dev[:, 3], dev[:, 4]))),
          'z': float(np.max(np.abs(dev[:, 0])))}
    worst = max(pk['A'] / c_r, pk['B'] / c_r, pk['z'] / c_a)
    return pk, worst, iso_zone(worst, limits)


def peak_after(t, X, sp, t0, c_a, c_r):
    """The largest excursion from the setpoint from ``t0`` on, per clearance (the worst
    axis or bearing), None when nothing was recorded after it."""
    d = X[int(np.searchsorted(t, t0 - 1e-9)):, :5] - sp
    if not len(d):
        return None
    return float(max(np.max(np.abs(d[:, 0])) / c_a, np.max(np.hypot(d[:, 1], d[:, 2])) / c_r,
                     np.max(np.hypot(d[:, 3], d[:, 4])) / c_r))


def saturated_fraction(Va, Vr, v_axial, v_radial, linear=False, u_max=None):
    """The fraction of steps with some coil voltage at its amplifier limit
    (``v_*``: (v_min, v_max) [V]); for Voronkov's model, with some pair's u = v- - v+
    at ``u_max``."""
    n = min(len(Va), len(Vr))
    if not n:
        return 0.0
    if linear:
        V = np.hstack([Va[:n], Vr[:n]])
        u = np.abs(V[:, 1::2] - V[:, 0::2])
        return float(np.mean(np.any(u >= u_max * (1 - 1e-9), axis=1)))
    (lo_a, hi_a), (lo_r, hi_r) = v_axial, v_radial
    sat = (np.any((Va[:n] <= lo_a + 1e-9) | (Va[:n] >= hi_a - 1e-9), axis=1)
           | np.any((Vr[:n] <= lo_r + 1e-9) | (Vr[:n] >= hi_r - 1e-9), axis=1))
    return float(np.mean(sat))


def synchronous(theta, X, I, n, dt):
    """The 1x of the last ``n`` steps (analysis.synchronous.SynchronousFit on the shaft
    angle): {'speed_hz', 'orbit_1x_m': {A, B}, 'current_1x_A': {A, B}} (per bearing the
    larger axis, the largest radial coil), None when the shaft did not turn."""
    from amb_ros.analysis.synchronous import SynchronousFit
    fo, fc = SynchronousFit(4), SynchronousFit(8)
    fo.add_batch(theta[len(X) - n:len(X)], X[len(X) - n:, 1:5])    # add's sums, bit for bit
    fc.add_batch(theta[len(X) - n:len(X)], I[len(X) - n:len(X), 2:10])
    ro, rc = fo.result(), fc.result()
    if ro is None or rc is None:
        return None
    return {'speed_hz': abs(fo.turned) / (2 * math.pi * (n - 1) * dt),
            'orbit_1x_m': {'A': max(ro[0][0], ro[1][0]), 'B': max(ro[2][0], ro[3][0])},
            'current_1x_A': {'A': max(x[0] for x in rc[:4]), 'B': max(x[0] for x in rc[4:])}}


def bag_losses(integrity, k_end, ended_early, silent, first):
    """['<topic>: N steps missing'] of the bag: every step 0..k_end on every topic; when
    the run ``ended_early`` (a fault, a signal), one less on all but the step's
    ``first`` message (the state: the plant's currents of the last step and the answers
    to it may still have been on their way when the loop stopped); a controller that
    the plant declared silent answered up to the step it went silent (``silent``:
    {topic: steps})."""
    lost = []
    for topic, i in integrity.items():
        want = None if k_end is None else k_end + 1 - (
            1 if ended_early and topic != first else 0)
        if topic in silent:
            want = silent[topic]
        short = (want - i['steps']) if want is not None and i['steps'] < want else 0
        if i['missing_steps'] or short > 0:
            lost.append('%s: %d steps missing' % (topic, i['missing_steps'] + max(short, 0)))
    return lost
