"""Physical faults injected into the simulated machine (``fault.*`` parameters).

Every fault has an onset ``at`` [s of sim time] (< 0: never) and acts from the
first step at or after it; a live ``ros2 param set`` of ``at`` to a time already
past fires it at the next step. Plant faults act on the machine (amplifiers,
supply, forces); sensor faults on what the probes report. Pure Python: the nodes
(plant, sensors) call these once per step.
"""
import math
import random

from amb_ros.model.channels import AXES, COILS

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


def coil_choices():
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


class PlantFaults(_Firings):
    """The plant's faults of one parameter set: shock, blade loss, amplifier, supply."""

    def __init__(self, p, axes_angle):
        super().__init__()
        self.p = p
        self.shock_at = p['fault.shock.at']
        self.blade_at = p['fault.blade_loss.at']
        self.amp_at = p['fault.amplifier.at']
        self.sag_at = p['fault.supply.at']
        self.amp_coils = _coils(p['fault.amplifier.coils'])
        # the shock's direction in the machine frame, on the bearing axes
        d = math.radians(p['fault.shock.direction_deg']) - axes_angle
        self.shock_dir = (math.cos(d), math.sin(d))
        self.blade_done = False

    def shock(self, t):
        """The shock load on (z, xa, ya, xb, yb) [N] at t, or None."""
        at, T = self.shock_at, self.p['fault.shock.duration']
        if at < 0 or not at <= t < at + T:
            return None
        F = self.p['fault.shock.force']
        if self.p['fault.shock.shape'] == 'half_sine':
            F *= math.sin(math.pi * (t - at) / T)
        self._fire(('shock', at), t, 'shock %g N %s for %g s at %g deg, plane %s' % (
            self.p['fault.shock.force'], self.p['fault.shock.shape'], T,
            self.p['fault.shock.direction_deg'], self.p['fault.shock.plane']))
        plane = self.p['fault.shock.plane']
        wa = 0.5 if plane == 'both' else 1.0 if plane == 'a' else 0.0
        wb = 0.5 if plane == 'both' else 1.0 - wa
        fx, fy = F * self.shock_dir[0], F * self.shock_dir[1]
        return (0.0, wa * fx, wa * fy, wb * fx, wb * fy)

    def blade_loss(self, t, plant):
        """Adds the sudden unbalance to ``plant`` once, at its onset."""
        if self.blade_done or self.blade_at < 0 or t < self.blade_at:
            return
        self.blade_done = True
        e, ph = self.p['fault.blade_loss.eccentricity'], self.p['fault.blade_loss.phase']
        plant.add_unbalance(e, ph)
        self._fire(('blade', self.blade_at), t, 'blade loss: %g m more eccentricity at %g rad'
                   % (e, ph))

    def open_coils(self, t):
        if self.amp_at >= 0 and t >= self.amp_at and self.p['fault.amplifier.kind'] == 'open':
            return self.amp_coils
        return ()

    def voltages(self, t, v, v_lo, v_hi):
        """The coil voltages the amplifiers deliver at t [V] (v already within limits)."""
        if self.sag_at >= 0 and self.sag_at <= t < self.sag_at + self.p['fault.supply.duration']:
            f = self.p['fault.supply.fraction']
            v = [min(max(x, f * lo), f * hi) for x, lo, hi in zip(v, v_lo, v_hi)]
            self._fire(('supply', self.sag_at), t, 'supply sag to %g of nominal for %g s' % (
                f, self.p['fault.supply.duration']))
        if self.amp_at >= 0 and t >= self.amp_at:
            kind = self.p['fault.amplifier.kind']
            self._fire(('amplifier', self.amp_at), t, 'amplifier %s on %s' % (
                kind, self.p['fault.amplifier.coils']))
            if kind != 'open':
                u = self.p['fault.amplifier.voltage'] if kind == 'stuck' else 0.0
                v = list(v)
                for j in self.amp_coils:
                    v[j] = u
        return v


class SensorFaults(_Firings):
    """The sensors' faults of one parameter set: a position probe and a current sensor."""

    def __init__(self, p):
        super().__init__()
        self.p = p
        self.pos_at, self.cur_at = p['fault.position.at'], p['fault.current.at']
        self.pos_axis = AXES.index(p['fault.position.axis'])
        self.cur_coils = _coils(p['fault.current.coils'])
        self.rng = random.Random(p['seed'] + 7919)
        self.held_pos = self.held_cur = None

    def _active(self, at, duration, t):
        return at >= 0 and t >= at and (duration <= 0 or t < at + duration)

    def position(self, t, pos):
        p = self.p
        if not self._active(self.pos_at, p['fault.position.duration'], t):
            self.held_pos = None
            return pos
        kind, j = p['fault.position.kind'], self.pos_axis
        self._fire(('position', self.pos_at), t, 'position probe %s %s' % (
            p['fault.position.axis'], kind))
        pos = list(pos)
        if kind == 'stuck':
            if self.held_pos is None:
                self.held_pos = pos[j]
            pos[j] = self.held_pos
        elif kind == 'open':
            pos[j] = p['position.full_scale']
        elif kind == 'noisy':
            pos[j] += self.rng.gauss(0.0, p['fault.position.noise'])
        else:                               # intermittent: open every other half period
            per = p['fault.position.period']
            if ((t - self.pos_at) / per + 1e-9) % 1.0 >= 0.5:   # (1e-9: t on the grid)
                pos[j] = p['position.full_scale']
        return pos

    def current(self, t, cur):
        p = self.p
        if not self._active(self.cur_at, p['fault.current.duration'], t):
            self.held_cur = None
            return cur
        kind = p['fault.current.kind']
        self._fire(('current', self.cur_at), t, 'current sensor %s %s' % (
            p['fault.current.coils'], kind))
        cur = list(cur)
        if kind == 'stuck' and self.held_cur is None:
            self.held_cur = [cur[j] for j in self.cur_coils]
        for n, j in enumerate(self.cur_coils):
            if kind == 'stuck':
                cur[j] = self.held_cur[n]
            elif kind == 'open':
                cur[j] = 0.0
            else:
                cur[j] += self.rng.gauss(0.0, p['fault.current.noise'])
        return cur
