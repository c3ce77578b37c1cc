"""Control laws on the nonlinear plant: the three-loop controller of Starikov &
Kostyukov (step, weight step, equal currents at the rational offset), the sampled-
data stability check against simulation, pole placement, Voronkov's law objects."""
import math

import numpy as np
import pytest

import amb_ros.analysis.starikov as st
import amb_ros.analysis.starikov_loop as sl
from amb_ros.analysis.cascade_loop import (cascade_roots, magnet_axis, place_cascade,
                                           sampled_spectral_radius)
from amb_ros.engine.simulate import run_loop
from amb_ros.analysis.voronkov_nonlinear import simulate_full
from amb_ros.control.cascade_axis import CascadeAxis, CascadeGains
from amb_ros.control.laws import three_loop_law
from amb_ros.control.voronkov_law import VoronkovAxialLaw, VoronkovRadialLaw
from amb_ros.model.magnet import MagnetPair
from amb_ros.model.plant import G_STD, LinearVoronkovPlant, NonlinearPlant, PlantParams
from amb_ros.model.rotor import RotorParams
from amb_ros.model.sensors import SensorModel
from amb_ros.model.touchdown import TouchdownBearing

DT = 1e-4
P = sl.ThreeLoopParams()
# the paper's bearing: k_em2 (15), 0.5 mm gap, 96.6 Ohm, PWM of 60 V (bias U/2R)
BTK = MagnetPair(k=4.121e-4, gap=0.5e-3, R=96.6, L_leak=0.9, bias_current=30.0 / 96.6,
                 v_max=60.0, v_min=0.0)
ROTOR = RotorParams(m=36.0, Jt=2.9, Jp=0.3, s_a=-0.3, s_b=0.3)   # 12.728 kg per 45-deg axis


def btk_plant():
    return NonlinearPlant(PlantParams(ROTOR, BTK, BTK, TouchdownBearing(2.5e-4, 2.5e-4)))


def paper_law(n, setpoints, tau=None):
    return three_loop_law(n, DT, P.k_pwm, P.U, P.k_os, P.k_pd, P.T_pd, P.k_p, P.k_v, P.T_i,
                          setpoints, derivative_filter=tau)


def rational_offset():
    m_axis = ROTOR.m / 2 * math.cos(math.pi / 4)
    return st.offset_physical_root(BTK.k, 2 * BTK.bias_voltage, BTK.R, m_axis, BTK.gap,
                                   g=G_STD)


def levitate(setpoint, steps, load_at=None, load=0.0, tau=None, start=None, ramp=0.0):
    """Levitated at ``start`` (default the setpoint) with bias currents."""
    pl = btk_plant()
    y = setpoint
    ax, rl = paper_law(1, [0.0], tau), paper_law(4, [y] * 4, tau)
    for a in rl.axes:
        a.ramp_time = ramp
    y0 = y if start is None else start
    s = pl.state((0.0, y0, y0, y0, y0))
    sens = SensorModel(DT, bearing_planes=(ROTOR.s_a, ROTOR.s_b))
    out1 = run_loop(pl, sens, ax, rl, s, DT, load_at or steps, 1)
    if load_at is None:
        return out1, pl, rl
    pl.load = [0.0, load, load, load, load]
    out2 = run_loop(pl, sens, ax, rl, out1['state'], DT, steps - load_at, 1,
                    t0=load_at * DT)
    return (out1, out2), pl, rl


def test_three_loop_gains_are_the_papers_loop():
    """The SI cascade of the three loops has the roots of (17) (consistent reading)."""
    r_formula = sl.characteristic_roots(P)
    r_cascade = sl.sort_roots(cascade_roots(P.m, sl.linear_axis_from_formulas(P), sl.loop_gains(P)))
    np.testing.assert_allclose(r_cascade[np.abs(r_cascade) > 1e-6][:4],
                               r_formula[:4], rtol=1e-6)


def test_offset_centre_carries_the_weight_with_equal_currents():
    """At the rational offset the steady currents of opposite magnets are equal
    (to 0.01 %); held at the centre the same weight needs clearly unequal ones."""
    y = rational_offset()
    out, pl, _ = levitate(y, 6000)
    i = out['currents'][-1]
    assert np.max(np.abs(out['positions'][-1, 1:] - y)) < 1e-9
    for a in range(1, 5):
        ip, im = i[2 * a], i[2 * a + 1]
        assert abs(ip - im) / BTK.bias_current < 1e-4      # measured: 4e-6
    # from the offset equilibrium, move the setpoint to the centre (0.3 s ramp)
    out0, _, _ = levitate(0.0, 8000, start=y, ramp=0.3)
    i0 = out0['currents'][-1]
    assert np.max(np.abs(out0['positions'][-1, 1:])) < 1e-9
    assert (i0[2] - i0[3]) / BTK.bias_current > 0.1       # the upper (+) magnet works harder
    # the paper measured 0.373 A / 0.248 A for this bearing at the centre (before (15))
    assert i0[2] == pytest.approx(0.373, rel=0.02) and i0[3] == pytest.approx(0.248, rel=0.02)


