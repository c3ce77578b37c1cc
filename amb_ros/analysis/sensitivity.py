"""Sensitivity of the implemented sampled-data loop, as ISO 14839-3 measures it.

The injection point is the controller input: a signal d is added to the measured
position of one axis, e = y_measured + d, as a commissioning engineer adds a sine to
the sensor signal of one bearing axis (ISO 14839-3; ROSS's ``run_amb_sensitivity``
does the same), with every other loop closed. Then

    S_ii(z) = e_i / d_i,   L_i = 1/S_ii - 1,   T_i = 1 - S_ii,

the loop seen at that point. Everything is the discrete loop the stack runs at dt:

- the plant's own step map (``NonlinearPlant.step``: RK4 sub-steps with the voltages
  held) linearised by central differences at the operating point (the setpoints,
  levitated, the weight carried as the stack's laws carry it), at a constant spin
  speed (gyroscopics), so coils L/R, back-EMF, the rigid rotor's coupling of the
  bearings and the offset operating point are all in;
- the sensor chain of ``model.sensors`` (probe planes, first-order probe bandwidth,
  delay in samples) on positions, velocities and currents;
- the law's exact discrete form (``law.linear_form``: filtered derivatives,
  rectangular integral; a stateless law such as Voronkov's by central differences
  of its step), without saturation and quantisation;
- no extra computation delay: in lockstep the voltages computed from the
  measurement of step k are held over [t_k, t_k+1], as the plant applies them.

Zones: ISO 14839-3 judges the peak of |S| (A/B 3 = 9.5 dB, B/C 4 = 12 dB, C/D 5 =
14 dB by default; parameters). No rclpy here.
"""
import math
from dataclasses import dataclass, field, replace

import numpy as np

ZONE_LIMITS = (3.0, 4.0, 5.0)      # ISO 14839-3 peak |S| at the A/B, B/C, C/D boundaries
AXIAL_COILS, RADIAL_COILS = (0, 1), tuple(range(2, 10))


def zone(peak, limits=ZONE_LIMITS):
    """ISO 14839-3 zone of a peak sensitivity (|S| as a ratio)."""
    for z, lim in zip('ABC', limits):
        if peak < lim:
            return z
    return 'D'


# ------------------------------------------------------------------ blocks

@dataclass
class Discrete:
    """x+ = A x + B u, y = C x + D u (sampled at dt)."""
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @staticmethod
    def gain(D):
        D = np.atleast_2d(np.asarray(D, dtype=float))
        return Discrete(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D)

    @property
    def n(self):
        return self.A.shape[0]


def block_diag(*blocks):
    """One Discrete of independent blocks (inputs and outputs stacked)."""
    from scipy.linalg import block_diag as bd
    return Discrete(bd(*[b.A for b in blocks]) if any(b.n for b in blocks) else np.zeros((0, 0)),
                    bd(*[b.B for b in blocks]), bd(*[b.C for b in blocks]),
                    bd(*[b.D for b in blocks]))


def probe_chain(effects, dt, n):
    """The linear part of ``model.sensors.ChannelBank`` on n channels: the gain, a
    low-pass y_k = a y_k-1 + (1 - a) x_k (a = exp(-2 pi f_c dt)), then a delay of d
    samples."""
    a = math.exp(-2.0 * math.pi * effects.bandwidth * dt) if effects.bandwidth else 0.0
    d = effects.delay
    # one channel, states: (y_k-1 of the low-pass, the last d outputs of it, newest first)
    ns = (1 if a else 0) + d
    A, B, C, D = np.zeros((ns, ns)), np.zeros((ns, 1)), np.zeros((1, ns)), np.zeros((1, 1))
    # the low-pass output as a row over (state, input)
    lp_x = np.zeros(ns)
    if a:
        lp_x[0], lp_u = a, 1.0 - a
        A[0, 0], B[0, 0] = a, 1.0 - a
    else:
        lp_u = 1.0
    o = 1 if a else 0
    if d:
        A[o] = lp_x                      # newest delayed value: the low-pass output now
        B[o, 0] = lp_u
        for j in range(1, d):
            A[o + j, o + j - 1] = 1.0
        C[0, o + d - 1] = 1.0            # the value of d steps ago
    else:
        C[0], D[0, 0] = lp_x, lp_u
    if effects.gain != 1.0:
        C, D = effects.gain * C, effects.gain * D
    one = Discrete(A, B, C, D)
    return block_diag(*[one] * n) if n > 1 else one


