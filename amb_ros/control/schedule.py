"""Gains scheduled over the spin speed: a cascade or PID law whose gains are given at
several speeds (``schedule.*``), as commercial AMB controllers schedule theirs, and an
lti law whose notches are (``ScheduledLti``: its sections designed at each point and
interpolated between them).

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
from dataclasses import dataclass, replace
from typing import Sequence
from typing import TYPE_CHECKING

import numpy as np

from amb_ros.analysis.cascade import CascadeGains
from amb_ros.control.laws import PerAxisCascade
from amb_ros.control.lti import S_A1, S_A2, S_B0, S_B1, S_B2, LtiLaw, sos_of
from amb_ros.errors import ParameterError
from amb_ros.jit import Row, jitable
from amb_ros.model.rotor import SpinProfile

if TYPE_CHECKING:
    from amb_ros.control.lti import LtiSpec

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


def check_speeds(sp: Sequence[float]) -> tuple[float, ...]:
    """``sp`` when it is 2 to MAX_POINTS strictly increasing speeds in [0, 1e5] rad/s,
    else ParameterError naming schedule.speeds."""
    ok = 2 <= len(sp) <= MAX_POINTS and all(
        math.isfinite(w) and 0.0 <= w <= 1e5 for w in sp) and all(
        b > a for a, b in zip(sp, sp[1:]))
    if not ok:
        raise ParameterError('schedule.speeds', list(sp), '2 to %d strictly increasing '
                             'speeds in [0, 1e5] rad/s (or none: no schedule)' % MAX_POINTS)
    return sp


@dataclass(frozen=True)
class GainSchedule:
    """``speeds`` [rad/s], strictly increasing, and per gain name (``GAINS``) its values
    at those speeds, or () for a gain that is not scheduled."""
    speeds: tuple
    values: dict

    def __post_init__(self):
        sp = check_speeds(self.speeds)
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


class _FollowsSpeed:
    """A scheduled law's step: re-tuned to the drive's speed reference first
    (``schedule_to``), then the law's own."""

    def step(self, t, pos, vel, cur):
        w = self.spin.at(t)[0]
        if w != self.speed:
            self.schedule_to(w)
        return super().step(t, pos, vel, cur)


class ScheduledCascade(_FollowsSpeed, PerAxisCascade):
    """A cascade (or PID) law on its axes with its gains following ``schedule`` over the
    speed of the spin profile ``spin``. ``set_gains`` (a live set) replaces the gains
    that are not scheduled; the compiled loop leaves its steps to this Python one."""

    def __init__(self, axes: Sequence, schedule: GainSchedule, spin: SpinProfile) -> None:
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


class ScheduledLti(_FollowsSpeed, LtiLaw):
    """An lti law whose notches follow the spin speed: ``specs_at`` (one list of
    LtiSpec per coordinate at each of ``speeds``, alike but for their notch
    frequencies) are discretised at each point and their sections' coefficients
    interpolated linearly in the speed between two points (held beyond), the filters'
    states kept (transposed direct form II: the output moves only as the coefficients
    do). The compiled loop leaves its steps to this Python one."""

    def __init__(self, specs_at: Sequence[Sequence[LtiSpec]], speeds: Sequence[float],
                 spin: SpinProfile, *args: object, **kw: object) -> None:
        self.speeds, self.spin = tuple(speeds), spin
        super().__init__(specs_at[0], *args, **kw)
        self._design(specs_at)
        self.speed = 0.0
        self.schedule_to(0.0)

    def _design(self, specs_at):
        """The sections at every point, checked to pair alike (one count per filter)."""
        rows = [[np.atleast_2d(sos_of(s, self.dt)) for s in specs] for specs in specs_at]
        for j, at in enumerate(rows):
            if [len(r) for r in at] != [len(f) for f in self.filters]:
                raise ParameterError('schedule.notch_frequencies', [
                    x for s in specs_at[j][:1] for x in s.notch_frequencies],
                    'notches whose sections pair alike at every scheduled speed (%d '
                    'sections at the first, %s here)' % (len(self.filters[0]), [
                        len(r) for r in at][0]))
        # normalised to a0 = 1 (as SosFilter keeps them), per point, filter and section
        self._at = [[r / r[:, 3:4] for r in at] for at in rows]
        self.specs_at = specs_at

    def schedule_to(self, speed: float) -> None:
        """The notches of spin speed ``speed`` [rad/s] in force: the rows of the two
        neighbouring points interpolated in place (the states untouched)."""
        i, s = schedule_point(self.speeds, speed)
        for f, lo, hi in zip(self.filters, self._at[i], self._at[i + 1]):
            sos = lo + s * (hi - lo)
            for row, r in zip(f.SOS, sos):
                row[S_B0], row[S_B1], row[S_B2] = float(r[0]), float(r[1]), float(r[2])
                row[S_A1], row[S_A2] = float(r[4]), float(r[5])
        self.speed = speed

    def set_specs(self, specs: Sequence[LtiSpec]) -> None:
        """A live change of the law's own coefficients: redesigned at every point with
        the schedule's notches."""
        specs_at = [[replace(s, notch_frequencies=a.notch_frequencies) for s, a in
                     zip(specs, at)] for at in self.specs_at]
        super().set_specs(specs_at[0])
        self._design(specs_at)
        self.schedule_to(self.speed)


