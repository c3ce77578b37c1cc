"""The plant's step without ROS: what the plant node wraps, and what an engine without
DDS steps the same way.

``PlantStation`` holds the model, its state and step counter, the faults (hooks the
model runs before each step), the amplifiers' over-current trip and the contacts
with the backup bearing. ``advance()`` takes one step with the voltages in ``v`` and
returns what the step produced (fault onsets, a trip, a failure) for its caller to
log and publish; ``outputs()`` gives the state and coil currents of the step as the
topics carry them.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from amb_ros.control.protection import OverCurrent
from amb_ros.stack import build_plant, plant_faults

TWO_PI = 2.0 * math.pi


@dataclass
class StepResult:
    """What one step produced: ``events`` the faults that fired [(t, text)], ``trip``
    the amplifiers' over-current trip (control.protection.trip_of's form) or None,
    ``failure`` the message of a state no node may receive (the run ends), or None."""
    events: list = field(default_factory=list)
    trip: dict = None
    failure: str = None


class PlantStation:
    """The plant of one parameter set ``p`` (the plant node's), stepping in lockstep.

    ``bound_velocity`` [m/s]: the largest speed a receiver accepts (nodes.base); a
    state beyond it is a failure, never an output."""

    def __init__(self, p: dict, bound_velocity: float) -> None:
        self.model, self.s = build_plant(p, truth=True)
        self.bound_velocity = bound_velocity
        self.faults = None
        self.overcurrent = None
        self.amps_off = False              # the over-current trip switched them off
        self._cur, self._cur_k = None, -1  # the coil currents of step _cur_k
        self.events = []                   # (t, text) of the faults that fired
        self.dead = set()                  # controllers declared silent (their coils off)
        self.theta_index = self.model.theta_index
        self.probes = self.model.probe_planes
        self.dt = p['dt']
        self.substeps = p['substeps']
        self.k = 0
        self.v = self.model.clip([0.0] * 10)
        self.contacts = 0
        self.last_contact = -1             # the last step that touched the backup bearing
        self.compiled = False              # use_compiled: steps through engine.station_kernels
        self.compiled_steps = 0            # steps the compiled kernel took
        self._kernel = self._uncovered = None
        self._out, self._out_k = None, -1  # the compiled step's outputs, of step _out_k
        self.rebuild(p)

    @classmethod
    def for_node(cls, p: dict, name: str, say: Callable[[str], object] = print) -> PlantStation:
        """The station of the plant node ``name`` (``interfaces.NodeSpec.station``)."""
        from amb_ros.interfaces import BOUND_VELOCITY
        return cls(p, BOUND_VELOCITY)

    def use_compiled(self) -> None:
        """Take the steps the compiled kernel covers through it (engine.station_kernels:
        the core engine's arithmetic); the others, and any model it does not cover, stay
        this station's Python. The kernel is loaded (or compiled, once per machine) now."""
        self.compiled = True
        kern = self._compiled()
        if kern is not None:
            kern.warm()

    def _drop_kernel(self):
        """The compiled step's over-current counts back into its OverCurrent, before the
        model or the trip changes."""
        if self._kernel is not None:
            self._kernel.leave(self)
            self._kernel = None

    def _compiled(self):
        """The compiled step when it covers the next step, else None (its state handed
        back first when it had it)."""
        kern = self._kernel
        if kern is not None and (kern.model is not self.model or
                                 kern.overcurrent is not self.overcurrent):
            self._drop_kernel()
            kern = None
        if self.faults is not None or self.amps_off:
            if kern is not None:
                kern.leave(self)
            return None
        if kern is None:
            from amb_ros.engine import station_kernels as sk
            kern = sk.new_kernel(self, self.model, lambda m: sk.pk.plant_covered(self),
                                 sk.PlantKernel)
        return kern

    def rebuild(self, p: dict) -> None:
        """The faults and the over-current trip of the (new) parameters ``p``; the faults
        that fired stay fired."""
        self._drop_kernel()                # its counts back into the old over-current trip
        if self.model.theta_index is None:         # the dimensionless 1991 model
            return
        self.overcurrent = OverCurrent(p['amplifier.max_current'], p['amplifier.current_time'],
                                       p['dt']) if p['amplifier.max_current'] > 0 else None
        old = self.faults
        faults = plant_faults(p, self.model.p.axes_angle)
        if old is None and not faults.hooks:
            return                         # none configured: nothing to do per step
        if old is not None:
            faults.keep(old)
        self.faults = faults

    def outputs(self) -> tuple[list[float], list[float], list[float]]:
        """(positions, velocities, currents) of step k as the topics carry them: the
        bearing planes, the shaft angle in [0, 2 pi) and speed, a flexible rotor's probe
        planes; the ten coil currents."""
        if self._out_k == self.k:
            return self._out
        s, model = self.s, self.model
        if self.theta_index is not None:
            th, om = s[self.theta_index] % TWO_PI, model.p.spin.at(self.k * self.dt)[0]
        else:
            th = om = 0.0
        if self.probes:
            pos = model.positions(s) + [th] + model.probe_positions(s)[1:]
            vel = model.velocities(s) + [om] + model.probe_velocities(s)[1:]
        else:
            pos, vel = model.positions(s) + [th], model.velocities(s) + [om]
        cur = self._cur if self._cur_k == self.k else model.currents(s)
        return pos, vel, cur

    def set_voltages(self, offset: int, values: Sequence[float]) -> None:
        """The commands of coils offset.. for the next step [V]."""
        for j, x in enumerate(values):
            self.v[offset + j] = x

    def silence(self, offset: int, n: int) -> None:
        """A controller declared silent: the amplifiers of its n coils from ``offset`` off
        (their lowest voltage) from now on."""
        self.dead.add(offset)
        for j in range(offset, offset + n):
            self.v[j] = self.model.v_lo[j]

    def advance(self, on_events: Callable[[list], object] | None = None) -> StepResult:
        """One step with the voltages ``v`` held: k -> k + 1. Returns a StepResult.
        ``on_events(events)`` is called with the faults that fired at step k, before the
        step (their reports carry step k)."""
        kern = self._compiled() if self.compiled else None
        if kern is not None:
            if kern.step(self):
                self.compiled_steps += 1
                return StepResult()
            kern.leave(self)               # this step is the Python's
        out = StepResult()
        v = self.v
        fa = self.faults
        model = self.model
        if fa is not None:
            v = fa.apply(self.k * self.dt, model, model.clip(v))
            if len(fa.events) > len(self.events):
                out.events = fa.events[len(self.events):]
                self.events = list(fa.events)
                if on_events is not None:
                    on_events(out.events)
        if self.amps_off:
            v = model.v_lo
        self.s, contact = model.step(self.s, self.k * self.dt, v, self.dt, self.substeps)
        if contact[0] or contact[1] or contact[2]:
            self.contacts += 1
            self.last_contact = self.k + 1
        self.k += 1
        x = sum(self.s)
        if x - x != 0.0:                   # NaN/inf: never published, never integrated on
            out.failure = ('plant fault: the rotor state became non-finite at step %d (t = '
                           '%.6f s) with the coil voltages %s' % (
                               self.k, self.k * self.dt, ['%.4g' % v for v in self.v]))
            return out
        vel = model.velocities(self.s) if self.theta_index is not None else ()
        bound = self.bound_velocity
        if vel and max(vel) > bound or vel and min(vel) < -bound:
            # what no receiver would take: the model left its validity (e.g. an unsaturated
            # magnet at a current far beyond its rating); named, not published
            out.failure = ('plant fault: the rotor speed reached %.3g m/s at step %d (t = '
                           '%.6f s), beyond the %g m/s any node accepts: the magnet model '
                           'is unsaturated (coil currents %s A)' % (
                               max(map(abs, vel)), self.k, self.k * self.dt, bound,
                               ['%.3g' % i for i in model.currents(self.s)]))
            return out
        if self.overcurrent is not None and not self.amps_off:
            self._cur, self._cur_k = model.currents(self.s), self.k   # outputs() reuses it
            trip = self.overcurrent.check(self.k * self.dt, self._cur)
            if trip is not None:
                self.amps_off = True       # every amplifier off from the next step
                out.trip = trip
        return out

    def final(self) -> dict:
        """The end state and the contacts, as the run summary reads them."""
        out = {'step': self.k, 'positions': self.model.positions(self.s),
               'contact_steps': self.contacts, 'last_contact_step': self.last_contact,
               'faults_injected': [list(e) for e in self.events]}
        contact = self.model.contact
        if contact is not None:
            out['backup_bearing'] = dict(contact.summary(), hard_stops=self.model.hard_stops)
        return out
