"""Sensor emulation: zero effects give the truth bit for bit; each effect does what
its parameter says; noise is seeded."""
import math

import numpy as np
import pytest

from amb_ros.errors import ParameterError
from amb_ros.model.sensors import ProbeEffects, SensorModel

DT = 1e-4
TRUTH = ([1.23e-6, -2.345e-5, 4.4567e-5, 1.70001e-4, -1.1e-4], [0.1, -0.2, 0.3, 0.0, 1e-3],
         [2.0, 1.9, 2.1, 2.05, 1.95, 2.0, 2.2, 1.8, 2.0, 2.0])


def measure_many(model, n, values=TRUTH, theta=lambda k: 0.0):
    return [model.measure(*values, theta(k)) for k in range(n)]


def test_ideal_sensors_return_the_truth_exactly():
    m = SensorModel(DT)
    pos, vel, cur = m.measure(*TRUTH)
    assert pos == TRUTH[0] and vel == TRUTH[1] and cur == TRUTH[2]


def test_noise_is_seeded_and_has_the_given_deviation():
    fx = ProbeEffects(noise=1e-7)
    a = [p for p, _, _ in measure_many(SensorModel(DT, fx, seed=3), 4000)]
    b = [p for p, _, _ in measure_many(SensorModel(DT, fx, seed=3), 4000)]
    c = [p for p, _, _ in measure_many(SensorModel(DT, fx, seed=4), 10)]
    assert a == b and a[:10] != c
    err = np.array(a) - TRUTH[0]
    assert np.std(err) == pytest.approx(1e-7, rel=0.05)
    assert abs(np.mean(err)) < 1e-8


def test_resolution_offset_delay_and_bandwidth():
    q = SensorModel(DT, ProbeEffects(counts_per_unit=1e7))      # 0.1 um counts
    pos, _, _ = q.measure(*TRUTH)
    assert pos == [round(x * 1e7) / 1e7 for x in TRUTH[0]] and pos != TRUTH[0]
    off = SensorModel(DT, ProbeEffects(offset=2e-6)).measure(*TRUTH)[0]
    assert off == pytest.approx([x + 2e-6 for x in TRUTH[0]])
    d = SensorModel(DT, ProbeEffects(delay=3))
    seq = [d.measure([k * 1e-6] * 5, [0.0] * 5, [0.0] * 10)[0][1] for k in range(10)]
    assert seq[3:] == pytest.approx([k * 1e-6 for k in range(7)]) and seq[:3] == [0.0] * 3
    # first-order probe: a step reaches 1 - exp(-2 pi fc t)
    fc = 1000.0
    lp = SensorModel(DT, ProbeEffects(bandwidth=fc))
    lp.measure([0.0] * 5, [0.0] * 5, [0.0] * 10)
    for _ in range(10):
        y = lp.measure([1.0] * 5, [0.0] * 5, [0.0] * 10)[0][1]
    assert y == pytest.approx(1 - math.exp(-2 * math.pi * fc * 10 * DT), rel=1e-12)


def test_runout_turns_with_the_shaft():
    m = SensorModel(DT, ProbeEffects(runout=3e-6, runout_phase=0.5))
    zero = [0.0] * 5
    vals = [m.measure(zero, zero, [0.0] * 10, th)[0][1] for th in (0.0, math.pi / 2)]
    assert vals == pytest.approx([3e-6 * math.cos(0.5), 3e-6 * math.cos(math.pi / 2 + 0.5)])


def test_probes_away_from_the_bearings_see_the_rigid_shaft_line():
    m = SensorModel(DT, bearing_planes=(-0.3, 0.3), sensor_planes=(-0.35, 0.35))
    pos, _, _ = m.measure([0.0, -1e-5, 0.0, 1e-5, 0.0], [0.0] * 5, [0.0] * 10)
    # tilt 1e-5/0.3 rad: the probes 0.35 m out read 1.1667e-5
    assert pos[1] == pytest.approx(-1e-5 * 0.35 / 0.3)
    assert pos[3] == pytest.approx(1e-5 * 0.35 / 0.3)


@pytest.mark.parametrize('kw, name', [({'noise': -1.0}, 'noise'), ({'delay': -1}, 'delay'),
                                      ({'delay': 2.5}, 'delay'), ({'bandwidth': -5.0},
                                                                  'bandwidth')])
def test_bad_probe_parameters(kw, name):
    with pytest.raises(ParameterError) as e:
        ProbeEffects(**kw)
    assert e.value.name == name


def test_a_probe_gain_scales_position_and_velocity_and_the_loop_sees_it():
    """A calibration error: the probe reads gain x the truth (velocity too, it is derived
    from the same probe); the linear loop of the analysis has the same gain, so a probe
    reading 20 % high raises the loop gain and changes the computed peak |S|."""
    m = SensorModel(DT, ProbeEffects(gain=1.2), ProbeEffects(gain=0.9))
    pos, vel, cur = m.measure(*TRUTH)
    assert pos == [1.2 * x for x in TRUTH[0]] and vel == [1.2 * x for x in TRUTH[1]]
    assert cur == [0.9 * x for x in TRUTH[2]]
    with pytest.raises(ParameterError):
        ProbeEffects(gain=0.0)
    import os

    from amb_ros import stack
    cfg = stack.load_stack(os.path.join(os.path.dirname(__file__), '..', 'config',
                                        'default.yaml'))
    peaks = []
    for g in (1.0, 1.2):
        sens = dict(cfg['sensors'], **{'position.gain': g})
        loop = stack.sensitivity_loops(None, cfg['radial_controller'], sensors=sens,
                                       only='radial')['radial']
        from amb_ros.analysis.margins import margins
        peaks.append(max(mg['peak'] for mg in margins(loop)))
    assert peaks[1] != pytest.approx(peaks[0], rel=1e-3)
