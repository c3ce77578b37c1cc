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
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from amb_ros.model.interface import Plant
    from amb_ros.model.plant import NonlinearPlant, PlantParams
    from amb_ros.model.sensors import ProbeEffects, SensorModel

AXIAL_COILS, RADIAL_COILS = (0, 1), tuple(range(2, 10))


# ------------------------------------------------------------------ blocks

class LinearisableLaw(Protocol):
    """What the loop analysis needs of a law (``control.laws.Law`` offers it): its
    discrete form from the axes' positions, or None (then its stateless step is
    linearised)."""

    def step(self, t: float, pos: Sequence[float], vel: Sequence[float],
             cur: Sequence[float]) -> Sequence[float]:
        """The coil voltages [V] of one period.

        Parameters
        ----------
        t : float
            Time [s].
        pos, vel, cur : sequence of float
            The measured positions [m], velocities [m/s] and currents [A].

        Returns
        -------
        sequence of float
        """

    def linear_form(self) -> Discrete | None:
        """The law as a Discrete from its axes' positions, or None.

        Returns
        -------
        Discrete or None
        """


@dataclass
class Discrete:
    """A discrete state space x+ = A x + B u, y = C x + D u (sampled at dt).

    Attributes
    ----------
    A, B, C, D : ndarray
        Its matrices.
    """
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @staticmethod
    def gain(D: ArrayLike) -> Discrete:
        """A static gain as a Discrete without states.

        Parameters
        ----------
        D : array_like
            The gain matrix (outputs, inputs).

        Returns
        -------
        Discrete
        """
        D = np.atleast_2d(np.asarray(D, dtype=float))
        return Discrete(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D)

    @property
    def n(self) -> int:
        """The number of states.

        Returns
        -------
        int
        """
        return self.A.shape[0]


def block_diag(*blocks: Discrete) -> Discrete:
    """One Discrete of independent blocks (inputs and outputs stacked).

    Parameters
    ----------
    *blocks : Discrete
        The blocks.

    Returns
    -------
    Discrete
    """
    from scipy.linalg import block_diag as bd
    return Discrete(bd(*[b.A for b in blocks]) if any(b.n for b in blocks) else np.zeros((0, 0)),
                    bd(*[b.B for b in blocks]), bd(*[b.C for b in blocks]),
                    bd(*[b.D for b in blocks]))


def probe_chain(effects: ProbeEffects, dt: float, n: int) -> Discrete:
    """The linear part of ``model.sensors.ChannelBank`` on n channels.

    The gain, a low-pass y_k = a y_k-1 + (1 - a) x_k (a = exp(-2 pi f_c dt)), then a
    delay of d samples.

    Parameters
    ----------
    effects : model.sensors.ProbeEffects
        The channels' effects (gain, bandwidth, delay).
    dt : float
        Sample period [s].
    n : int
        Channels.

    Returns
    -------
    Discrete
    """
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


def _use_kernels(plant: NonlinearPlant) -> None:
    """The plant's steps (``make_plant``'s: rigid or flexible) through model.kernels where
    numba's cache has them (never a compile inside an analysis)."""
    from amb_ros.model import kernels
    if kernels.available() and kernels.cache_ready():
        plant.use_kernels()


