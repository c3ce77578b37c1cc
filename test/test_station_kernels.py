"""The stations' compiled steps (engine.station_kernels, what the plant, sensors and
controller nodes step through) against the stations' Python: the same bag byte for
byte, the same end state, trips and counters, through the hand-overs between them (a
trip, a halt, a fault, live gains, a restart of the law)."""
import pytest
from core_runs import OVERCURRENT_TRIP, assert_same_runs, scenario, trip_step

from amb_ros.engine.core import CoreStack
from amb_ros.model import kernels

pytestmark = pytest.mark.skipif(not kernels.available(), reason='numba is a requirement')
def _run(cfg, bag, compiled, at=None, action=None):
    """The core engine's stations stepped one by one (its compiled whole step off), each
    through its compiled kernel when ``compiled``; ``action(st)`` before step ``at``."""
    st = CoreStack(cfg, bag, compiled=False)
    st._t0 = 0                              # log times comparable across the two runs
    if compiled:
        for s in (st.plant, st.sensors, st.axial, st.radial):
            s.use_compiled()
    try:
        while st.step():
            if at is not None and st.plant.k in at:
                action(st)
    finally:
        st.close()
    return st


def _both(tmp_path, files, duration, at=None, action=None, **nodes):
    cfg = scenario(files, duration, **nodes)
    fast = _run(cfg, tmp_path / 'compiled', True, at, action)
    ref = _run(cfg, tmp_path / 'python', False, at, action)
    a = assert_same_runs(fast, ref, tmp_path / 'compiled', tmp_path / 'python')
    for s in (ref.plant, ref.sensors, ref.axial, ref.radial):
        assert s.compiled_steps == 0
    n = int(round(duration / cfg['plant']['dt']))
    return fast, ref, n, a


def test_the_default_run_is_the_stations_step_for_step(tmp_path):
    """Lift-off, the ramp, the spin-up from 0.6 s (the keyphasor's marks), the noise of
    the probes: every step in the kernels, the Python's bag."""
    fast, ref, n, msgs = _both(tmp_path, ['default.yaml'], 0.9)
    assert fast.plant.compiled_steps == n          # the last step is answered, not taken
    for s in (fast.sensors, fast.axial, fast.radial):
        assert s.compiled_steps == n + 1
    assert fast.sensors.keyphasor.marks == []     # the kernel's while it steps...
    fast.sensors._drop_kernel()                   # ...the keyphasor's once it has left
    assert fast.sensors.keyphasor.marks == ref.sensors.keyphasor.marks
    assert len(ref.sensors.keyphasor.marks) == 3
    assert fast.sensors.model.pos.noise == ref.sensors.model.pos.noise


def test_probe_errors_and_planes_are_the_stations(tmp_path):
    fast, _, n, _ = _both(tmp_path, ['default.yaml'], 0.5, sensors={
        'position.offset': 1e-6, 'position.gain': 1.02, 'position.runout': 2e-6,
        'position.runout_phase': 0.4, 'sensor_offset_a': 0.01, 'current.offset': 0.01,
        'current.noise': 0.002, 'seed': 5}, plant={'spin.start': 0.1})
    assert fast.sensors.compiled_steps == n + 1


def test_a_trip_hands_the_steps_after_it_to_the_python(tmp_path):
    """The amplifiers' over-current trip during the lift-off: the plant's kernel leaves
    the tripping step to the Python, the controllers de-levitate in Python."""
    fast, ref, n, msgs = _both(tmp_path, ['default.yaml'], 0.3, plant=OVERCURRENT_TRIP)
    k_trip = trip_step(ref, 1e-4)
    assert 0 < fast.plant.compiled_steps < k_trip <= n
    assert 0 < fast.radial.compiled_steps <= k_trip + 1
    assert '/amb/protection/trip' in msgs


@pytest.mark.parametrize('scenario', ['controller_stops.yaml', 'shock_large.yaml',
                                      'probe_open.yaml'])
