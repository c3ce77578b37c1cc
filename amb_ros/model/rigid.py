"""The rigid rotor's equations of motion, written once (``rigid_derivative``): the
Python plant (``model.plant.NonlinearPlant``: one trajectory of floats, many as arrays)
and the compiled RK4 (``model.kernels``) call this same function.

Five degrees of freedom (z and the two bearing planes' x, y) under the five magnet pairs'
forces (``magnet.pair_from_flux``), the weight, the unbalance and the gyroscopic moments
of the spin; the coils' flux linkages psi' = v - R i.
"""
from __future__ import annotations

from amb_ros.jit import Row, jitable
from amb_ros.model.magnet import pair_from_flux
from amb_ros.model.touchdown import project_axial, project_radial

# The rigid rotor's constants as two rows, fields named once (the compiled kernels take
# them as they are): each magnet pair's (k, gap, L_leak, 2k, R), the axial pair's first
# (C_AXIAL) then the radial pairs' (C_RADIAL); the rotor's mass, bearing planes, 1/span,
# weight on the three axes, unbalance m e and its phase, Jp and 1/Jt.
C_AXIAL, C_RADIAL = 0, 5
C_K, C_GAP, C_L_LEAK, C_K2, C_R = range(5)
(Q_M, Q_SA, Q_SB, Q_INV_SPAN, Q_MG_X, Q_MG_Y, Q_MG_Z, Q_ME, Q_PHASE, Q_JP,
 Q_INV_JT) = range(11)


@jitable
def rigid_derivative(s: Row, v: Row, om: float, dom: float, cs: float, sn: float, c: Row,
                     q: Row, load: Row, loaded: bool, con: Row, contacted: bool,
                     d: Row) -> None:
    """ds/dt of the rigid rotor into ``d`` (21): voltages v (10), spin speed om and
    acceleration dom, (cs, sn) the cosine and sine of the unbalance's angle
    s[20] + q[Q_PHASE]; the bearing forces plus the external ``load`` (when ``loaded``)
    and the backup bearing's radial contact forces ``con`` (xa, ya, xb, yb; when
    ``contacted``). The five pairs' forces and currents from their flux linkages
    (``magnet.pair_from_flux``, Starikov & Kostyukov (1)); plain arithmetic, so that
    one trajectory (floats) and many (an array per state, ``step_batch``) take it."""
    z, xa, ya, xb, yb = s[0], s[1], s[2], s[3], s[4]
    vz, vxa, vya, vxb, vyb = s[5], s[6], s[7], s[8], s[9]
    a, r = C_AXIAL, C_RADIAL
    kz, gz0, Lz, k2z, Rz = c[a + C_K], c[a + C_GAP], c[a + C_L_LEAK], c[a + C_K2], c[a + C_R]
    k, g0, Ll, k2, R = c[r + C_K], c[r + C_GAP], c[r + C_L_LEAK], c[r + C_K2], c[r + C_R]
    fz, iz1, iz2 = pair_from_flux(s[10], s[11], z, gz0, Lz, k2z, kz)
    fxa, ixa1, ixa2 = pair_from_flux(s[12], s[13], xa, g0, Ll, k2, k)
    fya, iya1, iya2 = pair_from_flux(s[14], s[15], ya, g0, Ll, k2, k)
    fxb, ixb1, ixb2 = pair_from_flux(s[16], s[17], xb, g0, Ll, k2, k)
    fyb, iyb1, iyb2 = pair_from_flux(s[18], s[19], yb, g0, Ll, k2, k)
    if loaded:
        fz, fxa, fya, fxb, fyb = (fz + load[0], fxa + load[1], fya + load[2],
                                  fxb + load[3], fyb + load[4])
    if contacted:
        fxa, fya, fxb, fyb = fxa + con[0], fya + con[1], fxb + con[2], fyb + con[3]
    m, sa, sb, iL = q[Q_M], q[Q_SA], q[Q_SB], q[Q_INV_SPAN]
    Fx = fxa + fxb + q[Q_MG_X]
    Fy = fya + fyb + q[Q_MG_Y]
    me = q[Q_ME]
    if me != 0.0:
        Fx = Fx + me * (om * om * cs + dom * sn)
        Fy = Fy + me * (om * om * sn - dom * cs)
    # tilt: Jt beta'' = sum s F -/+ Jp (Omega beta' + Omega' beta) of the other plane
    Jp, iJt = q[Q_JP], q[Q_INV_JT]
    if om != 0.0 or dom != 0.0:
        gyx = Jp * (om * (vyb - vya) + dom * (yb - ya)) * iL
        gyy = Jp * (om * (vxb - vxa) + dom * (xb - xa)) * iL
    else:
        gyx = gyy = 0.0
    ddbx = (sa * fxa + sb * fxb - gyx) * iJt
    ddby = (sa * fya + sb * fyb + gyy) * iJt
    ax_c, ay_c = Fx / m, Fy / m
    d[0], d[1], d[2], d[3], d[4] = vz, vxa, vya, vxb, vyb
    d[5] = (fz + q[Q_MG_Z]) / m
    d[6], d[7] = ax_c + sa * ddbx, ay_c + sa * ddby
    d[8], d[9] = ax_c + sb * ddbx, ay_c + sb * ddby
    d[10], d[11] = v[0] - Rz * iz1, v[1] - Rz * iz2
    d[12], d[13] = v[2] - R * ixa1, v[3] - R * ixa2
    d[14], d[15] = v[4] - R * iya1, v[5] - R * iya2
    d[16], d[17] = v[6] - R * ixb1, v[7] - R * ixb2
    d[18], d[19] = v[8] - R * iyb1, v[9] - R * iyb2
    d[20] = om


@jitable
def coil_currents(s: Row, pos: Row, po: int, c: Row, out: Row, o: int) -> None:
    """The ten coil currents (z+, z-, xa+, ..., yb-) [A] into out[o:o + 10], from the
    flux linkages s[po:po + 10] at the bearing planes' positions ``pos`` (z, xa, ya, xb,
    yb) (``magnet.pair_from_flux``; either rotor: c its constant row)."""
    for j in range(5):
        b = C_AXIAL if j == 0 else C_RADIAL
        _, out[o + 2 * j], out[o + 2 * j + 1] = pair_from_flux(
            s[po + 2 * j], s[po + 2 * j + 1], pos[j], c[b + C_GAP], c[b + C_L_LEAK],
            c[b + C_K2], c[b + C_K])


@jitable
def rigid_project(s: Row, c_a: float, e_a: float, c_r: float, e_r: float,
                  clamp: bool) -> tuple:
    """The backup bearing as a projection, in place on the rigid rotor's state: the coil
    clamps (flux linkages >= 0, when ``clamp``: a two-quadrant amplifier), the axial
    stop (``touchdown.project_axial``, clearance c_a, restitution e_a) and each bearing
    plane inside the radial clearance c_r (``touchdown.project_radial``). Returns
    (axial, A, B) contact."""
    if clamp:
        for j in range(10, 20):
            if s[j] < 0.0:
                s[j] = 0.0
    s[0], s[5], c0 = project_axial(s[0], s[5], c_a, e_a)
    s[1], s[2], s[6], s[7], c1 = project_radial(s[1], s[2], s[6], s[7], c_r, e_r)
    s[3], s[4], s[8], s[9], c2 = project_radial(s[3], s[4], s[8], s[9], c_r, e_r)
    return c0, c1, c2
