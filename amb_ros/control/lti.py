"""Law ``lti``: any linear controller, given as engineers design it elsewhere
(python-control, MATLAB), run per bearing axis or per rigid-body mode.

One coordinate's controller maps its error e (position - setpoint [m], or the
tilt [rad]) to its control action u [V] (or [V m] for the tilt), u = -C(s) e: the
negative-feedback convention of python-control's ``feedback(P*C)``, with the
plant P from the differential coil voltage dV (v+ = U0 + dV, v- = U0 - dV) to
the position. C is given as

- ``tf``: numerator and denominator in s (descending powers), or ``zpk``: zeros,
  poles as (re, im) pairs (a pair with im != 0 stands for itself and its
  conjugate) and the gain, or ``ss``: A (n x n, row-major), B (n), C (n), D (1);
  discretised at dt by Tustin (``prewarp``: the frequency where it is exact) or
  ZOH;
- ``z_tf``: numerator and denominator in z (descending powers), or ``z_zpk``: its
  zeros, poles ((re, im) pairs) and gain in z, sampled at dt (what
  ``amb-analyze design`` writes: exact and well conditioned);

in series with notch filters (centre f0, depth [dB] at f0, -3 dB width [Hz]:
(s^2 + 2 zeta_z w s + w^2)/(s^2 + 2 zeta_p w s + w^2), zeta_p = width/(2 f0),
zeta_z = zeta_p 10^(-depth/20)), lead-lag sections ((s/w_z + 1)/(s/w_p + 1)) and
second-order low-pass sections (w^2/(s^2 + 2 zeta w s + w^2)), all discretised
with the controller (sections of a ``z_tf`` by Tustin).

The discrete controller runs as second-order sections (scipy's ``zpk2sos``,
transposed direct form II), never as one high-order polynomial in z. Output
limits: each coil voltage is clipped to the amplifier's range; while a pair is
clipped, an integrating section (a pole at z = 1) of a coordinate that drives it
is held wherever its update would push the action deeper into the limit
(conditional integration, the cascade's anti-windup generalised); the other
sections are stable and run on, so every state stays bounded. Radial coordinates: the
four bearing axes (xa, ya, xb, yb), or the rigid-body modes of each plane,
translation of the centre of mass and tilt: q = T x, T = [[s_b, -s_a], [-1, 1]]/l
(l = s_b - s_a), and the bearings' share of the modal actions is dV = T^-1 u
(dV_a = u_t + s_a u_r, dV_b = u_t + s_b u_r): the same controller on both modes is
the per-bearing law, and each mode can then be shaped on its own.
"""
import math
import warnings
from dataclasses import dataclass

import numpy as np

from amb_ros.control.cascade import SetpointRamp
from amb_ros.control.laws import Law
from amb_ros.errors import ParameterError

FORMS = ('tf', 'zpk', 'ss', 'z_tf', 'z_zpk')
METHODS = ('tustin', 'zoh')


@dataclass(frozen=True)
class LtiSpec:
    """One coordinate's controller as given (lists of floats; see the module)."""
    form: str = 'tf'
    num: tuple = ()
    den: tuple = ()
    zeros: tuple = ()
    poles: tuple = ()
    gain: float = 1.0
    A: tuple = ()
    B: tuple = ()
    C: tuple = ()
    D: tuple = ()
    discretisation: str = 'tustin'
    prewarp: float = 0.0
    notch_frequencies: tuple = ()
    notch_depths: tuple = ()
    notch_widths: tuple = ()
    lead_lag_zeros: tuple = ()
    lead_lag_poles: tuple = ()
    lowpass_frequencies: tuple = ()
    lowpass_damping: tuple = ()
    allow_unstable: bool = False
    prefix: str = 'lti'


def _err(spec, key, value, allowed):
    return ParameterError('%s.%s' % (spec.prefix, key), value, allowed)


def _strip(c):
    c = list(c)
    while c and c[0] == 0.0:
        c.pop(0)
    return c


def _pairs(spec, key, flat):
    if len(flat) % 2:
        raise _err(spec, key, list(flat), '(re, im) pairs: an even count of numbers')
    out = []
    for re, im in zip(flat[0::2], flat[1::2]):
        out.append(complex(re, im))
        if im != 0.0:
            out.append(complex(re, -im))
    return out


