"""Unbalance control at speed: adaptive synchronous compensation for the radial axes.

At spin speed W the unbalance is a once-per-revolution disturbance. With the
keyphasor's phase theta, a 1x signal is x = Re(X e^{j theta}) (X complex, one per
axis), and 2 x e^{-j theta} averages to X over a revolution. Two modes:

- ``force_free``: the estimate e^ = Re(C e^{j theta}) of the 1x part of the error
  is taken out of the controller's input (a generalised notch in the loop), so the
  bearings pass no synchronous force and the rotor turns about its axis of
  inertia. The residual r = e - e^ obeys, on average, R = S(jW) (D - C), with S
  the loop's sensitivity at the controller input (analysis.sensitivity) and D the
  1x of the error without compensation.
- ``displacement_free``: a feed-forward f = Re(C e^{j theta}) is added to the
  differential voltages, so that the 1x of the measured orbit goes to zero (the
  rotor turns about its geometric axis); on average R = S D + G(jW) C, with G the
  loop's map from a voltage added at the law's output to the controller input.

The update per step is C += mu Phi(W) 2 r e^{-j theta}, with Phi = S^-1
(force-free) or -G^-1 (displacement-free) interpolated in a table over speed.
Averaged, C_k+1 = C_k + mu M (C* - C_k), M = Phi S (or -Phi G), the identity
where the table is exact: every eigenvalue lambda of M must satisfy |1 - mu lambda|
< 1. That holds only for slow adaptation; the exact condition at a
constant speed is the spectral radius of the loop with the compensator
(analysis.synchronous), and its largest stable gain mu_max(W) falls steeply at low
speed for force-free (where the loop's stiffness is needed against the magnets'
negative stiffness). So the gain is scheduled: mu(W) = min(dt / time_constant,
mu_limit(W)), mu_limit = half the exact bound (``stack.unbalance_schedule``). Below ``min_speed``
the coefficients are held (``freeze``) or the
compensation is switched off and forgotten (``off``). The largest feed-forward is
bounded by ``max_voltage`` (displacement-free: where the amplifier allows it).
No rclpy here.
"""
from __future__ import annotations

import cmath
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from amb_ros.control.laws import Law

from amb_ros.errors import ParameterError

if TYPE_CHECKING:
    from amb_ros.analysis.sensitivity import Discrete

MODES = ('off', 'force_free', 'displacement_free')
BELOW = ('freeze', 'off')


class SpeedTable:
    """Phi(W): complex n x n matrices at increasing speeds, interpolated linearly."""

    def __init__(self, speeds: Sequence[float], matrices: Sequence[np.ndarray]) -> None:
        self.speeds = np.asarray(speeds, dtype=float)
        self.mats = np.asarray(matrices, dtype=complex)

    def __call__(self, speed):
        s = self.speeds
        if speed <= s[0]:
            return self.mats[0]
        if speed >= s[-1]:
            return self.mats[-1]
        i = int(np.searchsorted(s, speed)) - 1
        t = (speed - s[i]) / (s[i + 1] - s[i])
        return (1.0 - t) * self.mats[i] + t * self.mats[i + 1]


