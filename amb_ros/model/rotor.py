"""The rigid rotor: mass, inertias, bearing positions, unbalance, spin profile.

Generalised coordinates are the displacements at the two radial bearings
(xa, ya, xb, yb) and the axial z. With the bearings at axial positions s_a < s_b
from the centre of mass, translation and tilt are
``x_c = (s_b x_a - s_a x_b)/(s_b - s_a)``, ``beta_x = (x_b - x_a)/(s_b - s_a)``
and the Euler equations of a spinning symmetric rotor (small tilts) read
  Jt beta_x'' = sum s F_x - Jp (Omega beta_y' + Omega' beta_y)
  Jt beta_y'' = sum s F_y + Jp (Omega beta_x' + Omega' beta_x)
(gyroscopic coupling, e.g. Genta, Dynamics of Rotating Systems, ch. 4); a static
unbalance e at phase theta adds m e (Omega^2 cos(theta) + Omega' sin(theta),
Omega^2 sin(theta) - Omega' cos(theta)) to the force on the centre.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from amb_ros.errors import non_negative, positive, require
from amb_ros.jit import jitable


@dataclass(frozen=True)
class RotorParams:
    m: float             # rotor mass [kg]
    Jt: float            # transverse moment of inertia about the centre of mass [kg m^2]
    Jp: float            # polar moment of inertia [kg m^2]
    s_a: float           # axial position of bearing A from the centre of mass [m]
    s_b: float           # axial position of bearing B [m], s_b > s_a
    unbalance: float = 0.0        # eccentricity of the centre of mass e [m]
    unbalance_phase: float = 0.0  # its angle from the x axis at theta = 0 [rad]

    def __post_init__(self):
        positive('m', self.m)
        positive('Jt', self.Jt)
        non_negative('Jp', self.Jp)
        require('Jp', self.Jp, self.Jp <= 2.0 * self.Jt + 1e-12,
                '<= 2 Jt (a rigid body: Jp <= Jt + Jt)')
        require('s_b', self.s_b, self.s_b > self.s_a, '> s_a = %g m' % self.s_a)
        non_negative('unbalance', self.unbalance)

    def with_(self, **kw: float) -> RotorParams:
        return replace(self, **kw)

    @property
    def span(self) -> float:
        return self.s_b - self.s_a

    @property
    def symmetric(self) -> bool:
        return abs(self.s_a + self.s_b) <= 1e-12 * self.span

    @property
    def kappa(self) -> float:
        """Voronkov's kappa = m l^2/(4 J) for bearings at +-l/2."""
        return self.m * self.span ** 2 / (4.0 * self.Jt)


@jitable
def spin_at(t: float, speed: float, rate: float, start: float) -> tuple[float, float]:
    """(Omega, Omega') at time t of a run-up from ``start`` at ``rate`` to ``speed``."""
    if speed == 0.0 or t <= start:
        return 0.0, 0.0
    w = (t - start) * rate
    if w >= speed:
        return speed, 0.0
    return w, rate


@dataclass(frozen=True)
class SpinProfile:
    """Omega(t): zero until ``start``, then a ramp of ``rate`` up to ``speed``."""
    speed: float = 0.0   # final spin speed [rad/s]
    rate: float = 0.0    # spin-up acceleration [rad/s^2]
    start: float = 0.0   # start of the ramp [s]

    def __post_init__(self):
        non_negative('spin.speed', self.speed)     # named as the parameters are
        non_negative('spin.rate', self.rate)
        non_negative('spin.start', self.start)
        require('spin.rate', self.rate, self.speed == 0 or self.rate > 0,
                '> 0 when spin.speed > 0')

    def at(self, t: float) -> tuple[float, float]:
        """(Omega, Omega') at time t (``spin_at``)."""
        return spin_at(t, self.speed, self.rate, self.start)
