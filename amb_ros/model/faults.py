"""Physical faults injected into the simulated machine (``fault.*`` parameters).

Every fault has an onset ``at`` [s of sim time] (< 0: never) and acts from the
first step at or after it; a live ``ros2 param set`` of ``at`` to a time already
past fires it at the next step. Plant faults act on the machine (amplifiers,
supply, forces); sensor faults on what the probes report. Pure Python: the nodes
(plant, sensors) call these once per step.
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from amb_ros.model.channels import AXES, COILS

if TYPE_CHECKING:
    from amb_ros.model.interface import Plant

SHOCK_SHAPES = ('half_sine', 'rectangular')
SHOCK_PLANES = ('both', 'a', 'b')
AMPLIFIER_KINDS = ('open', 'stuck', 'supply_lost')
POSITION_KINDS = ('stuck', 'open', 'noisy', 'intermittent')
CURRENT_KINDS = ('stuck', 'open', 'noisy')


def _coils(name):
    """Coil indices of a coil name (xa+), an axis (xa: both its coils) or all."""
    if name == 'all':
        return tuple(range(10))
    if name in COILS:
        return (COILS.index(name),)
    j = AXES.index(name)
    return (2 * j, 2 * j + 1)


def coil_choices() -> tuple[str, ...]:
    return ('all',) + tuple(AXES) + tuple(COILS)


class _Firings:
    """What fired, each firing once: ``events`` [(t, text)] and the (kind, onset) keys.
    A node rebuilds its faults on a live parameter change and ``keep``s the old
    firings, so that a fault that fired stays reported once (a new onset fires anew)."""

    def __init__(self):
        self.events = []                   # (t, text) of the faults that fired
        self.fired = set()                 # (kind, onset): each firing reported once

    def keep(self, old):
        self.events, self.fired = old.events, old.fired

    def _fire(self, key, t, text):
        if key not in self.fired:
            self.fired.add(key)
            self.events.append((t, text))


# ------------------------------------------------------------------ plant faults
# Each is a hook: ``apply(t, plant, v, fire) -> v`` before the plant's step at sim
# time t, acting on the plant (a load, an open coil, an unbalance) or on the coil
# voltages v the amplifiers deliver; ``fire(key, t, text)`` reports its onset once.


@dataclass
class Shock:
    """An external force pulse: ``force`` [N] for ``duration`` [s] from ``at``, of
    ``shape`` half_sine or rectangular, in the machine-frame direction
    ``direction_deg``, on the bearing planes ``plane`` (both, a, b); ``axes_angle``
    [rad]: the bearing axes' angle from the machine's X."""
    at: float
    duration: float
    force: float
    shape: str
    direction_deg: float
    plane: str
    axes_angle: float

    def load(self, t: float) -> tuple[float, float, float, float, float] | None:
        """The force on (z, xa, ya, xb, yb) [N] at t, or None outside the pulse."""
        at, T = self.at, self.duration
        if not at <= t < at + T:
            return None
        F = self.force
        if self.shape == 'half_sine':
            F *= math.sin(math.pi * (t - at) / T)
        d = math.radians(self.direction_deg) - self.axes_angle
        wa = 0.5 if self.plane == 'both' else 1.0 if self.plane == 'a' else 0.0
        wb = 0.5 if self.plane == 'both' else 1.0 - wa
        fx, fy = F * math.cos(d), F * math.sin(d)
        return (0.0, wa * fx, wa * fy, wb * fx, wb * fy)

    def apply(self, t: float, plant: Plant, v: list[float],
              fire: Callable[[tuple, float, str], None]) -> list[float]:
        f = self.load(t)
        if f is not None:
            plant.load = f
            fire(('shock', self.at), t, 'shock %g N %s for %g s at %g deg, plane %s' % (
                self.force, self.shape, self.duration, self.direction_deg, self.plane))
        return v

    def keep(self, old: Shock) -> None:
        pass


@dataclass
class BladeLoss:
    """A sudden unbalance at ``at``: ``eccentricity`` [m] more of the centre of mass,
    at ``phase`` [rad] at theta = 0; added once."""
    at: float
    eccentricity: float
    phase: float
    done: bool = False

    def apply(self, t: float, plant: Plant, v: list[float],
              fire: Callable[[tuple, float, str], None]) -> list[float]:
        if not self.done and t >= self.at:
            self.done = True
            plant.add_unbalance(self.eccentricity, self.phase)
            fire(('blade', self.at), t, 'blade loss: %g m more eccentricity at %g rad'
                 % (self.eccentricity, self.phase))
        return v

    def keep(self, old: BladeLoss) -> None:
        """A rebuilt blade loss of the same onset is not added twice."""
        self.done = old.done and old.at == self.at


@dataclass
class SupplySag:
    """The supply at ``fraction`` of nominal for ``duration`` [s] from ``at``: every
    coil voltage within that fraction of its amplifier's limits."""
    at: float
    duration: float
    fraction: float

    def apply(self, t: float, plant: Plant, v: list[float],
              fire: Callable[[tuple, float, str], None]) -> list[float]:
        if self.at <= t < self.at + self.duration:
            f = self.fraction
            v = [min(max(x, f * lo), f * hi) for x, lo, hi in zip(v, plant.v_lo, plant.v_hi)]
            fire(('supply', self.at), t, 'supply sag to %g of nominal for %g s' % (
                f, self.duration))
        return v

    def keep(self, old: SupplySag) -> None:
        pass


