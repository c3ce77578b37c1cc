"""The flexible rotor's equations of motion, written once: the Python plant
(``model.flexible.FlexiblePlant``) and the compiled RK4 (``model.kernels``) call these
same functions (the rigid rotor's are ``model.rigid``).

State (n = 2 + 4 nm + 11, nm modes per plane): z, eta_x (nm), eta_y (nm), z',
eta_x' (nm), eta_y' (nm), the ten flux linkages, theta. The constants are the rigid
rotor's rows (``model.rigid``: C_*, Q_*) and the modal matrices: Pb (2 x nm, the modes
at the magnet planes A, B), gv (Phi^T M 1), G (the projected gyroscopic matrix) and the
diagonals Kd, Cd of the modal stiffness and damping. The matrices come flattened row by
row (Pb[r * nm + j], G[i * nm + j], Pinv[2 r + c]: one flat row, a list in Python and
an array when compiled, indexed alike). Sums run in index order.
"""
from __future__ import annotations

import math

from amb_ros.jit import Row, jitable
from amb_ros.model.magnet import pair_from_flux
from amb_ros.model.rigid import (C_AXIAL, C_GAP, C_K, C_K2, C_L_LEAK, C_R, C_RADIAL, Q_M,
                                 Q_ME, Q_MG_X, Q_MG_Y, Q_MG_Z, Q_PHASE)
from amb_ros.model.touchdown import project_axial, project_radial

# the plane motions (``modal_planes``): positions then velocities of (z, xa, ya, xb, yb)
PV_Z, PV_XA, PV_YA, PV_XB, PV_YB = range(5)
PV_VEL = 5


@jitable
def modal_at(s: Row, rows: Row, nm: int, velocity: bool, out: Row, o0: int) -> None:
    """(z, xa, ya, xb, yb) at the two planes of ``rows`` (Pb: the magnets', Ps: the
    probes'), displacements or velocities, into out[o0:o0 + 5]."""
    o = 1 + 2 * nm if velocity else 0
    out[o0] = s[o]
    for r in range(2):
        a = 0.0
        b = 0.0
        for j in range(nm):
            a += rows[r * nm + j] * s[o + 1 + j]
            b += rows[r * nm + j] * s[o + 1 + nm + j]
        out[o0 + 1 + 2 * r] = a
        out[o0 + 2 + 2 * r] = b


@jitable
def modal_planes(s: Row, Pb: Row, nm: int, pv: Row) -> None:
    """The magnet planes' positions and velocities into ``pv`` (10: PV_*, then PV_VEL +
    PV_*): what the magnets and the backup bearing see."""
    modal_at(s, Pb, nm, False, pv, 0)
    modal_at(s, Pb, nm, True, pv, PV_VEL)


