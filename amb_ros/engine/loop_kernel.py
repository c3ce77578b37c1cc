"""The core engine's step compiled whole (numba, cached on disk like ``model.kernels``):
plant, probes, keyphasor, both cascade laws with their trip rules, the amplifiers'
over-current watch, for a block of steps at once.

It is the same arithmetic in the same order as the Python stations it stands in for
(``PlantStation.advance`` and ``outputs``, ``SensorStation.measure``,
``ControllerStation.step`` with ``PerAxisCascade``, ``Protection.check``,
``OverCurrent.check``, ``Keyphasor.measure``), and those stay the reference: the test
runs both and compares the bags byte for byte. It covers only the steps where nothing
happens that a station reports: any step at which a trip rule fires, a law gives a
non-finite voltage, the state leaves its bounds or a controller halts is left undone
(every array as it was before the step) for the stations to take. What it does not
cover at all (faults, the contact model, a flexible rotor, other laws, injections,
filtered or delayed probes) ``engine.fused.covers`` names, and the stations run it.

Array layouts (filled and read by ``engine.fused``):
- ``S`` the plant state (21), ``V`` the coil voltages held (10), ``OC`` the
  over-current counts (10);
- ``CI`` int64: k, contacts, last contact step, noise row of the position probes,
  of the current sensors, saturated steps (axial, radial);
- ``KP`` the keyphasor: has previous, t_prev, a_prev, marks, m0, m1, m2, w, acc;
- ``PR`` (2, 24) each controller's protection: has rules, armed, arm_count, orbit
  counts (3), unused (2), frozen (5), has history, x1 (5), x2 (5);
- ``AX`` (5, 11) the cascade axes z, xa, ya, xb, yb: has start, start, k, setpoint,
  has e_prev, e_prev, d1, d2, w, saturated, pad;
- ``OUT`` (n, 54) per step: state positions (6), velocities (6), coil currents (10),
  keyphasor (2), measured currents (10), axial voltages (2), radial voltages (8),
  measured positions (5), velocities (5).
"""
import math

import numpy as np

from amb_ros.model.kernels import _jit, rigid_rk4

TWO_PI = 2.0 * math.pi
N_OUT = 54
DONE, STOPPED = 0, 1          # the block ran to its end; a step was left to the stations


@_jit
def _project_axial(z, vz, c, e):
    if -c <= z <= c:
        return z, vz, False
    side = 1.0 if z > 0 else -1.0
    if vz * side > 0.0:
        vz = -e * vz
    return side * c, vz, True


@_jit
def _project_radial(x, y, vx, vy, c, e):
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


@_jit
def _spin_at(t, speed, rate, start):
    if speed == 0.0 or t <= start:
        return 0.0, 0.0
    w = (t - start) * rate
    if w >= speed:
        return speed, 0.0
    return w, rate


@_jit
def _currents(s, c, out, o):
    """NonlinearPlant.currents into out[o:o + 10]."""
    Lz, k2z, gz0 = c[2], c[3], c[1]
    g0, Ll, k2 = c[6], c[7], c[8]
    z = s[0]
    gp, gm = gz0 - z, gz0 + z
    out[o] = s[10] * gp / (Lz * gp + k2z)
    out[o + 1] = s[11] * gm / (Lz * gm + k2z)
    for j in range(1, 5):
        x = s[j]
        gp, gm = g0 - x, g0 + x
        out[o + 2 * j] = s[10 + 2 * j] * gp / (Ll * gp + k2)
        out[o + 2 * j + 1] = s[11 + 2 * j] * gm / (Ll * gm + k2)


@_jit
def _bank(x, fx, theta, noise, use_noise):
    """ChannelBank.apply of one channel: fx = gain, offset, runout, runout phase, noise,
    counts per unit, ideal. (rint(y) + 0.0 is Python's round(y) as a float: an integer,
    and never -0.0.)"""
    if fx[6] != 0.0:
        return x
    if fx[0] != 1.0:
        x = fx[0] * x
    if fx[1] != 0.0:
        x = x + fx[1]
    if fx[2] != 0.0:
        x = x + fx[2] * math.cos(theta + fx[3])
    q = fx[5]
    if use_noise:
        if q != 0.0:
            return (np.rint((x + noise) * q) + 0.0) / q
        x = x + noise
    elif q != 0.0:
        x = (np.rint(x * q) + 0.0) / q
    return x


