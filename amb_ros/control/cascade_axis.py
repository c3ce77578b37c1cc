"""The cascade (position PID with a second derivative) that Starikov & Kostyukov's
three-loop controller reduces to, and the PID baseline as its special case.

Per axis, with the error e = x - x_set [m], the differential voltage
  dV = -(Kdd e'' + Kd e' + Kp e + Ki int e)   [V]
drives the pair around the bias voltage U0: v+ = U0 + dV, v- = U0 - dV (the +
magnet pulls towards +x, so a positive error lowers its voltage). The paper's
three loops N = -k_pd (T_pd p + 1)(k_v p + k_p + k_p/(T_i p)) k_os e, dU = k_pwm U N
(the reading that reproduces its (17), see ``analysis.starikov``) expand to
  Kdd = g T_pd k_v, Kd = g (T_pd k_p + k_v), Kp = g k_p (1 + T_pd/T_i),
  Ki = g k_p / T_i,  g = k_pwm U k_os k_pd;
a PID is Kdd = 0 (T_pd = 0).

Discrete form at the control period dt: backward-Euler filtered derivatives
s/(tau s + 1) applied twice for e'' (tau: ``derivative_filter``), rectangular
integral with conditional anti-windup (the integral stops while the output is
saturated in the direction the error pushes), each coil voltage clipped to the
amplifier range and, for a PWM, rounded to its step U k_pwm (12 bits).
"""
from __future__ import annotations

import numpy as np

from amb_ros.analysis import cascade as _c
from amb_ros.analysis.cascade import CascadeGains, three_loop_gains  # noqa: F401 (re-export)
from amb_ros.errors import non_negative, positive, require


class SetpointRamp:
    """Lift-off: the setpoint moves linearly from the first measurement to ``target``
    over ``time`` [s] (whole control periods), then holds the target (which may be
    changed live). Its state and constants are the ramp's fields of one axis's rows
    ``A``, ``G`` (``analysis.cascade``: the fields, ``ramp_next``, the update)."""

    def __init__(self, target: float, dt: float, time: float = 0.0) -> None:
        self.A = [0.0] * _c.N_STATE
        self.G = [0.0] * _c.N_CONST
        self.dt = dt
        self.target = target
        self.time = time
        self.reset()

    @property
    def time(self) -> float:
        return self.k_ramp * self.dt

    @time.setter
    def time(self, seconds: float) -> None:
        self.k_ramp = int(round(non_negative('ramp_time', seconds) / self.dt))

    k_ramp = property(lambda self: int(self.G[_c.G_RAMP_STEPS]),
                      lambda self, n: self.G.__setitem__(_c.G_RAMP_STEPS, float(n)))
    target = property(lambda self: self.G[_c.G_TARGET],
                      lambda self, x: self.G.__setitem__(_c.G_TARGET, x))
    setpoint = property(lambda self: self.A[_c.A_SETPOINT])
    k = property(lambda self: int(self.A[_c.A_RAMP_K]))
    start = property(lambda self: self.A[_c.A_RAMP_START] if self.A[_c.A_RAMP_STARTED]
                     else None)

    def reset(self) -> None:
        A = self.A
        A[_c.A_RAMP_STARTED] = A[_c.A_RAMP_START] = A[_c.A_RAMP_K] = 0.0
        A[_c.A_SETPOINT] = self.target

    def next(self, x: float) -> float:
        """The setpoint of this step, ``x`` the measurement."""
        return _c.ramp_next(self.A, self.G, x)


class CascadeAxis:
    """One axis of the cascade: ``step(x) -> (v+, v-)`` every control period
    (``analysis.cascade.cascade_update`` on the axis's rows, shared with its ramp)."""

    def __init__(self, gains: CascadeGains, dt: float, bias_voltage: float, v_min: float,
                 v_max: float, setpoint: float = 0.0, derivative_filter: float | None = None,
                 pwm_step: float = 0.0, ramp_time: float = 0.0) -> None:
        positive('dt', dt)
        require('v_max', v_max, v_max > v_min, '> v_min = %g V' % v_min)
        require('bias_voltage', bias_voltage, v_min <= bias_voltage <= v_max,
                '[v_min, v_max] = [%g, %g] V' % (v_min, v_max))
        non_negative('pwm_step', pwm_step)
        tau = 0.5 * dt if derivative_filter is None else non_negative(
            'derivative_filter', derivative_filter)
        self.ramp = SetpointRamp(setpoint, dt, ramp_time)
        self.A, self.G = self.ramp.A, self.ramp.G     # one axis's rows, shared with its ramp
        self.G[:] = _c.cascade_constants(gains, tau, dt, bias_voltage, v_min, v_max, pwm_step,
                                         self.ramp.k_ramp, self.ramp.target)
        self.gains = gains
        self.reset()

    dt = property(lambda self: self.G[_c.G_DT])
    tau = property(lambda self: self.G[_c.G_TAU])
    U0 = property(lambda self: self.G[_c.G_U0])
    v_min = property(lambda self: self.G[_c.G_V_MIN])
    v_max = property(lambda self: self.G[_c.G_V_MAX])
    pwm_step = property(lambda self: self.G[_c.G_PWM_STEP])
    e_prev = property(lambda self: self.A[_c.A_E_PREV] if self.A[_c.A_E_STARTED] else None)
    d1 = property(lambda self: self.A[_c.A_D1])
    d2 = property(lambda self: self.A[_c.A_D2])
    w = property(lambda self: self.A[_c.A_W])
    saturated = property(lambda self: self.A[_c.A_SATURATED] != 0.0)

    @property
    def ramp_time(self) -> float:
        return self.ramp.time

    @ramp_time.setter
    def ramp_time(self, seconds: float) -> None:
        self.ramp.time = seconds

    @property
    def target(self) -> float:
        return self.ramp.target

    @target.setter
    def target(self, value: float) -> None:
        self.ramp.target = value

    @property
    def setpoint(self) -> float:
        return self.ramp.setpoint

    def set_gains(self, gains: CascadeGains) -> None:
        self.gains = gains
        _c.put_gains(self.G, gains)

    def retune(self, gains: CascadeGains) -> None:
        """``set_gains`` in the running loop, the integral term carried across
        (``analysis.cascade.retune``: a scheduled law)."""
        self.gains = gains
        _c.retune(self.A, self.G, gains.Kp, gains.Ki, gains.Kd, gains.Kdd)

    def linear_form(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of the law without saturation and quantisation, from the error
        e_k to dV_k, state z = (e_k-1, d1_k-1, d2_k-1, w_k-1): ``step``'s own update
        applied to unit vectors (``analysis.cascade.cascade_linear``), less the states
        nothing reads (the integrator when Ki = 0: ``drop_unread_states``)."""
        return _c.drop_unread_states(*_c.cascade_linear(self.gains, self.tau, self.dt))

    def reset(self) -> None:
        self.ramp.reset()
        A = self.A
        for f in (_c.A_E_STARTED, _c.A_E_PREV, _c.A_D1, _c.A_D2, _c.A_W, _c.A_SATURATED):
            A[f] = 0.0

    def step(self, x: float) -> tuple[float, float]:
        return _c.cascade_update(self.A, self.G, x)
