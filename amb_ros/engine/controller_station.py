"""A controller's step without ROS: what the axial and radial controller nodes wrap,
and what an engine without DDS steps the same way.

``ControllerStation`` holds the law (and, radial, the unbalance compensator around
it), the trip rules and the de-levitation, the ISO 14839-3 injection and the
``fault.stop_at`` halt. ``step()`` turns one step's measurements into the coil
voltages, in the order a controller's processor runs them: halted? trip rules, a
trip obeyed (de-levitation), the keyphasor, the injection, the law.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from amb_ros.control.injection import (GUARD_OK, GUARD_SATURATED, IJ_CH, IJ_MAX_SAT,
                                       IJ_ORBIT, IJ_WINDOW, guard_state, injection_guard,
                                       injection_row, injection_sample)
from amb_ros.control.protection import Delevitation, Protection
from amb_ros.control.unbalance import CompensatedLaw
from amb_ros.errors import ParameterError
from amb_ros.stack import (accept, axis_pair, build_compensator, build_law, injection_plan,
                           kind_of, law_gains, lti_specs, params_key, radial_setpoints,
                           safe_injection, trip_rules)


@dataclass
class StepOut:
    """What one step gave: ``voltages`` (None: nothing to send this step), ``wait`` (the
    keyphasor of this step has not come: try again when it does), ``halted`` (the
    controller stopped answering at this step: ``fault.stop_at``), ``trip`` (its own
    trip at this step, to send), ``injection`` ((d [m], f [Hz], e [m]) of the stepped
    sine), ``injection_stopped`` (the sweep stopped itself at this step: why),
    ``failure`` (non-finite voltages: the run ends)."""
    voltages: list = None
    wait: bool = False
    halted: bool = False
    trip: dict = None
    injection: tuple = None
    injection_stopped: str = None
    failure: str = None


class ControllerStation:
    """The axial (``axial``) or radial controller of parameters ``p``; ``name`` its node
    name (it signs its trips). ``say(text)``: where the station's notes go (a log)."""

    def __init__(self, p: dict, axial: bool, name: str,
                 say: Callable[[str], object] = print) -> None:
        self.axial, self.name, self.say = axial, name, say
        self.law = build_law(p, axial)
        self.margins = []
        self.refusals = []
        try:
            self.stability, self.peak = accept(p, axial, details=self.margins,
                                               refusals=self.refusals)
        except ParameterError as e:
            raise ParameterError('%s %s law' % (name, p['law']), p['law'], e.allowed)
        self.sel = slice(0, 1) if axial else slice(1, 5)
        self.csel = slice(0, 2) if axial else slice(2, 10)
        self.needs_current = kind_of(p).saturating_law
        # the ramp after a trip reads every coil's measured current
        self.use_current = self.needs_current or (self.protected(p) and
                                                  p['protection.action'] == 'ramp')
        self.comp = None
        self._schedules = {}
        self.needs_key = False
        self.injection = safe_injection(p, axial, injection_plan(p, axial))
        self.injection_stop = None
        self.injection_stop_t = None
        # the sweep's row and its guard's state (control.injection: one source with the
        # compiled step)
        self.IJ = self.IG = None
        if self.injection is not None:
            sp = [p['setpoint']] if axial else radial_setpoints(p)
            c = p['touchdown.axial_clearance' if axial else 'touchdown.radial_clearance']
            self.IJ = injection_row(self.injection, sp, p['injection.max_orbit'] * c,
                                    p['injection.max_saturation'],
                                    int(round(p['injection.dwell'] / p['dt'])), axial)
            self.IG = guard_state()
        self.trip = None
        self.stopped = False
        self.stop_at = p['fault.stop_at']
        self.saturated_steps = 0
        self.compiled = False               # use_compiled: steps through station_kernels
        self.compiled_steps = 0             # steps the compiled kernel took
        self._kernel = self._uncovered = None
        self.protection(p)
        if not axial:
            self.base_law = self.law
            if p['unbalance.mode'] != 'off':
                self.unbalance(p)()

    @classmethod
    def for_node(cls, p: dict, name: str,
                 say: Callable[[str], object] = print) -> ControllerStation:
        """The station of the controller node ``name`` (``interfaces.NodeSpec.station``):
        axial when it owns the axial voltages."""
        from amb_ros.interfaces import BY_KEY
        return cls(p, name == BY_KEY['axial_voltage'].owner, name, say=say)

    def use_compiled(self) -> None:
        """Take the steps the compiled kernel covers through it (engine.station_kernels:
        the core engine's arithmetic); the others, and any law it does not cover, stay
        this station's Python. The kernel is loaded (or compiled, once per machine) now."""
        from amb_ros.model import kernels
        if not kernels.available():        # without numba the Python steps
            return
        self.compiled = True
        kern = self._compiled()
        if kern is not None:
            kern.warm(self)

    @property
    def python_only(self) -> bool:
        """A step only the Python takes (the compiled ones do not cover it, whatever the
        law): a trip in force, a halt, unbalance control."""
        return self.trip is not None or self.stopped or self.needs_key

    def _drop_kernel(self):
        """The compiled step's state back into the law and the trip rules, before they
        change."""
        if self._kernel is not None:
            self._kernel.leave()
            self._kernel = None

    def _compiled(self):
        """The compiled step when it covers this step, else None (its state handed back
        first when it had it)."""
        kern = self._kernel
        if kern is not None and (kern.law is not self.law or kern.protect is not self.protect):
            self._drop_kernel()
            kern = None
        if self.python_only:
            if kern is not None:
                kern.leave()
            return None
        if kern is None:
            from amb_ros.engine import station_kernels as sk
            kern = sk.new_kernel(self, self.law, sk.pk.law_covered, sk.ControllerKernel)
        return kern

    @staticmethod
    def protected(p: dict) -> bool:
        """Trip rules on the physical machine (the 1991 model is dimensionless, without a
        backup bearing)."""
        return p['protection.enabled'] and not kind_of(p).linear_model

    def protection(self, p: dict) -> None:
        """The trip rules and the de-levitation of ``p`` (control.protection)."""
        self._drop_kernel()
        sp = [p['setpoint'], None, None, None, None] if self.axial else \
            [None] + radial_setpoints(p)
        self.protect = Protection(trip_rules(p), sp, p['dt']) if self.protected(p) else None
        mp = axis_pair(p, self.axial)
        n = 2 if self.axial else 8
        L0 = mp.L_leak + 2.0 * mp.k / mp.gap
        self.delev = Delevitation(p['protection.action'], p['protection.ramp_time'],
                                  [mp.v_min] * n, [mp.v_max] * n, [mp.R] * n, [L0] * n, p['dt'])
        self.stop_at = p['fault.stop_at']

    def unbalance(self, p: dict) -> Callable[[], None]:
        """Unbalance control as ``unbalance.*`` says (radial controller): the
        compensator in front of or behind the law, its gain schedule from the loop at
        each speed (stack.build_compensator; built once per mode and gain set, and it
        may refuse). Builds what is needed and returns the step that switches to it."""
        mode = p['unbalance.mode']
        if mode == 'off':
            def off():
                self.needs_key = False
                if self.comp is not None:
                    self.comp.set_mode('off')
            return off
        key = params_key(p, ('injection.', 'margin.', 'unbalance.below',
                             'unbalance.max_voltage'))
        comp = self._schedules.get(key)
        if comp is None:
            comp, sched = build_compensator(p)
            if len(self._schedules) >= 4:
                self._schedules.pop(next(iter(self._schedules)))
            self._schedules[key] = comp
            worst = min(sched['checks'], key=lambda c: c['mu_max'] / max(c['mu'], 1e-30))
            self.say('unbalance control %s from %.0f rad/s: gain mu = dt/time_constant = %.3g, '
                     'scheduled to at most half the exact stability bound (%.3g at %.0f '
                     'rad/s, the tightest); compensated loop spectral radius <= %.4f' % (
                         mode, p['unbalance.min_speed'], sched['mu'], worst['mu_max'],
                         worst['speed'], max(c['radius'] for c in sched['checks'])))

        def switch():
            comp.set_mode(mode)                 # a cached one may have been switched off
            comp.below, comp.max_voltage = p['unbalance.below'], p['unbalance.max_voltage']
            comp.set_time_constant(p['unbalance.time_constant'])
            if comp is not self.comp:
                self.comp = comp
                mp = axis_pair(p, False)
                self.law = CompensatedLaw(self.base_law, comp, mp.v_min, mp.v_max)
            self.needs_key = True               # only once the compensator is in place
        return switch

    def new_law(self, new: dict, stability: float, peak: float, details: list) -> None:
        """The accepted gains or lti coefficients of ``new`` in force."""
        self.stability, self.peak, self.margins = stability, peak, details
        self._drop_kernel()                 # the gains change: packed again at the next step
        if kind_of(new).lti_law:
            self.law.set_specs(lti_specs(new, self.axial))
        else:
            self.law.set_gains(law_gains(new))
        if self.axial:
            self.law.set_targets([new['setpoint']])

    def restart(self, p: dict) -> None:
        """The plant restarted: the law, the trip and the halt start again."""
        self._drop_kernel()
        self.law.reset()
        self.trip = None                        # a new run: the trip rules arm again
        self.stopped = False
        self.protection(p)

    def obey(self, trip: dict) -> bool:
        """A trip from elsewhere (the other controller, the plant, an operator): obeyed
        from the next step. False when one is already in force."""
        if self.trip is not None:
            return False
        self.trip = trip
        return True

    def step(self, ns: int, positions: Sequence[float], velocities: Sequence[float],
             currents: Sequence[float] = (), key: tuple[float, float] | None = None) -> StepOut:
        """The voltages of step ``ns`` [ns] from the measured ``positions`` and
        ``velocities`` (all five axes) and, where the law or the ramp reads them, the ten
        measured coil ``currents``; ``key``: (phase, speed) of the keyphasor of this step,
        None when it has not come."""
        t = ns * 1e-9
        kern = self._compiled() if self.compiled else None
        if kern is not None:
            v = kern.step(self, t, positions)
            if v is not None:
                self.compiled_steps += 1
                return StepOut(v, injection=kern.injected)
            kern.leave()                    # this step is the Python's
        out = StepOut()
        if 0.0 <= self.stop_at <= t:
            if not self.stopped:                # the processor halted: nothing more is sent
                self.stopped = True
                out.halted = True
            return out
        if self.trip is None and self.protect is not None:
            trip = self.protect.check(t, positions[:5])
            if trip is not None:
                trip['by'] = self.name
                self.trip = out.trip = trip
        if self.trip is not None:
            out.voltages = self.delev.step(t, list(currents[self.csel]) if currents
                                           else None)
            return out
        if self.needs_key:
            if key is None:
                out.wait = True
                return out
            self.law.sync(key[0], key[1])
        pos = positions[self.sel]
        if self.injection is not None:
            pos, out.injection = self._inject(t, list(pos))
        cur = currents[self.csel] if self.needs_current else ()
        v = self.law.step(t, pos, velocities[self.sel], cur)
        x = sum(v)
        if x - x != 0.0:                        # never send a NaN to the amplifier
            out.failure = '%s fault: the law gave non-finite voltages %s at t = %.6f s' % (
                self.name, list(v), t)
            return out
        if self.law.saturated:
            self.saturated_steps += 1
        if out.injection is not None:
            out.injection_stopped = self._watch(t, positions, out.injection[1])
        out.voltages = v
        return out

    def _watch(self, t, positions, f):
        """The sweep's own guard (control.injection_guard) on the measured ``positions``
        (five axes): why it stops at this step (the injection is off from the next), or
        None."""
        IJ = self.IJ
        code, value = injection_guard(IJ, self.IG, positions, self.sel.start,
                                      bool(self.law.saturated), f)
        if code == GUARD_OK:
            return None
        if code == GUARD_SATURATED:
            why = ('the amplifiers saturated in %d steps at %g Hz (injection.max_saturation '
                   '= %g of %d)' % (value, f, IJ[IJ_MAX_SAT], IJ[IJ_WINDOW]))
        else:
            why = ('the orbit grew to %.1f um at %g Hz (injection.max_orbit: %.1f um)' % (
                1e6 * value, f, 1e6 * IJ[IJ_ORBIT]))
        self.injection = self.IJ = None
        self.injection_stop = '%s: the sweep stopped itself at t = %.4f s: %s' % (
            self.name, t, why)
        self.injection_stop_t = t
        return self.injection_stop

    def _inject(self, t, pos):
        """The stepped sine (control.injection_sample) added to the measured ``pos`` of
        the controller's axes, at the law's input: (the law's input, (d [m], f [Hz],
        e = measured + d [m]) or None outside the sweep)."""
        i, d, f = injection_sample(self.IJ, t)
        if i < 0:
            return pos, None
        j = int(self.IJ[IJ_CH])
        pos[j] += d
        return pos, (d, f, pos[j])
