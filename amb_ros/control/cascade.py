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
from amb_ros.analysis.cascade import CascadeGains, three_loop_gains  # noqa: F401 (re-export)
from amb_ros.errors import non_negative, positive, require


class SetpointRamp:
    """Lift-off: the setpoint moves linearly from the first measurement to ``target``
    over ``time`` [s] (whole control periods), then holds the target (which may be
    changed live)."""

    def __init__(self, target, dt, time=0.0):
        self.dt = dt
        self.target = target
        self.time = time
        self.reset()

    @property
    def time(self):
        return self.k_ramp * self.dt

    @time.setter
    def time(self, seconds):
        self.k_ramp = int(round(non_negative('ramp_time', seconds) / self.dt))

    def reset(self):
        self.start = None
        self.k = 0
        self.setpoint = self.target

    def next(self, x):
        """The setpoint of this step, ``x`` the measurement."""
        if self.start is None:
            self.start = x
        if self.k < self.k_ramp:
            self.setpoint = self.start + self.k / self.k_ramp * (self.target - self.start)
        else:
            self.setpoint = self.target
        self.k += 1
        return self.setpoint


class CascadeAxis:
    """One axis of the cascade: ``step(x) -> (v+, v-)`` every control period."""

    def __init__(self, gains, dt, bias_voltage, v_min, v_max, setpoint=0.0,
                 derivative_filter=None, pwm_step=0.0, ramp_time=0.0):
        positive('dt', dt)
        require('v_max', v_max, v_max > v_min, '> v_min = %g V' % v_min)
        require('bias_voltage', bias_voltage, v_min <= bias_voltage <= v_max,
                '[v_min, v_max] = [%g, %g] V' % (v_min, v_max))
        non_negative('pwm_step', pwm_step)
        self.dt = dt
        self.tau = 0.5 * dt if derivative_filter is None else non_negative(
            'derivative_filter', derivative_filter)
        self.U0, self.v_min, self.v_max = bias_voltage, v_min, v_max
        self.ramp = SetpointRamp(setpoint, dt, ramp_time)
        self.pwm_step = pwm_step
        self.set_gains(gains)
        self.reset()

    @property
    def ramp_time(self):
        return self.ramp.time

    @ramp_time.setter
    def ramp_time(self, seconds):
        self.ramp.time = seconds

    @property
    def target(self):
        return self.ramp.target

    @target.setter
    def target(self, value):
        self.ramp.target = value

    @property
    def setpoint(self):
        return self.ramp.setpoint

    def set_gains(self, gains):
        self.gains = gains
        self._g = (gains.Kp, gains.Ki, gains.Kd, gains.Kdd)

    def linear_form(self):
        """(A, B, C, D) of the law without saturation and quantisation, from the error
        e_k to dV_k, state z = (e_k-1, d1_k-1, d2_k-1, w_k-1): exactly ``step``'s
        equations (the sampled-loop and sensitivity analyses use it)."""
        import numpy as np
        Kp, Ki, Kd, Kdd = self._g
        tau, dt = self.tau, self.dt
        a = tau + dt

        def update(z, e):
            e_prev, d1p, d2p, wp = z
            d1 = (tau * d1p + e - e_prev) / a
            d2 = (tau * d2p + d1 - d1p) / a
            w = wp + e * dt
            return np.array([e, d1, d2, w]), -(Kdd * d2 + Kd * d1 + Kp * e + Ki * w)
        cols = [update(col, 0.0) for col in np.eye(4)]
        A = np.column_stack([c[0] for c in cols])
        C = np.array([[c[1] for c in cols]])
        zB, dD = update(np.zeros(4), 1.0)
        return A, zB[:, None], C, np.array([[dD]])

    def reset(self):
        self.ramp.reset()
        self.e_prev = None
        self.d1 = self.d2 = 0.0
        self.w = 0.0
        self.saturated = False

    def step(self, x):
        Kp, Ki, Kd, Kdd = self._g
        e = x - self.ramp.next(x)
        if self.e_prev is None:
            self.e_prev = e
        a = self.tau + self.dt
        d1 = (self.tau * self.d1 + (e - self.e_prev)) / a
        d2 = (self.tau * self.d2 + (d1 - self.d1)) / a
        self.e_prev, self.d1, self.d2 = e, d1, d2
        w = self.w + e * self.dt
        dv = -(Kdd * d2 + Kd * d1 + Kp * e + Ki * w)
        if self.pwm_step:
            dv = self.pwm_step * round(dv / self.pwm_step)
        vp, vm = self.U0 + dv, self.U0 - dv
        lo, hi = self.v_min, self.v_max
        sat = not (lo <= vp <= hi and lo <= vm <= hi)
        # conditional integration: hold the integral while it would deepen saturation
        if not sat or (e > 0) == (dv > 0):
            self.w = w
        self.saturated = sat
        return (lo if vp < lo else hi if vp > hi else vp,
                lo if vm < lo else hi if vm > hi else vm)
