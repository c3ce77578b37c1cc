"""The flight recorder: the last seconds of the loop before an event, kept without a bag.

A commissioning engineer's AMB controller keeps a ring buffer of its signals and
freezes it when it trips, so that what led up to the trip can be read afterwards even
when nothing was being recorded. ``FlightRecorder`` does that for a run: it holds the
last ``window`` seconds of the monitor's six stepped topics (the rotor's positions and
shaft angle, the coil currents, the axial and radial voltages, what the probes and the
current sensors read) in fixed ring buffers,
and on ``trigger`` (a trip, an injected fault) it captures the ``window`` before the
event and ``post`` after it. Memory is bounded whatever the run's length:
(window + post) / dt steps of 45 values, about 2.2 MB at 10 kHz for 0.5 s + 0.1 s.

``write_capture`` saves a capture as a small rosbag2 bag (MCAP) of those topics and
``plot_capture`` draws it (compute apart from plot); ``amb-run`` keeps them in the run
folder's ``trips/``, also with ``--no-record``. ROS-free: the monitor feeds it the
batches its statistics take.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from amb_ros.errors import require

KEYS = ('state', 'current', 'axial', 'radial',     # LoopStatistics.add's batches
        'measured', 'measured_current')             # and what the sensors measured
SLACK_S = 0.2                                       # sim time an event may be heard late


@dataclass
class Capture:
    """The signals around one event: ``series[key] = (stamps [ns], values (m, n))``."""
    reason: str                   # what triggered it: a trip's or a fault's one line
    t_ns: int                     # the event's sim time [ns]
    series: dict = field(default_factory=dict)
    rule: str = 'event'           # its kind in a word: the trip rule, 'fault'

    def to_dict(self) -> dict:
        """The capture's summary (JSON-able): what, when, how many steps of each."""
        return {'reason': self.reason, 'rule': self.rule, 't_s': self.t_ns * 1e-9,
                'steps': {k: int(len(s[0])) for k, s in self.series.items()}}


class _Ring:
    """The last ``n`` rows of (stamp, values) of one topic."""

    def __init__(self, n):
        self.n = n
        self.stamps = None
        self.values = None
        self.head = 0                 # where the next row goes
        self.count = 0

    def add(self, stamps, values):
        values = np.asarray(values, dtype=float)
        if self.values is None or self.values.shape[1] != values.shape[1]:
            self.stamps = np.zeros(self.n, dtype=np.int64)
            self.values = np.zeros((self.n, values.shape[1]))
            self.head = self.count = 0
        m = len(stamps)
        if m >= self.n:                         # only the newest n matter
            stamps, values, m = stamps[-self.n:], values[-self.n:], self.n
        idx = (self.head + np.arange(m)) % self.n
        self.stamps[idx] = stamps
        self.values[idx] = values
        self.head = (self.head + m) % self.n
        self.count = min(self.n, self.count + m)

    def between(self, lo_ns, hi_ns):
        """The held rows with lo <= stamp <= hi, oldest first."""
        if not self.count:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 0))
        idx = (self.head - self.count + np.arange(self.count)) % self.n
        s, v = self.stamps[idx], self.values[idx]
        keep = (s >= lo_ns) & (s <= hi_ns)
        return s[keep], v[keep]

    def newest(self):
        return int(self.stamps[(self.head - 1) % self.n]) if self.count else None


class FlightRecorder:
    """The last ``window`` s of the loop, captured around events.

    Parameters
    ----------
    dt : float
        The control period [s].
    window, post : float
        Seconds kept before an event, and after it [s].
    max_captures : int
        Events captured at most in a run (the first ones: what a trip set off is in
        the first capture).
    """

    def __init__(self, dt: float, window: float, post: float, max_captures: int = 4):
        require('flight.window', window, window > 0, '> 0 s')
        require('flight.post', post, post >= 0, '>= 0 s')
        self.dt_ns = int(round(dt * 1e9))
        self.window_ns = int(round(window * 1e9))
        self.post_ns = int(round(post * 1e9))
        # and a slack for an event heard late (a trip message comes after the states of
        # the steps it followed; the monitor takes its topics in batches)
        n = int(round((window + post + max(SLACK_S, post)) / dt)) + 2
        self.rings = {k: _Ring(n) for k in KEYS}
        self.max_captures = max_captures
        self.pending = []                       # [(t_ns, reason)] waiting for their post
        self.captures = []

    def add(self, state=None, current=None, axial=None, radial=None,
            measured=None, measured_current=None) -> None:
        """A batch as ``LoopStatistics.add`` takes it (and ``measured``,
        ``measured_current``: the probes' and current sensors' readings the controllers
        took): each None or (stamps [ns], values (m, n), arrival); captures whose
        ``post`` has passed are cut."""
        batches = {k: (np.asarray(b[0], dtype=np.int64), np.asarray(b[1], dtype=float))
                   for k, b in zip(KEYS, (state, current, axial, radial, measured,
                                          measured_current))
                   if b is not None and len(b[0])}
        while batches:
            # a capture is cut when its post has passed, before newer rows overwrite its
            # window: the batch goes in up to the next event's end first
            end = min((t + self.post_ns for t, _, _ in self.pending), default=None)
            first, rest = batches, {}
            if end is not None:
                first = {}
                for k, (s, v) in batches.items():
                    i = int(np.searchsorted(s, end, 'right'))
                    if i:
                        first[k] = (s[:i], v[:i])
                    if i < len(s):
                        rest[k] = (s[i:], v[i:])
                if not first:                   # nothing before the end: all of it
                    first, rest = batches, {}
            for k, (s, v) in first.items():
                self.rings[k].add(s, v)
            self._cut(final=False)
            batches = rest

    def trigger(self, t_ns: int, reason: str, rule: str = 'event') -> bool:
        """An event at sim time ``t_ns``: captured once ``post`` has passed (False when
        the run already has ``max_captures``)."""
        if len(self.captures) + len(self.pending) >= self.max_captures:
            return False
        self.pending.append((int(t_ns), str(reason), str(rule)))
        self._cut(final=False)              # heard after its post had passed already
        return True

    def finish(self) -> list:
        """The run's end: the events still waiting are captured with what came after
        them. Returns every capture."""
        self._cut(final=True)
        return self.captures

    def _cut(self, final):
        if not self.pending:
            return
        now = self.rings['state'].newest()
        left = []
        for t_ns, reason, rule in self.pending:
            if final or (now is not None and now >= t_ns + self.post_ns):
                lo, hi = t_ns - self.window_ns, t_ns + self.post_ns
                self.captures.append(Capture(reason, t_ns, {
                    k: r.between(lo, hi) for k, r in self.rings.items()}, rule))
            else:
                left.append((t_ns, reason, rule))
        self.pending = left


