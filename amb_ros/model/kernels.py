"""Compiled RK4 sub-steps of the plants (numba, cached to disk: compiled once per
machine), the hot path of every step. The rigid rotor's kernel compiles the very
derivative its Python step calls (``model.rigid.rigid_derivative``: the same state bit
for bit); the flexible one's derivative is written here as loops over the modes, beside
``model.flexible``'s matrix form (tests hold them equal to rounding, the products
summed in another order than BLAS's).

What they cover is the plants' common path: magnets, coils, gravity, unbalance,
gyroscopics, an external load. The backup bearing's contact model (forces from a
stateful ``touchdown.ContactState``) stays in Python: a plant with
``touchdown.model: contact`` steps in Python.

``available()`` tells whether numba could be imported; without it the plants step in
their own Python code. Importing this module imports numba (about half a second):
the plants import it only when they are built with ``kernel: compiled``.
"""
import math

import numpy as np

from amb_ros.jit import available, compiled  # noqa: F401 (available: re-export)
from amb_ros.model.magnet import pair_from_flux
from amb_ros.model.rigid import Q_ME, Q_PHASE, rigid_derivative
from amb_ros.model.touchdown import project_axial, project_radial


# ------------------------------------------------------------------ rigid rotor
# c, q: the rigid rotor's constant rows (model.rigid: C_*, Q_*)


@compiled
def _rigid_stage(x, v, om, dom, c, q, load, loaded, con, d):
    """model.rigid.rigid_derivative at the state x, the unbalance's angle taken there."""
    cs = sn = 0.0
    if q[Q_ME] != 0.0:
        th = x[20] + q[Q_PHASE]
        cs, sn = math.cos(th), math.sin(th)
    rigid_derivative(x, v, om, dom, cs, sn, c, q, load, loaded, con, False, d)