def _sections(spec, nyquist):
    """Zeros, poles, gain (continuous) of the notch, lead-lag and low-pass sections."""
    z, p, k = [], [], 1.0
    nf = spec.notch_frequencies
    if not len(nf) == len(spec.notch_depths) == len(spec.notch_widths):
        raise _err(spec, 'notch.depths', list(spec.notch_depths), 'one depth and one width '
                   'per notch frequency (%d given)' % len(nf))
    for f0, depth, width in zip(nf, spec.notch_depths, spec.notch_widths):
        if not 0.0 < f0 < nyquist:
            raise _err(spec, 'notch.frequencies', f0, '(0, %g) Hz: below the Nyquist '
                       'frequency of dt' % nyquist)
        if not 0.0 < width < 2.0 * f0:
            raise _err(spec, 'notch.widths', width, '(0, %g) Hz for a notch at %g Hz' % (
                2.0 * f0, f0))
        if not 0.0 < depth <= 200.0:
            raise _err(spec, 'notch.depths', depth, '(0, 200] dB')
        w = 2.0 * math.pi * f0
        zp = width / (2.0 * f0)
        zz = zp * 10.0 ** (-depth / 20.0)
        z += list(np.roots([1.0, 2.0 * zz * w, w * w]))
        p += list(np.roots([1.0, 2.0 * zp * w, w * w]))
    if len(spec.lead_lag_zeros) != len(spec.lead_lag_poles):
        raise _err(spec, 'lead_lag.poles', list(spec.lead_lag_poles), 'one pole frequency '
                   'per zero frequency (%d given)' % len(spec.lead_lag_zeros))
    for fz, fp in zip(spec.lead_lag_zeros, spec.lead_lag_poles):
        for key, f in (('lead_lag.zeros', fz), ('lead_lag.poles', fp)):
            if not 0.0 < f < nyquist:
                raise _err(spec, key, f, '(0, %g) Hz: below the Nyquist frequency' % nyquist)
        z.append(-2.0 * math.pi * fz)
        p.append(-2.0 * math.pi * fp)
        k *= fp / fz
    if len(spec.lowpass_frequencies) != len(spec.lowpass_damping):
        raise _err(spec, 'lowpass.damping', list(spec.lowpass_damping), 'one damping per '
                   'low-pass frequency (%d given)' % len(spec.lowpass_frequencies))
    for fc, zeta in zip(spec.lowpass_frequencies, spec.lowpass_damping):
        if not 0.0 < fc < nyquist:
            raise _err(spec, 'lowpass.frequencies', fc, '(0, %g) Hz: below the Nyquist '
                       'frequency' % nyquist)
        if not 0.05 <= zeta <= 10.0:
            raise _err(spec, 'lowpass.damping', zeta, '[0.05, 10]')
        w = 2.0 * math.pi * fc
        p += list(np.roots([1.0, 2.0 * zeta * w, w * w]))
        k *= w * w
    return z, p, k


def _continuous(spec):
    """(zeros, poles, gain) of the given controller in s; non-proper refused."""
    from scipy import signal
    if spec.form == 'tf':
        num, den = _strip(spec.num), _strip(spec.den)
        if not den:
            raise _err(spec, 'den', list(spec.den), 'a denominator with a non-zero '
                       'coefficient (descending powers of s)')
        if not num:
            raise _err(spec, 'num', list(spec.num), 'a numerator with a non-zero coefficient')
        if len(num) > len(den):
            raise _err(spec, 'num', list(spec.num), 'a proper transfer function: degree '
                       '%d of the numerator <= %d of the denominator' % (len(num) - 1,
                                                                       len(den) - 1))
        z, p, k = signal.tf2zpk(num, den)
        return list(z), list(p), float(k)
    if spec.form == 'zpk':
        return _given_zpk(spec, 'a proper controller')
    # ss
    n = int(round(math.sqrt(len(spec.A))))
    if n * n != len(spec.A) or n == 0:
        raise _err(spec, 'A', list(spec.A), 'n x n numbers, row-major (%d given)'
                   % len(spec.A))
    for key, want in (('B', n), ('C', n), ('D', 1)):
        got = len(getattr(spec, key))
        if got != want:
            raise _err(spec, key, list(getattr(spec, key)), '%d number%s for a %d-state A'
                       % (want, 's' if want > 1 else '', n))
    A = np.array(spec.A, float).reshape(n, n)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', signal.BadCoefficients)
        z, p, k = signal.ss2zpk(A, np.array(spec.B, float).reshape(n, 1),
                            np.array(spec.C, float).reshape(1, n),
                            np.array(spec.D, float).reshape(1, 1))
    z = [x for x in np.atleast_1d(z) if np.isfinite(x)]
    if not np.isfinite(k) or k == 0.0:
        raise _err(spec, 'C', list(spec.C), 'a state space with a non-zero transfer function')
    return z, list(p), float(k)