# ------------------------------------------------------------------ the plant

def _constant_spin(plant_params, speed):
    from amb_ros.model.rotor import SpinProfile
    return replace(plant_params, rotor=plant_params.rotor.with_(unbalance=0.0),
                   spin=SpinProfile(speed, 1e12, 0.0) if speed > 0 else SpinProfile())


def plant_map(plant, s0, v0, dt, substeps):
    """(Phi, Gamma, C_currents) of the step map at (s0, v0): every state but the angle
    (it drops out without unbalance), inputs the 10 coil voltages."""
    s0 = list(s0)
    n, m = plant.n_states - 1, 10
    scale = plant.fd_scale(s0)
    hv = 1e-4
    th = s0[n]

    def f(s, v):
        out, _ = plant.step(s + [th], 1.0, v, dt, substeps)
        return np.array(out[:n])
    base = s0[:n]
    Phi = np.zeros((n, n))
    for j in range(n):
        sp, sm = list(base), list(base)
        sp[j] += scale[j]
        sm[j] -= scale[j]
        Phi[:, j] = (f(sp, v0) - f(sm, v0)) / (2 * scale[j])
    Gam = np.zeros((n, m))
    for j in range(m):
        vp, vm = list(v0), list(v0)
        vp[j] += hv
        vm[j] -= hv
        Gam[:, j] = (f(base, vp) - f(base, vm)) / (2 * hv)
    Ci = np.zeros((10, n))
    for j in range(n):
        sp, sm = list(s0), list(s0)
        sp[j] += scale[j]
        sm[j] -= scale[j]
        Ci[:, j] = (np.array(plant.currents(sp)) - np.array(plant.currents(sm))) / (2 * scale[j])
    return Phi, Gam, Ci


# ------------------------------------------------------------------ the loop

@dataclass
class Loop:
    """The closed sampled loop of one bearing type with the injection d (inputs) at the
    controller input and e (outputs) there: S(z) = C (zI - A)^-1 B + I."""
    axes: tuple
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    dt: float
    Bu: np.ndarray = None           # a differential voltage added at the law's output
    Cv: np.ndarray = None           # the law's coil voltages (outputs) ...
    Dv: np.ndarray = None           # ... and their feed-through from d
    spectral_radius: float = field(init=False)

    def __post_init__(self):
        self.poles = np.linalg.eigvals(self.A) if len(self.A) else np.zeros(0)
        self.spectral_radius = float(np.max(np.abs(self.poles))) if len(
            self.A) else 0.0

    @property
    def stable(self):
        return self.spectral_radius < 1.0

    def S(self, f):
        """S(e^{j 2 pi f dt}) for frequencies f [Hz]: array (len(f), n, n), one batched
        solve (the law's delay states make the loop defective at z = 0: no eigenvector
        shortcut)."""
        return self._response(f, self.B) + np.eye(self.B.shape[1])[None]

    def G(self, f):
        """G(e^{j 2 pi f dt}): the controller input per differential voltage added at
        the law's output (v+ += u, v- -= u), the other loops closed: (len(f), n, n)."""
        return self._response(f, self.Bu)

    def KS(self, f):
        """The coil voltages per metre injected (the change about the operating point,
        [V/m]): (len(f), coils, n), the other loops closed."""
        return self._response(f, self.B, self.Cv) + self.Dv[None]

    def _response(self, f, B, C=None):
        """C (zI - A)^-1 B on the unit circle, by the complex Schur form of the balanced
        A (D^-1 A D = U T U^H, computed once per loop; A spans 1e-8 to 4e7 without the
        balancing, and the Schur solution then loses 4 % against a dense solve, 4e-10
        with it): one back-substitution over all frequencies at once, O(n^2) per
        frequency instead of a dense O(n^3) solve; exact where the loop is defective
        (the law's delay states), unlike an eigenvector basis."""
        from scipy.linalg import matrix_balance, schur
        f = np.atleast_1d(np.asarray(f, dtype=float))
        z = np.exp(2j * np.pi * f * self.dt)
        n = self.A.shape[0]
        C = self.C if C is None else C
        if n == 0:
            return np.zeros((len(f), C.shape[0], B.shape[1]), dtype=complex)
        if getattr(self, '_schur', None) is None:
            _, (sc, _) = matrix_balance(self.A, permute=False, separate=True)
            Ab = self.A / sc[:, None] * sc[None, :]
            self._schur = schur(Ab.astype(complex), output='complex') + (sc,)
        T, U, sc = self._schur
        Bt = U.conj().T @ (B / sc[:, None])                   # (n, m)
        X = np.empty((len(f), n, B.shape[1]), dtype=complex)
        d = z[:, None] - np.diag(T)[None, :]                  # (F, n)
        for i in range(n - 1, -1, -1):
            acc = Bt[i][None, :] + (T[i, i + 1:] @ X[:, i + 1:, :] if i + 1 < n else 0.0)
            X[:, i, :] = acc / d[:, i:i + 1]
        return np.einsum('ij,fjk->fik', (C * sc[None, :]) @ U, X)


