"""Protection: the trip rules of an AMB controller and the de-levitation after a trip.

Both controllers run the sensor rules on the same measurements (every axis's
position), so both trip on the same step without waiting for each other: the rules run in the control cycle, as they do in a
commercial AMB controller's processor. The orbit rule needs the setpoints: each
controller judges its own bearings and the other obeys its trip on
``amb/protection/trip``. The rules arm once the rotor levitates (every axis within
``arm_zone`` of its clearance from its setpoint for ``ARM_S``); before that the lift-off
is judged by the start-up, not by trips.

Rules (each names the axis or coil, the value and the limit):
- orbit: a bearing beyond ``orbit_limit`` x clearance from its setpoint (ISO 14839-2
  zone C/D) for ``orbit_time`` (the time out there, leaking at a quarter of the rate
  while inside: an orbit crossing the limit a fifth of each turn or more trips);
- sensor range: a reading beyond ``sensor_range`` clearances from the centre, where the
  backup bearing cannot let the rotor be;
- sensor jump: a reading further than ``sensor_jump`` from the prediction
  2 x[k-1] - x[k-2] (the largest magnet force moves the rotor far less in one step),
  judged while the readings are within ``JUMP_ZONE`` of the clearance (no impact);
- sensor frozen: a reading unchanged for ``frozen_samples`` samples.

``Delevitation`` is what the controller sends after a trip: every coil at the
amplifier's lowest voltage (``coils_off``), or every coil current ramped from its
value at the trip to zero in ``ramp_time`` by a proportional current loop (``ramp``).
"""
import math
from dataclasses import dataclass

from amb_ros.model.channels import AXES, COILS

ARM_S = 0.05
JUMP_ZONE = 0.8             # the jump rule judges readings within this of the clearance
GROUPS = (('z', (0,)), ('A', (1, 2)), ('B', (3, 4)))


@dataclass(frozen=True)
class TripRules:
    """The limits of the trip rules (the ``protection.*`` parameters; see the module).

    ``orbit_limit``, ``sensor_range``, ``arm_zone``: fractions of the clearance;
    ``orbit_time`` [s]; ``sensor_jump`` [m]; ``frozen_samples``: samples;
    ``c_a``, ``c_r``: the backup bearing's axial and radial clearance [m].
    """
    orbit_limit: float
    orbit_time: float
    sensor_range: float
    sensor_jump: float
    frozen_samples: int
    arm_zone: float
    c_a: float
    c_r: float


class Protection:
    def __init__(self, rules, setpoints, dt):
        """``rules``: TripRules; ``setpoints``: z, xa, ya, xb, yb [m], None for the axes
        another controller judges (their bearing is left out of the orbit rule and of
        arming)."""
        self.rules = rules
        self.dt = dt
        self.sp = list(setpoints)
        self.groups = [(n, ix) for n, ix in GROUPS if all(setpoints[i] is not None for i in ix)]
        c_r, c_a = rules.c_r, rules.c_a
        self.clear = [c_a, c_r, c_r, c_r, c_r]
        self.armed = False
        self.arm_count = 0
        self.orbit_count = [0, 0, 0]                # z, A, B
        self.frozen = [0] * 5
        self.hist = None                            # (x[k-1], x[k-2])

    def check(self, t, pos):
        """None, or the trip {'rule', 'channel', 'value', 'limit', 't'} of this sample.
        (Run every step by both controllers: written out per group and per rule, each
        rule's first axis deciding as before, the rules in the order of the module.)"""
        r, c, sp = self.rules, self.clear, self.sp
        pos = list(pos)
        dev = []
        for _, ix in self.groups:
            i = ix[0]
            if len(ix) == 2:
                k = ix[1]
                dev.append(math.sqrt((pos[i] - sp[i]) ** 2 + (pos[k] - sp[k]) ** 2) / c[i])
            else:
                dev.append(math.sqrt((pos[i] - sp[i]) ** 2) / c[i])
        if not self.armed:
            self.arm_count = self.arm_count + 1 if max(dev) < r.arm_zone else 0
            self.armed = self.arm_count * self.dt >= ARM_S
            self.hist = (pos, pos)
            return None
        trip = None
        rng = r.sensor_range
        for j in range(5):
            x = pos[j]
            if abs(x) > rng * c[j]:
                trip = ('sensor range', AXES[j], abs(x), rng * c[j])
                break
        jump = r.sensor_jump
        x1, x2 = self.hist
        if jump > 0 and trip is None:
            for j in range(5):
                x, a, b = pos[j], x1[j], x2[j]
                e = abs(x - 2.0 * a + b)
                # away from the backup bearing only magnets, gravity and unbalance act (an
                # impact there is a real jump of the velocity)
                if e > jump:
                    far = JUMP_ZONE * c[j]
                    if abs(x) < far and abs(a) < far and abs(b) < far:
                        trip = ('sensor jump', AXES[j], e, jump)
                        break
        nf = r.frozen_samples
        if nf > 0:
            fr = self.frozen
            for j in range(5):
                fr[j] = fr[j] + 1 if pos[j] == x1[j] else 0
                if fr[j] >= nf and trip is None:
                    trip = ('sensor frozen', AXES[j], fr[j], nf)
        self.hist = (pos, x1)
        lim, n_orbit = r.orbit_limit, r.orbit_time / self.dt
        oc = self.orbit_count
        for j, (name, _) in enumerate(self.groups):
            # time beyond the limit, leaking at a quarter of its rate: a whirling orbit
            # out there a fifth of each turn or more trips too
            oc[j] = oc[j] + 1 if dev[j] > lim else max(0.0, oc[j] - 0.25)
            if oc[j] > n_orbit and trip is None:
                trip = ('orbit', name, dev[j], lim)
        if trip is None:
            return None
        return {'rule': trip[0], 'channel': trip[1], 'value': float(trip[2]),
                'limit': float(trip[3]), 't': t}


