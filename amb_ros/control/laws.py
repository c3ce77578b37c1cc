"""Control-law objects the controller nodes run; one interface for all of them:

``law.step(t, positions, velocities, currents) -> voltages`` for the law's own
axes (axial: z; radial: xa, ya, xb, yb) and coils (2 per axis, + then -), in SI
units (Voronkov's units for his dimensionless experiment); ``law.saturated`` tells
whether the last output hit a limit.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from amb_ros.control.cascade_axis import CascadeAxis, three_loop_gains

if TYPE_CHECKING:
    from amb_ros.analysis.cascade import CascadeGains
    from amb_ros.analysis.sensitivity import Discrete


class Law:
    """What every law offers the controller nodes, the core loop and the loop analysis.

    ``step(t, positions, velocities, currents) -> voltages``; ``saturated``;
    ``reset()`` after a restarted plant; ``set_targets(targets)``, the setpoints the
    axes move to (ramped where the law ramps); ``linear_form()``, the law as an
    ``analysis.sensitivity.Discrete`` from its axes' positions, or None where it has
    none (then its stateless step is linearised); ``sync(phase, speed)``, the
    keyphasor of the step before ``step`` (only unbalance compensation reads it);
    ``schedule_to(speed)``, the gains of a spin speed (only a scheduled law has any).
    """
    saturated = False

    def step(self, t: float, pos: Sequence[float], vel: Sequence[float],
             cur: Sequence[float]) -> list[float]:
        raise NotImplementedError

    def reset(self) -> None:
        """Start again (a restarted plant); a stateless law has nothing to reset."""

    def set_targets(self, targets: Sequence[float]) -> None:
        raise NotImplementedError('%s holds no setpoint of its own' % type(self).__name__)

    def linear_form(self) -> Discrete | None:
        return None

    def sync(self, phase: float, speed: float) -> None:
        """The keyphasor: unused by a law without synchronous compensation."""

    def schedule_to(self, speed: float) -> None:
        """Put in force the gains of spin speed ``speed`` [rad/s]: a law scheduled over
        speed (``control.schedule``) before its ``linear_form`` is judged at that speed;
        one set of gains for every speed has nothing to do."""


class PerAxisCascade(Law):
    """One ``CascadeAxis`` per axis (the three-loop controller or the PID baseline)."""

    def __init__(self, axes: Iterable[CascadeAxis]) -> None:
        self.axes = list(axes)
        self.saturated = False

    def set_targets(self, targets: Sequence[float]) -> None:
        for a, t in zip(self.axes, targets):
            a.target = t

    def set_gains(self, gains: CascadeGains) -> None:
        for a in self.axes:
            a.set_gains(gains)

    def reset(self) -> None:
        """Start again (a restarted plant): integrators, filters and the ramp."""
        for a in self.axes:
            a.reset()

    @property
    def setpoints(self) -> list[float]:
        """The setpoint each axis holds now (the lift-off ramp's)."""
        return [a.setpoint for a in self.axes]

    def linear_form(self) -> Discrete:
        """Discrete form from the axes' positions to the coil voltages (+, - per axis;
        v+ = U0 + dV, v- = U0 - dV), one ``CascadeAxis.linear_form`` per axis."""
        from scipy.linalg import block_diag

        from amb_ros.analysis.sensitivity import Discrete
        forms = [a.linear_form() for a in self.axes]
        pm = np.array([[1.0], [-1.0]])
        return Discrete(block_diag(*[f[0] for f in forms]), block_diag(*[f[1] for f in forms]),
                        block_diag(*[pm @ f[2] for f in forms]),
                        block_diag(*[pm @ f[3] for f in forms]))

    def step(self, t: float, pos: Sequence[float], vel: Sequence[float],
             cur: Sequence[float]) -> list[float]:
        out = []
        sat = False
        for a, x in zip(self.axes, pos):
            out.extend(a.step(x))
            sat = sat or a.saturated
        self.saturated = sat
        return out


def cascade_law(n_axes: int, gains: CascadeGains, dt: float, bias_voltage: float, v_min: float,
                v_max: float, setpoints: Sequence[float] | None = None,
                derivative_filter: float | None = None, pwm_step: float = 0.0,
                ramp_time: float = 0.0) -> PerAxisCascade:
    sp = setpoints or [0.0] * n_axes
    return PerAxisCascade(CascadeAxis(gains, dt, bias_voltage, v_min, v_max, sp[j],
                                      derivative_filter, pwm_step, ramp_time)
                          for j in range(n_axes))


def three_loop_law(n_axes: int, dt: float, k_pwm: float, U: float, k_os: float, k_pd: float,
                   T_pd: float, k_p: float, k_v: float, T_i: float,
                   setpoints: Sequence[float] | None = None,
                   derivative_filter: float | None = None,
                   ramp_time: float = 0.0) -> PerAxisCascade:
    """Starikov & Kostyukov's three-loop controller on a 12-bit PWM of supply U.

    Coil voltages in [0, U] around U/2, in steps of U k_pwm (k_pwm = 1/8190 for 12
    bits); the gains are the paper's, expanded by ``three_loop_gains``.
    """
    gains = three_loop_gains(k_pwm, U, k_os, k_pd, T_pd, k_p, k_v, T_i)
    return cascade_law(n_axes, gains, dt, 0.5 * U, 0.0, U, setpoints, derivative_filter,
                       pwm_step=k_pwm * U, ramp_time=ramp_time)


__all__ = ['Law', 'PerAxisCascade', 'cascade_law', 'three_loop_law', 'CascadeAxis']
