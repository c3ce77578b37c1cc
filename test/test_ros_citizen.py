"""ROS conventions: namespaces, params files under a namespace, ros2-param-dump round
trips, a restarted plant, many SIGINTs mid-flow, a second stack refused, a full disk."""
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
import yaml
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.node import Node

from amb_ros.bag import read_bag, step_series
from amb_ros.nodes.executor import make_executor
from rclpy.parameter import parameter_value_to_python as value_of
from amb_ros.cli.run import InProcessStack
from amb_ros.stack import load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')


def amb_run(*args, timeout=300, **kw):
    return subprocess.Popen([sys.executable, '-m', 'amb_ros.cli.run', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def states(bag, dt=1e-4):
    d = read_bag(str(bag), ['amb/rotor/state'])['amb/rotor/state']
    return step_series(d, 'position', dt, 6)[2]


def test_two_namespaced_stacks_on_one_domain_equal_two_lone_runs(tmp_path):
    procs = [amb_run('--duration', '0.15', '--quiet', '--namespace', ns, '--out',
                     str(tmp_path / ns), '--record', str(tmp_path / (ns + '.bag')))
             for ns in ('rig1', 'rig2')]
    outs = [p.communicate(timeout=300) for p in procs]
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err
    meta = (tmp_path / 'rig1.bag' / 'metadata.yaml').read_text()
    assert '/rig1/amb/rotor/state' in meta and 'ros_distro: jazzy' in meta
    cfg = load_stack(DEFAULT)
    cfg['plant']['duration'] = 0.15
    st = InProcessStack(cfg, tmp_path / 'lone.bag', monitor=True)
    try:
        assert st.spin_until(lambda: st.plant.finished, 120)
        st.drain()
    finally:
        st.close()
    lone = states(tmp_path / 'lone.bag')
    assert len(lone) == 1501
    for ns in ('rig1', 'rig2'):
        np.testing.assert_array_equal(states(tmp_path / (ns + '.bag')), lone)


def test_a_second_stack_in_the_same_namespace_is_refused(tmp_path):
    from amb_ros.cli.run import other_publishers
    first = amb_run('--duration', '30', '--quiet', '--no-record', '--out', str(tmp_path / 'a'))
    try:
        t_end = time.monotonic() + 60              # until the first stack is on the graph
        while time.monotonic() < t_end and not other_publishers('/', 0.5):
            time.sleep(0.2)
        time.sleep(1.0)
        # a generous discovery wait: CI runs this on a loaded 2-core machine
        r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--duration', '0.1', '--out',
                            str(tmp_path / 'b')], capture_output=True, text=True, timeout=60,
                           env=dict(os.environ, AMB_DISCOVERY_WAIT='5'))
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        # on one machine the first's lock answers at once (cli.run.namespace.lock_namespace)
        assert len(lines) == 1 and lines[0] == (
            'amb-run: another amb-run stack (pid %d) runs in namespace / on ROS domain %s on '
            'this machine; stop it, or run this stack with its own --namespace' % (
                first.pid, os.environ['ROS_DOMAIN_ID'])), lines
        assert not (tmp_path / 'b').exists()             # nothing created
    finally:
        first.send_signal(signal.SIGINT)
        out, err = first.communicate(timeout=60)
    assert first.returncode == 130 and 'Traceback' not in err


@pytest.mark.parametrize('mode', [[], ['--processes']])
def test_a_hand_started_publisher_on_the_topics_is_refused_and_nothing_is_kept(tmp_path,
                                                                                mode):
    """A node of this process (no amb-run stack: no lock, no claim) publishes on the
    state topic of namespace /intruded: amb-run there is refused in one line naming the
    topic and the node, exit 2, no run folder and no bag. In one process the look goes
    on beside the stack's build and holds its step 0 (cli.run.namespace.Probe: its own
    publishers told by their GIDs); with --processes before the children start."""
    from sensor_msgs.msg import JointState

    from amb_ros.nodes.base import QOS
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = Node('intruder', namespace='intruded', context=ctx)
        node.create_publisher(JointState, 'amb/rotor/state', QOS)
        r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', *mode, '--duration', '0.3',
                            '--namespace', 'intruded', '--quiet', '--out', str(tmp_path / 'o'),
                            '--record', str(tmp_path / 'bag')], capture_output=True,
                           text=True, timeout=300,
                           # the look ends when it finds one: a long wait costs nothing here
                           env=dict(os.environ, AMB_DISCOVERY_WAIT='5'))
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    lines = r.stderr.strip().splitlines()
    # (in one process the stack's nodes had started and logged their start)
    assert r.returncode == 2 and 'Traceback' not in r.stderr, r.stdout + r.stderr
    assert len(lines) == 1 or not mode and all('] [intruded.' in ln for ln in lines[:-1]), lines
    assert lines[-1].startswith("amb-run: another publisher is already on this stack's topics "
                               'in namespace /intruded: /intruded/amb/rotor/state (nodes '
                               '/intruded/intruder)'), lines
    assert not (tmp_path / 'bag').exists()
    assert not any((tmp_path / 'o').iterdir()) if (tmp_path / 'o').exists() else True


