"""Sensor emulation: what a position probe or a current sensor reports of the truth.

Per channel, in this order: the true value (for positions, interpolated from the
bearings to the sensor planes, since a rigid shaft is a straight line), plus an
offset, plus runout (an error that turns with the shaft: a_r cos(theta + phi_r)),
then a first-order low-pass of the probe bandwidth (exact discretisation,
a = exp(-2 pi f_c dt)), then a delay of whole samples, then seeded Gaussian noise,
then quantisation to the converter's counts. With every effect zero the truth
comes back unchanged (bit for bit).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from amb_ros.errors import non_negative, require
from amb_ros.jit import Row, jitable

NOISE_BLOCK = 4096      # samples of noise drawn at once per channel bank


@dataclass(frozen=True)
class ProbeEffects:
    noise: float = 0.0             # standard deviation of white noise [unit]
    counts_per_unit: float = 0.0   # converter resolution (0: none) [1/unit]
    offset: float = 0.0            # constant error [unit]
    runout: float = 0.0            # once-per-revolution error amplitude [unit]
    runout_phase: float = 0.0      # [rad]
    delay: int = 0                 # samples
    bandwidth: float = 0.0         # -3 dB frequency of the probe (0: infinite) [Hz]
    gain: float = 1.0              # sensitivity: measured = gain x true (+ offset ...)

    def __post_init__(self):
        for k in ('noise', 'counts_per_unit', 'runout', 'bandwidth'):
            non_negative(k, getattr(self, k))
        require('gain', self.gain, 0.1 <= self.gain <= 10.0, '0.1 .. 10')
        require('delay', self.delay, isinstance(self.delay, int) and 0 <= self.delay <= 1000,
                'an integer 0..1000 samples')

    @property
    def ideal(self) -> bool:
        return self == ProbeEffects()


# A bank's effects as one row of floats, each field named once (the compiled loop's
# BP rows): gain, offset, runout and its phase, noise, counts per unit, ideal (1: none).
F_GAIN, F_OFFSET, F_RUNOUT, F_RUNOUT_PHASE, F_NOISE, F_COUNTS, F_IDEAL = range(7)
N_EFFECTS = 7


@jitable
def runout_at(F: Row, theta: float) -> float:
    """The runout of this sample at shaft angle theta [unit]."""
    return F[F_RUNOUT] * math.cos(theta + F[F_RUNOUT_PHASE]) if F[F_RUNOUT] != 0.0 else 0.0


@jitable
def channel_front(x: float, F: Row, r: float) -> float:
    """A channel's reading before the probe's own dynamics: gain, offset, runout ``r``."""
    if F[F_GAIN] != 1.0:
        x = F[F_GAIN] * x
    if F[F_OFFSET] != 0.0:
        x = x + F[F_OFFSET]
    if F[F_RUNOUT] != 0.0:
        x = x + r
    return x


@jitable
def channel_back(x: float, F: Row, noise: float, use_noise: bool) -> float:
    """After them: the noise sample (``use_noise``) and the converter's counts."""
    q = F[F_COUNTS]
    if use_noise:
        if q != 0.0:
            return round((x + noise) * q) / q
        x = x + noise
    elif q != 0.0:
        x = round(x * q) / q
    return x


class ChannelBank:
    """The same effects on n channels; ``apply(values, theta) -> measured``
    (``channel_front``, the low-pass and the delay, ``channel_back`` per channel, on the
    effects' row ``F``)."""

    def __init__(self, n: int, effects: ProbeEffects, dt: float, seed: int = 0) -> None:
        self.n, self.fx = n, effects
        self.ideal = effects.ideal
        self.a = math.exp(-2.0 * math.pi * effects.bandwidth * dt) if effects.bandwidth else 0.0
        self.lp = None
        self.buf = deque(maxlen=effects.delay + 1)
        self.rng = np.random.default_rng(seed)
        self.noise = []
        self.q = effects.counts_per_unit
        F = [0.0] * N_EFFECTS
        F[F_GAIN], F[F_OFFSET], F[F_NOISE] = effects.gain, effects.offset, effects.noise
        F[F_RUNOUT], F[F_RUNOUT_PHASE] = effects.runout, effects.runout_phase
        F[F_COUNTS], F[F_IDEAL] = self.q, float(self.ideal)
        self.F = F

    def apply(self, values: Sequence[float], theta: float = 0.0) -> list[float]:
        if self.ideal:
            return list(values)
        F = self.F
        r = runout_at(F, theta)
        v = [channel_front(x, F, r) for x in values]
        if self.a:
            if self.lp is None:
                self.lp = list(v)
            a = self.a
            self.lp = v = [a * y + (1.0 - a) * x for y, x in zip(self.lp, v)]
        if self.fx.delay:
            self.buf.append(v)
            v = self.buf[0]               # the oldest of delay + 1 samples
        if F[F_NOISE]:
            if not self.noise:
                # one numpy draw per NOISE_BLOCK steps, handed out as Python floats
                blk = self.rng.normal(0.0, F[F_NOISE], (NOISE_BLOCK, self.n)).tolist()
                blk.reverse()
                self.noise = blk
            return [channel_back(x, F, e, True) for x, e in zip(v, self.noise.pop())]
        return [channel_back(x, F, 0.0, False) for x in v] if self.q else v