class SynchronousCompensator:
    """``step(e, phase, speed) -> (controller input, feed-forward voltages)`` for the
    radial axes (lists of 4), per the module docstring."""

    def __init__(self, mode: str, dt: float, time_constant: float, min_speed: float,
                 table: SpeedTable, below: str = 'freeze', max_voltage: float = math.inf,
                 mu_limit: float | None = None) -> None:
        if mode not in MODES:
            raise ParameterError('unbalance.mode', mode, ' | '.join(MODES))
        if below not in BELOW:
            raise ParameterError('unbalance.below', below, ' | '.join(BELOW))
        self.mode, self.below, self.table = mode, below, table
        self.mu_limit = mu_limit            # speed -> the largest gain used there
        self.dt = dt
        self.set_time_constant(time_constant)
        self.min_speed = min_speed
        self.max_voltage = max_voltage
        self.n = table.mats.shape[1] if table is not None else 4
        self.reset()

    def set_time_constant(self, tau: float) -> None:
        if not tau > 0:
            raise ParameterError('unbalance.time_constant', tau, '> 0 s')
        self.mu = self.dt / tau
        self._phi_speed = None              # the gain is in the cached Phi: recompute it

    def reset(self) -> None:
        self.C = np.zeros(self.n, dtype=complex)
        self.active = False
        self._phi_speed = None

    def set_mode(self, mode: str) -> None:
        """Live switch: a new mode starts from zero coefficients."""
        if mode not in MODES:
            raise ParameterError('unbalance.mode', mode, ' | '.join(MODES))
        if mode != self.mode:
            self.mode = mode
            self.reset()

    def step(self, e: Sequence[float], phase: float,
             speed: float) -> tuple[list[float], list[float]]:
        n = self.n
        if self.mode == 'off':
            return e, [0.0] * n
        running = speed >= self.min_speed and speed > 0.0
        if not running and self.below == 'off':
            self.C[:] = 0.0
        self.active = running
        rot = cmath.exp(1j * phase)
        C = self.C
        est = [(C[j] * rot).real for j in range(n)]
        if self.mode == 'force_free':
            r = [e[j] - est[j] for j in range(n)]
            ff = [0.0] * n
        else:
            r = list(e)
            ff = [min(max(x, -self.max_voltage), self.max_voltage) for x in est]
        if running:
            if self._phi_speed is None or abs(speed - self._phi_speed) > 1e-3 * speed:
                mu = self.mu if self.mu_limit is None else min(self.mu, self.mu_limit(speed))
                self._phi = 2.0 * mu * self.table(speed)
                self._phi_speed = speed
            g = rot.conjugate()
            self.C = C + self._phi @ (np.asarray(r) * g)
        return (r if self.mode == 'force_free' else e), ff


class CompensatedLaw(Law):
    """A radial law with a SynchronousCompensator in front (force-free: the 1x
    estimate taken out of its input) or behind it (displacement-free: the
    feed-forward added to its differential voltages, clipped to the amplifier).
    ``sync(phase, speed)`` gives it the keyphasor of the step before ``step``;
    everything else (linear_form, set_gains, reset, ...) is the law's."""

    def __init__(self, law: Law, compensator: SynchronousCompensator, v_min: float,
                 v_max: float) -> None:
        self.law, self.comp = law, compensator
        self.v_min, self.v_max = v_min, v_max
        self.phase = self.speed = 0.0
        self.saturated = False

    def __getattr__(self, name):
        return getattr(self.__dict__['law'], name)

    def set_targets(self, targets: Sequence[float]) -> None:
        self.law.set_targets(targets)

    def linear_form(self) -> Discrete | None:
        return self.law.linear_form()

    def sync(self, phase: float, speed: float) -> None:
        self.phase, self.speed = phase, speed

    def schedule_to(self, speed: float) -> None:
        self.law.schedule_to(speed)

    def reset(self) -> None:
        self.law.reset()
        self.comp.reset()

    def step(self, t: float, pos: Sequence[float], vel: Sequence[float],
             cur: Sequence[float]) -> list[float]:
        sp = self.law.setpoints
        e = [x - s for x, s in zip(pos, sp)]
        e_in, ff = self.comp.step(e, self.phase, self.speed)
        v = self.law.step(t, [s + x for s, x in zip(sp, e_in)], vel, cur)
        sat = self.law.saturated
        if self.comp.mode == 'displacement_free':
            lo, hi = self.v_min, self.v_max
            for j, f in enumerate(ff):
                for k, sgn in ((2 * j, 1.0), (2 * j + 1, -1.0)):
                    x = v[k] + sgn * f
                    if x < lo or x > hi:
                        sat = True
                        x = lo if x < lo else hi
                    v[k] = x
        self.saturated = sat
        return v