@pytest.mark.parametrize('mode, gap', [(['--processes'], None), ([], 0.3)])
def test_of_two_stacks_started_close_together_the_later_is_refused(tmp_path, mode, gap):
    """A stack claims its namespace from its first second (cli.run.namespace.Claim), before any of
    its nodes is up (--processes takes seconds to start its children): a second stack
    started ``gap`` s later (None: as soon as the first is past its checks and starts its
    children) is refused in one line (exit 2, nothing created), while the first lifts off
    and steps on untouched (stopped by SIGINT at 0.3 s of sim time: exit 130, no fault,
    lifted off and clear of the backup bearing). (Both used to end in a lockstep fault.)"""
    import threading
    first = amb_run(*mode, '--duration', '30', '--out', str(tmp_path / 'a'))
    lines_a, err_a = [], []
    readers = [threading.Thread(target=lambda f=f, into=into: into.extend(iter(f.readline, '')),
                                daemon=True)
               for f, into in ((first.stdout, lines_a), (first.stderr, err_a))]
    for th in readers:
        th.start()

    def sim_time():                          # the first stack's progress lines
        ts = [float(m.group(1)) for m in (re.search(r't = +([0-9.]+) /', ln)
                                          for ln in list(lines_a)) if m]
        return max(ts, default=0.0)
    try:
        from amb_ros.cli.run.namespace import lock_path
        lock = lock_path('/')

        def claimed():                       # the first holds the namespace (its lock)
            try:
                with open(lock) as f:
                    return f.read().strip() == str(first.pid)
            except OSError:
                return False
        # later: after the first claimed the namespace (a start 0.3 s after the first's
        # process alone may overtake its imports on a loaded machine); with gap None
        # after its checks too (its run folder). A guard against a hang, not a budget.
        t_end = time.monotonic() + 600
        while not (claimed() and (gap is not None or (tmp_path / 'a').exists())) and \
                first.poll() is None and time.monotonic() < t_end:
            time.sleep(0.02)
        time.sleep(gap or 0.0)
        # the default discovery wait (1.5 s): the first's children are not up by then
        env = {k: v for k, v in os.environ.items() if k != 'AMB_DISCOVERY_WAIT'}
        r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', *mode, '--duration', '0.3',
                            '--quiet', '--no-record', '--out', str(tmp_path / 'b')],
                           capture_output=True, text=True, timeout=300, env=env)
        t_end = time.monotonic() + 300       # the first lifts off and steps on
        while first.poll() is None and sim_time() < 0.3 and time.monotonic() < t_end:
            time.sleep(0.1)
        assert first.poll() is None, 'the first stack ended'
        first.send_signal(signal.SIGINT)
        first.wait(timeout=120)
        for th in readers:
            th.join(timeout=30)
    finally:
        if first.poll() is None:
            first.kill()
    out, err = ''.join(lines_a), ''.join(err_a)
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('amb-run: another ') and \
        '--namespace' in lines[0], lines
    assert not (tmp_path / 'b').exists()
    assert first.returncode == 130, out[-2000:] + err[-2000:]
    assert 'Traceback' not in err and 'lockstep fault' not in out + err, err[-2000:]
    assert re.search(r'lift-off +0\.0', out) and 'clear after lift-off' in out, out[-2000:]


