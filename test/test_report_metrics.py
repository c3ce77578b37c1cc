"""The summary's figures as pure functions (amb_ros.report.metrics), on series made
here whose answers are known, with no ROS and no bag."""
import math

import numpy as np
import pytest

from amb_ros.interfaces import NAMES
from amb_ros.report import metrics as m

C = 250e-6
DT = 1e-4


def trajectory(n=4000, lift_k=100, settle_k=1500, r=3e-6, f=200.0):
    """At rest on the backup bearing (ya = xb = -C) until ``lift_k``, then a linear
    approach to the setpoint reached at ``settle_k``, then a circular 1x orbit of
    radius ``r`` about it at ``f`` [Hz]."""
    t = DT * np.arange(n)
    sp = np.array([0.0, 0.0, -20e-6, 0.0, -20e-6])
    X = np.zeros((n, 5))
    rest = np.array([0.0, 0.0, -C, 0.0, -C])
    a = np.clip((np.arange(n) - lift_k) / (settle_k - lift_k), 0.0, 1.0)[:, None]
    X[:] = rest + a * (sp - rest)
    th = 2 * np.pi * f * t
    on = np.arange(n) >= settle_k
    for jx, jy in ((1, 2), (3, 4)):
        X[on, jx] += r * np.cos(th[on])
        X[on, jy] += r * np.sin(th[on])
    return t, X, sp, np.mod(th, 2 * np.pi)


def test_levitating_and_contact_masks_follow_the_clearances():
    X = np.array([[0, 0, 0, 0, 0], [0, 0.95 * C, 0, 0, 0], [0, 0.6 * C, 0.6 * C, 0, 0],
                  [C, 0, 0, 0, 0], [0, 0, 0, 0, -C]])
    assert m.inside(X, C, C, 0.9).tolist() == [True, False, True, False, False]
    assert m.in_contact(X, C, C).tolist() == [False, False, False, True, True]


def test_lift_off_is_the_step_after_the_last_contact_and_settling_is_within_5_percent():
    t, X, sp, _ = trajectory()
    lev, con = m.inside(X, C, C, 0.9), m.in_contact(X, C, C)
    lift, settled = m.lift_off_and_settled(t, X, sp, C, C, lev, con)
    assert lift == pytest.approx(t[101])
    # within 5 % of C of the setpoint: (230 um) * (1 - a) <= 12.5 um
    k = 100 + math.ceil((1 - 0.05 * C / (C - 20e-6)) * 1400)
    assert settled == pytest.approx(t[k])
    X2 = X.copy()
    X2[-1, 2] = -C                        # back on the bearing at the end: no lift-off
    assert m.lift_off_and_settled(t, X2, sp, C, C, m.inside(X2, C, C, 0.9),
                                  m.in_contact(X2, C, C)) == (None, None)


def test_the_peak_orbit_is_the_orbit_radius_with_its_iso_zone():
    t, X, sp, _ = trajectory(r=3e-6)
    _, settled = m.lift_off_and_settled(t, X, sp, C, C, m.inside(X, C, C, 0.9),
                                        m.in_contact(X, C, C))
    pk, worst, zone = m.peak_orbit(t, X, sp, settled, C, C, [0.3, 0.4, 0.5])
    assert pk['A'] == pytest.approx(3e-6, rel=1e-9) and pk['B'] == pytest.approx(3e-6)
    assert pk['z'] == 0.0 and worst == pytest.approx(3e-6 / C) and zone == 'A'
    _, worst, zone = m.peak_orbit(t, X * 0 + sp + [0, 0.35 * C, 0, 0, 0], sp, 0.0, C, C,
                                  [0.3, 0.4, 0.5])
    assert zone == 'B'
    pk, worst, zone = m.peak_orbit(t, X, sp, t[-1], C, C, [0.3, 0.4, 0.5])
    assert math.isnan(worst) and zone == '-'           # settled too late to judge
    assert m.peak_after(t, X, sp, t[-1] + 1.0, C, C) is None
    assert m.peak_after(t, X, sp, 0.0, C, C) == pytest.approx((C - 20e-6) / C)


