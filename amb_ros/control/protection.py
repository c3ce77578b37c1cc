"""Protection: the trip rules of an AMB controller and the de-levitation after a trip.

Both controllers run the sensor rules on the same measurements (every axis's
position), so both trip on the same step without waiting for each other: the rules run in the
control cycle, as they do in a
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
from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Sequence

from amb_ros.jit import Row, jitable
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


# A Protection's state row P and its rules' row R, each field named once (the compiled
# loop, engine.loop_kernel, keeps them as its PR and RULES rows).
P_ARMED, P_ARM_COUNT = 0, 1
P_ORBIT = 2              # 3: the time out beyond the orbit limit of the groups z, A, B
P_FROZEN = 5             # 5: each axis's unchanged samples
P_X1, P_X2 = 10, 15      # 5 each: the readings of the last sample and of the one before
N_PROTECT = 20
(R_ACTIVE, R_ORBIT_LIMIT, R_ORBIT_SAMPLES, R_SENSOR_RANGE, R_SENSOR_JUMP,
 R_FROZEN_SAMPLES, R_ARM_ZONE, R_ARM_S, R_DT, R_JUMP_ZONE) = range(10)
R_CLEAR = 10             # 5: each axis's clearance [m]
R_SETPOINT = 15          # 5: each axis's setpoint [m] (NaN: another controller's)
R_GROUP = 20             # 3: 1 where this controller judges the group z, A, B
N_RULES = 23
# what protect_check returns first: no trip, or the rule that tripped
TRIP_NONE, TRIP_RANGE, TRIP_JUMP, TRIP_FROZEN, TRIP_ORBIT = range(5)
RULE_NAMES = ('', 'sensor range', 'sensor jump', 'sensor frozen', 'orbit')


@jitable
def _deviation(R: Row, pos: Row, g: int) -> float:
    """Group g's distance from its setpoint over its clearance, -1 where not judged."""
    if R[R_GROUP + g] == 0.0:
        return -1.0
    if g == 0:
        return math.sqrt((pos[0] - R[R_SETPOINT]) ** 2) / R[R_CLEAR]
    i = 2 * g - 1
    return math.sqrt((pos[i] - R[R_SETPOINT + i]) ** 2 + (pos[i + 1] - R[R_SETPOINT + i + 1])
                     ** 2) / R[R_CLEAR + i]


@jitable
def protect_check(P: Row, R: Row, pos: Row) -> tuple[int, int, float, float]:
    """The trip rules on one sample of the five readings ``pos``, the state row ``P``
    moved on: (rule, axis or group, value, limit), rule TRIP_NONE or the first rule that
    tripped, in the order of the module (every rule's counts move on regardless)."""
    d0, d1, d2 = _deviation(R, pos, 0), _deviation(R, pos, 1), _deviation(R, pos, 2)
    if P[P_ARMED] == 0.0:
        dmax = max(d0, max(d1, d2))
        P[P_ARM_COUNT] = P[P_ARM_COUNT] + 1.0 if dmax < R[R_ARM_ZONE] else 0.0
        P[P_ARMED] = 1.0 if P[P_ARM_COUNT] * R[R_DT] >= R[R_ARM_S] else 0.0
        for j in range(5):
            P[P_X1 + j] = pos[j]
            P[P_X2 + j] = pos[j]
        return TRIP_NONE, 0, 0.0, 0.0
    rule, idx, val, lim = TRIP_NONE, 0, 0.0, 0.0
    rng = R[R_SENSOR_RANGE]
    for j in range(5):
        c = rng * R[R_CLEAR + j]
        if abs(pos[j]) > c:
            rule, idx, val, lim = TRIP_RANGE, j, abs(pos[j]), c
            break
    jump = R[R_SENSOR_JUMP]
    if jump > 0 and rule == TRIP_NONE:
        for j in range(5):
            x, a, b = pos[j], P[P_X1 + j], P[P_X2 + j]
            e = abs(x - 2.0 * a + b)
            # away from the backup bearing only magnets, gravity and unbalance act (an
            # impact there is a real jump of the velocity)
            if e > jump:
                far = R[R_JUMP_ZONE] * R[R_CLEAR + j]
                if abs(x) < far and abs(a) < far and abs(b) < far:
                    rule, idx, val, lim = TRIP_JUMP, j, e, jump
                    break
    nf = R[R_FROZEN_SAMPLES]
    if nf > 0:
        for j in range(5):
            f = P_FROZEN + j
            P[f] = P[f] + 1.0 if pos[j] == P[P_X1 + j] else 0.0
            if P[f] >= nf and rule == TRIP_NONE:
                rule, idx, val, lim = TRIP_FROZEN, j, P[f], nf
    for j in range(5):
        P[P_X2 + j] = P[P_X1 + j]
        P[P_X1 + j] = pos[j]
    olim, n_orbit = R[R_ORBIT_LIMIT], R[R_ORBIT_SAMPLES]
    for g in range(3):
        if R[R_GROUP + g] == 0.0:
            continue
        d = d0 if g == 0 else d1 if g == 1 else d2
        # time beyond the limit, leaking at a quarter of its rate: a whirling orbit out
        # there a fifth of each turn or more trips too
        o = P_ORBIT + g
        P[o] = P[o] + 1.0 if d > olim else max(0.0, P[o] - 0.25)
        if P[o] > n_orbit and rule == TRIP_NONE:
            rule, idx, val, lim = TRIP_ORBIT, g, d, olim
    return rule, idx, val, lim