def test_a_claim_in_the_domain_names_the_earlier_stack_to_the_later_one():
    """Across machines no lock is shared: each stack's TRANSIENT_LOCAL claim on
    amb/stack/claim tells a later one (in the same namespace, on any of the same nodes)
    that it came first; the earlier one sees no earlier claim; other nodes or another
    namespace do not conflict."""
    from amb_ros.cli.run.namespace import Claim
    a = Claim('/', ['plant', 'sensors'])
    b = c = d = None
    try:
        time.sleep(0.01)
        b = Claim('/', ['sensors', 'monitor'])
        c = Claim('/', ['axial_controller'])             # no node of a's or b's
        d = Claim('/rig9', ['plant'])                    # another namespace
        t_end = time.monotonic() + 60
        while not b.earlier(0.1) and time.monotonic() < t_end:
            pass                                         # until discovery delivered it
        assert b.earlier() == [a.me]
        assert a.earlier() == []
        assert c.earlier() == [] and d.earlier() == []
        assert a.me < b.me
    finally:
        for x in (a, b, c, d):
            if x is not None:
                x.close()


def test_the_start_probe_counts_a_namesake_node_as_another_stack():
    """Before its own nodes exist, amb-run must see a node named like one of its own
    (another stack's /plant) as foreign, whether or not its name has arrived yet; a
    running stack's monitor allows the namesake owner (CI once raced on this)."""
    from sensor_msgs.msg import JointState

    from amb_ros.nodes.graph import UNKNOWN, foreign_publishers
    ctx_a, ctx_b = rclpy.Context(), rclpy.Context()
    rclpy.init(context=ctx_a)
    rclpy.init(context=ctx_b)
    try:
        other = Node('plant', context=ctx_a)
        other.create_publisher(JointState, 'amb/rotor/state', 10)
        probe = Node('probe', context=ctx_b)
        t_end = time.monotonic() + 30          # until the name is known, not only the topic
        while time.monotonic() < t_end and not any(
                '/plant' == w for _, w in foreign_publishers(probe, ours={})):
            time.sleep(0.05)
        assert ('/amb/rotor/state', '/plant') in foreign_publishers(probe, ours={})
        assert not [f for f in foreign_publishers(probe) if UNKNOWN not in f[1]]
    finally:
        rclpy.try_shutdown(context=ctx_a)
        rclpy.try_shutdown(context=ctx_b)


@pytest.mark.parametrize('args,beside', [
    ([], True), (['--namespace', 'rig2', '--no-record'], True),
    (['--processes'], False), (['--nodes', 'plant,recorder'], False),
    (['--engine', 'core'], False), (['--faults', 'config/faults'], False),
    (['--namespace', '2bad'], False)])
def test_the_look_beside_the_build_is_told_from_the_command_line_alone(args, beside,
                                                                      monkeypatch):
    """amb-run starts its look for another stack (namespace.Probe) before it reads the
    configs when it will build a whole stack in this process; any other command line
    looks before anything starts (or is refused by ``configure``: no look at all)."""
    from amb_ros.cli.run.cli import early_probe, parse_args
    from amb_ros.cli.run.namespace import Probe
    monkeypatch.setenv('AMB_DISCOVERY_WAIT', '0.1')
    for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'FASTRTPS_DEFAULT_PROFILES_FILE'):
        monkeypatch.setenv(k, os.environ.get(k, ''))    # what amb-run sets is undone after
        if not os.environ[k]:
            monkeypatch.delenv(k)
    probe = early_probe(parse_args(args))
    try:
        assert isinstance(probe, Probe) == beside
    finally:
        if probe is not None:
            probe.close()
    monkeypatch.setenv('AMB_DISCOVERY_WAIT', 'soon')       # configure says so, in one line
    assert early_probe(parse_args(args)) is None


def _node(ctx, args):
    """A plant node as `ros2 run amb_ros plant --ros-args ARGS` makes it."""
    from amb_ros.nodes.plant import Plant
    rclpy.init(context=ctx, args=['plant', '--ros-args'] + args)
    return Plant(context=ctx)