def _series_ss(z, p, k):
    """A well-conditioned state space of a continuous zpk: its first- and second-order
    real sections (conjugates paired) in series, each from a low-order polynomial
    (one companion form of the whole product loses digits at high order)."""
    from scipy import signal

    def real_groups(roots):
        roots = sorted(roots, key=lambda r: (abs(r.imag) == 0, r.real, abs(r.imag)))
        out, used = [], [False] * len(roots)
        for i, r in enumerate(roots):
            if used[i]:
                continue
            used[i] = True
            if abs(complex(r).imag) > 1e-12 * max(1.0, abs(r)):
                j = min((j for j in range(len(roots)) if not used[j]),
                        key=lambda j: abs(roots[j] - np.conj(r)))
                used[j] = True
                out.append(np.real(np.poly([r, np.conj(r)])))
            else:
                out.append(np.array([1.0, -float(np.real(r))]))
        return out
    dens = real_groups(list(p))
    nums = real_groups(list(z))
    # attach the zeros' factors to the sections with room for them, in order
    sections = []
    for d in dens:
        n = np.array([1.0])
        while nums and len(n) + len(nums[0]) - 1 <= len(d):
            n = np.polymul(n, nums.pop(0))
        sections.append((n, d))
    if nums:                                    # cannot happen for a proper zpk
        raise ValueError('improper')
    A = np.zeros((0, 0))
    B = np.zeros((0, 1))
    C = np.zeros((1, 0))
    D = np.array([[float(k)]])
    for n, d in sections:                       # x' = A x + B u, then the next section
        a, b, c, dd = signal.tf2ss(n, d)
        nA = A.shape[0]
        A2 = np.zeros((nA + a.shape[0],) * 2)
        A2[:nA, :nA] = A
        A2[nA:, :nA] = b @ C
        A2[nA:, nA:] = a
        B = np.vstack([B, b @ D])
        C = np.hstack([dd @ C, c])
        D = dd @ D
        A = A2
    return A, B, C, D


def _given_zpk(spec, what, where=''):
    """(zeros, poles, gain) of a zpk or z_zpk form, checked."""
    z, p = _pairs(spec, 'zeros', spec.zeros), _pairs(spec, 'poles', spec.poles)
    if len(z) > len(p):
        raise _err(spec, 'zeros', list(spec.zeros), '%s: at most as many zeros (%d) as poles '
                   '(%d)%s' % (what, len(z), len(p), where))
    if spec.gain == 0.0:
        raise _err(spec, 'gain', spec.gain, 'a non-zero gain')
    return z, p, float(spec.gain)


def _tustin_fs(spec, dt):
    """The sample rate of scipy's bilinear map: 1/dt, or prewarped at ``prewarp``."""
    if spec.prewarp <= 0.0:
        return 1.0 / dt
    w = 2.0 * math.pi * spec.prewarp
    return w / (2.0 * math.tan(w * dt / 2.0))


def discrete_zpk(spec, dt):
    """(zeros, poles, gain) in z of the controller and its sections at dt; refuses a
    non-proper, an unstable (unless ``allow_unstable``) or an ill-posed one with a
    ParameterError naming the key."""
    from scipy import signal
    nyq = 0.5 / dt
    if spec.form not in FORMS:
        raise _err(spec, 'form', spec.form, ' | '.join(FORMS))
    if spec.discretisation not in METHODS:
        raise _err(spec, 'discretisation', spec.discretisation, ' | '.join(METHODS))
    if not 0.0 <= spec.prewarp < nyq:
        raise _err(spec, 'prewarp', spec.prewarp, '[0, %g) Hz: below the Nyquist frequency'
                   % nyq)
    zs, ps, ks = _sections(spec, nyq)
    if spec.form in ('z_zpk', 'z_tf'):
        if spec.form == 'z_zpk':
            z, p, k = _given_zpk(spec, 'a causal controller', ' in z')
        else:
            num, den = _strip(spec.num), _strip(spec.den)
            if not den or not num:
                raise _err(spec, 'den' if not den else 'num', list(spec.den if not den else
                                                                 spec.num),
                           'coefficients in descending powers of z with a non-zero one')
            if len(num) > len(den):
                raise _err(spec, 'num', list(spec.num), 'a causal controller: degree %d of '
                           'the numerator <= %d of the denominator in z' % (len(num) - 1,
                                                                            len(den) - 1))
            z, p, k = signal.tf2zpk(num, den)
            z, p = list(z), list(p)
        if zs or ps:                    # the sections, by Tustin at dt
            sz, sp, sk = signal.bilinear_zpk(zs, ps, ks, 1.0 / dt)
            z, p, k = z + list(sz), p + list(sp), k * sk
    else:
        z, p, k = _continuous(spec)
        z, p, k = z + zs, p + ps, k * ks
        if spec.discretisation == 'tustin':
            z, p, k = signal.bilinear_zpk(z, p, k, _tustin_fs(spec, dt))
        else:
            A, B, C, D = _series_ss(z, p, k)
            Ad, Bd, Cd, Dd, _ = signal.cont2discrete((A, B, C, D), dt, method='zoh')
            with warnings.catch_warnings():     # leading ~0 numerator terms: trimmed
                warnings.simplefilter('ignore', signal.BadCoefficients)
                z, p, k = signal.ss2zpk(Ad, Bd, Cd, Dd)
            z = [x for x in np.atleast_1d(z) if np.isfinite(x)]
        z, p = list(z), list(p)
    if not (np.all(np.isfinite(z)) and np.all(np.isfinite(p)) and math.isfinite(k)):
        raise _err(spec, 'form', spec.form, 'a controller whose discretisation is finite')
    worst = max((abs(x) for x in p), default=0.0)
    if worst > 1.0 + 1e-9 and not spec.allow_unstable:
        raise _err(spec, 'den' if spec.form in ('tf', 'z_tf') else
                   'poles' if spec.form in ('zpk', 'z_zpk') else 'A', 'unstable',
                   'a stable controller (poles |z| <= 1 at dt = %g s; this one has |z| = '
                   '%.6g) or allow_unstable: true' % (dt, worst))
    return z, p, float(k)


