"""amb_ros.nodes.live: live sets through the parameter services, as `ros2 param set`
sends them, never stall the lockstep loop; what is refused says what is allowed;
what is accepted is put in force between two steps (validate in on-set, act in
post-set)."""
import os
import subprocess
import sys

import pytest
from rclpy.parameter import Parameter

from amb_ros import stack
from amb_ros.nodes.live import IN_FORCE
from amb_ros.cli.run import InProcessStack

from param_client import ParamClient

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')
RADIAL = '/radial_controller'


def spinning_scenario():
    """The default machine spun up from 0.2 s (250 Hz by 0.36 s), no end of its own; the
    shipped lockstep_timeout (2 s): what a stalled loop would miss."""
    cfg = stack.load_stack(DEFAULT)
    for sec in cfg.values():
        sec['spin.start'] = 0.2
        sec['spin.rate'] = 1e4
    cfg['plant']['duration'] = 0.0
    assert cfg['plant']['lockstep_timeout'] == 2.0
    return cfg


def busy_loops(n=2):
    """n processes that each keep a core busy: the machine made about twice as slow."""
    return [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(n)]


def test_unbalance_mode_switched_live_three_times_on_a_loaded_machine(tmp_path):
    """force_free, off (typed as the CLI sends it: YAML's boolean false), then
    displacement_free, each through the parameter service while the stack steps with
    two busy loops beside it: each set is answered 'in force from the next step', the
    loop advances while the schedule is being built, and the run has no fault."""
    st = InProcessStack(spinning_scenario(), monitor=False)
    client = ParamClient()
    load = busy_loops()
    try:
        ctl, plant = st.nodes['radial_controller'], st.plant
        assert st.spin_until(lambda: plant.k >= 3000, 180)
        comps = {}
        for text, mode in (('force_free', 'force_free'), ('off', 'off'),
                           ('displacement_free', 'displacement_free'),
                           ('force_free', 'force_free')):
            k0 = plant.k
            fut = client.request(RADIAL, 'unbalance.mode', text)
            assert st.spin_until(fut.done, 180)
            r = fut.result().results[0]
            assert r.successful and r.reason == IN_FORCE, r.reason
            k_answer = plant.k
            assert st.spin_until(lambda: ctl.params['unbalance.mode'] == mode, 60)
            assert ctl.needs_key == (mode != 'off')
            if mode != 'off':
                assert ctl.comp.mode == mode
                comps.setdefault(mode, ctl.comp)
                assert ctl.comp is comps[mode]        # built once, cached for the way back
            if mode == 'force_free' and len(comps) == 1:
                # the loop stepped on while the gain schedule was built (seconds of work)
                assert k_answer > k0 + 100, (k0, k_answer)
            assert st.fault() is None
        k_end = plant.k + 3000
        assert st.spin_until(lambda: plant.k >= k_end, 180)
        assert st.fault() is None
    finally:
        for p in load:
            p.kill()
            p.wait()
        client.close()
        st.close()


@pytest.fixture
def radial():
    """The radial controller alone (its parameter services on their own thread)."""
    st = InProcessStack(stack.load_stack(DEFAULT), monitor=False, only=['radial_controller'])
    client = ParamClient()
    try:
        yield st, st.nodes['radial_controller'], client
    finally:
        client.close()
        st.close()


def _set(st, client, name, text):
    fut = client.request(RADIAL, name, text)
    assert st.spin_until(fut.done, 120)
    return fut.result().results[0]


def test_every_refusal_through_the_service_says_what_is_allowed(radial):
    st, ctl, client = radial
    kp = ctl.params['cascade.Kp']
    for name, text, words in (
            ('cascade.Kp', '1e16', ('cascade.Kp', 'wrong type', ': allowed')),
            ('cascade.Kp', '1.0e+16', ('cascade.Kp', 'out of range', ': allowed')),
            ('unbalance.mode', 'sideways', ('unbalance.mode', ': allowed off | ')),
            ('unbalance.mode', 'on', ('unbalance.mode', ': allowed')),
            ('cascade.kp', '1.0', ("unknown parameter 'cascade.kp'", 'did you mean cascade.Kp',
                                   ': allowed the names in cascade.*: cascade.Kd')),
            ('cascade.Kp', '.nan', ('cascade.Kp', 'not a finite number', ': allowed')),
            ('cascade.Kp', '0.0', ('cascade.Kp = 0.0 is out of range: allowed (0, 1e+15]',))):
        r = _set(st, client, name, text)
        assert not r.successful, (name, text)
        assert all(w in r.reason for w in words), (name, text, r.reason)
        assert r.reason.startswith('/radial_controller: '), r.reason
    assert ctl.params['cascade.Kp'] == kp and not ctl.live.pending


def test_off_typed_as_the_cli_sends_it_restores_the_default(radial):
    st, ctl, client = radial
    assert ctl.params['unbalance.mode'] == 'off'
    assert _set(st, client, 'unbalance.mode', 'force_free').successful
    assert st.spin_until(lambda: not ctl.live.pending, 10) or True
    r = _set(st, client, 'unbalance.mode', 'off')          # YAML: the boolean false
    assert r.successful, r.reason
    ctl.live.apply()
    assert ctl.params['unbalance.mode'] == 'off' and not ctl.needs_key
    assert ctl.get_parameter('unbalance.mode').value == 'off'