@_jit
def _keyphasor(KP, t, angle, out, o):
    """Keyphasor.measure: (phase, speed) into out[o], out[o + 1]."""
    if KP[0] != 0.0 and angle < KP[2]:
        step = angle + 2.0 * math.pi - KP[2]
        mark = KP[1] + (t - KP[1]) * (2.0 * math.pi - KP[2]) / step
        n = int(KP[3])
        if n < 3:
            KP[4 + n] = mark
            n += 1
        else:
            KP[4], KP[5], KP[6] = KP[5], KP[6], mark
        KP[3] = n
        if n == 3:
            m0, m1, m2 = KP[4], KP[5], KP[6]
            w1, w2 = 2.0 * math.pi / (m1 - m0), 2.0 * math.pi / (m2 - m1)
            KP[8] = (w2 - w1) / (0.5 * (m2 - m0))
            KP[7] = w2 + KP[8] * 0.5 * (m2 - m1)
        elif n == 2:
            KP[7], KP[8] = 2.0 * math.pi / (KP[5] - KP[4]), 0.0
    KP[0], KP[1], KP[2] = 1.0, t, angle
    n = int(KP[3])
    if n < 2:
        out[o], out[o + 1] = 0.0, 0.0
        return
    tau = t - KP[4 + n - 1]
    out[o] = np.fmod(KP[7] * tau + 0.5 * KP[8] * tau * tau, 2.0 * math.pi)
    out[o + 1] = KP[7] + KP[8] * tau


@_jit
def _protect(P, R, pos, t):
    """Protection.check: True when a rule trips at this sample (the caller then undoes
    the step). R = orbit limit, orbit samples, sensor range, sensor jump, frozen
    samples, arm zone, arm samples (ARM_S/dt as a product test), dt, clear (5),
    setpoints (5, NaN: judged elsewhere), groups (3: 1 where judged), jump zone."""
    clear = R[8:13]
    sp = R[13:18]
    dev = np.zeros(3)
    dmax = -1.0
    for g in range(3):
        if R[18 + g] == 0.0:
            continue
        if g == 0:
            d = math.sqrt((pos[0] - sp[0]) ** 2) / clear[0]
        else:
            i = 2 * g - 1
            d = math.sqrt((pos[i] - sp[i]) ** 2 + (pos[i + 1] - sp[i + 1]) ** 2) / clear[i]
        dev[g] = d
        if d > dmax:
            dmax = d
    if P[1] == 0.0:                          # not armed
        P[2] = P[2] + 1.0 if dmax < R[5] else 0.0
        P[1] = 1.0 if P[2] * R[7] >= R[6] else 0.0
        P[13] = 1.0
        for j in range(5):
            P[14 + j] = pos[j]
            P[19 + j] = pos[j]
        return False
    trip = False
    rng = R[2]
    for j in range(5):
        if abs(pos[j]) > rng * clear[j]:
            trip = True
    jump = R[3]
    if jump > 0:
        for j in range(5):
            x, x1, x2 = pos[j], P[14 + j], P[19 + j]
            e = abs(x - 2.0 * x1 + x2)
            far = R[21] * clear[j]
            if e > jump and abs(x) < far and abs(x1) < far and abs(x2) < far:
                trip = True
    nf = R[4]
    if nf > 0:
        for j in range(5):
            P[8 + j] = P[8 + j] + 1.0 if pos[j] == P[14 + j] else 0.0
            if P[8 + j] >= nf:
                trip = True
    for j in range(5):
        P[19 + j] = P[14 + j]
        P[14 + j] = pos[j]
    lim, n_orbit = R[0], R[1]
    jj = 0
    for g in range(3):
        if R[18 + g] == 0.0:
            continue
        if dev[g] > lim:
            P[3 + jj] = P[3 + jj] + 1.0
        else:
            P[3 + jj] = max(0.0, P[3 + jj] - 0.25)
        if P[3 + jj] > n_orbit:
            trip = True
        jj += 1
    return trip