class SosFilter:
    """A discrete SISO filter as second-order sections, transposed direct form II."""

    def __init__(self, sos):
        self.set_sos(sos)

    def set_sos(self, sos, keep_state=False):
        sos = np.atleast_2d(np.asarray(sos, dtype=float))
        sos = sos / sos[:, 3:4]                      # a0 = 1
        self.sos = sos
        self._c = [tuple(map(float, (r[0], r[1], r[2], r[4], r[5]))) for r in sos]
        # the sections that integrate (a pole at z = 1): the ones that can wind up
        self.integrating = [i for i, r in enumerate(sos)
                            if np.min(np.abs(np.roots([1.0, r[4], r[5]]) - 1.0)) < 1e-6]
        if not keep_state or len(getattr(self, 's', ())) != len(sos):
            self.reset()

    def reset(self):
        self.s = [[0.0, 0.0] for _ in self._c]

    def output(self, x, state=None):
        """y for input x with the given (or the current) state, without advancing."""
        st = self.s if state is None else state
        for (b0, _, _, _, _), s in zip(self._c, st):
            x = b0 * x + s[0]
        return x

    def step(self, x):
        """(y, the state after this step) without committing it."""
        new = []
        for (b0, b1, b2, a1, a2), s in zip(self._c, self.s):
            y = b0 * x + s[0]
            new.append([b1 * x - a1 * y + s[1], b2 * x - a2 * y])
            x = y
        return x, new

    def linear_form(self):
        """(A, B, C, D) of exactly ``step``: state (s1, s2) per section, in order."""
        n = 2 * len(self._c)
        A, B = np.zeros((n, n)), np.zeros((n, 1))
        Crow, D = np.zeros((1, n)), 1.0
        # the input to section i as a row over (state, input): (cx, du)
        cx, du = np.zeros(n), 1.0
        for i, (b0, b1, b2, a1, a2) in enumerate(self._c):
            j = 2 * i
            yx = b0 * cx
            yx[j] += 1.0                       # y = b0 x_in + s1
            yu = b0 * du
            A[j] = b1 * cx - a1 * yx
            A[j, j + 1] += 1.0
            B[j, 0] = b1 * du - a1 * yu
            A[j + 1] = b2 * cx - a2 * yx
            B[j + 1, 0] = b2 * du - a2 * yu
            cx, du = yx, yu
        Crow[0], D = cx, du
        return A, B, Crow, np.array([[D]])


def sos_of(spec, dt):
    """Second-order sections of the discrete controller. scipy's ``zpk2sos`` pads a
    strictly proper one with zeros at z = 0 (a time advance of H); the padding is
    undone by delay sections z^-1, z^-2, so that H is exactly the zpk."""
    from scipy import signal
    z, p, k = discrete_zpk(spec, dt)
    m = len(p) - len(z)
    sos = signal.zpk2sos(list(z) + [0.0] * m, list(p), k) if len(p) else np.array(
        [[k, 0.0, 0.0, 1.0, 0.0, 0.0]])
    delays = [[0.0, 0.0, 1.0, 1.0, 0.0, 0.0]] * (m // 2) + (
        [[0.0, 1.0, 0.0, 1.0, 0.0, 0.0]] if m % 2 else [])
    return np.vstack([sos] + ([np.array(delays)] if delays else []))