def closed_loop(Phi, Gam, Hs, sensor, law, n_pos, axes, dt):
    """The loop of the module docstring: plant (Phi, Gam), sensor inputs Hs x (positions
    first), sensor block, law block (inputs: measured positions + d, then the other
    measured channels; outputs: the coil voltages)."""
    ns, nk, nx = sensor.n, law.n, Phi.shape[0]
    Ed = np.zeros((law.D.shape[1], n_pos))
    Ed[:n_pos] = np.eye(n_pos)
    W_x, W_s = sensor.D @ Hs, sensor.C           # w = W_x x + W_s sigma + Ed d
    Dk, Ck = law.D, law.C
    A = np.zeros((nx + ns + nk,) * 2)
    A[:nx, :nx] = Phi + Gam @ Dk @ W_x
    A[:nx, nx:nx + ns] = Gam @ Dk @ W_s
    A[:nx, nx + ns:] = Gam @ Ck
    A[nx:nx + ns, :nx] = sensor.B @ Hs
    A[nx:nx + ns, nx:nx + ns] = sensor.A
    A[nx + ns:, :nx] = law.B @ W_x
    A[nx + ns:, nx:nx + ns] = law.B @ W_s
    A[nx + ns:, nx + ns:] = law.A
    B = np.zeros((nx + ns + nk, n_pos))
    B[:nx] = Gam @ Dk @ Ed
    B[nx + ns:] = law.B @ Ed
    C = np.zeros((n_pos, nx + ns + nk))
    C[:, :nx] = W_x[:n_pos]
    C[:, nx:nx + ns] = W_s[:n_pos]
    Bu = np.zeros((nx + ns + nk, n_pos))
    Bu[:nx] = Gam @ np.kron(np.eye(n_pos), [[1.0], [-1.0]])
    Cv = np.hstack([Dk @ W_x, Dk @ W_s, Ck])          # v = Dk w + Ck x_k
    return Loop(tuple(axes), A, B, C, dt, Bu, Cv, Dk @ Ed)


def safe_amplitudes(loop, axis, freqs, amplitude, headroom, orbit, share=0.5):
    """The injection amplitude [m] per frequency of a sweep on ``axis`` (its index in
    ``loop.axes``): at most ``amplitude``, and with the computed loop every coil
    voltage's swing below ``share`` of ``headroom`` [V] (the distance from the
    operating voltage to the amplifier's limit) and the motion at the probe,
    |S - 1| d, below ``share`` of ``orbit`` [m] (the zone the sweep must stay in)."""
    freqs = np.asarray(freqs, dtype=float)
    v = np.abs(loop.KS(freqs)[:, :, axis]).max(axis=1)          # [V/m] worst coil
    x = np.abs(loop.S(freqs)[:, axis, axis] - 1.0)              # [m/m] at the probe
    with np.errstate(divide='ignore'):
        out = np.minimum.reduce([np.full(len(freqs), float(amplitude)),
                                 share * headroom / v, share * orbit / x])
    return [float(a) for a in out]


