"""The core engine's compiled step (engine.fused, engine.loop_kernel) against the
stations it stands in for: the same bag, message for message and byte for byte
(log times included), the same end state, trips and counters, in scenarios that
hand steps over between them (a trip, a halted controller, a fault's onset)."""
import os

import pytest
from core_runs import OVERCURRENT_TRIP, assert_same_runs, scenario, trip_step

from amb_ros.engine.core import CoreStack
from amb_ros.model import kernels

pytestmark = pytest.mark.skipif(not kernels.available(), reason='numba is a requirement')
def _run(cfg, bag, compiled):
    st = CoreStack(cfg, bag, compiled=compiled)
    st._t0 = 0                              # log times comparable across the two runs
    try:
        st.run()
    finally:
        st.close()
    return st


def _both(tmp_path, files, duration, **nodes):
    cfg = scenario(files, duration, **nodes)
    fast = _run(cfg, tmp_path / 'compiled', True)
    ref = _run(cfg, tmp_path / 'python', False)
    a = assert_same_runs(fast, ref, tmp_path / 'compiled', tmp_path / 'python')
    assert ref.fused is None
    n = int(round(duration / cfg['plant']['dt']))
    return fast, ref, n, a


def test_the_default_scenario_is_compiled_whole_and_writes_the_stations_bag(tmp_path):
    """Lift-off, the ramp, the spin-up from 0.6 s (the keyphasor's marks): every step
    but the last in the kernel."""
    fast, ref, n, msgs = _both(tmp_path, ['default.yaml'], 0.9)
    assert fast.fused.steps == n             # the last step is the stations'
    assert len(msgs['/amb/rotor/state']) == n + 1
    assert fast.sensors.keyphasor.marks == ref.sensors.keyphasor.marks
    assert len(fast.sensors.keyphasor.marks) == 3


def test_probe_errors_and_planes_are_the_stations(tmp_path):
    """Offset, gain, runout, non-collocated probes, current offsets, another seed."""
    fast, _, n, _ = _both(tmp_path, ['default.yaml'], 0.7, sensors={
        'position.offset': 1e-6, 'position.gain': 1.02, 'position.runout': 2e-6,
        'position.runout_phase': 0.4, 'sensor_offset_a': 0.01, 'current.offset': 0.01,
        'seed': 5}, plant={'spin.start': 0.3})
    assert fast.fused.steps == n


def test_the_compiled_cascade_is_the_python_one_on_a_pwm():
    """analysis.cascade.cascade_update compiled (as engine.loop_kernel compiles it) on
    numpy rows against the same function run as Python by CascadeAxis.step on its
    lists, on Starikov & Kostyukov's 12-bit PWM three-loop law: the lift-off ramp,
    saturation both ways and the conditional integration, value for value; the rows
    back in the axis are the axis's."""
    import numpy as np

    from amb_ros.analysis.cascade import A_SATURATED, cascade_update
    from amb_ros.analysis.starikov_loop import ThreeLoopParams
    from amb_ros.control.laws import three_loop_law
    from amb_ros.jit import compiled

    @compiled
    def step(A, G, x):
        return cascade_update(A, G, x)
    P = ThreeLoopParams()
    make = lambda: three_loop_law(1, 1e-4, P.k_pwm, P.U, P.k_os, P.k_pd, P.T_pd, P.k_p,
                                  P.k_v, P.T_i, setpoints=[2e-5], ramp_time=0.01).axes[0]
    ref, ax = make(), make()
    assert ref.pwm_step > 0
    A, G = np.array(ax.A), np.array(ax.G)
    rng = np.random.default_rng(1)
    xs = np.concatenate([np.linspace(-2e-4, 0.0, 300), 1e-5 * rng.normal(size=300),
                         np.full(200, 3e-4), np.full(200, -3e-4)])
    sat = 0
    for x in xs:
        assert step(A, G, x) == ref.step(float(x))
        assert bool(A[A_SATURATED]) == ref.saturated
        sat += ref.saturated
    assert 0 < sat < len(xs)
    ax.A[:] = A.tolist()
    assert (ax.ramp.k, ax.ramp.setpoint, ax.e_prev, ax.d1, ax.d2, ax.w) == (
        ref.ramp.k, ref.ramp.setpoint, ref.e_prev, ref.d1, ref.d2, ref.w)


def test_a_trip_hands_the_rest_of_the_run_to_the_stations(tmp_path):
    """The amplifiers' over-current trip during the lift-off: the kernel leaves the
    tripping step undone, the stations take it and every step after."""
    fast, ref, n, msgs = _both(tmp_path, ['default.yaml'], 0.3, plant=OVERCURRENT_TRIP)
    k_trip = trip_step(ref, 1e-4)
    assert 0 < fast.fused.steps < k_trip <= n
    assert '/amb/protection/trip' in msgs


@pytest.mark.parametrize('scenario', ['controller_stops.yaml', 'shock_large.yaml',
                                      'probe_open.yaml'])
