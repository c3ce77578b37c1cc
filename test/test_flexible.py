"""The flexible rotor in the plant (model.flexible) and through the node graph: the
stiff-shaft limit is the rigid plant, the loop analysis sees the bending mode, and
config/flexible.yaml levitates with its notch while the cascade alone lets the
343 Hz mode grow until the protection trips (issue: flexible rotor)."""
import copy
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from amb_ros import stack
from amb_ros.engine.simulate import run_loop
from amb_ros.bag import read_bag, step_series
from amb_ros.errors import ParameterError

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', 'config')
DEFAULT = os.path.join(CONFIG, 'default.yaml')
FLEX = os.path.join(CONFIG, 'flexible.yaml')
NO_NOTCH = os.path.join(CONFIG, 'flexible_no_notch.yaml')


def _lift_off(cfg, steps=3000, substeps=1):
    pl, s0 = stack.build_plant(dict(cfg['plant'], substeps=substeps))
    ax = stack.build_law(cfg['axial_controller'], True)
    rad = stack.build_law(cfg['radial_controller'], False)
    quiet = {'position.noise': 0.0, 'current.noise': 0.0, 'position.counts_per_metre': 0.0,
             'current.counts_per_ampere': 0.0}
    sen = stack.build_sensors(dict(cfg['sensors'], **quiet))
    return run_loop(pl, sen, ax, rad, s0, cfg['plant']['dt'], steps, substeps,
                    theta_index=pl.theta_index)


def _as_flexible(cfg, E_factor):
    c = copy.deepcopy(cfg)
    rotor, _, _ = stack.shaft_rotor(dict(c['plant'], **{'shaft.E': c['plant']['shaft.E'] *
                                                        E_factor}))
    m, _, Jt, Jp = rotor.rigid_properties()
    for sec in c.values():
        if 'rotor.model' in sec:
            sec.update({'rotor.model': 'flexible', 'rotor.mass': m, 'rotor.Jt': Jt,
                        'rotor.Jp': Jp, 'shaft.E': sec['shaft.E'] * E_factor})
    return c


def test_the_stiff_shaft_limit_of_the_plant_is_the_rigid_plant():
    """The default machine's lift-off (0.3 s, every nonlinearity) on the flexible plant
    approaches the rigid plant's as the shaft stiffens: 25 nm, then 10 and 100 times
    stiffer (more sub-steps for the faster modes) ever closer."""
    cfg = stack.load_stack(DEFAULT)
    ref = _lift_off(_as_flexible(cfg, 1.0))             # the default shaft
    rigid = copy.deepcopy(cfg)
    for sec in rigid.values():
        if 'rotor.mass' in sec:
            sec.update({k: ref_cfg for k, ref_cfg in _as_flexible(cfg, 1.0)['plant'].items()
                        if k in ('rotor.mass', 'rotor.Jt', 'rotor.Jp')})
    base = _lift_off(rigid)['positions']
    errs = [np.max(np.abs(ref['positions'] - base))]
    for f, sub in ((10.0, 2), (100.0, 4)):
        errs.append(np.max(np.abs(_lift_off(_as_flexible(cfg, f), substeps=sub)['positions']
                                  - base)))
    assert errs[0] < 1e-7                     # 0.04 % of the 250 um lift
    assert errs[2] < errs[1] < errs[0]
    assert errs[2] < 1e-9


def test_the_loop_analysis_sees_the_bending_mode_and_the_notch_cures_it():
    cfg = stack.load_stack(FLEX)
    r = cfg['radial_controller']
    cascade = dict(r, law='cascade')
    with pytest.raises(ParameterError, match='spectral radius is 1.01'):
        stack.accept(cascade, False)
    loop = stack.sensitivity_loops(None, cascade, only='radial')['radial']
    worst = loop.poles[np.argmax(np.abs(loop.poles))]
    f = abs(np.angle(worst)) / (2 * math.pi * cfg['plant']['dt'])
    # the unstable pole is the first bending mode, near its free-free 351 Hz
    rotor, _, _ = stack.shaft_rotor(cfg['plant'])
    from amb_ros.model.shaft import free_free_frequencies
    f_ff = free_free_frequencies(rotor, 1)[0]
    assert 0.9 * f_ff < f < 1.05 * f_ff
    rho, peak = stack.accept(r, False)
    assert rho < 1 and peak < 3                                 # zone A with the notch
    # the same controller on the rigid machine is the cascade (the lti default)
    rigid = stack.load_stack(DEFAULT)['radial_controller']
    assert stack.accept(dict(rigid, law='lti'), False)[1] == pytest.approx(
        stack.accept(rigid, False)[1], rel=1e-3)