def test_means_are_taken_over_whole_revolutions():
    _, _, _, theta = trajectory(n=4000, f=200.0)      # 50 steps a revolution
    n = m.whole_turns(theta, 420)          # 420 steps: 8.4 revolutions; 400 are 8
    assert n == 400
    assert abs(np.cos(theta[-n:]).mean()) < 1e-12 and abs(np.cos(theta[-420:]).mean()) > 1e-3
    assert m.whole_turns(theta, 2) == 2 and m.whole_turns(None, 400) == 400


def test_saturation_counts_steps_with_any_voltage_at_its_limit():
    Va = np.zeros((10, 2))
    Vr = np.zeros((10, 8))
    Va[2, 1] = 48.0
    Vr[5, 7] = -48.0
    Vr[5, 0] = 48.0                      # the same step twice: one step
    Vr[7, 3] = 47.9                      # not at the limit
    assert m.saturated_fraction(Va, Vr, (-48, 48), (-48, 48)) == pytest.approx(0.2)
    assert m.saturated_fraction(Va[:0], Vr, (-48, 48), (-48, 48)) == 0.0
    # Voronkov's model: u = v- - v+ of a pair at u_max
    Va[:] = 0.0
    Va[4] = [0.0, 1.0]
    assert m.saturated_fraction(Va, np.zeros((10, 8)), None, None, True, 1.0) == 0.1


def test_the_1x_fit_finds_the_orbit_and_the_current_amplitudes():
    t, X, sp, theta = trajectory(n=4000, r=3e-6, f=200.0)
    n = 1000
    I = 2.0 + 0.25 * np.cos(theta[:, None] + np.linspace(0, 1, 10)[None, :])
    I[:, 6] += 0.1 * np.cos(theta)        # one coil larger: bearing B's 1x
    s = m.synchronous(theta, X, I, n, DT)
    assert s['speed_hz'] == pytest.approx(200.0, rel=1e-9)
    assert s['orbit_1x_m']['A'] == pytest.approx(3e-6, rel=1e-6)
    assert s['current_1x_A']['A'] == pytest.approx(0.25, rel=1e-6)
    assert s['current_1x_A']['B'] > 0.3
    assert m.synchronous(np.zeros(4000), X, I, n, DT) is None      # at rest: no 1x


def test_bag_losses_count_missing_and_short_topics():
    STATE = NAMES['state']
    full = {'steps': 101, 'missing_steps': 0}
    assert m.bag_losses({'amb/rotor/state': full, 'amb/axial/voltage': full}, 100, False,
                        {}, STATE) == []
    # stopped early: the answer to the last state may be missing
    short = {'steps': 100, 'missing_steps': 0}
    assert m.bag_losses({'amb/axial/voltage': short}, 100, True, {}, STATE) == []
    assert m.bag_losses({'amb/axial/voltage': short}, 100, False, {}, STATE) == [
        'amb/axial/voltage: 1 steps missing']
    assert m.bag_losses({'amb/rotor/state': {'steps': 90, 'missing_steps': 3}}, 100, True,
                        {}, STATE) == ['amb/rotor/state: 14 steps missing']
    # stopped by a signal: the plant's currents of its last step may not have reached
    # the recorder (their reader in the process had not taken them), its state has
    assert m.bag_losses({'amb/coil/current': short, 'amb/rotor/state': full}, 100, True,
                        {}, STATE) == []
    assert m.bag_losses({'amb/rotor/state': short}, 100, True, {}, STATE) == [
        'amb/rotor/state: 1 steps missing']
    # a controller declared silent at step 40 answered 40 steps
    assert m.bag_losses({'amb/axial/voltage': {'steps': 40, 'missing_steps': 0}}, 100, False,
                        {'amb/axial/voltage': 40}, STATE) == []