def test_faults_are_compiled_until_their_onset(tmp_path, scenario):
    """A controller that halts (fault.stop_at, met inside the kernel), a shock on the
    plant and an open probe (onsets the kernel stops before)."""
    fast, ref, n, _ = _both(tmp_path, ['default.yaml', 'faults/' + scenario], 0.25)
    assert ref.trips or ref.plant.events
    assert 1400 < fast.fused.steps <= 1500   # every onset is at 0.15 s (step 1500)


@pytest.mark.parametrize('files,coordinates', [
    (['flexible.yaml'], 'bearings'), (['default.yaml', 'lti_example.yaml'], 'bearings'),
    (['default.yaml', 'lti_example.yaml'], 'modes')])
def test_the_flexible_rotor_and_lti_laws_are_the_stations(tmp_path, files, coordinates):
    """The flexible rotor (its probe planes, the notch of its lti law) lifting off, and
    an lti law on the rigid rotor, without the ramp (the step saturates the amplifiers:
    the integrating sections are held), in the bearings' coordinates and in the modal
    ones: compiled whole, the stations' bag."""
    fast, ref, n, _ = _both(tmp_path, files, 0.4, axial_controller={'ramp_time': 0.0},
                            radial_controller={'ramp_time': 0.0,
                                               'lti.coordinates': coordinates})
    assert ref.radial.law.identity == (coordinates == 'bearings')
    assert fast.fused.steps == n
    assert 'LtiLaw' in (type(ref.axial.law).__name__, type(ref.radial.law).__name__)
    sat = ref.axial.saturated_steps + ref.radial.saturated_steps
    assert sat > 0                           # the lift-off saturates: the anti-windup acts


def test_warm_runs_the_compiled_step_of_the_default_stack():
    """engine.core.warm (what the test session and a study run first on a new machine)
    runs the compiled step: the schema's default stack is one it covers."""
    from amb_ros.engine import loop_kernel
    from amb_ros.engine.core import warm
    assert warm()
    assert loop_kernel.cache_ready()
    # numba keys its cache on the source's content: a checkout that only touches the
    # file (a newer modification time, the same text) leaves the cache in force
    st = os.stat(loop_kernel.__file__)
    os.utime(loop_kernel.__file__, (st.st_atime, st.st_mtime + 3600.0))
    try:
        assert loop_kernel.cache_ready()
    finally:
        os.utime(loop_kernel.__file__, (st.st_atime, st.st_mtime))


def test_a_machine_without_the_compiled_step_in_its_cache_is_told_so(tmp_path):
    """cache_ready() is False where numba's cache has no entry yet (an empty
    NUMBA_CACHE_DIR: a new machine), so that amb-run announces the compile and a study
    or the test session compiles before its workers start."""
    import subprocess
    import sys
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / 'empty'))
    r = subprocess.run([sys.executable, '-c', 'from amb_ros.engine.loop_kernel import '
                        'cache_ready; print(cache_ready())'], capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.stdout.strip() == 'False', r.stderr


# ISO 14839-3 sweeps: the shipped one (radial, computed amplitudes), one without them
# that saturates at 1 kHz (its second frequency here) and stops itself, an axial one
# whose orbit guard stops it
SWEEPS = {
    'shipped': ({}, None),
    'saturates': ({'radial_controller': {'injection.safe': False,
                                         'injection.frequencies': [100.0, 1000.0]}},
                  'saturated'),
    'orbit': ({'radial_controller': {'injection.axis': ''},
               'axial_controller': {'injection.axis': 'z', 'injection.safe': False,
                                    'injection.max_orbit': 0.002,
                                    'injection.frequencies': [50.0, 400.0]}},
              'the orbit grew')}


@pytest.mark.parametrize('sweep', sorted(SWEEPS))
def test_a_commissioning_sweep_is_compiled_and_its_guard_stops_it_as_the_stations_do(
        tmp_path, sweep):
    """config/commissioning.yaml: the stepped sine added at the law's input and its
    messages (control.injection, one source with the stations), compiled; the step at
    which the sweep's guard stops it is the stations' (they say why), and the steps after
    it are compiled again, without the sine."""
    nodes, stop = SWEEPS[sweep]
    fast, ref, n, msgs = _both(tmp_path, ['commissioning.yaml'], 0.8, **nodes)
    inj = msgs['/amb/injection']
    assert len(inj) > 20
    notes = [x for x in ref.notes if 'the sweep stopped itself' in x]
    if stop is None:
        assert fast.fused.steps == n and not notes
        # one message per step from injection.start to the run's end
        assert len(inj) == n + 1 - int(round(0.5 / 1e-4))
    else:
        assert len(notes) == 1 and stop in notes[0], ref.notes
        assert fast.fused.steps == n - 1          # only the guard's step is the stations'
        # one message per step from injection.start to the guard's step, none after it
        t_stop = float(notes[0].split('t = ')[1].split(' s')[0])
        assert len(inj) == int(round((t_stop - 0.5) / 1e-4)) + 1