class OverCurrent:
    """The amplifiers' own over-current trip (the plant's ``amplifier.max_current``):
    a coil current above ``limit`` [A] for ``duration`` [s] (0 = never)."""

    def __init__(self, limit, duration, dt):
        self.limit, self.n, self.count = limit, duration / dt, [0] * 10

    def check(self, t, cur):
        lim = self.limit
        if lim <= 0:
            return None
        if max(cur) <= lim and min(cur) >= -lim and not any(self.count):
            return None                    # every count stays 0: nothing to judge
        trip = None
        for j, i in enumerate(cur):
            self.count[j] = self.count[j] + 1 if abs(i) > self.limit else 0
            if self.count[j] > self.n and trip is None:
                trip = {'rule': 'coil current', 'channel': COILS[j], 'value': float(abs(i)),
                        'limit': float(self.limit), 't': t}
        return trip


def trip_of(msg, stamp_ns):
    """The trip of an ``amb/protection/trip`` DiagnosticArray (rclpy's or a bag's: any
    object with its fields) stamped ``stamp_ns``, or None when it is not one. Bounded:
    any peer may publish there, and a trip from anyone is obeyed, like an emergency
    stop; a field that is missing or not a number gets a neutral value."""
    if len(msg.status) < 1 or len(msg.status) > 8:
        return None
    st = msg.status[0]
    vals = {kv.key[:40]: kv.value[:200] for kv in st.values[:16]}
    try:
        t = float(vals.get('t', 'nan'))
        value, limit = float(vals.get('value', 'nan')), float(vals.get('limit', 'nan'))
    except ValueError:
        t = value = limit = float('nan')
    by = st.name[:80]
    by = by[len('amb_ros/'):-len('/trip')] if by.startswith('amb_ros/') and \
        by.endswith('/trip') else by or 'an unnamed publisher'
    return {'rule': vals.get('rule', 'external')[:60], 'channel': vals.get('channel', '-')[:20],
            'value': value if math.isfinite(value) else 0.0,
            'limit': limit if math.isfinite(limit) else 0.0,
            't': t if math.isfinite(t) and abs(t) < 1e9 else stamp_ns * 1e-9, 'by': by}


def describe(trip):
    """One line of a trip: the rule, its channel, the value and the limit."""
    unit = {'orbit': 'of the clearance', 'coil current': 'A', 'sensor frozen': 'samples',
            'silent controller': 's of wall time'}.get(trip['rule'], 'm')
    return 'trip at t = %.4f s: %s on %s, %.4g > %.4g %s (%s)' % (
        trip['t'], trip['rule'], trip['channel'], trip['value'], trip['limit'], unit,
        trip.get('by', 'this controller'))


class Delevitation:
    """The voltages after a trip for the coils ``coils`` (indices into the ten)."""

    def __init__(self, action, ramp_time, v_lo, v_hi, R, L0, dt):
        self.action, self.T = action, ramp_time
        self.v_lo, self.v_hi, self.R, self.L0, self.dt = v_lo, v_hi, R, L0, dt
        self.t0 = self.i0 = None

    def step(self, t, cur):
        """Coil voltages at t; ``cur``: the measured currents of these coils (ramp)."""
        if self.action == 'coils_off' or cur is None:
            return list(self.v_lo)
        if self.t0 is None:
            self.t0, self.i0 = t, list(cur)
        f = max(0.0, 1.0 - (t - self.t0) / self.T)
        if f == 0.0:
            return list(self.v_lo)
        out = []
        tc = 5.0 * self.dt                  # the current loop's time constant
        for i0, i, lo, hi, R, L in zip(self.i0, cur, self.v_lo, self.v_hi, self.R, self.L0):
            ref = f * i0
            v = R * ref + L * (ref - i) / tc - L * i0 / self.T
            out.append(min(max(v, lo), hi))
        return out
