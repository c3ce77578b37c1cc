"""Touchdown (backup) bearing: the rotor never goes past its clearance.

Contact is handled by projection after every integration sub-step: a radial
bearing is a circle of radius c_r around the housing centre, the axial one the
interval |z| <= c_a. A displacement outside is put back on the boundary and the
outward normal velocity v_n is replaced by -e v_n (restitution e; 0 = the rotor
stays on the bearing). No interpenetration, no stiff contact spring, no NaN.
Friction on the backup bearing is not modelled (the rotor is lifted before it spins).
"""
import math
from dataclasses import dataclass

import numpy as np

from amb_ros.errors import positive, require


@dataclass(frozen=True)
class TouchdownBearing:
    radial_clearance: float   # radius of the radial backup bearing c_r [m]
    axial_clearance: float    # axial play each side c_a [m]
    restitution: float = 0.0  # coefficient of restitution e in [0, 1]

    def __post_init__(self):
        positive('radial_clearance', self.radial_clearance)
        positive('axial_clearance', self.axial_clearance)
        require('restitution', self.restitution, 0.0 <= self.restitution <= 1.0, '[0, 1]')

    def check_inside(self, radial_gap, axial_gap):
        """The backup bearing must catch the rotor before a magnet does."""
        require('radial_clearance', self.radial_clearance, self.radial_clearance < radial_gap,
                '< the radial air gap %g m' % radial_gap)
        require('axial_clearance', self.axial_clearance, self.axial_clearance < axial_gap,
                '< the axial air gap %g m' % axial_gap)


def project_radial(x, y, vx, vy, c, e):
    """Scalar contact of one radial bearing: (x, y, vx, vy, in_contact)."""
    r2 = x * x + y * y
    if r2 <= c * c:
        return x, y, vx, vy, False
    r = math.sqrt(r2)
    nx, ny = x / r, y / r
    vn = vx * nx + vy * ny
    if vn > 0.0:
        k = (1.0 + e) * vn
        vx, vy = vx - k * nx, vy - k * ny
    return c * nx, c * ny, vx, vy, True


def project_axial(z, vz, c, e):
    if -c <= z <= c:
        return z, vz, False
    side = 1.0 if z > 0 else -1.0
    if vz * side > 0.0:
        vz = -e * vz
    return side * c, vz, True


def project_radial_array(x, y, vx, vy, c, e):
    """The same on arrays (one row per trajectory)."""
    r = np.sqrt(x * x + y * y)
    out = r > c
    rs = np.where(out, r, 1.0)
    nx, ny = np.where(out, x / rs, 0.0), np.where(out, y / rs, 0.0)
    vn = vx * nx + vy * ny
    k = np.where(out & (vn > 0), (1.0 + e) * vn, 0.0)
    return (np.where(out, c * nx, x), np.where(out, c * ny, y), vx - k * nx, vy - k * ny, out)


def project_axial_array(z, vz, c, e):
    out = np.abs(z) > c
    side = np.sign(z)
    vz = np.where(out & (vz * side > 0), -e * vz, vz)
    return np.where(out, side * c, z), vz, out