def test_bad_flexible_input_is_one_line_exit_2(tmp_path):
    for extra, key in (('/**:\n  ros__parameters:\n    rotor: {mass: 30.0}\n', 'rotor.mass'),
                       ('/**/plant:\n  ros__parameters:\n    substeps: 1\n/**:\n  '
                        'ros__parameters:\n    shaft: {bending_modes: 12}\n', 'substeps'),
                       ('/**:\n  ros__parameters:\n    shaft: {bending_modes: 70}\n',
                        'bending_modes'),
                       ('/**/sensors:\n  ros__parameters:\n    sensor_offset_a: 0.01\n',
                        'sensor_offset_a')):
        f = tmp_path / 'bad.yaml'
        f.write_text(extra)
        r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', FLEX, '--config',
                            str(f), '--out', str(tmp_path / 'o')], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 2, (key, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and key in lines[0] and 'allowed' in lines[0], lines


def _run(tmp_path, *configs):
    env = dict(os.environ, AMB_DISCOVERY_WAIT='0.5')
    args = []
    for c in configs:
        args += ['--config', c]
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run'] + args + [
        '--duration', '0.5', '--out', str(tmp_path), '--quiet'], capture_output=True,
        text=True, timeout=600, env=env)
    (run,) = [d for d in tmp_path.iterdir() if d.is_dir()]
    return r, run


def test_through_the_graph_the_notch_levitates_and_without_it_the_mode_grows(tmp_path):
    """config/flexible.yaml: lift-off and levitation in zone A, the probe planes on the
    state topic. Without the notch (margin.enforce false): the probes' motion grows at
    the computed unstable pole's frequency until the protection trips (exit 3)."""
    r, run = _run(tmp_path / 'notch', FLEX)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert 'ISO 14839-2 zone A' in r.stdout
    data = read_bag(str(run / 'bag'), ['amb/rotor/state'])
    t, names, X, integ = step_series(data['amb/rotor/state'], 'position', 1e-4, 10)
    assert names[6:] == ['xa_probe', 'ya_probe', 'xb_probe', 'yb_probe']
    assert integ['missing_steps'] == 0 and len(t) == 5001
    r2, run2 = _run(tmp_path / 'cascade', FLEX, NO_NOTCH)
    assert r2.returncode == 3, r2.stdout[-2000:] + r2.stderr[-2000:]
    assert 'margin.enforce is false' in r2.stderr and 'TRIPPED' in r2.stdout
    data = read_bag(str(run2 / 'bag'), ['amb/rotor/state'])
    t, _, X, _ = step_series(data['amb/rotor/state'], 'position', 1e-4, 10)
    # the growth before the trip: the probe's bending motion about its trend
    lev = np.nonzero(np.abs(X[:, 7] - X[0, 7]) > 0)[0]
    seg = X[(t > 0.06) & (t < 0.12), 7]       # growing, not yet saturated
    seg = seg - np.polyval(np.polyfit(np.arange(len(seg)), seg, 3), np.arange(len(seg)))
    spec = np.abs(np.fft.rfft(seg * np.hanning(len(seg)), 8 * len(seg)))
    f = np.fft.rfftfreq(8 * len(seg), 1e-4)[np.argmax(spec)]
    cfg = stack.load_stack(FLEX)
    loop = stack.sensitivity_loops(None, dict(cfg['radial_controller'], law='cascade'),
                                   only='radial')['radial']
    worst = loop.poles[np.argmax(np.abs(loop.poles))]
    f_pole = abs(np.angle(worst)) / (2 * math.pi * 1e-4)
    assert len(lev) and f == pytest.approx(f_pole, rel=0.03), (f, f_pole)