class SensorModel:
    """Positions (5) and coil currents (10) as the controllers see them.

    ``sensor_planes`` = (s_sa, s_sb) are the axial positions of the radial probes,
    ``bearing_planes`` = (s_a, s_b) those of the bearings (non-collocation).
    Velocities are the true ones through the same offset-free path (delay, bandwidth).
    """

    def __init__(self, dt: float, position: ProbeEffects = ProbeEffects(),
                 current: ProbeEffects = ProbeEffects(), seed: int = 0,
                 bearing_planes: tuple[float, float] = (0.0, 1.0),
                 sensor_planes: tuple[float, float] | None = None) -> None:
        self.pos = ChannelBank(5, position, dt, seed)
        self.cur = ChannelBank(10, current, dt, seed + 1)
        self.vel = ChannelBank(5, ProbeEffects(delay=position.delay,
                                               bandwidth=position.bandwidth,
                                               gain=position.gain), dt, seed + 2)
        sa, sb = bearing_planes
        pa, pb = sensor_planes if sensor_planes is not None else bearing_planes
        require('sensor_planes', sensor_planes, sensor_planes is None or pb != pa,
                'two different axial positions')
        self.interp = None if (pa, pb) == (sa, sb) else ((pa - sa) / (sb - sa),
                                                         (pb - sa) / (sb - sa))

    def _planes(self, v):
        if self.interp is None:
            return v
        fa, fb = self.interp
        z, xa, ya, xb, yb = v
        return [z, xa + fa * (xb - xa), ya + fa * (yb - ya), xa + fb * (xb - xa),
                ya + fb * (yb - ya)]

    def measure(self, positions: Sequence[float], velocities: Sequence[float],
                currents: Sequence[float],
                theta: float = 0.0) -> tuple[list[float], list[float], list[float]]:
        """(positions, velocities, currents) measured."""
        return (self.pos.apply(self._planes(positions), theta),
                self.vel.apply(self._planes(velocities)),
                self.cur.apply(currents))


# The keyphasor's state, one row of floats with its fields named once: seen a sample
# yet, its time and angle, the marks held (0..3), the last three marks, the speed at
# the last mark and the acceleration.
K_SEEN, K_T_PREV, K_A_PREV, K_MARKS, K_M0, K_M1, K_M2, K_W, K_ACC = range(9)
N_KEY = 9


@jitable
def keyphasor_measure(K: Row, t: float, angle: float) -> tuple[float, float]:
    """One sample of the ``Keyphasor`` with state row ``K``: (phase [rad], speed
    [rad/s]) at time t, the plant's shaft angle in [0, 2 pi)."""
    if K[K_SEEN] != 0.0 and angle < K[K_A_PREV]:                # passed the mark
        step = angle + 2.0 * math.pi - K[K_A_PREV]
        mark = K[K_T_PREV] + (t - K[K_T_PREV]) * (2.0 * math.pi - K[K_A_PREV]) / step
        n = int(K[K_MARKS])
        if n < 3:
            K[K_M0 + n] = mark
            n += 1
        else:
            K[K_M0], K[K_M1], K[K_M2] = K[K_M1], K[K_M2], mark
        K[K_MARKS] = n
        if n == 3:
            m0, m1, m2 = K[K_M0], K[K_M1], K[K_M2]
            w1, w2 = 2.0 * math.pi / (m1 - m0), 2.0 * math.pi / (m2 - m1)
            K[K_ACC] = (w2 - w1) / (0.5 * (m2 - m0))
            K[K_W] = w2 + K[K_ACC] * 0.5 * (m2 - m1)            # the speed at the mark
        elif n == 2:
            K[K_W], K[K_ACC] = 2.0 * math.pi / (K[K_M1] - K[K_M0]), 0.0
    K[K_SEEN], K[K_T_PREV], K[K_A_PREV] = 1.0, t, angle
    n = int(K[K_MARKS])
    if n < 2:
        return 0.0, 0.0
    tau = t - K[K_M0 + n - 1]
    return (float(np.fmod(K[K_W] * tau + 0.5 * K[K_ACC] * tau * tau, 2.0 * math.pi)),
            K[K_W] + K[K_ACC] * tau)


class Keyphasor:
    """A once-per-revolution mark on the shaft and the speed/phase signal derived from
    it, as a commissioning rig's keyphasor gives it: a pulse when the shaft angle
    passes 0 (its time captured between samples, as a hardware timer does); from the
    last three pulses the speed at the last one and the acceleration (two periods),
    and the phase since the last pulse extrapolated with both (a constant-speed
    extrapolation is 1 rad wrong within a revolution at 37 Hz on a 250 Hz/s ramp).
    Until two pulses have been seen both are 0 (the rotor is not known to turn).
    ``measure(t, angle) -> (phase [rad], speed [rad/s])``, the angle the plant's, in
    [0, 2 pi) (``keyphasor_measure`` on the state row ``K``)."""

    def __init__(self) -> None:
        self.K = [0.0] * N_KEY

    def reset(self) -> None:
        self.K[:] = [0.0] * N_KEY

    @property
    def marks(self) -> list[float]:
        """The times of the last (up to three) marks [s]."""
        return self.K[K_M0:K_M0 + int(self.K[K_MARKS])]

    w = property(lambda self: self.K[K_W], doc='the speed at the last mark [rad/s]')
    acc = property(lambda self: self.K[K_ACC], doc='the acceleration [rad/s^2]')

    def measure(self, t: float, angle: float) -> tuple[float, float]:
        return keyphasor_measure(self.K, t, angle)