def lti_schedule_specs(p: dict, specs: Sequence[LtiSpec]) -> list[list[LtiSpec]]:
    """One list of LtiSpec per scheduled speed: ``specs`` (the lti law's, per coordinate)
    with the ``lti`` notches at ``schedule.notch_frequencies`` (a row per speed of
    ``schedule.speeds``); ParameterError naming the key otherwise."""
    speeds = tuple(p.get('schedule.speeds', ()))
    table = tuple(p.get('schedule.notch_frequencies', ()))
    n = len(p['lti.notch.frequencies'])
    check_speeds(speeds)
    if n == 0 or len(table) != n * len(speeds):
        raise ParameterError('schedule.notch_frequencies', list(table), '%d numbers: the %d '
                             'notch frequencies of lti.notch.frequencies at each of the %d '
                             'speeds of schedule.speeds, a row per speed [Hz]' % (
                                 n * len(speeds), n, len(speeds)))
    nyquist = 0.5 / p['dt']
    for f in table:
        if not (math.isfinite(f) and 0.0 < f < nyquist):
            raise ParameterError('schedule.notch_frequencies', f, '(0, %g) Hz: below the '
                                 'Nyquist frequency of dt' % nyquist)
    rows = [table[j * n:(j + 1) * n] for j in range(len(speeds))]
    return [[replace(s, notch_frequencies=tuple(row)) if s.prefix == 'lti' else s
             for s in specs] for row in rows]


def gain_schedule(p: dict) -> GainSchedule | None:
    """The GainSchedule of a controller's ``schedule.*`` parameters, None without one;
    ParameterError naming the key for a law whose gains cannot be scheduled."""
    speeds = tuple(p.get('schedule.speeds', ()))
    values = {g: tuple(p.get('schedule.' + g, ())) for g in GAINS}
    notches = tuple(p.get('schedule.notch_frequencies', ()))
    if not speeds:
        given = [g for g, v in values.items() if v] + (['notch_frequencies'] if notches
                                                        else [])
        if given:
            raise ParameterError('schedule.' + given[0], list(
                values.get(given[0], notches)), 'none without schedule.speeds')
        return None
    if p['law'] == 'lti':
        given = [g for g, v in values.items() if v]
        if given:
            raise ParameterError('schedule.' + given[0], list(values[given[0]]),
                                 'none for law lti: its schedule is of its notches '
                                 '(schedule.notch_frequencies)')
        return None                          # lti_schedule_specs judges the rest
    if notches:
        raise ParameterError('schedule.notch_frequencies', list(notches), 'none for law %s: '
                             'only an lti law has notches' % p['law'])
    if p['law'] not in ('cascade', 'pid'):
        raise ParameterError('schedule.speeds', list(speeds), 'none for law %s: a schedule '
                             'takes the gains of a cascade or pid law, or the notches of an '
                             'lti law' % p['law'])
    if p['law'] == 'pid' and values['Kdd']:
        raise ParameterError('schedule.Kdd', list(values['Kdd']), 'none for law pid (it has '
                             'no Kdd)')
    return GainSchedule(speeds, values)


__all__ = ['GainSchedule', 'ScheduledCascade', 'ScheduledLti', 'gain_schedule',
           'lti_schedule_specs', 'schedule_point', 'GAINS']