@jitable
def modal_derivative(s: Row, v: Row, om: float, dom: float, c: Row, q: Row, load: Row,
                     loaded: bool, con: Row, contacted: bool, Pb: Row, gv: Row, G: Row,
                     Kd: Row, Cd: Row, nm: int, pv: Row, d: Row) -> None:
    """ds/dt of the flexible rotor into ``d``; the magnet planes' positions at ``s`` go
    into pv[:5] (``modal_at``); the other arguments as ``rigid.rigid_derivative``'s, the
    unbalance's angle taken at ``s``. Per plane (model.flexible's docstring):
    eta_x'' = Pb^T F_x + gv (g_x + e u_x) - C eta_x' - K eta_x - G (Omega eta_y' + Omega' eta_y)
    and the y plane with the gyroscopic term's sign changed. One function for a whole
    stage of the RK4, so that the compiled step makes one call of it per stage."""
    ivz = 1 + 2 * nm
    ips = 2 + 4 * nm
    modal_at(s, Pb, nm, False, pv, 0)
    cs = sn = 0.0
    if q[Q_ME] != 0.0:
        th = s[ips + 10] + q[Q_PHASE]
        cs, sn = math.cos(th), math.sin(th)
    a, r = C_AXIAL, C_RADIAL
    kz, gz0, Lz, k2z, Rz = c[a + C_K], c[a + C_GAP], c[a + C_L_LEAK], c[a + C_K2], c[a + C_R]
    k, g0, Ll, k2, R = c[r + C_K], c[r + C_GAP], c[r + C_L_LEAK], c[r + C_K2], c[r + C_R]
    fz, iz1, iz2 = pair_from_flux(s[ips], s[ips + 1], pv[PV_Z], gz0, Lz, k2z, kz)
    fxa, ixa1, ixa2 = pair_from_flux(s[ips + 2], s[ips + 3], pv[PV_XA], g0, Ll, k2, k)
    fya, iya1, iya2 = pair_from_flux(s[ips + 4], s[ips + 5], pv[PV_YA], g0, Ll, k2, k)
    fxb, ixb1, ixb2 = pair_from_flux(s[ips + 6], s[ips + 7], pv[PV_XB], g0, Ll, k2, k)
    fyb, iyb1, iyb2 = pair_from_flux(s[ips + 8], s[ips + 9], pv[PV_YB], g0, Ll, k2, k)
    if loaded:
        fz, fxa, fya, fxb, fyb = (fz + load[0], fxa + load[1], fya + load[2],
                                  fxb + load[3], fyb + load[4])
    if contacted:
        fxa, fya, fxb, fyb = fxa + con[0], fya + con[1], fxb + con[2], fyb + con[3]
    m = q[Q_M]
    gx, gy = q[Q_MG_X] / m, q[Q_MG_Y] / m
    me = q[Q_ME]
    e = ux = uy = 0.0
    if me != 0.0:
        e = me / m
        ux, uy = om * om * cs + dom * sn, om * om * sn - dom * cs
    for i in range(nm):
        gxv = gyv = 0.0
        for j in range(nm):
            gxv += G[i * nm + j] * (om * s[ivz + 1 + nm + j] + dom * s[1 + nm + j])
            gyv += G[i * nm + j] * (om * s[ivz + 1 + j] + dom * s[1 + j])
        fx = Pb[i] * fxa + Pb[nm + i] * fxb + gv[i] * gx
        fy = Pb[i] * fya + Pb[nm + i] * fyb + gv[i] * gy
        if me != 0.0:
            fx = fx + gv[i] * e * ux
            fy = fy + gv[i] * e * uy
        d[ivz + 1 + i] = fx - Cd[i] * s[ivz + 1 + i] - Kd[i] * s[1 + i] - gxv
        d[ivz + 1 + nm + i] = fy - Cd[i] * s[ivz + 1 + nm + i] - Kd[i] * s[1 + nm + i] + gyv
        d[1 + i] = s[ivz + 1 + i]
        d[1 + nm + i] = s[ivz + 1 + nm + i]
    d[0] = s[ivz]
    d[ivz] = (fz + q[Q_MG_Z]) / m
    d[ips], d[ips + 1] = v[0] - Rz * iz1, v[1] - Rz * iz2
    d[ips + 2], d[ips + 3] = v[2] - R * ixa1, v[3] - R * ixa2
    d[ips + 4], d[ips + 5] = v[4] - R * iya1, v[5] - R * iya2
    d[ips + 6], d[ips + 7] = v[6] - R * ixb1, v[7] - R * ixb2
    d[ips + 8], d[ips + 9] = v[8] - R * iyb1, v[9] - R * iyb2
    d[ips + 10] = om


@jitable
def modal_project(s: Row, nm: int, Pb: Row, Pinv: Row, c_a: float, e_a: float, c_r: float,
                  e_r: float, clamp: bool, pv: Row) -> tuple:
    """The flexible rotor's backup bearing, in place on ``s`` (``rigid.rigid_project``'s
    arguments): the coil clamps, the axial stop, and each magnet plane put back inside
    the radial clearance by moving the rigid-body modal coordinates (Pinv: the rigid
    columns of Pb inverted), the bending shape kept. ``pv``: scratch for the plane
    motions. Returns (axial, A, B) contact."""
    ips = 2 + 4 * nm
    if clamp:
        for j in range(ips, ips + 10):
            if s[j] < 0.0:
                s[j] = 0.0
    ivz = 1 + 2 * nm
    s[0], s[ivz], c0 = project_axial(s[0], s[ivz], c_a, e_a)
    modal_planes(s, Pb, nm, pv)
    V = PV_VEL
    dxa = dya = dxb = dyb = wxa = wya = wxb = wyb = 0.0
    x, y, vx, vy, hit_a = project_radial(pv[PV_XA], pv[PV_YA], pv[V + PV_XA], pv[V + PV_YA],
                                         c_r, e_r)
    if hit_a:
        dxa, dya, wxa, wya = (x - pv[PV_XA], y - pv[PV_YA], vx - pv[V + PV_XA],
                              vy - pv[V + PV_YA])
    x, y, vx, vy, hit_b = project_radial(pv[PV_XB], pv[PV_YB], pv[V + PV_XB], pv[V + PV_YB],
                                         c_r, e_r)
    if hit_b:
        dxb, dyb, wxb, wyb = (x - pv[PV_XB], y - pv[PV_YB], vx - pv[V + PV_XB],
                              vy - pv[V + PV_YB])
    if hit_a or hit_b:
        for r in range(2):
            s[1 + r] += Pinv[2 * r + 0] * dxa + Pinv[2 * r + 1] * dxb
            s[ivz + 1 + r] += Pinv[2 * r + 0] * wxa + Pinv[2 * r + 1] * wxb
            s[1 + nm + r] += Pinv[2 * r + 0] * dya + Pinv[2 * r + 1] * dyb
            s[ivz + 1 + nm + r] += Pinv[2 * r + 0] * wya + Pinv[2 * r + 1] * wyb
    return c0, hit_a, hit_b