def test_the_params_file_applies_under_a_namespace(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters: {dt: 2.0e-4}\n'
                    '/**/plant:\n  ros__parameters: {duration: 0.7, substeps: 3}\n')
    ctx = rclpy.Context()
    try:
        n = _node(ctx, ['-r', '__ns:=/amb2', '--params-file', str(path)])
        assert n.get_fully_qualified_name() == '/amb2/plant'
        assert (n.params['duration'], n.params['substeps'], n.params['dt']) == (0.7, 3, 2e-4)
        assert n.pub_state.topic_name == '/amb2/amb/rotor/state'
        assert n.pub_clock.topic_name == '/amb2/clock'
        n.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def dump(node_fqn, ctx):
    """What `ros2 param dump <node>` prints: every parameter through the node's own
    services, nested by dots (as ros2param's dump verb writes it)."""
    cli = Node('dumper', context=ctx)
    ex = make_executor(ctx)
    ex.add_node(cli)
    lp = cli.create_client(ListParameters, node_fqn + '/list_parameters')
    gp = cli.create_client(GetParameters, node_fqn + '/get_parameters')

    def call(client, req):
        assert client.wait_for_service(timeout_sec=10)
        fut = client.call_async(req)
        t_end = time.monotonic() + 10
        while not fut.done() and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        return fut.result()
    names = sorted(call(lp, ListParameters.Request()).result.names)
    values = call(gp, GetParameters.Request(names=names)).values
    tree = {}
    for name, v in zip(names, values):
        d = tree
        parts = name.split('.')
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value_of(v)
    cli.destroy_node()
    return {node_fqn: {'ros__parameters': tree}}


def test_a_dumped_params_file_round_trips_unchanged(tmp_path):
    cfg = load_stack(DEFAULT)
    cfg['plant']['duration'] = 0.0
    st = InProcessStack(cfg, None, monitor=False, namespace='/rig3')
    try:
        ctl = st.nodes['radial_controller']
        from rclpy.parameter import Parameter
        assert ctl.set_parameters([Parameter('cascade.Kp', value=1100000)])[0].successful
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        try:
            import threading
            stop = threading.Event()
            th = threading.Thread(target=lambda: [st.spin_once(0.02) for _ in iter(
                lambda: stop.is_set(), True)])
            th.start()
            try:
                doc = dump('/rig3/radial_controller', ctx)
            finally:
                stop.set()
                th.join()
        finally:
            rclpy.try_shutdown(context=ctx)
        text = yaml.safe_dump(doc)
        assert 'start_type_description_service' in text and 'use_sim_time' in text
        path = tmp_path / 'dump.yaml'
        path.write_text(text)
        before = dict(ctl.params)
    finally:
        st.close()
    # fed back unchanged: to a node (rcl parses it) and to amb-run's loader
    from amb_ros.nodes.controller import RadialController
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=['x', '--ros-args', '-r', '__ns:=/rig3', '--params-file',
                                  str(path)])
    try:
        n = RadialController(context=ctx)
        assert n.params == before and n.params['cascade.Kp'] == 1.1e6
        assert n.get_parameter('cascade.Kp').type_ == Parameter.Type.DOUBLE
        n.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    assert load_stack(str(path))['radial_controller']['cascade.Kp'] == 1.1e6


def test_a_restarted_plant_is_followed(tmp_path):
    """The plant node is replaced mid-run (time goes back to 0): the controllers,
    sensors and monitor reset and the new run is the same as a fresh one."""

    from amb_ros.nodes.base import overrides
    from amb_ros.nodes.plant import Plant
    cfg = load_stack(DEFAULT)
    cfg['plant']['duration'] = 0.05
    st = InProcessStack(cfg, None, monitor=True)
    try:
        assert st.spin_until(lambda: st.plant.finished, 60) and st.plant.fault is None
        first = st.plant.final()['positions']
        old = st.nodes.pop('plant')
        st.ex.remove_node(old)
        old.destroy_node()
        # the listeners the stack's own plant waited for (the sensors; the monitor too
        # when it listens through DDS and not the in-process bus)
        vals = dict(cfg['plant'], min_subscribers=old.min_subs, start_settle=0.2)
        new = Plant(context=st.ctx, parameter_overrides=overrides(vals))
        st.nodes['plant'] = new
        st.ex.add_node(new)
        assert st.spin_until(lambda: new.finished, 60)
        assert new.fault is None, new.fault
        assert new.final()['positions'] == first          # the same run again, to the bit
        ctl = st.nodes['radial_controller']
        assert st.spin_until(lambda: ctl.gate.last == new.k * new.dt_ns, 5)
        assert st.nodes['monitor'].stats.steps > 0
    finally:
        st.close()