@compiled
def rigid_rk4(s, v, h, w, c, q, load, loaded):
    """One RK4 sub-step of length h (NonlinearPlant._rk4) without the contact model;
    w = (om, dom) at t0, t0 + h/2 and t0 + h."""
    n = s.shape[0]
    con = np.zeros(4)
    k1, k2, k3, k4, x = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    _rigid_stage(s, v, w[0], w[1], c, q, load, loaded, con, k1)
    for i in range(n):
        x[i] = s[i] + 0.5 * h * k1[i]
    _rigid_stage(x, v, w[2], w[3], c, q, load, loaded, con, k2)
    for i in range(n):
        x[i] = s[i] + 0.5 * h * k2[i]
    _rigid_stage(x, v, w[2], w[3], c, q, load, loaded, con, k3)
    for i in range(n):
        x[i] = s[i] + h * k3[i]
    _rigid_stage(x, v, w[4], w[5], c, q, load, loaded, con, k4)
    h6 = h / 6.0
    out = np.empty(n)
    for i in range(n):
        out[i] = s[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    return out


# ------------------------------------------------------------------ flexible rotor


@compiled
def flexible_derivative(s, v, om, dom, c, q, load, loaded, Pb, gv, G, Kd, Cd, nm, d):
    """FlexiblePlant.derivative without the contact model, into ``d``; Kd, Cd: the
    diagonals of the modal stiffness and damping. Written as loops over the modes (no
    temporary arrays: a third of the time of the array form, the same sums)."""
    o = 1 + 2 * nm
    ps = 2 + 4 * nm
    # the bearing planes' displacements and velocities (FlexiblePlant._at with Pb)
    xa_ = xb_ = ya_ = yb_ = vxa = vxb = vya = vyb = 0.0
    for j in range(nm):
        p0, p1 = Pb[0, j], Pb[1, j]
        qx, qy, wx, wy = s[1 + j], s[1 + nm + j], s[o + 1 + j], s[o + 1 + nm + j]
        xa_ += p0 * qx
        xb_ += p1 * qx
        ya_ += p0 * qy
        yb_ += p1 * qy
        vxa += p0 * wx
        vxb += p1 * wx
        vya += p0 * wy
        vyb += p1 * wy
    # the magnets (FlexiblePlant._magnets): forces and flux rates
    F = np.empty(5)
    pos = (s[0], xa_, ya_, xb_, yb_)
    for jj in range(5):
        if jj == 0:
            kk, gg, LL, KK, RR = c[0], c[1], c[2], c[3], c[4]
        else:
            kk, gg, LL, KK, RR = c[5], c[6], c[7], c[8], c[9]
        F[jj], i1, i2 = pair_from_flux(s[ps + 2 * jj], s[ps + 2 * jj + 1], pos[jj], gg, LL,
                                       KK, kk)
        d[ps + 2 * jj] = v[2 * jj] - RR * i1
        d[ps + 2 * jj + 1] = v[2 * jj + 1] - RR * i2
    fz, fxa, fya, fxb, fyb = F[0], F[1], F[2], F[3], F[4]
    if loaded:
        fz, fxa, fya, fxb, fyb = (fz + load[0], fxa + load[1], fya + load[2],
                                  fxb + load[3], fyb + load[4])
    m = q[0]
    gx, gy = q[4] / m, q[5] / m
    me = q[7]
    e = ux = uy = 0.0
    if me != 0.0:
        e = me / m
        th = s[-1] + q[8]
        cs, sn = math.cos(th), math.sin(th)
        ux, uy = om * om * cs + dom * sn, om * om * sn - dom * cs
    # the modal accelerations: forces, unbalance, damping, stiffness, gyroscopic coupling
    for i in range(nm):
        gxv = gyv = 0.0
        for j in range(nm):
            gxv += G[i, j] * (om * s[o + 1 + nm + j] + dom * s[1 + nm + j])
            gyv += G[i, j] * (om * s[o + 1 + j] + dom * s[1 + j])
        fx = Pb[0, i] * fxa + Pb[1, i] * fxb + gv[i] * gx
        fy = Pb[0, i] * fya + Pb[1, i] * fyb + gv[i] * gy
        if me != 0.0:
            fx = fx + gv[i] * e * ux
            fy = fy + gv[i] * e * uy
        d[o + 1 + i] = fx - Cd[i] * s[o + 1 + i] - Kd[i] * s[1 + i] - gxv
        d[o + 1 + nm + i] = fy - Cd[i] * s[o + 1 + nm + i] - Kd[i] * s[1 + nm + i] + gyv
        d[1 + i] = s[o + 1 + i]
        d[1 + nm + i] = s[o + 1 + nm + i]
    d[0] = s[o]
    d[o] = (fz + q[6]) / m
    d[-1] = om


@compiled
def flexible_rk4(s, v, h, w, c, q, load, loaded, Pb, gv, G, Kd, Cd, nm):
    """One RK4 sub-step of the flexible plant (FlexiblePlant.step's)."""
    n = s.shape[0]
    k1, k2, k3, k4, x = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    f = flexible_derivative
    f(s, v, w[0], w[1], c, q, load, loaded, Pb, gv, G, Kd, Cd, nm, k1)
    for i in range(n):
        x[i] = s[i] + 0.5 * h * k1[i]
    f(x, v, w[2], w[3], c, q, load, loaded, Pb, gv, G, Kd, Cd, nm, k2)
    for i in range(n):
        x[i] = s[i] + 0.5 * h * k2[i]
    f(x, v, w[2], w[3], c, q, load, loaded, Pb, gv, G, Kd, Cd, nm, k3)
    for i in range(n):
        x[i] = s[i] + h * k3[i]
    f(x, v, w[4], w[5], c, q, load, loaded, Pb, gv, G, Kd, Cd, nm, k4)
    h6 = h / 6.0
    for i in range(n):
        x[i] = s[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    return x


@compiled
def flexible_at(s, rows, nm, velocity):
    """FlexiblePlant._at: (z, xa, ya, xb, yb) at the planes of ``rows`` (Pb or Ps),
    displacements or velocities, each a sum in index order (the same in the plant's
    compiled step and in the core engine's)."""
    o = 1 + 2 * nm if velocity else 0
    out = np.empty(5)
    out[0] = s[o]
    for r in range(2):
        a = 0.0
        b = 0.0
        for j in range(nm):
            a += rows[r, j] * s[o + 1 + j]
            b += rows[r, j] * s[o + 1 + nm + j]
        out[1 + 2 * r] = a
        out[2 + 2 * r] = b
    return out


@compiled
def flexible_project(s, nm, Pb, Pinv, c_a, c_r, e, clamp):
    """FlexiblePlant._contact_flex without the contact model, in place on ``s``: the
    coil clamps, the axial stop, each bearing plane put back inside the clearance by
    the rigid-body modal coordinates (Pinv: the rigid columns of Pb inverted). Returns
    (axial, A, B) contact."""
    ps = 2 + 4 * nm
    if clamp:
        for j in range(ps, ps + 10):
            if s[j] < 0.0:
                s[j] = 0.0
    ivz = 1 + 2 * nm
    s[0], s[ivz], c0 = project_axial(s[0], s[ivz], c_a, e)
    pos = flexible_at(s, Pb, nm, False)
    vel = flexible_at(s, Pb, nm, True)
    npos, nvel = pos.copy(), vel.copy()
    hit = np.zeros(2, dtype=np.bool_)
    for n, (i, k) in enumerate(((1, 2), (3, 4))):
        x, y, vx, vy, out = project_radial(pos[i], pos[k], vel[i], vel[k], c_r, e)
        if out:
            npos[i], npos[k], nvel[i], nvel[k] = x, y, vx, vy
        hit[n] = out
    if hit[0] or hit[1]:
        for plane in range(2):               # x: xa, xb (1, 3); y: ya, yb (2, 4)
            ia, ib = 1 + plane, 3 + plane
            da, db = npos[ia] - pos[ia], npos[ib] - pos[ib]
            wa, wb = nvel[ia] - vel[ia], nvel[ib] - vel[ib]
            q0 = 1 + plane * nm
            v0 = ivz + 1 + plane * nm
            for r in range(2):
                s[q0 + r] += Pinv[r, 0] * da + Pinv[r, 1] * db
                s[v0 + r] += Pinv[r, 0] * wa + Pinv[r, 1] * wb
    return c0, hit[0], hit[1]