def modal_transform(s_a, s_b):
    """T of the module docstring: (translation, tilt) of a pair from (bearing A, B)."""
    span = s_b - s_a
    return np.array([[s_b / span, -s_a / span], [-1.0 / span, 1.0 / span]])


class LtiLaw(Law):
    """``lti`` on n_axes axes (axial: z; radial: xa, ya, xb, yb) with one SosFilter
    per coordinate; ``step(t, pos, vel, cur) -> voltages`` (+, - per axis)."""

    def __init__(self, specs, dt, bias_voltage, v_min, v_max, setpoints, ramp_time=0.0,
                 modes=None):
        self.dt = dt
        self.U0, self.v_min, self.v_max = bias_voltage, v_min, v_max
        self.n = len(setpoints)
        self.ramps = [SetpointRamp(sp, dt, ramp_time) for sp in setpoints]
        if modes is None:
            self.T = np.eye(self.n)
        else:                        # radial: (xa, ya, xb, yb) -> (x_t, y_t, x_tilt, y_tilt)
            Tm = modal_transform(*modes)
            T = np.zeros((4, 4))
            for c in (0, 1):                     # x and y of each bearing
                T[np.ix_([c, 2 + c], [c, 2 + c])] = Tm
            self.T = T
        self.Tinv = np.linalg.inv(self.T)
        self._Tl = self.T.tolist()
        self._TiL = self.Tinv.tolist()
        self.identity = modes is None
        self.filters = [SosFilter(sos_of(s, dt)) for s in specs]
        self.saturated = False

    def set_specs(self, specs):
        """A live change: new sections for every coordinate (validated first, all or
        none); a filter keeps its state where its number of sections is unchanged."""
        sos = [sos_of(s, self.dt) for s in specs]
        for f, s in zip(self.filters, sos):
            f.set_sos(s, keep_state=True)

    @property
    def setpoints(self):
        return [r.setpoint for r in self.ramps]

    @property
    def targets(self):
        return [r.target for r in self.ramps]

    def set_targets(self, targets):
        for r, t in zip(self.ramps, targets):
            r.target = t

    def reset(self):
        for r in self.ramps:
            r.reset()
        for f in self.filters:
            f.reset()
        self.saturated = False

    def linear_form(self):
        """Discrete form from the axes' positions to the coil voltages (+, - per
        axis), without limits: the sections as run, in the coordinates as run."""
        from scipy.linalg import block_diag

        from amb_ros.analysis.sensitivity import Discrete
        forms = [f.linear_form() for f in self.filters]
        A = block_diag(*[f[0] for f in forms])
        B = block_diag(*[f[1] for f in forms]) @ self.T
        C = self.Tinv @ block_diag(*[-f[2] for f in forms])
        D = self.Tinv @ block_diag(*[-f[3] for f in forms]) @ self.T
        pm = np.zeros((2 * self.n, self.n))
        for j in range(self.n):
            pm[2 * j, j], pm[2 * j + 1, j] = 1.0, -1.0
        return Discrete(A, B, pm @ C, pm @ D)

    def step(self, t, pos, vel, cur):
        e = [x - r.next(x) for x, r in zip(pos, self.ramps)]
        q = e if self.identity else [sum(a * b for a, b in zip(row, e)) for row in self._Tl]
        outs = [f.step(x) for f, x in zip(self.filters, q)]
        u = [-y for y, _ in outs]
        dv = u if self.identity else [sum(a * b for a, b in zip(row, u)) for row in self._TiL]
        lo, hi, U0 = self.v_min, self.v_max, self.U0
        volts, sat_axes = [], []
        for j, d in enumerate(dv):
            vp, vm = U0 + d, U0 - d
            if not (lo <= vp <= hi and lo <= vm <= hi):
                sat_axes.append(j)
            volts += [lo if vp < lo else hi if vp > hi else vp,
                      lo if vm < lo else hi if vm > hi else vm]
        self.saturated = bool(sat_axes)
        for i, (f, (y, new)) in enumerate(zip(self.filters, outs)):
            if sat_axes and f.integrating and (not self.identity or i in sat_axes):
                # an integrating section is held where its update would deepen the limit
                y_next = f.output(q[i], new)
                for j in f.integrating:
                    held = list(new)
                    held[j] = f.s[j]
                    if (y_next - f.output(q[i], held)) * y > 0.0:
                        new[j] = f.s[j]
            f.s = new
        return volts