@dataclass
class AmplifierFault:
    """Amplifiers failed from ``at``: ``kind`` open (the coil circuit open, no current),
    stuck (the output at ``voltage`` [V]) or supply_lost (0 V), on ``coils`` (a coil,
    an axis or all)."""
    at: float
    kind: str
    coils: str
    voltage: float = 0.0

    def apply(self, t: float, plant: Plant, v: list[float],
              fire: Callable[[tuple, float, str], None]) -> list[float]:
        if t < self.at:
            return v
        fire(('amplifier', self.at), t, 'amplifier %s on %s' % (self.kind, self.coils))
        idx = _coils(self.coils)
        if self.kind == 'open':
            plant.open_coils = idx
            return v
        u = self.voltage if self.kind == 'stuck' else 0.0
        v = list(v)
        for j in idx:
            v[j] = u
        return v

    def keep(self, old: AmplifierFault) -> None:
        pass


class PlantFaults(_Firings):
    """The plant's faults of one parameter set, as hooks the plant runs in order before
    each step (``apply``); the plant names no fault."""

    def __init__(self, hooks: Sequence) -> None:
        super().__init__()
        self.hooks = list(hooks)

    def apply(self, t: float, plant: Plant, v: Sequence[float]) -> list[float]:
        """The coil voltages the amplifiers deliver at t [V] (v within their limits),
        with the plant's load and open coils set for this step."""
        plant.load = (0.0,) * 5
        plant.open_coils = ()
        for h in self.hooks:
            v = h.apply(t, plant, v, self._fire)
        return v

    def keep(self, old: PlantFaults | None) -> None:
        """The firings of ``old`` (the faults before a live change), and the state of
        each of its hooks of the same kind."""
        super().keep(old)
        for h in self.hooks:
            for o in old.hooks:
                if type(o) is type(h):
                    h.keep(o)


@dataclass
class ProbeFault:
    """A position probe failed from ``at`` for ``duration`` [s] (0: for good) on ``axis``:
    ``kind`` stuck (holds its last reading), open (reads ``full_scale`` [m]), noisy
    (``noise`` [m] rms added) or intermittent (open every other half ``period`` [s])."""
    at: float
    duration: float
    axis: str
    kind: str
    noise: float
    period: float
    full_scale: float


@dataclass
class CurrentSensorFault:
    """Current sensors failed from ``at`` for ``duration`` [s] (0: for good) on ``coils``
    (a coil, an axis or all): ``kind`` stuck, open (reads 0) or noisy (``noise`` [A])."""
    at: float
    duration: float
    coils: str
    kind: str
    noise: float


class SensorFaults(_Firings):
    """The sensors' faults of one parameter set: what a position probe (``probe``) and a
    current sensor (``current_sensor``) report, each None when not configured; the
    noise of a noisy one is seeded by ``seed``."""

    def __init__(self, probe: ProbeFault | None = None,
                 current_sensor: CurrentSensorFault | None = None, seed: int = 0) -> None:
        super().__init__()
        self.probe, self.cur_fault = probe, current_sensor
        self.pos_axis = AXES.index(probe.axis) if probe else None
        self.cur_coils = _coils(current_sensor.coils) if current_sensor else ()
        self.rng = random.Random(seed + 7919)
        self.held_pos = self.held_cur = None

    @staticmethod
    def _active(f, t):
        return f is not None and t >= f.at and (f.duration <= 0 or t < f.at + f.duration)

    def position(self, t: float, pos: Sequence[float]) -> Sequence[float]:
        f = self.probe
        if not self._active(f, t):
            self.held_pos = None
            return pos
        kind, j = f.kind, self.pos_axis
        self._fire(('position', f.at), t, 'position probe %s %s' % (f.axis, kind))
        pos = list(pos)
        if kind == 'stuck':
            if self.held_pos is None:
                self.held_pos = pos[j]
            pos[j] = self.held_pos
        elif kind == 'open':
            pos[j] = f.full_scale
        elif kind == 'noisy':
            pos[j] += self.rng.gauss(0.0, f.noise)
        else:                               # intermittent: open every other half period
            if ((t - f.at) / f.period + 1e-9) % 1.0 >= 0.5:   # (1e-9: t on the grid)
                pos[j] = f.full_scale
        return pos

    def current(self, t: float, cur: Sequence[float]) -> Sequence[float]:
        f = self.cur_fault
        if not self._active(f, t):
            self.held_cur = None
            return cur
        kind = f.kind
        self._fire(('current', f.at), t, 'current sensor %s %s' % (f.coils, kind))
        cur = list(cur)
        if kind == 'stuck' and self.held_cur is None:
            self.held_cur = [cur[j] for j in self.cur_coils]
        for n, j in enumerate(self.cur_coils):
            if kind == 'stuck':
                cur[j] = self.held_cur[n]
            elif kind == 'open':
                cur[j] = 0.0
            else:
                cur[j] += self.rng.gauss(0.0, f.noise)
        return cur
