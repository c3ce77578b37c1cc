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
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from amb_ros.analysis.cascade import ramp_next
from amb_ros.control.cascade_axis import SetpointRamp
from amb_ros.control.laws import Law
from amb_ros.errors import ParameterError
from amb_ros.jit import Row, jitable

if TYPE_CHECKING:
    from amb_ros.analysis.sensitivity import Discrete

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


def discrete_zpk(spec: LtiSpec, dt: float) -> tuple[np.ndarray, np.ndarray, float]:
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


# An lti law's rows, each field named once (the compiled loop takes them as they are):
# its constants LG (identity: 1 without a coordinate change; U0, v_min, v_max; the change
# T and its inverse, 4 x 4 row-major), its sections SOS (b0, b1, b2, a1, a2, integrating)
# with filter i's sections FO[i]..FO[i+1]-1, and their states LS (s1, s2).
LG_IDENTITY, LG_U0, LG_V_MIN, LG_V_MAX, LG_T, LG_TINV = 0, 1, 2, 3, 4, 20
N_LG = 36
S_B0, S_B1, S_B2, S_A1, S_A2, S_INTEGRATING = range(6)
N_SOS = 6
W_E, W_Q, W_Y, W_DV, W_SAT = range(5)         # the scratch rows of lti_update (5 x 4)


@jitable
def _sos_output(x: float, SOS: Row, st: Row, a: int, b: int) -> float:
    """The output of sections a..b-1 for input x with states st, without advancing."""
    for j in range(a, b):
        x = SOS[j][S_B0] * x + st[j][0]
    return x


@jitable
def sos_step(x: float, SOS: Row, st: Row, new: Row, a: int, b: int) -> float:
    """Sections a..b-1 (transposed direct form II) for input x with states st: the
    output; the states after this step into ``new`` (st unchanged)."""
    for j in range(a, b):
        y = SOS[j][S_B0] * x + st[j][0]
        new[j][0] = SOS[j][S_B1] * x - SOS[j][S_A1] * y + st[j][1]
        new[j][1] = SOS[j][S_B2] * x - SOS[j][S_A2] * y
        x = y
    return x


@jitable
def lti_update(AX: Row, GA: Row, a0: int, n: int, mp: Row, LG: Row, SOS: Row, FO: Row, LS: Row,
               W: Row, NEW: Row, HELD: Row, out: Row, o: int) -> bool:
    """One control period of an lti law on the axes a0..a0+n-1 (their ramps' rows AX,
    GA, ``analysis.cascade``) from the measurements ``mp``: the coil voltages (+, - per
    axis) into out[o:o + 2n], the states LS moved on; returns whether a pair was
    clipped. W (5 x 4), NEW and HELD (like LS) are scratch."""
    E, Q, Y, DV, SAT = W[W_E], W[W_Q], W[W_Y], W[W_DV], W[W_SAT]
    for j in range(n):
        x = mp[a0 + j]
        E[j] = x - ramp_next(AX[a0 + j], GA[a0 + j], x)
    ident = LG[LG_IDENTITY] != 0.0
    for r in range(n):
        if ident:
            Q[r] = E[r]
        else:
            acc = 0.0
            for j in range(n):
                acc += LG[LG_T + 4 * r + j] * E[j]
            Q[r] = acc
    m = FO[n]
    for j in range(m):
        NEW[j][0], NEW[j][1] = LS[j][0], LS[j][1]
    for i in range(n):
        Y[i] = sos_step(Q[i], SOS, LS, NEW, FO[i], FO[i + 1])
    for r in range(n):
        if ident:
            DV[r] = -Y[r]
        else:
            acc = 0.0
            for j in range(n):
                acc += LG[LG_TINV + 4 * r + j] * -Y[j]
            DV[r] = acc
    U0, lo, hi = LG[LG_U0], LG[LG_V_MIN], LG[LG_V_MAX]
    any_sat = False
    for j in range(n):
        vp, vm = U0 + DV[j], U0 - DV[j]
        sat = not (lo <= vp <= hi and lo <= vm <= hi)
        SAT[j] = 1.0 if sat else 0.0
        any_sat = any_sat or sat
        out[o + 2 * j] = lo if vp < lo else hi if vp > hi else vp
        out[o + 2 * j + 1] = lo if vm < lo else hi if vm > hi else vm
    if any_sat:
        # an integrating section is held where its update would deepen the limit
        for i in range(n):
            a, b = FO[i], FO[i + 1]
            integ = False
            for j in range(a, b):
                integ = integ or SOS[j][S_INTEGRATING] != 0.0
            if not integ or (ident and SAT[i] == 0.0):
                continue
            y_next = _sos_output(Q[i], SOS, NEW, a, b)
            for j in range(a, b):
                if SOS[j][S_INTEGRATING] == 0.0:
                    continue
                for k in range(a, b):
                    HELD[k][0], HELD[k][1] = NEW[k][0], NEW[k][1]
                HELD[j][0], HELD[j][1] = LS[j][0], LS[j][1]
                if (y_next - _sos_output(Q[i], SOS, HELD, a, b)) * Y[i] > 0.0:
                    NEW[j][0], NEW[j][1] = LS[j][0], LS[j][1]
    for j in range(m):
        LS[j][0], LS[j][1] = NEW[j][0], NEW[j][1]
    return any_sat