class Protection:
    def __init__(self, rules: TripRules, setpoints: Sequence[float | None], dt: float) -> None:
        """``rules``: TripRules; ``setpoints``: z, xa, ya, xb, yb [m], None for the axes
        another controller judges (their bearing is left out of the orbit rule and of
        arming). The state and the rules are the rows ``P`` and ``R`` of
        ``protect_check``."""
        self.rules = rules
        self.dt = dt
        self.sp = list(setpoints)
        self.groups = [(n, ix) for n, ix in GROUPS if all(setpoints[i] is not None for i in ix)]
        c_r, c_a = rules.c_r, rules.c_a
        self.clear = [c_a, c_r, c_r, c_r, c_r]
        R = [0.0] * N_RULES
        R[R_ACTIVE] = 1.0
        R[R_ORBIT_LIMIT], R[R_ORBIT_SAMPLES] = rules.orbit_limit, rules.orbit_time / dt
        R[R_SENSOR_RANGE], R[R_SENSOR_JUMP] = rules.sensor_range, rules.sensor_jump
        R[R_FROZEN_SAMPLES], R[R_ARM_ZONE] = rules.frozen_samples, rules.arm_zone
        R[R_ARM_S], R[R_DT], R[R_JUMP_ZONE] = ARM_S, dt, JUMP_ZONE
        R[R_CLEAR:R_CLEAR + 5] = self.clear
        R[R_SETPOINT:R_SETPOINT + 5] = [math.nan if x is None else x for x in self.sp]
        R[R_GROUP:R_GROUP + 3] = [float(any(n == g for g, _ in self.groups))
                                  for n, _ in GROUPS]
        self.R = R
        self.P = [0.0] * N_PROTECT

    armed = property(lambda self: self.P[P_ARMED] != 0.0)

    def check(self, t: float, pos: Sequence[float]) -> dict | None:
        """None, or the trip {'rule', 'channel', 'value', 'limit', 't'} of this sample
        (``protect_check``)."""
        rule, i, value, limit = protect_check(self.P, self.R, list(pos))
        if rule == TRIP_NONE:
            return None
        return {'rule': RULE_NAMES[rule], 'channel': GROUPS[i][0] if rule == TRIP_ORBIT
                else AXES[i], 'value': float(value), 'limit': float(limit), 't': t}


@jitable
def overcurrent_check(count: Row, cur: Row, limit: float, n: float) -> int:
    """The amplifiers' watch of the ten coil currents ``cur``: each coil's count of
    samples above ``limit`` [A] moved on; -1, or the first coil whose count passed n."""
    trip = -1
    for j in range(10):
        count[j] = count[j] + 1.0 if abs(cur[j]) > limit else 0.0
        if count[j] > n and trip < 0:
            trip = j
    return trip


class OverCurrent:
    """The amplifiers' own over-current trip (the plant's ``amplifier.max_current``):
    a coil current above ``limit`` [A] for ``duration`` [s] (0 = never)
    (``overcurrent_check`` on the counts)."""

    def __init__(self, limit: float, duration: float, dt: float) -> None:
        self.limit, self.n, self.count = limit, duration / dt, [0.0] * 10

    def check(self, t: float, cur: Sequence[float]) -> dict | None:
        lim = self.limit
        if lim <= 0:
            return None
        if max(cur) <= lim and min(cur) >= -lim and not any(self.count):
            return None                    # every count stays 0: nothing to judge
        j = overcurrent_check(self.count, cur, lim, self.n)
        if j < 0:
            return None
        return {'rule': 'coil current', 'channel': COILS[j], 'value': float(abs(cur[j])),
                'limit': float(lim), 't': t}


def trip_of(msg: object, stamp_ns: int) -> dict | None:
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


def describe(trip: dict) -> str:
    """One line of a trip: the rule, its channel, the value and the limit."""
    unit = {'orbit': 'of the clearance', 'coil current': 'A', 'sensor frozen': 'samples',
            'silent controller': 's of wall time'}.get(trip['rule'], 'm')
    return 'trip at t = %.4f s: %s on %s, %.4g > %.4g %s (%s)' % (
        trip['t'], trip['rule'], trip['channel'], trip['value'], trip['limit'], unit,
        trip.get('by', 'this controller'))


class Delevitation:
    """The voltages after a trip for the coils ``coils`` (indices into the ten)."""

    def __init__(self, action: str, ramp_time: float, v_lo: Sequence[float], v_hi: Sequence[float],
                 R: Sequence[float], L0: Sequence[float], dt: float) -> None:
        self.action, self.T = action, ramp_time
        self.v_lo, self.v_hi, self.R, self.L0, self.dt = v_lo, v_hi, R, L0, dt
        self.t0 = self.i0 = None

    def step(self, t: float, cur: Sequence[float] | None) -> list[float]:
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
