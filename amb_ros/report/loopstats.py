"""The statistics of the loop as the monitor reports them, per status window of sim
time, with no ROS: a batch of messages at once, a single message as a batch of one.

Per window: the mean, peak (half peak-to-peak) and RMS deviation of every axis, the
mean and max of every coil current, the 1x fit of orbit and radial currents on the
shaft angle (analysis.synchronous.SynchronousFit), the steps with a coil voltage at
its amplifier limit and the steps whose commands were missing. Over the run:
levitation (every bearing within ``margin`` of its clearance), the lift-off time and
the steps on the touchdown bearing.
"""
import math

import numpy as np

from amb_ros.analysis.synchronous import SynchronousFit, sequential_sum


class Window:
    """Running statistics of n channels."""

    def __init__(self, n):
        self.n = n
        self.reset()

    def reset(self):
        self.count = 0
        self.s = [0.0] * self.n
        self.s2 = [0.0] * self.n
        self.lo = [math.inf] * self.n
        self.hi = [-math.inf] * self.n

    def add(self, values):
        self.count += 1
        s, s2, lo, hi = self.s, self.s2, self.lo, self.hi
        for j in range(self.n):
            v = values[j]
            s[j] += v
            s2[j] += v * v
            if v < lo[j]:
                lo[j] = v
            if v > hi[j]:
                hi[j] = v

    def add_batch(self, values):
        """``add`` for each row of ``values`` (m, >= n), at once: the same sums, bit for
        bit, whatever the batches."""
        if len(values) == 0:
            return
        X = np.asarray(values, dtype=float)[:, :self.n]
        self.count += len(X)
        tot = sequential_sum(self.s + self.s2, np.hstack([X, X * X])).tolist()
        self.s, self.s2 = tot[:self.n], tot[self.n:]
        self.lo = [min(a, b) for a, b in zip(self.lo, X.min(axis=0).tolist())]
        self.hi = [max(a, b) for a, b in zip(self.hi, X.max(axis=0).tolist())]

    def mean(self, j):
        return self.s[j] / self.count

    def rms_dev(self, j):
        m = self.mean(j)
        return math.sqrt(max(self.s2[j] / self.count - m * m, 0.0))

    def peak_dev(self, j):
        return 0.5 * (self.hi[j] - self.lo[j])