class SosFilter:
    """A discrete SISO filter as second-order sections, transposed direct form II: its
    rows SOS and states ``s`` (``sos_step``)."""

    def __init__(self, sos: np.ndarray) -> None:
        self.set_sos(sos)

    def set_sos(self, sos: np.ndarray, keep_state: bool = False) -> None:
        sos = np.atleast_2d(np.asarray(sos, dtype=float))
        sos = sos / sos[:, 3:4]                      # a0 = 1
        self.sos = sos
        # the sections that integrate (a pole at z = 1): the ones that can wind up
        self.integrating = [i for i, r in enumerate(sos)
                            if np.min(np.abs(np.roots([1.0, r[4], r[5]]) - 1.0)) < 1e-6]
        rows = []
        for i, r in enumerate(sos):
            row = [0.0] * N_SOS
            row[S_B0], row[S_B1], row[S_B2] = float(r[0]), float(r[1]), float(r[2])
            row[S_A1], row[S_A2] = float(r[4]), float(r[5])
            row[S_INTEGRATING] = float(i in self.integrating)
            rows.append(row)
        self.SOS = rows
        if not keep_state or len(getattr(self, 's', ())) != len(sos):
            self.reset()

    def __len__(self):
        return len(self.SOS)

    def reset(self) -> None:
        self.s = [[0.0, 0.0] for _ in self.SOS]

    def output(self, x: float, state: Sequence[float] | None = None) -> float:
        """y for input x with the given (or the current) state, without advancing."""
        return _sos_output(x, self.SOS, self.s if state is None else state, 0, len(self))

    def step(self, x: float) -> tuple[float, list]:
        """(y, the state after this step) without committing it."""
        new = [[0.0, 0.0] for _ in self.SOS]
        return sos_step(x, self.SOS, self.s, new, 0, len(self)), new

    def linear_form(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of ``step``, state (s1, s2) per section in order: ``sos_step``
        applied to the unit vectors."""
        n = 2 * len(self)

        def update(z, x):
            st = [[z[2 * j], z[2 * j + 1]] for j in range(len(self))]
            new = [[0.0, 0.0] for _ in self.SOS]
            y = sos_step(x, self.SOS, st, new, 0, len(self))
            return [v for row in new for v in row], y
        cols = [update(col, 0.0) for col in np.eye(n)]
        zB, dD = update(np.zeros(n), 1.0)
        return (np.array([c[0] for c in cols]).T, np.array(zB)[:, None],
                np.array([[c[1] for c in cols]]), np.array([[dD]]))


def sos_of(spec: LtiSpec, dt: float) -> np.ndarray:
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


def modal_transform(s_a: float, s_b: float) -> np.ndarray:
    """T of the module docstring: (translation, tilt) of a pair from (bearing A, B)."""
    span = s_b - s_a
    return np.array([[s_b / span, -s_a / span], [-1.0 / span, 1.0 / span]])


class LtiLaw(Law):
    """``lti`` on n_axes axes (axial: z; radial: xa, ya, xb, yb) with one SosFilter
    per coordinate; ``step(t, pos, vel, cur) -> voltages`` (+, - per axis)."""

    def __init__(self, specs: Sequence[LtiSpec], dt: float, bias_voltage: float, v_min: float,
                 v_max: float, setpoints: Sequence[float], ramp_time: float = 0.0,
                 modes: tuple[float, float] | None = None) -> None:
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
        LG = [0.0] * N_LG
        LG[LG_IDENTITY], LG[LG_U0] = float(self.identity), bias_voltage
        LG[LG_V_MIN], LG[LG_V_MAX] = v_min, v_max
        for r in range(self.n):
            for j in range(self.n):
                LG[LG_T + 4 * r + j] = self._Tl[r][j]
                LG[LG_TINV + 4 * r + j] = self._TiL[r][j]
        self.LG = LG
        self._AX = [r.A for r in self.ramps]
        self._GA = [r.G for r in self.ramps]
        self._W = [[0.0] * 4 for _ in range(5)]
        self._out = [0.0] * (2 * self.n)
        self._rows()

    def _rows(self):
        """SOS, FO and LS from the filters (LS shares each section's state list with its
        filter, so both see every step)."""
        self.SOS = [row for f in self.filters for row in f.SOS]
        self.FO = [0]
        for f in self.filters:
            self.FO.append(self.FO[-1] + len(f))
        self.LS = [st for f in self.filters for st in f.s]
        self._NEW = [[0.0, 0.0] for _ in self.LS]
        self._HELD = [[0.0, 0.0] for _ in self.LS]

    def set_specs(self, specs: Sequence[LtiSpec]) -> None:
        """A live change: new sections for every coordinate (validated first, all or
        none); a filter keeps its state where its number of sections is unchanged."""
        sos = [sos_of(s, self.dt) for s in specs]
        for f, s in zip(self.filters, sos):
            f.set_sos(s, keep_state=True)
        self._rows()

    @property
    def setpoints(self) -> list[float]:
        return [r.setpoint for r in self.ramps]

    @property
    def targets(self) -> list[float]:
        return [r.target for r in self.ramps]

    def set_targets(self, targets: Sequence[float]) -> None:
        for r, t in zip(self.ramps, targets):
            r.target = t

    def reset(self) -> None:
        for r in self.ramps:
            r.reset()
        for f in self.filters:
            f.reset()
        self.saturated = False
        self._rows()

    def linear_form(self) -> Discrete:
        """Discrete form from the axes' positions to the coil voltages (+, - per
        axis), without limits, state (s1, s2) per section in order: ``step``'s own update
        (``lti_update``) applied to the unit vectors, the setpoints at 0."""
        from amb_ros.analysis.cascade import N_CONST, N_STATE
        from amb_ros.analysis.sensitivity import Discrete
        n, m = self.n, len(self.LS)
        LG = list(self.LG)
        LG[LG_U0], LG[LG_V_MIN], LG[LG_V_MAX] = 0.0, -math.inf, math.inf
        W = [[0.0] * 4 for _ in range(5)]
        scratch = [[0.0, 0.0] for _ in range(m)], [[0.0, 0.0] for _ in range(m)]

        def update(z, x):
            LS = [[z[2 * j], z[2 * j + 1]] for j in range(m)]
            out = [0.0] * (2 * n)
            lti_update([[0.0] * N_STATE for _ in range(n)], [[0.0] * N_CONST
                                                              for _ in range(n)],
                       0, n, list(x), LG, self.SOS, self.FO, LS, W, *scratch, out, 0)
            return [v for row in LS for v in row], out
        cols = [update(col, np.zeros(n)) for col in np.eye(2 * m)]
        ins = [update(np.zeros(2 * m), col) for col in np.eye(n)]
        return Discrete(np.array([c[0] for c in cols]).T.reshape(2 * m, 2 * m),
                        np.array([c[0] for c in ins]).T.reshape(2 * m, n),
                        np.array([c[1] for c in cols]).T.reshape(2 * n, 2 * m),
                        np.array([c[1] for c in ins]).T.reshape(2 * n, n))

    def step(self, t: float, pos: Sequence[float], vel: Sequence[float],
             cur: Sequence[float]) -> list[float]:
        """The coil voltages (+, - per axis) of this period (``lti_update``)."""
        out = self._out
        self.saturated = lti_update(self._AX, self._GA, 0, self.n, pos, self.LG, self.SOS,
                                    self.FO, self.LS, self._W, self._NEW, self._HELD, out, 0)
        return list(out)