def law_form(law, pos0, vel0, cur0, n_axes, n_coils):
    """The law's Discrete: inputs (positions, velocities, currents), outputs voltages.
    ``law.linear_form()`` where it has one, else central differences of a stateless
    step at the operating point."""
    lf = law.linear_form()                      # inputs: positions only
    if lf is not None:
        D = np.zeros((lf.D.shape[0], n_axes * 2 + n_coils))
        D[:, :n_axes] = lf.D
        B = np.zeros((lf.n, n_axes * 2 + n_coils))
        B[:, :n_axes] = lf.B
        return Discrete(lf.A, B, lf.C, D)
    x0 = list(pos0) + list(vel0) + list(cur0)
    h = [1e-9] * n_axes + [1e-7] * n_axes + [1e-6] * n_coils

    def out(x):
        return np.array(law.step(0.0, x[:n_axes], x[n_axes:2 * n_axes], x[2 * n_axes:]))
    D = np.zeros((n_coils, len(x0)))
    for j in range(len(x0)):
        xp, xm = list(x0), list(x0)
        xp[j] += h[j]
        xm[j] -= h[j]
        D[:, j] = (out(xp) - out(xm)) / (2 * h[j])
    return Discrete.gain(D)


_PLANT_CACHE = {}      # the plant's linearisation does not depend on the gains
_SENSOR_CACHE = {}     # nor the probes' chain (a few kinds of probes per process)


def loops(plant_params, sensors, axial_law, radial_law, setpoints, bias, dt, substeps,
          speed=0.0, sensor_interp=None):
    """{'axial': Loop, 'radial': Loop} of the stack at spin speed ``speed`` [rad/s].

    ``setpoints`` (5, in the sensor planes), ``bias`` the 5 pairs' bias voltages,
    ``sensors`` a ``SensorModel``-like object with ``pos``/``vel``/``cur`` effects
    (or None: ideal), ``sensor_interp`` the probe planes' (fa, fb) of SensorModel."""
    from amb_ros.model.flexible import make_plant
    from amb_ros.model.sensors import ProbeEffects
    plant = make_plant(_constant_spin(plant_params, speed))
    positions = plant.probe_setpoints(setpoints, sensor_interp)
    key = (repr(plant_params), tuple(positions), tuple(bias), dt, substeps, speed)
    if key not in _PLANT_CACHE:
        s0, v0 = plant.operating_point(positions, bias)
        if len(_PLANT_CACHE) >= 16:
            _PLANT_CACHE.pop(next(iter(_PLANT_CACHE)))
        _PLANT_CACHE[key] = (s0, v0) + plant_map(plant, s0, v0, dt, substeps)
    s0, v0, Phi, Gam, Ci = _PLANT_CACHE[key]
    Cp_all, Cv_all = plant.probe_rows(sensor_interp)
    pos_fx, cur_fx = ((sensors.pos.fx, sensors.cur.fx) if sensors is not None else
                      (ProbeEffects(), ProbeEffects()))
    vel_fx = ProbeEffects(delay=pos_fx.delay, bandwidth=pos_fx.bandwidth, gain=pos_fx.gain)
    out = {}
    for name, law, coils, ax in (('axial', axial_law, AXIAL_COILS, (0,)),
                                 ('radial', radial_law, RADIAL_COILS, (1, 2, 3, 4))):
        if law is None:
            continue
        sx = plant.loop_states(name == 'axial')
        coils, ax = list(coils), list(ax)
        ph, gm = Phi[np.ix_(sx, sx)], Gam[np.ix_(sx, coils)]
        Cpos = Cp_all[np.ix_(ax, sx)]
        Cvel = Cv_all[np.ix_(ax, sx)]
        Ccur = Ci[np.ix_(coils, sx)]
        Hs = np.vstack([Cpos, Cvel, Ccur])
        skey = (pos_fx, vel_fx, cur_fx, dt, len(ax), len(coils))
        if skey not in _SENSOR_CACHE:
            _SENSOR_CACHE[skey] = block_diag(probe_chain(pos_fx, dt, len(ax)),
                                             probe_chain(vel_fx, dt, len(ax)),
                                             probe_chain(cur_fx, dt, len(coils)))
        sensor = _SENSOR_CACHE[skey]
        lf = law_form(law, Cpos @ np.array(s0)[sx], np.zeros(len(ax)),
                      [plant.currents(s0)[c] for c in coils], len(ax), len(coils))
        out[name] = closed_loop(ph, gm, Hs, sensor, lf, len(ax), ax, dt)
    return out


# ------------------------------------------------------------------ margins

AXIS_NAMES = ('z', 'xa', 'ya', 'xb', 'yb')