@_jit
def _cascade(A, G, x):
    """CascadeAxis.step: (v+, v-). G = Kp, Ki, Kd, Kdd, tau, dt, U0, v_min, v_max,
    pwm step, ramp samples, target."""
    Kp, Ki, Kd, Kdd = G[0], G[1], G[2], G[3]
    tau, dt = G[4], G[5]
    # SetpointRamp.next
    if A[0] == 0.0:
        A[0], A[1] = 1.0, x
    k, k_ramp, target = A[2], G[10], G[11]
    if k < k_ramp:
        A[3] = A[1] + k / k_ramp * (target - A[1])
    else:
        A[3] = target
    A[2] = k + 1.0
    e = x - A[3]
    if A[4] == 0.0:
        A[4], A[5] = 1.0, e
    a = tau + dt
    d1 = (tau * A[6] + (e - A[5])) / a
    d2 = (tau * A[7] + (d1 - A[6])) / a
    A[5], A[6], A[7] = e, d1, d2
    w = A[8] + e * dt
    dv = -(Kdd * d2 + Kd * d1 + Kp * e + Ki * w)
    if G[9] != 0.0:
        dv = G[9] * (np.rint(dv / G[9]) + 0.0)
    U0, lo, hi = G[6], G[7], G[8]
    vp, vm = U0 + dv, U0 - dv
    sat = not (lo <= vp <= hi and lo <= vm <= hi)
    if not sat or (e > 0) == (dv > 0):
        A[8] = w
    A[9] = 1.0 if sat else 0.0
    return (lo if vp < lo else hi if vp > hi else vp,
            lo if vm < lo else hi if vm > hi else vm)