def test_faults_are_the_stations(tmp_path, scenario):
    """A controller that halts (its kernel meets fault.stop_at and leaves the step), a
    shock on the plant (a fault on the plant: its Python steps) and an open probe (the
    sensors' faults applied after the compiled measurement)."""
    fast, ref, n, _ = _both(tmp_path, ['default.yaml', 'faults/' + scenario], 0.25)
    assert ref.trips or ref.plant.events
    assert fast.sensors.compiled_steps == fast.plant.k + 1 or \
        fast.sensors.compiled_steps > 1400


@pytest.mark.parametrize('files,coordinates', [
    (['flexible.yaml'], 'bearings'), (['default.yaml', 'lti_example.yaml'], 'modes')])
def test_the_flexible_rotor_and_lti_laws_are_the_stations(tmp_path, files, coordinates):
    """The flexible rotor (its probe planes, the notch of its lti law) and an lti law in
    modal coordinates, the lift-off saturating the amplifiers (the anti-windup acts)."""
    fast, ref, n, _ = _both(tmp_path, files, 0.3, axial_controller={'ramp_time': 0.0},
                            radial_controller={'ramp_time': 0.0,
                                               'lti.coordinates': coordinates})
    assert fast.plant.compiled_steps == n
    assert fast.radial.compiled_steps == n + 1
    assert ref.axial.saturated_steps + ref.radial.saturated_steps > 0


def test_live_gains_and_a_restarted_law_hand_over_their_state(tmp_path):
    """New gains in force at step 1500 (the law's state handed back to it before they
    change) and the sensors' and controllers' restart at step 2500: the Python's bag."""
    def action(st):
        if st.plant.k == 1500:
            for c, node in ((st.axial, 'axial_controller'), (st.radial, 'radial_controller')):
                new = dict(st.cfg[node])
                new['cascade.Kp'] *= 1.2
                c.new_law(new, c.stability, c.peak, c.margins)
        else:
            for s, node in ((st.sensors, 'sensors'), (st.axial, 'axial_controller'),
                            (st.radial, 'radial_controller')):
                s.restart(st.cfg[node])

    fast, ref, n, _ = _both(tmp_path, ['default.yaml'], 0.3, at=(1500, 2500), action=action)
    assert fast.radial.compiled_steps == n + 1
    assert fast.radial.law.axes[0].G == ref.radial.law.axes[0].G


def test_a_live_halt_is_the_stations(tmp_path):
    """fault.stop_at set live (the controller node's post-set writes it on the station)
    at step 500: the compiled radial controller halts at 0.1 s as the Python one does."""
    def action(st):
        st.radial.stop_at = 0.1
    fast, ref, n, _ = _both(tmp_path, ['default.yaml'], 0.2, at=(500,), action=action)
    assert ref.radial.stopped and fast.radial.stopped
    assert fast.radial.compiled_steps == 1000      # steps 0..999, then the halt


@pytest.mark.parametrize('safe', [True, False])
def test_a_commissioning_sweep_is_the_stations(tmp_path, safe):
    """config/commissioning.yaml, the radial controller's sweep in its compiled step: the
    stepped sine and its messages; without the computed amplitudes its guard stops it
    at 1 kHz (here its second frequency), a step the station takes, and the steps after
    it are compiled again."""
    fast, ref, n, msgs = _both(tmp_path, ['commissioning.yaml'], 0.8, radial_controller={
        'injection.safe': safe, 'injection.frequencies': [100.0, 1000.0]})
    assert len(msgs['/amb/injection']) > 1000
    stopped = [x for x in ref.notes if 'the sweep stopped itself' in x]
    assert len(stopped) == (0 if safe else 1)
    assert fast.radial.compiled_steps == n + 1 - len(stopped)
    assert fast.radial.injection_stop == ref.radial.injection_stop