def test_twenty_sigints_of_nodes_mid_flow_give_no_traceback(tmp_path):
    """Four --processes runs, two at a time in namespaces of their own; in each, SIGINT
    reaches all five nodes at once while data flows (20 SIGINTs), 0 to 0.9 s after the
    monitor's first report: every node stops quietly, rc 0."""
    def interrupt(runs, p, after):
        # data flows once the monitor reports (every node is up and stepping: a node
        # still importing ends quietly too, test_entry); then ``after`` s more
        t_end = time.monotonic() + 120
        while time.monotonic() < t_end:
            logs = list(runs.glob('*/monitor.log'))
            if logs and ']: t=' in logs[0].read_text():
                break
            time.sleep(0.1)
        time.sleep(after)
        pids = subprocess.run(['pgrep', '-f', 'amb_ros.entry.*%s' % runs],
                              capture_output=True, text=True).stdout.split()
        assert len(pids) == 5, pids
        for pid in pids:
            os.kill(int(pid), signal.SIGINT)
        p.communicate(timeout=60)

    for pair in ((0, 1), (2, 3)):
        started = []
        try:
            for i in pair:
                runs = tmp_path / ('runs%d' % i)
                started.append((i, runs, amb_run(
                    '--duration', '60', '--processes', '--quiet', '--no-record', '--namespace',
                    'sig%d' % i, '--out', str(runs))))
            for i, runs, p in started:
                interrupt(runs, p, 0.3 * i)
        finally:
            for _, _, p in started:
                if p.poll() is None:
                    p.kill()
        for _, runs, _ in started:
            for log in runs.glob('*/*.log'):
                text = log.read_text()
                assert 'Traceback' not in text and 'context is invalid' not in text, (log, text)
                assert 'stopped by signal 2' in text, (log, text[-500:])


@pytest.mark.skipif(os.geteuid() != 0 and shutil.which('unshare') is None,
                    reason='needs root or unshare to mount a small tmpfs')
@pytest.mark.parametrize('mode', [[], ['--processes'], ['--engine', 'core'],
                                  ['--no-record']])
def test_a_disk_too_small_to_start_on_is_one_line_before_anything_starts(tmp_path, mode):
    """The run folder (and the bag) on a 200 kB tmpfs: refused before anything is created,
    one line naming the place, the free and the needed bytes, exit 2: in one process,
    with --processes, with the core engine, and without a bag (the run folder's 256 kB
    alone do not fit)."""
    mnt = tmp_path / 'small'
    mnt.mkdir()
    script = ('mount -t tmpfs -o size=200k tmpfs %s && %s -m amb_ros.cli.run --duration 0.05 '
              '--quiet --out %s/runs %s; rc=$?; ls -A %s; exit $rc' % (
                  mnt, sys.executable, mnt, ' '.join(mode), mnt))
    cmd = ['unshare', '-m', 'sh', '-c', script] if os.geteuid() == 0 else \
        ['unshare', '-rm', 'sh', '-c', script]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stdout + r.stderr
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1 and 'Traceback' not in err, err
    assert err.startswith('amb-run: no room for the run on %s: ' % mnt), err
    free, need = map(int, re.search(r': (\d+) bytes free, (\d+) needed', err).groups())
    assert free < need and free <= 200 * 1024
    assert r.stdout.strip() == ''          # the tmpfs was left empty: nothing created


@pytest.mark.skipif(os.geteuid() != 0 and shutil.which('unshare') is None,
                    reason='needs root or unshare to mount a small tmpfs')