@_jit
def loop_block(n, S, V, OC, CI, KP, PR, AX, OUT,
               PP, c, q, load, loaded, VL, BP, NP, NC, RULES, GA, CTL):
    """Up to ``n`` steps from step CI[0]; returns (steps done, DONE or STOPPED).

    PP: dt, dt_ns, substeps, c_a, c_r, e, clamp, velocity bound, spin speed, rate,
    start, over-current limit (0: none), over-current samples, sensor interp (has, fa,
    fb); c, q, load, loaded: the rigid kernel's (model.kernels); VL (2, 10) the
    amplifiers' voltage limits; BP (3, 7) the position, velocity and current banks' effects; NP, NC their
    noise rows (position, current) from rows CI[3], CI[4]; RULES (2, 22) the two
    controllers' trip rules; GA (5, 12) the axes' gains; CTL: each controller's
    stop_at (axial, radial)."""
    dt, dt_ns, substeps = PP[0], np.int64(PP[1]), int(PP[2])
    h = dt / substeps
    bound = PP[7]
    vals = np.empty(20)
    mp = np.empty(5)
    for i in range(n):
        k = CI[0]
        S0, V0, OC0, CI0 = S.copy(), V.copy(), OC.copy(), CI.copy()
        KP0, PR0, AX0 = KP.copy(), PR.copy(), AX.copy()
        ns = k * dt_ns
        t = ns * 1e-9
        row = OUT[i]
        # outputs(): the bearing planes, the shaft angle and speed, the coil currents
        om = _spin_at(k * dt, PP[8], PP[9], PP[10])[0]
        for j in range(5):
            row[j] = S[j]
            row[6 + j] = S[5 + j]
        row[5] = S[20] % TWO_PI
        row[11] = om
        _currents(S, c, row, 12)
        # the sensors: planes, banks, keyphasor
        if PP[13] != 0.0:
            fa, fb = PP[14], PP[15]
            for src, dst in ((0, 0), (6, 10)):
                z, xa, ya, xb, yb = (row[src], row[src + 1], row[src + 2], row[src + 3],
                                     row[src + 4])
                vals[dst], vals[dst + 1], vals[dst + 2] = z, xa + fa * (xb - xa), \
                    ya + fa * (yb - ya)
                vals[dst + 3], vals[dst + 4] = xa + fb * (xb - xa), ya + fb * (yb - ya)
        else:
            for j in range(5):
                vals[j] = row[j]
                vals[10 + j] = row[6 + j]
        theta = row[5]
        noisy_p, noisy_c = BP[0, 4] != 0.0 and BP[0, 6] == 0.0, \
            BP[2, 4] != 0.0 and BP[2, 6] == 0.0
        rp, rc = CI[3], CI[4]
        for j in range(5):
            mp[j] = _bank(vals[j], BP[0], theta, NP[rp, j] if noisy_p else 0.0, noisy_p)
            row[44 + j] = mp[j]
            row[49 + j] = _bank(vals[10 + j], BP[1], 0.0, 0.0, False)
        for j in range(10):
            row[24 + j] = _bank(row[12 + j], BP[2], 0.0, NC[rc, j] if noisy_c else 0.0,
                                noisy_c)
        if noisy_p:
            CI[3] = rp + 1
        if noisy_c:
            CI[4] = rc + 1
        _keyphasor(KP, t, theta, row, 22)
        # the controllers: halted? trip rules, the law
        undo = False
        for ci in range(2):
            if 0.0 <= CTL[ci] <= t:
                undo = True
                break
            if PR[ci, 0] != 0.0 and _protect(PR[ci], RULES[ci], mp, t):
                undo = True
                break
            sat = False
            if ci == 0:
                vp, vm = _cascade(AX[0], GA[0], mp[0])
                sat = AX[0, 9] != 0.0
                row[34], row[35] = vp, vm
                if not (math.isfinite(vp) and math.isfinite(vm)):
                    undo = True
                    break
            else:
                for a in range(1, 5):
                    vp, vm = _cascade(AX[a], GA[a], mp[a])
                    sat = sat or AX[a, 9] != 0.0
                    row[34 + 2 * a], row[35 + 2 * a] = vp, vm
                x = 0.0
                for j in range(36, 44):
                    x += row[j]
                if x - x != 0.0:
                    undo = True
                    break
            if sat:
                CI[5 + ci] += 1
        if not undo:
            for j in range(10):
                V[j] = row[34 + j]
            # advance(): the clipped voltages held over the sub-steps
            vc = np.empty(10)
            for j in range(10):
                lo, hi = VL[0, j], VL[1, j]
                x = V[j]
                vc[j] = lo if x < lo else hi if x > hi else x
            touched = False
            t0 = k * dt
            w = np.empty(6)
            for j in range(substeps):
                tj = t0 + j * h
                w[0], w[1] = _spin_at(tj, PP[8], PP[9], PP[10])
                w[2], w[3] = _spin_at(tj + 0.5 * h, PP[8], PP[9], PP[10])
                w[4], w[5] = _spin_at(tj + h, PP[8], PP[9], PP[10])
                if PP[8] <= 0.0:
                    w[:] = 0.0
                x = rigid_rk4(S, vc, h, w, c, q, load, loaded)
                if PP[6] != 0.0:
                    for m in range(10, 20):
                        if x[m] < 0.0:
                            x[m] = 0.0
                x[0], x[5], c0 = _project_axial(x[0], x[5], PP[3], PP[5])
                x[1], x[2], x[6], x[7], c1 = _project_radial(x[1], x[2], x[6], x[7],
                                                             PP[4], PP[5])
                x[3], x[4], x[8], x[9], c2 = _project_radial(x[3], x[4], x[8], x[9],
                                                             PP[4], PP[5])
                S[:] = x
                touched = touched or c0 or c1 or c2
            if touched:
                CI[1] += 1
                CI[2] = k + 1
            CI[0] = k + 1
            tot = 0.0
            for j in range(21):
                tot += S[j]
            vmax, vmin = S[5], S[5]
            for j in range(6, 10):
                vmax, vmin = max(vmax, S[j]), min(vmin, S[j])
            if tot - tot != 0.0 or vmax > bound or vmin < -bound:
                undo = True
            elif PP[11] > 0.0:
                _currents(S, c, vals, 0)
                for j in range(10):
                    OC[j] = OC[j] + 1.0 if abs(vals[j]) > PP[11] else 0.0
                    if OC[j] > PP[12]:
                        undo = True
        if undo:
            S[:], V[:], OC[:], CI[:] = S0, V0, OC0, CI0
            KP[:], PR[:], AX[:] = KP0, PR0, AX0
            return i, STOPPED
    return n, DONE
