"""The node graph on the real rclpy: in-process stacks (private Context, one
executor), the entry script, bags read back with rosbags."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from amb_ros.engine.simulate import run_loop
from amb_ros.bag import joint_arrays, read_bag, step_series
from amb_ros.cli.run import InProcessStack
from amb_ros.stack import build_law, build_plant, build_sensors, load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')
VORONKOV = os.path.join(HERE, '..', 'config', 'voronkov_1991.yaml')


def config(path=DEFAULT, duration=0.3, **plant):
    cfg = load_stack(path)
    cfg['plant']['duration'] = duration
    cfg['plant'].update(plant)
    return cfg


def run_stack(cfg, bag=None, monitor=True, timeout=120):
    st = InProcessStack(cfg, bag, monitor)
    try:
        assert st.spin_until(lambda: st.plant.finished, timeout), 'stack did not finish'
        st.drain()
        return st.plant.k, st.plant.fault
    finally:
        st.close()


def positions(bag):
    t, _, X = joint_arrays(read_bag(str(bag), ['amb/rotor/state'])['amb/rotor/state'],
                           'position')
    return t, X


def core(cfg, steps):
    pl, s0 = build_plant(cfg['plant'])
    out = run_loop(pl, build_sensors(cfg['sensors']), build_law(cfg['axial_controller'], True),
                   build_law(cfg['radial_controller'], False), s0, cfg['plant']['dt'], steps,
                   cfg['plant']['substeps'], theta_index=20 if pl.n_states == 21 else None)
    return out['positions']


def test_default_scenario_lifts_off_and_levitates(tmp_path):
    cfg = config(duration=0.4)
    k, fault = run_stack(cfg, tmp_path / 'bag')
    assert fault is None and k == 4000
    t, X = positions(tmp_path / 'bag')
    c = cfg['plant']['touchdown.radial_clearance']
    rA = np.hypot(X[:, 1], X[:, 2])
    assert rA[0] == pytest.approx(c)                 # resting on the backup bearing
    from amb_ros.stack import radial_setpoints
    sp = radial_setpoints(cfg['radial_controller'])
    k_lift = np.argmax(rA < 0.99 * c)
    assert 0 < t[k_lift] < 0.05                       # lifted within 50 ms
    assert np.all(rA[k_lift:] < 0.99 * c)             # and never back
    assert np.max(np.abs(X[-500:, 1:5] - sp)) < 0.5e-6  # held at the offset to 0.5 um


def test_graph_equals_core_loop_and_runs_are_deterministic(tmp_path):
    """The node graph reproduces the core sampled-data loop, and twice the same."""
    cfg = config(duration=0.25)
    run_stack(cfg, tmp_path / 'a', monitor=False)
    run_stack(cfg, tmp_path / 'b', monitor=False)
    _, Xa = positions(tmp_path / 'a')
    _, Xb = positions(tmp_path / 'b')
    assert np.array_equal(Xa, Xb)
    ref = core(cfg, 2500)
    np.testing.assert_allclose(Xa[:, :5], ref, rtol=0, atol=1e-15)


def test_voronkov_1991_through_the_graph_equals_the_core_simulation(tmp_path):
    cfg = config(VORONKOV, duration=4.0)
    run_stack(cfg, tmp_path / 'bag', monitor=False)
    t, X = positions(tmp_path / 'bag')
    ref = core(cfg, 4000)
    assert len(X) == 4001
    assert np.max(np.abs(X[:, :5] - ref)) <= 1e-9 * np.max(np.abs(ref))
    # and it is the paper's experiment: the saturated translation transient from node 1
    from amb_ros.analysis.voronkov_nonlinear import simulate_full
    x0 = build_plant(cfg['plant'])[1][:6]            # plane x of the start near node 1
    _, Xc, _ = simulate_full(x0, 3.0, 0.4, 2.0, 10.0, 4.0, 1e-3)
    assert np.max(np.abs(X[:, 1] - Xc[:, 0, 0])) < 0.02 * np.max(np.abs(Xc[:, 0, 0]))


def test_bag_has_one_message_per_step_per_topic_and_no_gap(tmp_path):
    cfg = config(duration=0.2, clock_every=1)
    run_stack(cfg, tmp_path / 'bag')
    data = read_bag(str(tmp_path / 'bag'))
    for topic in ('clock', 'amb/rotor/state', 'amb/coil/current', 'amb/sensor/position',
                  'amb/sensor/current', 'amb/axial/voltage', 'amb/radial/voltage'):
        stamps = np.array([s for s, _ in data[topic]])
        assert len(stamps) == 2001, topic            # steps 0..2000, each once
        assert stamps[0] == 0 and np.all(np.diff(stamps) == 100_000), topic
    diag = data['diagnostics']
    names = {s.name for _, m in diag for s in m.status}
    assert {'amb_ros/levitation', 'amb_ros/orbit', 'amb_ros/lockstep', 'amb_ros/plant'} <= names


def test_live_gain_change_takes_effect_and_unstable_one_is_refused():
    from rclpy.parameter import Parameter
    cfg = config(duration=0.0)
    st = InProcessStack(cfg, None, monitor=False)
    try:
        ctl = st.nodes['radial_controller']
        kp = ctl.law.axes[0].gains.Kp
        ok = ctl.set_parameters([Parameter('cascade.Kp', value=1.1 * kp)])[0]
        assert ok.successful and ctl.law.axes[0].gains.Kp == pytest.approx(1.1 * kp)
        assert ctl.get_parameter('cascade.Kp').value == pytest.approx(1.1 * kp)
        bad = ctl.set_parameters([Parameter('cascade.Kdd', value=40.0)])[0]
        assert not bad.successful and 'spectral radius' in bad.reason
        assert bad.reason.startswith('/radial_controller: cascade.Kdd = 40')
        assert ctl.law.axes[0].gains.Kdd == pytest.approx(cfg['radial_controller']['cascade.Kdd'])
        neg = ctl.set_parameters([Parameter('cascade.Ki', value=-1.0)])[0]
        assert not neg.successful and neg.reason.startswith(
            '/radial_controller: cascade.Ki = -1.0 is out of range: allowed [0, ')
        ro = ctl.set_parameters([Parameter('law', value='pid')])[0]
        assert not ro.successful                            # read-only
        ro = ctl.set_parameters([Parameter('kernel', value='python')])[0]
        assert not ro.successful                            # read-only: the step is fixed
        assert ctl.st.compiled
        # the plant runs on with the new gain
        st.plant.n_end = 500
        assert st.spin_until(lambda: st.plant.finished, 60)
    finally:
        st.close()


def test_missing_controller_is_a_fault_within_the_timeout():
    cfg = config(duration=1.0)
    st = InProcessStack(cfg, None, monitor=False,
                        only=['sensors', 'axial_controller', 'plant'],
                        extra={'plant': {'startup_timeout': 1.0, 'lockstep_timeout': 0.5}})
    try:
        assert st.spin_until(lambda: st.plant.finished, 60)      # a guard, not a budget
        f = st.plant.fault
        assert f.startswith('start-up fault: within 1 s') and 'radial_controller' in f, f
        assert 'axial' not in f
    finally:
        st.close()


def _amb_run(*args, timeout=300):
    return subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize('yaml_text, words', [
    ('/**:\n  ros__parameters:\n    rotor: {masss: 3.0}\n', ["'rotor.masss'", 'rotor.mass']),
    ('/**:\n  ros__parameters:\n    rotor: {mass: heavy}\n', ['rotor.mass', 'wrong type',
                                                               'float']),
    ('/**:\n  ros__parameters:\n    rotor: {mass: -1.0}\n', ['rotor.mass = -1.0',
                                                              'allowed (0, 100000]']),
    ('/**:\n  ros__parameters:\n    touchdown: {radial_clearance: 1.0e-3}\n',
     ['radial_clearance', '< the radial air gap']),
    ('/**:\n  ros__parameters:\n    rotor: [1, 2\n', ['malformed YAML', 'line']),
    ('plantt:\n  ros__parameters: {duration: 1.0}\n', ["unknown node 'plantt'"]),
    ('/**:\n  ros__parameters: {substeps: 2}\n', ["'substeps' is a parameter of plant",
                                                  'plant: ros__parameters']),
    (None, ['no such config file']),
    ('radial_controller:\n  ros__parameters:\n    cascade: {Kdd: 40.0}\n',
     ['radial_controller.cascade gains', 'spectral radius']),
    ('/**:\n  ros__parameters: {model: voronkov_linear, voronkov: {beta0: 0.8}}\n'
     'axial_controller:\n  ros__parameters: {law: voronkov}\n'
     'radial_controller:\n  ros__parameters: {law: voronkov}\n',
     ['voronkov.beta0 = 0.8', 'allowed > 1 (the axial law: one input)']),
])
def test_bad_config_is_one_line_and_exit_2(tmp_path, yaml_text, words):
    path = tmp_path / 'c.yaml'
    if yaml_text is not None:
        path.write_text(yaml_text)
    r = _amb_run('--config', str(path), '--duration', '0.1', '--out', str(tmp_path / 'runs'))
    assert r.returncode == 2, r.stderr
    assert 'Traceback' not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    for w in words:
        assert w in r.stderr
    assert not (tmp_path / 'runs').exists()             # nothing half-made


@pytest.mark.parametrize('how', ['--duration', 'duration:'])
def test_a_duration_shorter_than_one_step_is_refused_before_anything_starts(tmp_path, how):
    """No run of zero steps that ends FAILED: exit 2, one line naming the allowed
    range, no run folder, with the bag or without."""
    args = ['--out', str(tmp_path / 'runs')]
    if how == '--duration':
        args += ['--duration', '1e-9']
        word = '--duration = 1e-09 is out of range: allowed [0.0001, 1e6] s'
    else:
        cfg = tmp_path / 'short.yaml'
        cfg.write_text('/**/plant:\n  ros__parameters: {duration: 1.0e-9}\n')
        args += ['--config', str(cfg)]
        word = 'plant.duration = 1e-09 is out of range: allowed 0 (no end, with --duration) ' \
            'or [0.0001, 1e6] s'
    for extra in ([], ['--no-record']):
        r = _amb_run(*(args + extra))
        assert r.returncode == 2, r.stdout + r.stderr
        err = r.stderr.strip()
        assert word in err and len(err.splitlines()) == 1 and 'Traceback' not in err, err
        assert not (tmp_path / 'runs').exists()


def test_bad_command_line_values(tmp_path):
    r = _amb_run('--duration', '-1', '--out', str(tmp_path))
    assert r.returncode == 2 and '--duration' in r.stderr and 'Traceback' not in r.stderr
    r = _amb_run('--mode', 'fast')
    assert r.returncode == 2 and 'invalid choice' in r.stderr
    r = _amb_run('--no-plots', '--plots', str(tmp_path / 'p'), '--out', str(tmp_path / 'r'))
    assert r.returncode == 2 and '--plots DIR and --no-plots exclude each other' in r.stderr
    assert not (tmp_path / 'r').exists() and not (tmp_path / 'p').exists()


def test_one_process_and_process_per_node_give_the_same_trajectory(tmp_path):
    r = _amb_run('--duration', '0.2', '--processes', '--quiet', '--out', str(tmp_path / 'runs'),
                 '--record', str(tmp_path / 'multi'))
    assert r.returncode == 0, r.stdout + r.stderr
    # the summary states the bag's size and the size expected from the messages' sizes
    import json
    s = json.loads(next((tmp_path / 'runs').iterdir()).joinpath('summary.json').read_text())
    assert s['bag_bytes'] == sum(f.stat().st_size for f in (tmp_path / 'multi').iterdir())
    assert abs(s['bag_expected_bytes'] / s['bag_bytes'] - 1) < 0.05, s
    assert 'MB (%.1f MB expected)' % (s['bag_expected_bytes'] / 1e6) in r.stdout
    run_stack(config(duration=0.2), tmp_path / 'single')
    # per step: while it waits for an answer the plant re-publishes its step every
    # 0.25 s of wall time (a slow start of a child process), and the bag keeps every
    # message as received; a re-published step is the same step, never other values
    dt = config()['plant']['dt']
    (Xm, im), (Xs, is_) = (step_series(read_bag(str(tmp_path / b), ['amb/rotor/state'])[
        'amb/rotor/state'], 'position', dt)[2:] for b in ('multi', 'single'))
    for integ in (im, is_):
        assert integ['steps'] == 2001 and integ['missing_steps'] == 0, integ
        assert integ['conflicting'] == 0, integ
    assert np.array_equal(Xm, Xs)
    # the plant's step 0 waited for amb-run's word (nodes.plant.StartHold), given once the
    # recorder had matched every other child: each child's topic holds step 0 on
    multi = read_bag(str(tmp_path / 'multi'), ['amb/sensor/position', 'amb/axial/voltage',
                                               'amb/radial/voltage'])
    for topic, field in (('amb/sensor/position', 'position'), ('amb/axial/voltage', 'effort'),
                         ('amb/radial/voltage', 'effort')):
        t, _, _, integ = step_series(multi[topic], field, dt)
        assert t[0] == 0.0 and integ['steps'] == 2001 and integ['missing_steps'] == 0, (
            topic, integ)


def test_an_in_process_stack_s_step_0_waits_for_its_hold_from_the_plant_s_construction():
    """amb-run's look for another stack (cli.run.namespace.Probe) holds step 0 from the
    plant's first look, which its construction makes: nothing is published while it
    holds, and the run is the same once it lets go."""
    class Hold:
        on = True

        def held(self):
            return self.on
    hold = Hold()
    cfg = config(duration=0.01)
    st = InProcessStack(cfg, None, monitor=False, hold=hold)
    try:
        assert st.plant.hold is hold and st.plant.t_pub is None
        st.spin_until(lambda: st.plant.t_pub is not None, 1.0)    # held: not reached
        assert st.plant.t_pub is None and st.plant.k == 0 and not st.plant.started
        hold.on = False
        assert st.spin_until(lambda: st.plant.finished, 60)
        assert st.fault() is None and st.plant.k == 100
    finally:
        st.close()


def test_the_plant_s_start_hold_waits_for_a_line_and_an_end_of_file_holds_on():
    from amb_ros.nodes.plant import HOLD_ENV, StartHold
    assert not StartHold({}).held()                 # a plant started by hand: no hold
    r, w = os.pipe()
    try:
        hold = StartHold({HOLD_ENV: 'stdin'})
        hold.fd = r
        assert hold.held() and hold.held()           # nothing written yet
        os.write(w, b'go\n')
        assert not hold.held() and not hold.held()   # released for good
        r2, w2 = os.pipe()
        hold = StartHold({HOLD_ENV: 'stdin'})
        hold.fd = r2
        os.close(w2)                                 # amb-run gone without its word
        assert hold.held() and hold.eof and hold.held()
        os.close(r2)
    finally:
        os.close(r)
        os.close(w)


def _wait_for(pred, timeout):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(0.1)
    return False


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_the_run_and_closes_the_bag(tmp_path, sig):
    bag = tmp_path / 'bag'
    p = subprocess.Popen([sys.executable, '-m', 'amb_ros.cli.run', '--duration', '60', '--out',
                          str(tmp_path / 'runs'), '--record', str(bag)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # the signal once the run is stepping and recording (its first chunk written),
        # however long a slow machine takes to get there
        assert _wait_for(lambda: (bag / 'bag.mcap').exists() and
                         (bag / 'bag.mcap').stat().st_size > 200_000, 120)
        p.send_signal(sig)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 128 + sig, err
    assert 'Traceback' not in err and 'the bag is closed' in err
    t, X = positions(bag)                              # readable: metadata written
    assert len(t) > 100 and np.all(np.diff(t) > 0)


@pytest.mark.parametrize('node', ['plant', 'sensors', 'axial_controller', 'radial_controller',
                                  'monitor'])
def test_killed_node_is_named_and_the_bag_closed(tmp_path, node):
    """kill -9 of one child mid-run: a named failure in one wording, a contiguous bag,
    every other child stopped, and the summary counts what the bag holds (it stated
    fewer steps when the plant's last step was not known)."""
    import json
    bag = tmp_path / 'bag'
    runs = tmp_path / 'runs'
    p = subprocess.Popen([sys.executable, '-m', 'amb_ros.cli.run', '--duration', '60',
                          '--processes', '--out', str(runs), '--record', str(bag),
                          '--no-plots'],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_for(lambda: (bag / 'bag.mcap').exists() and
                         (bag / 'bag.mcap').stat().st_size > 200_000, 90)
        pids = subprocess.run(['pgrep', '-f', "start\\('%s'\\).*%s" % (node, runs)],
                              capture_output=True, text=True).stdout.split()
        assert pids
        os.kill(int(pids[0]), signal.SIGKILL)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 1
    assert 'node %s was killed by signal 9' % node in err, err
    assert 'Traceback' not in err
    t, X = positions(bag)
    # in step order, every step from the first to the last; a step the plant sent again
    # while it waited for the killed node's answer (every 0.25 s of wall time: a loaded
    # machine takes longer to stop) follows itself with the same values
    k = np.round(t / 1e-4).astype(np.int64)
    steps, first = np.unique(k, return_index=True)
    assert len(steps) > 10 and np.all(np.diff(k) >= 0), k
    assert np.array_equal(steps, np.arange(steps[0], steps[-1] + 1))
    assert np.array_equal(X, X[first][np.searchsorted(steps, k)])
    summary = json.loads(next(runs.iterdir()).joinpath('summary.json').read_text())
    assert summary['steps_recorded'] == len(steps), (summary['steps_recorded'], len(steps))
    left = subprocess.run(['pgrep', '-f', 'amb_ros.entry.*%s' % runs], capture_output=True,
                          text=True).stdout.split()
    assert left == []                                  # every child stopped


def test_the_nodes_of_a_killed_amb_run_end_with_it(tmp_path):
    """amb-run --processes killed by SIGKILL (no chance to stop its children): each node
    gets SIGTERM from the kernel (PR_SET_PDEATHSIG) and ends; none is left running."""
    runs = tmp_path / 'runs'
    p = subprocess.Popen([sys.executable, '-m', 'amb_ros.cli.run', '--duration', '60',
                          '--processes', '--no-record', '--out', str(runs)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    pattern = 'amb_ros.entry.*%s' % runs

    def children():
        return subprocess.run(['pgrep', '-f', pattern], capture_output=True,
                              text=True).stdout.split()
    try:
        assert _wait_for(lambda: len(children()) == 5, 120), children()
        p.kill()
        p.communicate(timeout=60)
        assert _wait_for(lambda: not children(), 60), children()
    finally:
        for pid in children():
            os.kill(int(pid), signal.SIGKILL)


def test_realtime_mode_runs_on_the_wall_clock_with_the_latest_commands(tmp_path):
    cfg = config(duration=0.1, mode='realtime', realtime_factor=0.1)
    t0 = time.monotonic()
    k, fault = run_stack(cfg, tmp_path / 'bag', monitor=False)
    wall = time.monotonic() - t0
    assert fault is None and k == 1000
    assert wall > 0.9                                 # 0.1 s simulated at 0.1x real time
    t, X = positions(tmp_path / 'bag')
    assert np.hypot(X[-1, 1], X[-1, 2]) < 0.9 * cfg['plant']['touchdown.radial_clearance']


def test_every_childs_death_is_said_in_one_wording():
    """The plant's death reads as any other node's (it read 'exited with code -9')."""
    from amb_ros.cli.run.processes import death
    assert death(-9) == 'was killed by signal 9'
    assert death(-15) == 'was killed by signal 15'
    assert death(3) == 'exited with code 3'