def test_an_accepted_set_waits_for_the_loop_and_a_refused_one_changes_nothing():
    """Validate in on-set, act in post-set: a refused set that also changes protection.*
    leaves the protection as it was; an accepted one from another thread changes the
    law only when the node's loop applies it."""
    import threading
    st = InProcessStack(stack.load_stack(DEFAULT), monitor=False, only=['radial_controller'])
    try:
        ctl = st.nodes['radial_controller']
        protect, gains = ctl.protect, ctl.law.axes[0].__dict__.copy()
        bad = ctl.set_parameters_atomically([
            Parameter('protection.orbit_limit', value=0.3),
            Parameter('cascade.Kp', value=ctl.params['cascade.Kp'] * 1e-3)])
        assert not bad.successful and 'cascade.Kp' in bad.reason
        assert ctl.protect is protect and ctl.params['protection.orbit_limit'] == 0.5
        out = []
        t = threading.Thread(target=lambda: out.append(ctl.set_parameters_atomically([
            Parameter('protection.orbit_limit', value=0.3),
            Parameter('cascade.Kp', value=ctl.params['cascade.Kp'] * 1.01)])))
        t.start()
        t.join(60)
        assert out and out[0].successful, out
        assert ctl.protect is protect and ctl.law.axes[0].__dict__ == gains
        assert len(ctl.live.pending) == 1
        ctl.live.apply()
        assert ctl.protect is not protect and ctl.params['protection.orbit_limit'] == 0.3
        assert ctl.law.axes[0].__dict__ != gains
    finally:
        st.close()


def test_each_accepted_and_each_refused_set_is_one_line_of_the_node_log(capfd):
    """What an operator reads in the node's log after `ros2 param set`: one line per
    set, naming the parameter, the value and (refused) why."""
    st = InProcessStack(stack.load_stack(DEFAULT), monitor=False, only=['radial_controller'])
    try:
        ctl = st.nodes['radial_controller']
        kp = ctl.params['cascade.Kp']
        capfd.readouterr()
        assert not ctl.set_parameters([Parameter('cascade.Kp', value=kp * 1e-3)])[0].successful
        assert ctl.set_parameters([Parameter('cascade.Kp', value=kp * 1.01)])[0].successful
        ctl.live.apply()
    finally:
        st.close()
    err = capfd.readouterr().err.splitlines()
    refused = [ln for ln in err if 'live set refused' in ln]
    accepted = [ln for ln in err if 'live set in force' in ln]
    assert len(refused) == 1 and 'cascade.Kp = %r' % (kp * 1e-3) in refused[0], err
    assert 'allowed' in refused[0] and '[radial_controller]' in refused[0]
    assert len(accepted) == 1 and 'cascade.Kp = %r' % (kp * 1.01) in accepted[0], err


def _describe(st, client, node, names):
    """The descriptors `ros2 param describe` gets, through the node's describe service."""
    import time

    from rcl_interfaces.srv import DescribeParameters
    cli = client.node.create_client(DescribeParameters, node + '/describe_parameters')
    t_end = time.monotonic() + 60.0
    while not cli.service_is_ready():
        assert time.monotonic() < t_end, 'no describe service on %s' % node
        time.sleep(0.02)
    fut = cli.call_async(DescribeParameters.Request(names=list(names)))
    assert st.spin_until(fut.done, 60)
    return {d.name: d for d in fut.result().descriptors}


def test_describe_shows_every_interval_as_the_descriptors_range(radial):
    """Every parameter of the radial controller whose allowed set is an interval carries it
    as floating_point_range / integer_range (what rqt_reconfigure draws as a slider); the
    choices stay in additional_constraints; the bounds are the schema's."""
    import math

    from amb_ros.params import NODE_SCHEMAS
    st, ctl, client = radial
    schema = NODE_SCHEMAS['radial_controller']
    got = _describe(st, client, RADIAL, list(schema.entries))
    assert set(got) == set(schema.entries)
    ranged = 0
    for name, d in got.items():
        meta = schema.meta[name]
        lo, hi = meta['lo'], meta['hi']
        assert d.additional_constraints.startswith('allowed: '), name
        if lo is None and hi is None:
            assert not d.floating_point_range and not d.integer_range, name
            continue
        ranged += 1
        rng = (d.floating_point_range or d.integer_range)
        assert len(rng) == 1, name
        r = rng[0]
        assert r.from_value == (lo if lo is not None else r.from_value), name
        assert r.to_value == (hi if hi is not None else r.to_value), name
        if lo is None:
            assert r.from_value in (-math.inf, -2 ** 63), name
        if hi is None:
            assert r.to_value in (math.inf, 2 ** 63 - 1), name
        assert bool(d.integer_range) == isinstance(schema.entries[name][0], int), name
    assert ranged > 20, ranged
    kp = got['cascade.Kp'].floating_point_range[0]
    assert (kp.from_value, kp.to_value) == (schema.meta['cascade.Kp']['lo'],
                                            schema.meta['cascade.Kp']['hi'])
    assert 'off | ' in got['unbalance.mode'].additional_constraints
    assert not got['unbalance.mode'].floating_point_range


def test_a_value_past_the_declared_range_is_refused_in_the_schemas_form(radial):
    """rclpy would refuse it first with its own "out of range. Min: ..." line; the schema's
    one-line form is kept, naming the parameter and the allowed interval."""
    from amb_ros.params import NODE_SCHEMAS
    st, ctl, client = radial
    hi = NODE_SCHEMAS['radial_controller'].meta['cascade.Kp']['hi']
    kp = ctl.params['cascade.Kp']
    r = _set(st, client, 'cascade.Kp', repr(float(hi) * 2))
    assert not r.successful
    assert r.reason.startswith('/radial_controller: cascade.Kp = ') and \
        'out of range: allowed' in r.reason and 'Min:' not in r.reason, r.reason
    assert ctl.params['cascade.Kp'] == kp and ctl.get_parameter('cascade.Kp').value == kp