def test_step_response_settles():
    y = rational_offset()
    pl = btk_plant()
    ax, rl = paper_law(1, [0.0]), paper_law(4, [y] * 4)
    s = pl.state((0.0, y, y, y, y))
    sens = SensorModel(DT, bearing_planes=(ROTOR.s_a, ROTOR.s_b))
    out = run_loop(pl, sens, ax, rl, s, DT, 100, 1)
    for a in rl.axes:
        a.target = y + 5e-6        # a 5 um step of every radial setpoint
    out = run_loop(pl, sens, ax, rl, out['state'], DT, 8000, 1, t0=0.01)
    x = out['positions'][:, 1] - y
    assert np.max(x) < 5e-6 * 1.6              # overshoot below 60 %
    assert abs(x[-1] - 5e-6) < 5e-9            # settled to 0.1 % in 0.8 s
    k = np.argmax(np.abs(x - 5e-6) < 0.05 * 5e-6)
    assert 0 < k * DT < 0.1


def test_weight_step_settles_back_to_the_setpoint():
    y = rational_offset()
    load = -0.2 * ROTOR.m / 2 * G_STD / math.sqrt(2)      # +20 % weight on each axis
    (o1, o2), pl, _ = levitate(y, 10000, load_at=500, load=load)
    x = o2['positions'][:, 1] - y
    assert np.min(x) < -1e-7                   # the load pushed it down ...
    assert abs(x[-1]) < 1e-9                    # ... and the integral brought it back
    assert np.max(np.abs(x)) < 2.5e-4           # never near the backup bearing


def test_sampled_stability_check_predicts_the_nonlinear_simulation():
    """The derivative filter: tau = 2 dt destabilises the paper's loop at 10 kHz,
    tau = dt/2 does not; the sampled-data analysis says so before the run."""
    y = rational_offset()
    ax_lin = magnet_axis(BTK, y)
    rho = {tau: sampled_spectral_radius(18.0, ax_lin, sl.loop_gains(P), DT, tau)
           for tau in (0.5 * DT, 2 * DT)}
    assert rho[0.5 * DT] < 1 < rho[2 * DT]
    for tau in (0.5 * DT, 2 * DT):
        pl = btk_plant()
        ax, rl = paper_law(1, [0.0], tau), paper_law(4, [y] * 4, tau)
        s = pl.state((0.0, y + 1e-6, y, y, y))
        out = run_loop(pl, SensorModel(DT, bearing_planes=(-0.3, 0.3)), ax, rl, s, DT, 4000, 1)
        grew = np.max(np.abs(out['positions'][-500:, 1] - y)) > 1e-6
        assert grew == (rho[tau] > 1)


def test_sampled_radius_tends_to_the_continuous_roots():
    ax_lin = magnet_axis(BTK)
    g = sl.loop_gains(P)
    cont = np.max(cascade_roots(18.0, ax_lin, g).real)
    rho = sampled_spectral_radius(18.0, ax_lin, g, 1e-6, 0.0)
    assert math.log(rho) / 1e-6 == pytest.approx(cont, rel=1e-3)


def test_pole_placement_puts_the_poles():
    pair = MagnetPair(k=7.8e-6, gap=5e-4, R=1.0, L_leak=0.005, bias_current=2.0, v_max=100,
                      v_min=-100)
    want = [-350 + 606j, -350 - 606j, -700, -80]
    g = place_cascade(18.0, magnet_axis(pair), want)
    r = cascade_roots(18.0, magnet_axis(pair), g)
    for p in want:
        assert np.min(np.abs(r - p)) < 1e-3 * abs(p)
    assert np.min(np.abs(r + pair.R / pair.L0)) < 1e-6     # the common mode stays


def test_anti_windup_holds_the_integral_while_saturated():
    a = CascadeAxis(CascadeGains(Kp=1e6, Ki=1e8), DT, 2.0, -10.0, 10.0)
    for _ in range(100):
        v = a.step(1e-3)
    assert a.saturated and v == (-10.0, 10.0)
    assert a.w == 0.0                           # saturated from the start: never integrated
    for _ in range(3):
        a.step(-1e-9)                           # an error that unwinds: integrates again
    assert a.w == pytest.approx(-3e-9 * DT)


def test_pwm_quantisation_and_limits():
    law = paper_law(1, [0.0])
    v = law.step(0.0, [3e-7], [0.0], [0.0, 0.0])
    stepv = P.k_pwm * P.U
    assert 0.0 <= min(v) and max(v) <= P.U
    assert (v[0] - 30.0) / stepv == pytest.approx(round((v[0] - 30.0) / stepv), abs=1e-9)


