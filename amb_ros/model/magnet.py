"""One bearing axis: a pair of opposite electromagnets with their own coils.

The + magnet pulls the rotor towards +x across the gap g+ = g0 - x, the - magnet
towards -x across g- = g0 + x. Each coil has the inductance
``L(g) = L_leak + 2 k / g`` (flux through the gap plus leakage), which is the
magnetic model behind Starikov & Kostyukov's force law (1):
``F = k i^2 / g^2`` = dW'/dx of the co-energy W' = L(g) i^2 / 2. The state of a coil
is its flux linkage psi = L(g) i, so ``psi' = v - R i`` carries the back-EMF
``i dL/dx x'`` without a separate term.

Linearised about x = 0 with both coils at the bias current I0 and the current
difference I = (i- - i+)/2 (Voronkov's convention, f = a x - b I):
  ks = 4 k I0^2 / g0^3   (the paper's a, negative stiffness) [N/m]
  ki = 4 k I0 / g0^2     (the paper's b) [N/A]
and the pair's differential circuit ``-ki x' + 2 L0 I' + 2 R I = u`` with
u = v- - v+ and L0 = L(g0): Voronkov's (2.1) with L = 2 L0, R = 2 R_coil.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from amb_ros.errors import non_negative, positive, require
from amb_ros.jit import jitable


# The force law and the coils' currents, written once: plain arithmetic on floats that
# the plants' Python steps call and numba compiles into the kernels (model.kernels,
# engine.loop_kernel call these same functions).
@jitable
def force_of_currents(k: float, gap: float, x: float, i_plus: float,
                      i_minus: float) -> float:
    """Net force towards +x of a pair at displacement ``x`` with coil currents i+, i-:
    Starikov & Kostyukov (1), k (i+^2/g+^2 - i-^2/g-^2), g+- = gap -+ x [N]."""
    gp, gm = gap - x, gap + x
    return k * (i_plus * i_plus / (gp * gp) - i_minus * i_minus / (gm * gm))


@jitable
def pair_from_flux(psi_plus: float, psi_minus: float, x: float, gap: float, L_leak: float,
                   k2: float, k: float) -> tuple[float, float, float]:
    """(force [N], i+ [A], i- [A]) of a pair at displacement ``x`` from its coils' flux
    linkages (k2 = 2 k): with a = psi / (L_leak g + 2 k), i = psi / L(g) = a g and
    F = k i^2/g^2 = k a^2 per magnet, so F = k (a+^2 - a-^2)."""
    gp, gm = gap - x, gap + x
    a1, a2 = psi_plus / (L_leak * gp + k2), psi_minus / (L_leak * gm + k2)
    return k * (a1 * a1 - a2 * a2), a1 * gp, a2 * gm


@dataclass(frozen=True)
class MagnetPair:
    """Physical parameters of one bearing axis (SI units)."""
    k: float            # force constant of F = k i^2/g^2 (Starikov's k_em2) [N m^2/A^2]
    gap: float          # air gap of each magnet at the magnetic centre g0 [m]
    R: float            # resistance of one coil [Ohm]
    L_leak: float       # leakage inductance of one coil [H]
    bias_current: float  # design current of both coils I0 [A]
    v_max: float        # amplifier output limit of one coil [V]
    v_min: float = 0.0  # lower limit (0: unipolar PWM; -v_max: bipolar bridge) [V]

    def __post_init__(self):
        for name in ('k', 'gap', 'R'):
            positive(name, getattr(self, name))
        non_negative('L_leak', self.L_leak)
        non_negative('bias_current', self.bias_current)
        positive('v_max', self.v_max)
        require('v_min', self.v_min, self.v_min < self.v_max, '< v_max = %g' % self.v_max)
        require('bias_current', self.bias_current,
                self.v_min <= self.bias_voltage <= self.v_max,
                'R * bias_current within [v_min, v_max] = [%g, %g] V' % (self.v_min, self.v_max))

    def with_(self, **kw: float) -> MagnetPair:
        return replace(self, **kw)

    # -- the magnetic circuit -------------------------------------------------
    def inductance(self, g: float) -> float:
        """L(g) = L_leak + 2 k / g of one coil at gap g [H]."""
        return self.L_leak + 2.0 * self.k / g

    def force(self, x: float, i_plus: float, i_minus: float) -> float:
        """Net force towards +x, Starikov & Kostyukov (1): k (i+^2/g+^2 - i-^2/g-^2) [N]."""
        return force_of_currents(self.k, self.gap, x, i_plus, i_minus)

    def flux(self, x: float, i_plus: float, i_minus: float) -> tuple[float, float]:
        """Flux linkages (psi+, psi-) [Wb] of the two coils at displacement x."""
        return (self.inductance(self.gap - x) * i_plus, self.inductance(self.gap + x) * i_minus)

    def currents(self, x: float, psi_plus: float, psi_minus: float) -> tuple[float, float]:
        """Coil currents (i+, i-) [A] from the flux linkages (``pair_from_flux``)."""
        return pair_from_flux(psi_plus, psi_minus, x, self.gap, self.L_leak, 2.0 * self.k,
                              self.k)[1:]

    # -- the linearisation (Voronkov's a, b, L, R) -------------------------------
    @property
    def bias_voltage(self) -> float:
        """Coil voltage that holds the bias current, R I0 [V]."""
        return self.R * self.bias_current

    @property
    def ks(self) -> float:
        """Negative stiffness at the centre, 4 k I0^2/g0^3 [N/m] (Voronkov's a)."""
        return 4.0 * self.k * self.bias_current ** 2 / self.gap ** 3

    @property
    def ki(self) -> float:
        """Force/current gain at the centre, 4 k I0/g0^2 [N/A] (Voronkov's b)."""
        return 4.0 * self.k * self.bias_current / self.gap ** 2

    @property
    def L0(self) -> float:
        """Inductance of one coil at the centre [H]."""
        return self.inductance(self.gap)

    @property
    def differential_circuit(self) -> tuple[float, float]:
        """(L, R) of Voronkov's circuit -b x' + L I' + R I = u for u = v- - v+."""
        return 2.0 * self.L0, 2.0 * self.R

    @property
    def max_voltage_difference(self) -> float:
        """Largest u = v- - v+ the amplifier gives symmetrically around the bias (Voronkov's
        saturation level u_m): 2 min(v_max - R I0, R I0 - v_min) [V]."""
        U0 = self.bias_voltage
        return 2.0 * min(self.v_max - U0, U0 - self.v_min)
