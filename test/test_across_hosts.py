"""The node graph split over two hosts: two network namespaces joined by a veth link,
made by the test, DDS over the veth addresses (UDP only, not localhost, not shared
memory). amb-run --nodes on each side; the trajectory equals the one-process run's
exactly; a link cut mid-run is a named fault on both sides, nothing hangs.

Namespaces need root: without it these tests are skipped with that reason; as root
(CI on these machines) a namespace that cannot be made fails the test."""
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from amb_ros.bag import read_bag

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')

# skipped only without root; as root (CI here) a missing `ip` or a namespace that
# cannot be made fails the tests, so .ci/run cannot pass with them skipped
pytestmark = pytest.mark.skipif(os.geteuid() != 0, reason='network namespaces need root')


def _ip(*args):
    assert shutil.which('ip'), 'iproute2 (ip) is needed to make the network namespaces'
    subprocess.run(['ip'] + list(args), check=True, capture_output=True, timeout=20)


@pytest.fixture
def hosts():
    """Two namespaces (two 'hosts'), a veth between them, 10.x.y.1 and .2/24; removed
    afterwards with everything in them."""
    tag = '%d' % (os.getpid() % 10000)
    a, b = 'amba' + tag, 'ambb' + tag
    net = '10.%d.%d' % (100 + os.getpid() % 100, (os.getpid() // 100) % 250)
    made = []
    try:
        for ns in (a, b):
            _ip('netns', 'add', ns)
            made.append(ns)
        _ip('link', 'add', 'va' + tag, 'type', 'veth', 'peer', 'name', 'vb' + tag)
        for ns, dev, addr in ((a, 'va' + tag, net + '.1'), (b, 'vb' + tag, net + '.2')):
            _ip('link', 'set', dev, 'netns', ns)
            _ip('-n', ns, 'addr', 'add', addr + '/24', 'dev', dev)
            _ip('-n', ns, 'link', 'set', dev, 'up')
            _ip('-n', ns, 'link', 'set', 'lo', 'up')
        yield {'a': (a, 'va' + tag, net + '.1'), 'b': (b, 'vb' + tag, net + '.2')}
    finally:
        for ns in made:
            subprocess.run(['ip', 'netns', 'pids', ns], capture_output=True)
            pids = subprocess.run(['ip', 'netns', 'pids', ns], capture_output=True,
                                  text=True).stdout.split()
            for pid in pids:
                try:
                    os.kill(int(pid), 9)
                except (ProcessLookupError, ValueError):
                    pass
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True)


def side(hosts, which, args, env_extra=None):
    """amb-run in one namespace: DDS over the veth only (UDPv4 transport, discovery on
    the subnet with the other side as a static peer)."""
    ns, _, _ = hosts[which]
    other = hosts['b' if which == 'a' else 'a'][2]
    env = dict(os.environ)
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.update({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_STATIC_PEERS': other,
                'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4', 'AMB_DISCOVERY_WAIT': '1.0'})
    env.update(env_extra or {})
    return subprocess.Popen(['ip', 'netns', 'exec', ns, sys.executable, '-m', 'amb_ros.cli.run',
                             '--config', DEFAULT] + args, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def positions(bag):
    st = read_bag(str(bag), ['amb/rotor/state'])['amb/rotor/state']
    return np.array([m.position[:5] for _, m in st])


def test_the_split_run_equals_the_one_process_run(hosts, tmp_path):
    from test_stack import config, run_stack
    cfg = config(duration=0.3)
    run_stack(cfg, tmp_path / 'one')
    a = side(hosts, 'a', ['--nodes', 'plant,sensors,recorder', '--duration', '0.3', '--quiet',
                          '--out', str(tmp_path / 'runs'), '--record', str(tmp_path / 'split')])
    b = side(hosts, 'b', ['--nodes', 'axial_controller,radial_controller,monitor',
                          '--duration', '0.3', '--quiet'])
    out_a, err_a = a.communicate(timeout=180)
    out_b, err_b = b.communicate(timeout=60)
    assert a.returncode == 0, err_a[-2000:]
    assert b.returncode == 0, err_b[-2000:]
    assert 'none missing' in out_a and 'result                    OK' in out_a
    assert 'done: the plant finished at step 3000' in out_b
    np.testing.assert_array_equal(positions(tmp_path / 'split'), positions(tmp_path / 'one'))


def test_a_link_cut_mid_run_is_a_named_fault_on_both_sides(hosts, tmp_path):
    a = side(hosts, 'a', ['--nodes', 'plant,sensors,recorder', '--duration', '60',
                          '--out', str(tmp_path / 'runs'), '--record', str(tmp_path / 'bag')])
    b = side(hosts, 'b', ['--nodes', 'axial_controller,radial_controller,monitor',
                          '--duration', '60', '--quiet'])
    # let it run past 0.15 s simulated (the plant side prints its progress once a second;
    # on a loaded machine that can take more than one line)
    t_end = time.monotonic() + 90
    line, t_sim = '', 0.0
    while time.monotonic() < t_end and t_sim < 0.15 and a.poll() is None:
        line = a.stdout.readline()
        if 'steps/s' in line:
            t_sim = float(line.split('t =')[1].split('/')[0])
    assert t_sim >= 0.15, 'the split stack did not start or crawled: %r' % line
    ns, dev, _ = hosts['a']
    _ip('-n', ns, 'link', 'set', dev, 'down')
    out_a, err_a = a.communicate(timeout=120)      # guards against a hang, not budgets
    out_b, err_b = b.communicate(timeout=120)
    assert a.returncode == 1 and b.returncode == 1, (err_a[-800:], err_b[-800:])
    assert 'lockstep fault' in err_a and 'amb/' in err_a          # names what went missing
    assert 'the plant stopped publishing' in err_b
    assert 'Traceback' not in err_a + err_b
    X = positions(tmp_path / 'bag')                               # closed and readable
    assert len(X) > 1000
    for ns, _, _ in hosts.values():                               # nothing left running
        left = subprocess.run(['ip', 'netns', 'pids', ns], capture_output=True,
                              text=True).stdout.split()
        assert not left, (ns, left)


def test_a_host_that_never_shows_up_is_named_on_each_side(hosts, tmp_path):
    """Each side alone (the other host never joins): the plant's side stops at its
    start-up timeout naming the controllers it waited for; the controllers' side stops
    naming the nodes it expected on the other host; both exit 1, nothing left."""
    cfg = tmp_path / 'c.yaml'
    text = open(DEFAULT).read()
    assert '    lockstep_timeout: 2.0' in text
    cfg.write_text(text.replace('    lockstep_timeout: 2.0', '    lockstep_timeout: 2.0\n'
                                '    startup_timeout: 3.0'))
    # (the --config given last wins over side()'s default one)
    a = side(hosts, 'a', ['--config', str(cfg), '--nodes', 'plant,sensors,recorder',
                          '--duration', '1', '--quiet', '--out', str(tmp_path / 'runs')])
    b = side(hosts, 'b', ['--config', str(cfg), '--nodes', 'axial_controller,radial_controller',
                          '--duration', '1', '--quiet', '--no-monitor'],
             {'ROS_DOMAIN_ID': str((int(os.environ.get('ROS_DOMAIN_ID', '100')) + 1) % 200)})
    _, err_a = a.communicate(timeout=60)
    _, err_b = b.communicate(timeout=60)
    assert a.returncode == 1 and b.returncode == 1, (err_a[-500:], err_b[-500:])
    assert 'start-up fault' in err_a and 'controller' in err_a
    assert 'no plant' in err_b and 'plant, sensors' in err_b
    assert 'Traceback' not in err_a + err_b