class LoopStatistics:
    """The loop's statistics of one run (see the module).

    Parameters
    ----------
    dt, period : float
        The step and the status window [s].
    c_a, c_r : float
        Axial and radial backup-bearing clearance [m].
    margin : float
        Levitating: every bearing within ``margin`` times its clearance.
    v_lim : ((float, float), (float, float))
        The axial and radial amplifiers' (v_min, v_max) [V].
    linear : bool
        The dimensionless 1991 model: no backup bearing, no saturation counted.
    on_report : callable(stamp_ns)
        Called at the state that closes each window, its statistics complete.
    """

    def __init__(self, dt, period, c_a, c_r, margin, v_lim, linear, on_report):
        self.dt_ns = int(round(dt * 1e9))
        self.period_ns = int(round(period * 1e9))
        self.c_a, self.c_r, self.margin = c_a, c_r, margin
        self.v_lim = v_lim
        self.linear = linear
        self.on_report = on_report
        self.pos = Window(5)
        self.cur = Window(10)
        self.sync_pos = SynchronousFit(4)          # xa, ya, xb, yb
        self.sync_cur = SynchronousFit(8)          # the radial coils
        self.also = None                           # called with every batch (the flight recorder)
        self.reset()

    def reset(self):
        """A new run (the plant restarted)."""
        self.close_window()
        self.angle = (None, 0.0)                   # (stamp, shaft angle) of the last state
        self.early_cur = None                      # a current that came before its state
        self.missing = 0
        self.k_state = self.k_ax = self.k_rad = -1
        self.sat_now = False
        self.levitating = False
        self.lift_off_time = None
        self.touchdown_steps = 0
        self.next_ns = self.period_ns

    def close_window(self):
        """The window's statistics start again (the run's go on)."""
        self.pos.reset()
        self.cur.reset()
        self.sync_pos.reset()
        self.sync_cur.reset()
        self.steps = self.sat_steps = 0

    def add(self, state=None, current=None, axial=None, radial=None):
        """Add a batch: each of ``state`` (positions, the shaft angle in column 5),
        ``current`` (every coil), ``axial`` and ``radial`` (coil voltages) is None or
        (stamps [ns], values (m, n), arrival [ns, non-decreasing]), of one step each,
        the states following on step by step. A message belongs to the status window
        open when it arrived (ties: state, current, commands), a command's saturation
        counts at the next state, a state whose previous step's commands had not
        arrived counts as missing; ``on_report(stamp)`` is called at the state that
        closes each window, before the window's statistics start again."""
        if self.also is not None:
            self.also(state, current, axial, radial)
        dt_ns = self.dt_ns
        st, cu, ax, rad = (b if b is not None and len(b[0]) else None
                           for b in (state, current, axial, radial))
        if st is None:
            ns = np.zeros(0, dtype=np.int64)
            X = np.zeros((0, 6))
            ts = np.zeros(0, dtype=np.int64)
        else:
            ns, X, ts = st
        m = len(ns)
        # report boundaries (the state that closes each window), as on_state decides them
        ends = []
        next_ns = self.next_ns
        while True:
            i = int(np.searchsorted(ns, next_ns, 'left'))
            if ends:
                i = max(i, ends[-1] + 1)
            if i >= m:
                break
            ends.append(i)
            next_ns += self.period_ns

        # commands: saturation at the next state, the last stamp before each state
        sat_state = np.zeros(m + 1, dtype=bool)     # [m]: after the last state
        sat_state[0] = self.sat_now                 # a command of the previous batch
        last_cmd = []
        for cmd, lim, carried in ((ax, self.v_lim[0], self.k_ax), (rad, self.v_lim[1],
                                                                   self.k_rad)):
            if cmd is None:
                last_cmd.append(np.full(m, carried, dtype=np.int64))
                continue
            cns, V, ct = cmd
            if not self.linear:
                sat = ((V <= lim[0] + 1e-9) | (V >= lim[1] - 1e-9)).any(axis=1)
                sat_state[np.searchsorted(ts, ct[sat], 'right')] = True
            idx = np.searchsorted(ct, ts, 'left')
            k_cmd = cns // dt_ns
            last_cmd.append(np.where(idx > 0, k_cmd[np.maximum(idx - 1, 0)], carried))
            if cmd is ax:
                self.k_ax = int(k_cmd[-1])
            else:
                self.k_rad = int(k_cmd[-1])
        self.sat_now = bool(sat_state[m])
        k = ns // dt_ns
        k_prev = np.concatenate(([self.k_state], k[:-1])) if m else k
        missing = (k_prev >= 0) & ((last_cmd[0] < k_prev) | (last_cmd[1] < k_prev))
        # currents: the window open at arrival; 1x paired with the state of their stamp
        cur_win = pair_theta = None
        if cu is not None:
            cns, I, ct = cu
            j = np.searchsorted(ts, ct, 'right')       # the next state after each current
            cur_win = np.searchsorted(ends, j, 'left')
            prev_ns = np.where(j > 0, ns[np.maximum(j - 1, 0)] if m else 0, self.angle[0]
                               if self.angle[0] is not None else -1)
            prev_th = np.where(j > 0, X[np.maximum(j - 1, 0), 5] if m else 0.0,
                               self.angle[1])
            pair = cns == prev_ns
            pair_theta = np.where(pair, prev_th, np.nan)
            # an early current (it came before its state): the last unpaired one before a
            # state is paired with it if their stamps agree
            u = np.flatnonzero(~pair)
            ju = j[u]
            last_u = u[np.append(ju[1:] != ju[:-1], True) & (ju < m)]
            if len(last_u):
                jn = j[last_u]
                hit = last_u[cns[last_u] == ns[jn]]
                pair_theta[hit] = X[j[hit], 5]
        early_in = self.early_cur
        if early_in is not None and m and early_in[0] == ns[0] and not (
                cu is not None and (j[~pair] == 0).any()):
            self.sync_cur.add(X[0, 5], early_in[3][2:10])
        if m:
            self.early_cur = None
        if cu is not None:
            after = (j == m) & ~pair
            if after.any():
                i = int(np.flatnonzero(after)[-1])
                self.early_cur = (int(cns[i]), (), (), tuple(I[i].tolist()))
        # window by window, in order: add, then report at the state that closes it
        c_a, c_r, mg = self.c_a, self.c_r, self.margin
        if not self.linear and m:
            inside = ((np.abs(X[:, 0]) < mg * c_a) & (np.hypot(X[:, 1], X[:, 2]) < mg * c_r)
                      & (np.hypot(X[:, 3], X[:, 4]) < mg * c_r))
        a = 0
        for w in range(len(ends) + 1):
            b = ends[w] + 1 if w < len(ends) else m
            if b > a:
                seg = slice(a, b)
                self.pos.add_batch(X[seg])
                self.sync_pos.add_batch(X[seg, 5], X[seg, 1:5])
                self.steps += b - a
                self.sat_steps += int(sat_state[a:b].sum())
                self.missing += int(missing[seg].sum())
                if not self.linear:
                    ins = inside[seg]
                    if self.lift_off_time is None and ins.any():
                        self.lift_off_time = float(ns[a + int(np.argmax(ins))]) * 1e-9
                    self.touchdown_steps += int((~ins).sum())
                    self.levitating = bool(ins[-1])
            if cu is not None:
                sel = cur_win == w
                if sel.any():
                    self.cur.add_batch(I[sel])
                    ok = sel & ~np.isnan(pair_theta)
                    self.sync_cur.add_batch(pair_theta[ok], I[ok][:, 2:10])
            if w < len(ends):
                self.next_ns += self.period_ns
                self.on_report(int(ns[ends[w]]))
                self.close_window()
            a = b
        if m:
            last = int(ns[-1])
            self.k_state = last // dt_ns
            self.angle = (last, float(X[-1, 5]))

    def add_one(self, key, stamp, values):
        """One message (``key``: 'state', 'current', 'axial' or 'radial'): a batch of one."""
        self.add(**{key: (np.array([stamp], dtype=np.int64),
                          np.asarray(values, dtype=float)[None, :],
                          np.zeros(1, dtype=np.int64))})