@pytest.mark.parametrize('engine', ['graph', 'core'])
def test_a_full_disk_gives_a_readable_partial_bag_and_a_named_fault(tmp_path, engine):
    """The run folder on a 6 MiB tmpfs: the bag fills it, the run ends with the named
    fault (exit 1), and the bag opens up to its last complete message; the core engine
    (its compiled steps recorded in blocks) stops there too."""
    mnt = tmp_path / 'small'
    mnt.mkdir()
    out = tmp_path / 'copy'
    script = ('mount -t tmpfs -o size=6m tmpfs %s && %s -m amb_ros.cli.run --engine %s '
              '--duration 30 --quiet --out %s/runs --record %s/bag; rc=$?; cp -r %s %s; '
              'exit $rc' % (
                  mnt, sys.executable, engine, mnt, mnt, mnt, out))
    cmd = ['unshare', '-m', 'sh', '-c', script] if os.geteuid() == 0 else \
        ['unshare', '-rm', 'sh', '-c', script]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stdout + r.stderr
    assert 'writing the bag' in r.stderr and 'No space left' in r.stderr
    # said before the start: the bag expected for 30 s does not fit in 6 MiB
    assert re.search(r'amb-run: warning: the bag of this run is expected to take [\d.]+ MB, '
                     r'\S+ has [\d.]+ MB free', r.stderr), r.stderr
    assert 'recorder fault: ' in r.stderr or engine == 'core'
    assert 'Traceback' not in r.stderr
    X = states(out / 'bag')
    assert len(X) > 1000 and np.all(np.isfinite(X))
    assert (out / 'bag' / 'metadata.yaml').exists()
    assert not (out / 'bag' / '.space-reserve').exists()


@pytest.mark.parametrize('names', [['monitor'], ['']])
def test_a_foreign_reader_there_first_does_not_open_the_plant_s_gate(names):
    """A reader of the state that is not the stack's (a ``ros2 topic echo``, a forger's)
    subscribed before the plant starts: with ``listener_nodes`` (what amb-run
    --processes passes) the plant counts no listener until the named node subscribed
    too, so the recorder never misses its first steps; without names (a hand-started
    stack with ``ros2 bag record``) any subscription counts, as documented."""
    from sensor_msgs.msg import JointState

    from amb_ros.nodes.base import QOS, overrides
    from amb_ros.nodes.plant import Plant
    cfg = load_stack(DEFAULT)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        ns = ['--ros-args', '-r', '__ns:=/gate']
        plant = Plant(context=ctx, parameter_overrides=overrides(
            dict(cfg['plant'], min_subscribers=1, listener_nodes=names)), cli_args=ns)
        echo = Node('echo', context=ctx, cli_args=ns)
        echo.create_subscription(JointState, 'amb/rotor/state', lambda m: None, QOS)
        ex = make_executor(ctx)
        for n in (plant, echo):
            ex.add_node(n)

        def spin_until(cond):
            t_end = time.monotonic() + 600          # a guard against a hang
            while not cond() and time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.05)
            return cond()
        assert spin_until(lambda: plant.pub_state.get_subscription_count() == 1)
        if names == ['']:
            assert plant.listeners() == 1
            return
        t = time.monotonic() + 1.0
        while time.monotonic() < t:                  # the foreign reader alone: no
            ex.spin_once(timeout_sec=0.05)
            assert plant.listeners() == 0
        mon = Node('monitor', context=ctx, cli_args=ns)
        mon.create_subscription(JointState, 'amb/rotor/state', lambda m: None, QOS)
        ex.add_node(mon)
        assert spin_until(lambda: plant.listeners() == 2)
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('gids, refused', [([], True), ([None], False)])
def test_the_look_beside_the_build_tells_its_own_by_gid_or_else_by_name(gids, refused,
                                                                        monkeypatch):
    """A node named ``plant`` (not this stack's) publishes the state in /lookalike: told by
    GIDs (none of them ours) it is another stack's; where a GID of ours could not be had
    (``None``) the look falls back to the names, and a node of the owner's name passes."""
    from sensor_msgs.msg import JointState

    from amb_ros.cli.run.namespace import Probe
    from amb_ros.nodes.base import QOS
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = Node('plant', namespace='lookalike', context=ctx)
        node.create_publisher(JointState, 'amb/rotor/state', QOS)
        # the look ends early when it finds one; passing one by name takes the whole wait
        monkeypatch.setenv('AMB_DISCOVERY_WAIT', '5' if refused else '2')
        probe = Probe('/lookalike')
        assert probe.held()                         # nothing judged before own()
        probe.own(gids)
        probe._thread.join(60)
        assert probe.done()
        assert (probe.found == [('/lookalike/amb/rotor/state', '/lookalike/plant')]) == refused
        assert probe.held() == refused and (refused or probe.found == []), probe.found
        probe.close()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