def draw_zone_limits(ax, x, limits=ZONE_LIMITS):
    """The ISO 14839-3 zone boundaries of |S| [dB] on a matplotlib axes, labelled at
    abscissa ``x`` (A/B, B/C, C/D)."""
    for z, lim in zip('ABC', limits):
        ax.axhline(20 * math.log10(lim), ls='--', lw=0.8, color='k')
        ax.text(x, 20 * math.log10(lim), ' zone %s/%s' % (z, chr(ord(z) + 1)), va='bottom',
                fontsize=8)


def frequency_grid(dt, f_min=1.0, n=160):
    return np.geomspace(f_min, 0.5 / dt * 0.999, n)


def resonances(loop, radius=0.98):
    """Frequencies [Hz] at and around the loop's lightly damped poles (|z| > radius):
    a bending mode's peak of |S| is narrower than the log grid's 5 % spacing, so the
    grid gets these points (each pole's frequency and +-0.05 .. 1 % of it)."""
    p = getattr(loop, 'poles', np.zeros(0))
    ang = np.angle(p[(np.abs(p) > radius) & (p.imag > 0)])
    f0 = ang / (2 * math.pi * loop.dt)
    f0 = f0[(f0 > 0.5) & (f0 < 0.4995 / loop.dt)]
    rel = np.array([-0.01, -0.003, -0.001, -0.0005, 0.0, 0.0005, 0.001, 0.003, 0.01])
    return (f0[:, None] * (1.0 + rel[None, :])).ravel() if len(f0) else np.zeros(0)


def margins(loop, limits=ZONE_LIMITS, f=None):
    """Per axis: peak |S| and its frequency, gain margins (up and down) and phase margin
    of L = 1/S - 1, and the zone; {'stable': False, ...} when the loop is not."""
    f = frequency_grid(loop.dt) if f is None else f
    f = np.union1d(f, resonances(loop))
    out = []
    if not loop.stable:
        return [{'axis': AXIS_NAMES[a], 'stable': False,
                 'spectral_radius': loop.spectral_radius} for a in loop.axes]
    S = loop.S(f)
    # each axis's peak refined between the grid's neighbours, all axes in one sweep
    fine = []
    for i in range(len(loop.axes)):
        k = int(np.argmax(np.abs(S[:, i, i])))
        fine.append(np.linspace(f[max(k - 1, 0)], f[min(k + 1, len(f) - 1)], 61))
    Sf = loop.S(np.concatenate(fine))
    for i, a in enumerate(loop.axes):
        s = S[:, i, i]
        sf = Sf[61 * i:61 * (i + 1), i, i]
        kk = int(np.argmax(np.abs(sf)))
        peak, f_peak = float(np.abs(sf[kk])), float(fine[i][kk])
        L = 1.0 / s - 1.0
        gm_up = gm_down = pm = None
        ph = np.angle(L)
        for j in range(len(f) - 1):
            # phase crossing of -180 deg (the sign of Im L changes with Re L < 0)
            if L[j].imag * L[j + 1].imag < 0 and (L[j].real + L[j + 1].real) < 0:
                t = L[j].imag / (L[j].imag - L[j + 1].imag)
                mag = abs(L[j] + t * (L[j + 1] - L[j]))
                gm = 1.0 / mag
                if gm > 1 and (gm_up is None or gm < gm_up):
                    gm_up = gm
                if gm < 1 and (gm_down is None or gm > gm_down):
                    gm_down = gm
            if (abs(L[j]) - 1.0) * (abs(L[j + 1]) - 1.0) < 0:
                t = (abs(L[j]) - 1.0) / (abs(L[j]) - abs(L[j + 1]))
                p = math.degrees(abs(math.remainder(ph[j] + t * (ph[j + 1] - ph[j]) - math.pi,
                                                    2 * math.pi)))
                pm = p if pm is None else min(pm, p)
        out.append({'axis': AXIS_NAMES[a], 'stable': True, 'peak': peak,
                    'peak_db': 20 * math.log10(peak), 'f_peak_hz': f_peak,
                    'gain_margin_db': 20 * math.log10(gm_up) if gm_up else None,
                    'gain_reduction_margin_db': -20 * math.log10(gm_down) if gm_down else None,
                    'phase_margin_deg': pm, 'zone': zone(peak, limits),
                    'spectral_radius': loop.spectral_radius})
    return out