def plant_map(plant: Plant, s0: Sequence[float], v0: Sequence[float], dt: float,
              substeps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plant's sampled step map linearised at an operating point.

    Every state but the angle (it drops out without unbalance); the inputs are the ten
    coil voltages, held over the step (central differences of the plant's own step).

    Parameters
    ----------
    plant : model.interface.Plant
        The plant (rigid or flexible).
    s0 : sequence of float
        The operating state (without the angle).
    v0 : sequence of float
        The operating coil voltages [V].
    dt : float
        Sample period [s].
    substeps : int
        RK4 sub-steps per period.

    Returns
    -------
    Phi, Gamma, C_currents : ndarray
        x+ = Phi x + Gamma v, and the coil currents as C_currents x.
    """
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
    """The closed sampled loop of one bearing type, S(z) = C (zI - A)^-1 B + I, with the
    injection d (inputs) at the controller input and e (outputs) there.

    Attributes
    ----------
    axes : tuple of int
        The bearing axes of the loop (0 z, 1 xa, 2 ya, 3 xb, 4 yb).
    A, B, C : ndarray
        The closed loop's matrices.
    dt : float
        Sample period [s].
    Bu : ndarray, optional
        Input of a differential voltage added at the law's output.
    Cv, Dv : ndarray, optional
        The law's coil voltages as outputs, and their feed-through from d.
    spectral_radius : float
        max |eig A| (< 1: stable).
    """
    axes: tuple
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    dt: float
    Bu: np.ndarray | None = None    # a differential voltage added at the law's output
    Cv: np.ndarray | None = None    # the law's coil voltages (outputs) ...
    Dv: np.ndarray | None = None    # ... and their feed-through from d
    spectral_radius: float = field(init=False)

    def __post_init__(self):
        self.poles = np.linalg.eigvals(self.A) if len(self.A) else np.zeros(0)
        self.spectral_radius = float(np.max(np.abs(self.poles))) if len(
            self.A) else 0.0

    @property
    def stable(self) -> bool:
        """Whether the loop is asymptotically stable (its spectral radius below 1).

        Returns
        -------
        bool
        """
        return self.spectral_radius < 1.0

    def S(self, f: ArrayLike) -> np.ndarray:
        """The sensitivity S(e^{j 2 pi f dt}) at frequencies ``f``.

        One batched solve (the law's delay states make the loop defective at z = 0: no
        eigenvector shortcut).

        Parameters
        ----------
        f : array_like
            Frequencies [Hz].

        Returns
        -------
        ndarray of complex
            (len(f), n, n).
        """
        return self._response(f, self.B) + np.eye(self.B.shape[1])[None]

    def G(self, f: ArrayLike) -> np.ndarray:
        """The controller input per differential voltage added at the law's output.

        v+ += u, v- -= u, the other loops closed.

        Parameters
        ----------
        f : array_like
            Frequencies [Hz].

        Returns
        -------
        ndarray of complex
            (len(f), n, n) [m/V].
        """
        return self._response(f, self.Bu)

    def KS(self, f: ArrayLike) -> np.ndarray:
        """The coil voltages per metre injected, the other loops closed.

        Parameters
        ----------
        f : array_like
            Frequencies [Hz].

        Returns
        -------
        ndarray of complex
            (len(f), coils, n): the change about the operating point [V/m].
        """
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


def closed_loop(Phi: np.ndarray, Gam: np.ndarray, Hs: np.ndarray, sensor: Discrete, law: Discrete,
                n_pos: int, axes: tuple[int, ...], dt: float) -> Loop:
    """The closed loop of the module docstring.

    Parameters
    ----------
    Phi, Gam : ndarray
        The plant's step map (``plant_map``).
    Hs : ndarray
        The sensor inputs as Hs x (positions first).
    sensor : Discrete
        The sensor block.
    law : Discrete
        The law block (inputs: the measured positions + d, then the other measured
        channels; outputs: the coil voltages).
    n_pos : int
        Measured positions among the sensor's outputs.
    axes : tuple of int
        The bearing axes of the loop.
    dt : float
        Sample period [s].

    Returns
    -------
    Loop
    """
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


def safe_amplitudes(loop: Loop, axis: int, freqs: ArrayLike, amplitude: float, headroom: float,
                    orbit: float, share: float = 0.5) -> np.ndarray:
    """The injection amplitude per frequency of a sweep that the computed loop keeps safe.

    At most ``amplitude``, and with the computed loop every coil voltage's swing below
    ``share`` of ``headroom`` and the motion at the probe, |S - 1| d, below ``share`` of
    ``orbit``.

    Parameters
    ----------
    loop : Loop
        The loop the sweep runs on.
    axis : int
        The swept axis's index in ``loop.axes``.
    freqs : array_like
        The sweep's frequencies [Hz].
    amplitude : float
        The largest amplitude [m].
    headroom : float
        The distance from the operating voltage to the amplifier's limit [V].
    orbit : float
        The zone the sweep must stay in [m].
    share : float, optional
        The share of ``headroom`` and ``orbit`` allowed.

    Returns
    -------
    ndarray
        Amplitudes [m], one per frequency.
    """
    freqs = np.asarray(freqs, dtype=float)
    v = np.abs(loop.KS(freqs)[:, :, axis]).max(axis=1)          # [V/m] worst coil
    x = np.abs(loop.S(freqs)[:, axis, axis] - 1.0)              # [m/m] at the probe
    with np.errstate(divide='ignore'):
        out = np.minimum.reduce([np.full(len(freqs), float(amplitude)),
                                 share * headroom / v, share * orbit / x])
    return [float(a) for a in out]


def law_form(law: LinearisableLaw, pos0: Sequence[float], vel0: Sequence[float],
             cur0: Sequence[float], n_axes: int, n_coils: int) -> Discrete:
    """The law's Discrete: inputs (positions, velocities, currents), outputs the voltages.

    ``law.linear_form()`` where it has one, else central differences of a stateless step
    at the operating point.

    Parameters
    ----------
    law : LinearisableLaw
        The law (``control.laws.Law``).
    pos0, vel0, cur0 : sequence of float
        The operating point's measured positions [m], velocities [m/s], currents [A].
    n_axes : int
        Axes of the law.
    n_coils : int
        Coils of the law.

    Returns
    -------
    Discrete
    """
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


def loops(plant_params: PlantParams, sensors: SensorModel | None,
          axial_law: LinearisableLaw | None, radial_law: LinearisableLaw | None,
          setpoints: Sequence[float], bias: Sequence[float], dt: float, substeps: int,
          speed: float = 0.0, sensor_interp: tuple[float, ...] | None = None,
          compiled: bool = False) -> dict:
    """The closed loops of the stack at a spin speed.

    Parameters
    ----------
    plant_params : model.plant.PlantParams
        The plant's parameters.
    sensors : model.sensors.SensorModel or None
        An object with ``pos``/``vel``/``cur`` effects (None: ideal sensors).
    axial_law, radial_law : LinearisableLaw or None
        The laws (None: that loop is not built).
    setpoints : sequence of float
        The five setpoints, in the sensor planes [m].
    bias : sequence of float
        The five pairs' bias voltages [V].
    dt : float
        Sample period [s].
    substeps : int
        RK4 sub-steps per period.
    speed : float, optional
        Spin speed [rad/s].
    sensor_interp : tuple of float, optional
        The probe planes' (fa, fb) of SensorModel.
    compiled : bool, optional
        Linearise the plant through its compiled RK4 (model.kernels: its Python step bit
        for bit) when numba's cache holds it: for a caller that builds the loops of many
        machines (a fit), not one (loading the kernels costs more than one map saves).

    Returns
    -------
    dict
        {'axial': Loop, 'radial': Loop} (the ones built).
    """
    from amb_ros.model.flexible import make_plant
    from amb_ros.model.sensors import ProbeEffects
    plant = make_plant(_constant_spin(plant_params, speed))
    positions = plant.probe_setpoints(setpoints, sensor_interp)
    key = (repr(plant_params), tuple(positions), tuple(bias), dt, substeps, speed)
    if key not in _PLANT_CACHE:
        if compiled:
            _use_kernels(plant)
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