def test_voronkov_laws_on_the_linear_plant_match_the_continuous_experiment():
    """Voronkov's law objects on the exactly discretised (2.2) at a small period
    track the continuous-time closed loop of the analysis code (section 5 start)."""
    from amb_ros.analysis.voronkov_nonlinear import node_starts
    _, _, starts = node_starts(3.0, 0.4, 2.0, 1.0, 0.9)
    x0 = starts[0][1]
    lp = LinearVoronkovPlant(3.0, 0.4, 2.0)
    s = lp.state_from_planes(x0, x0)
    dt, n = 1e-3, 25000
    out = run_loop(lp, SensorModel(dt), VoronkovAxialLaw(0.4, 2.0, 10.0),
                   VoronkovRadialLaw(3.0, 0.4, 2.0, 10.0), s, dt, n)
    _, X, _ = simulate_full(x0, 3.0, 0.4, 2.0, 10.0, n * dt, dt)
    ref = X[:, 0, 0]
    got = out['positions'][:, 1]
    assert np.max(np.abs(got - ref)) < 0.02 * np.max(np.abs(ref))
    assert abs(got[-1]) < 1e-3 * abs(got[0])


def test_voronkov_law_scaled_to_the_physical_machine_levitates_the_nonlinear_rotor():
    """Voronkov's law in SI (his scales from the machine's linearisation, (kappa, h, T)
    from its bearings) on the 1/gap^2 plant without gravity: a 20 um start decays."""
    import os
    from amb_ros.stack import build_law, build_plant, build_sensors, load_stack, voronkov_machine
    cfg = load_stack(os.path.join(os.path.dirname(__file__), '..', 'config', 'default.yaml'))
    for name in cfg:
        cfg[name].update({'gravity': [0.0, 0.0, 0.0], 'law': 'voronkov', 'initial': 'centred',
                          'voronkov.beta0': 10.0, 'voronkov.u_max': 1.0})
    cfg['plant']['rotor.unbalance'] = 0.0
    kappa, h, T, sc = voronkov_machine(cfg['radial_controller'], False)
    assert kappa == pytest.approx(36.0 * 0.6 ** 2 / (4 * 2.9))
    pl, _ = build_plant(cfg['plant'])
    s0 = pl.state((2e-5, 2e-5, -1e-5, 0.0, 1e-5))
    out = run_loop(pl, build_sensors(cfg['sensors']), build_law(cfg['axial_controller'], True),
                   build_law(cfg['radial_controller'], False), s0, 1e-4, 3000, 1)
    x = out['positions']
    assert np.max(np.abs(x[-300:])) < 1e-2 * 2e-5          # down to the probe noise (20 nm)
    assert not out['contact'].any()


def test_the_papers_loop_does_not_survive_a_lift_off_on_its_own_coils():
    """Finding (README): from the backup bearing, with the coils off, the paper's gains
    on its 2.9 H coils and 60 V PWM lift the rotor but do not hold it: the saturated
    voltages end in a limit cycle that hits the backup bearing again, even with a
    0.3 s setpoint ramp. The default scenario therefore uses another bearing."""
    y = rational_offset()
    pl_rest = btk_plant()                               # horizontal shaft, 45-degree axes
    ax, rl = paper_law(1, [0.0]), paper_law(4, [y] * 4)
    for a in rl.axes:
        a.ramp_time = 0.3
    out = run_loop(pl_rest, SensorModel(DT, bearing_planes=(-0.3, 0.3)), ax, rl,
                   pl_rest.resting_state(), DT, 10000, 1)
    c = out['contact'][:, 1]
    first_free = np.argmax(~c)
    assert first_free > 0                               # it did leave the bearing ...
    assert c[first_free:].any()                         # ... and came back to it
    assert np.mean(np.abs(out['voltages'][-2000:, 2] - 30.0) > 29.9) > 0.3   # bang-bang


@pytest.mark.parametrize('law, key', [('cascade', 'cascade.Ki'), ('pid', 'pid.Ki')])
def test_a_law_without_integral_is_judged_by_what_reaches_the_rotor(law, key):
    """Ki = 0 (a PD): the integrator nothing reads leaves the linear form, so its pole at
    1 does not make the acceptance call a stable loop marginal; the form still gives
    the law's own output for any error history (checked against its step)."""
    import os

    from amb_ros.stack import build_law, load_stack
    from amb_ros.stack.acceptance import check_stability
    cfg = load_stack(os.path.join(os.path.dirname(__file__), '..', 'config', 'default.yaml'),
                     check_gains=False)
    p = dict(cfg['axial_controller'], law=law)
    p[key] = 0.0
    full = build_law(dict(p, **{key: 1.0}), True).linear_form()
    lf = build_law(p, True).linear_form()
    assert lf.n == full.n - 1 and np.max(np.abs(np.linalg.eigvals(lf.A))) < 1.0
    assert check_stability(p, True) < 1.0     # the floor: the loop is stable (its
    # margin is judged apart: the default's pid gains without Ki are in zone D)
    # the reduced form against the law's own step (no saturation: tiny errors)
    ax = build_law(p, True).axes[0]
    ax.ramp.reset()
    z = np.zeros(lf.n)
    rng = np.random.default_rng(1)
    dv0 = ax.step(ax.setpoint)[0]               # the first step: no derivative kick
    for e in rng.normal(0.0, 1e-10, 30):
        got = ax.step(ax.setpoint + e)[0] - dv0
        y = float(lf.C[0] @ z + lf.D[0, 0] * e)
        z = lf.A @ z + lf.B[:, 0] * e
        assert got == pytest.approx(y, abs=1e-9)