def write_capture(cap: Capture, path: str, topics: dict) -> None:
    """``cap`` as a small rosbag2 bag (MCAP) at ``path``: one JointState per step and
    topic (``topics[key] = (resolved name, channel names, field)``, field 'position' or
    'effort'), stamped and logged at its sim time, readable by ``rosbags`` and the ROS
    tools as any bag of the stack."""
    from amb_ros.bag import TYPES, BagWriter, relative
    from amb_ros.cdr import JointStateCodec
    used = {k: v for k, v in topics.items() if len(cap.series.get(k, ((),))[0])}
    bag = BagWriter(path, {name: TYPES[relative(name)] for name, _, _ in used.values()})
    try:
        for k, (name, names, fld) in used.items():
            s, v = cap.series[k]
            x = v[:, :len(names)]
            bag.write_values(name, JointStateCodec(list(names)), s,
                             (x if fld == 'position' else None, None,
                              x if fld == 'effort' else None), s)
    finally:
        bag.close()
    if bag.error is not None:
        raise OSError(bag.error)


def _orbit(ax, cap):
    """The rotor's orbit at both bearings over the capture (x against y, um), where it
    was at the event marked."""
    s, v = cap.series.get('state', (np.zeros(0), np.zeros((0, 0))))
    if len(s) and v.shape[1] >= 5:
        at = int(np.searchsorted(s, cap.t_ns))
        for j, (name, c) in enumerate((('A', 'C0'), ('B', 'C1'))):
            x, y = 1e6 * v[:, 1 + 2 * j], 1e6 * v[:, 2 + 2 * j]
            ax.plot(x, y, lw=0.6, color=c, label='bearing %s' % name)
            if at < len(s):
                ax.plot(x[at], y[at], 'o', ms=5, color=c)
        ax.legend(fontsize=7, loc='upper right')
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel('x, along the magnets\' x axis [um]')
    ax.set_ylabel('y [um]')
    ax.set_title('orbit (o: at the event)', fontsize=9)
    ax.grid(alpha=0.3)


def plot_capture(cap: Capture, path: str, names: dict) -> None:
    """The capture drawn to ``path`` (PNG): positions (and, dotted, what the probes read),
    coil currents and voltages against the time from the event, the event marked, and
    the orbit at both bearings."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(12, 7.5))
    gs = fig.add_gridspec(3, 2, width_ratios=(3.0, 1.4))
    axs = [fig.add_subplot(gs[0, 0])]
    axs += [fig.add_subplot(gs[i, 0], sharex=axs[0]) for i in (1, 2)]
    _orbit(fig.add_subplot(gs[:, 1]), cap)
    panels = (('state', 1e6, 'position [um]', 5), ('current', 1.0, 'coil current [A]', None),
              ('radial', 1.0, 'voltage [V]', None))
    for ax, (key, scale, label, ncol) in zip(axs, panels):
        s, v = cap.series.get(key, (np.zeros(0), np.zeros((0, 0))))
        if key == 'radial' and 'axial' in cap.series:
            sa, va = cap.series['axial']
            if len(sa):
                for j, name in enumerate(names.get('axial', ())):
                    ax.plot((sa - cap.t_ns) * 1e-6, va[:, j], lw=0.8, label=name)
        if len(s):
            cols = range(v.shape[1] if ncol is None else min(ncol, v.shape[1]))
            for j in cols:
                ax.plot((s - cap.t_ns) * 1e-6, v[:, j] * scale, lw=0.8,
                        label=list(names.get(key, ()))[j] if j < len(names.get(key, ()))
                        else str(j))
        sm, vm = cap.series.get('measured', (np.zeros(0), None))
        if key == 'state' and len(sm):            # what the controllers read, dashed
            for j in range(min(5, vm.shape[1])):
                ax.plot((sm - cap.t_ns) * 1e-6, vm[:, j] * scale, lw=0.7, ls=':',
                        color='C%d' % j, label='%s read' % list(names.get(key, ()))[j]
                        if j < len(names.get(key, ())) else None)
        ax.axvline(0.0, color='k', lw=1.0, ls='--')
        ax.set_ylabel(label)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6, ncol=5, loc='upper left')
        ax.grid(alpha=0.3)
    axs[-1].set_xlabel('time from the event [ms]')
    axs[0].set_title('flight recorder: %s' % cap.reason[:90], fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
