"""Gains scheduled over the spin speed: a cascade or PID law whose gains are given at
several speeds (``schedule.*``), as commercial AMB controllers schedule theirs.

The rule: each scheduled gain is linear in the speed between two neighbouring points
of ``schedule.speeds`` and held at the end value beyond the first and the last point
(``schedule_point``); a gain not scheduled keeps the law's own value at every speed.
The speed is the drive's speed reference ``spin_at(t)`` (``spin.*``), as controllers
that take it from the drive do; the law re-tunes itself whenever it changes, with the
integral term carried across (``analysis.cascade.retune``: a change of Ki alone moves
no voltage), so a spin-up switches the gains bumplessly. The acceptance judges every
scheduled point and the midpoints between them (``stack.acceptance.judged_speeds``),
through ``schedule_to``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from amb_ros.analysis.cascade import CascadeGains
from amb_ros.control.laws import PerAxisCascade
from amb_ros.errors import ParameterError
from amb_ros.jit import Row, jitable
from amb_ros.model.rotor import SpinProfile

GAINS = ('Kp', 'Ki', 'Kd', 'Kdd')
MAX_POINTS = 16


@jitable
def schedule_point(speeds: Row, w: float) -> tuple[int, float]:
    """(i, s): the speed ``w`` lies between speeds[i] and speeds[i + 1] at the fraction s
    of that interval, s clamped to [0, 1] beyond the ends."""
    n = len(speeds)
    if w <= speeds[0]:
        return 0, 0.0
    if w >= speeds[n - 1]:
        return n - 2, 1.0
    i = 0
    while w > speeds[i + 1]:
        i += 1
    return i, (w - speeds[i]) / (speeds[i + 1] - speeds[i])


@dataclass(frozen=True)
class GainSchedule:
    """``speeds`` [rad/s], strictly increasing, and per gain name (``GAINS``) its values
    at those speeds, or () for a gain that is not scheduled."""
    speeds: tuple
    values: dict

    def __post_init__(self):
        sp = self.speeds
        ok = 2 <= len(sp) <= MAX_POINTS and all(
            math.isfinite(w) and 0.0 <= w <= 1e5 for w in sp) and all(
            b > a for a, b in zip(sp, sp[1:]))
        if not ok:
            raise ParameterError('schedule.speeds', list(sp), '2 to %d strictly increasing '
                                 'speeds in [0, 1e5] rad/s (or none: no schedule)' % MAX_POINTS)
        for g, v in self.values.items():
            if len(v) and len(v) != len(sp):
                raise ParameterError('schedule.' + g, list(v), 'one value per speed of '
                                     'schedule.speeds (%d), or none' % len(sp))
            for x in v:
                if not math.isfinite(x) or x < 0.0 or (g == 'Kp' and x == 0.0):
                    raise ParameterError('schedule.' + g, x, '%s 0' % (
                        '>' if g == 'Kp' else '>='))
        if not any(len(v) for v in self.values.values()):
            raise ParameterError('schedule.speeds', list(sp), 'speeds with at least one '
                                 'of schedule.Kp, .Ki, .Kd, .Kdd given at them')

    def gains_at(self, base: CascadeGains, w: float) -> CascadeGains:
        """The gains in force at spin speed ``w`` [rad/s]: ``base`` where not scheduled."""
        i, s = schedule_point(self.speeds, w)
        kw = {g: v[i] + s * (v[i + 1] - v[i]) for g, v in self.values.items() if len(v)}
        return base.with_(**kw)


class ScheduledCascade(PerAxisCascade):
    """A cascade (or PID) law on its axes with its gains following ``schedule`` over the
    speed of the spin profile ``spin``. ``set_gains`` (a live set) replaces the gains
    that are not scheduled; the compiled loop leaves its steps to this Python one."""

    def __init__(self, axes: Sequence, schedule: GainSchedule, spin: SpinProfile):
        super().__init__(axes)
        self.schedule, self.spin = schedule, spin
        self.base = self.axes[0].gains
        self.speed = 0.0
        self.schedule_to(0.0)

    def schedule_to(self, speed: float) -> None:
        """Put the gains of spin speed ``speed`` [rad/s] in force, bumplessly."""
        g = self.schedule.gains_at(self.base, speed)
        for a in self.axes:
            a.retune(g)
        self.speed = speed

    def set_gains(self, gains: CascadeGains) -> None:
        self.base = gains
        self.schedule_to(self.speed)

    def step(self, t, pos, vel, cur):
        w = self.spin.at(t)[0]
        if w != self.speed:
            self.schedule_to(w)
        return super().step(t, pos, vel, cur)


def gain_schedule(p) -> GainSchedule | None:
    """The GainSchedule of a controller's ``schedule.*`` parameters, None without one;
    ParameterError naming the key for a law whose gains cannot be scheduled."""
    speeds = tuple(p.get('schedule.speeds', ()))
    values = {g: tuple(p.get('schedule.' + g, ())) for g in GAINS}
    if not speeds:
        given = [g for g, v in values.items() if v]
        if given:
            raise ParameterError('schedule.' + given[0], list(values[given[0]]),
                                 'none without schedule.speeds')
        return None
    if p['law'] not in ('cascade', 'pid'):
        raise ParameterError('schedule.speeds', list(speeds), 'none for law %s: a schedule '
                             'takes the gains of a cascade or pid law' % p['law'])
    if p['law'] == 'pid' and values['Kdd']:
        raise ParameterError('schedule.Kdd', list(values['Kdd']), 'none for law pid (it has '
                             'no Kdd)')
    return GainSchedule(speeds, values)


__all__ = ['GainSchedule', 'ScheduledCascade', 'gain_schedule', 'schedule_point', 'GAINS']
