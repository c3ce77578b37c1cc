"""Forged and malformed messages on every contract topic, from a foreign node in the
same process (real rclpy, real DDS): the stack keeps levitating, or ends in a fault
that names the topic and the reason; nothing raises; the bag keeps every real
sample; NaN never reaches the physics."""
import math
import os

import numpy as np
import pytest
from rclpy.node import Node
from sensor_msgs.msg import JointState

from amb_ros.bag import Foreign, read_bag, step_series
from amb_ros.model.channels import AXES, AXIAL_COILS, COILS, RADIAL_COILS
from amb_ros.cdr import JointStateCodec
from amb_ros.nodes.base import QOS
from amb_ros.cli.run import InProcessStack
from amb_ros.stack import load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')
NAN = float('nan')

TOPICS = {'amb/rotor/state': list(AXES) + ['spin'], 'amb/coil/current': COILS,
          'amb/sensor/position': AXES, 'amb/sensor/current': COILS,
          'amb/axial/voltage': AXIAL_COILS, 'amb/radial/voltage': RADIAL_COILS,
          'amb/sensor/keyphasor': ['shaft']}


PLAUSIBLE = ('reversed names', 'next step')     # well-formed, stamped where real data goes


def forgeries(names, k, dt_ns, plausible=False):
    """Each way a message on a topic of these channel names can be wrong, at step k:
    the invalid ones, or (``plausible``) the well-formed ones with a current stamp."""
    for kind, raw in _forgeries(names, k, dt_ns):
        if (kind in PLAUSIBLE) == plausible:
            yield kind, raw


def _forgeries(names, k, dt_ns):
    n = len(names)
    enc = JointStateCodec(names).encode
    ok_pos = [0.0] * n
    now = k * dt_ns
    yield 'nan', enc(now, [NAN] * n, [0.0] * n, [NAN] * n)
    yield 'inf', enc(now, [math.inf] * n, [0.0] * n, [-math.inf] * n)
    yield 'short', enc(now, ok_pos[:-1], [0.0] * (n - 1), [0.0] * (n - 1))
    yield 'long', enc(now, ok_pos + [0.0], [0.0] * (n + 1), [0.0] * (n + 1))
    yield 'reversed names', JointStateCodec(list(reversed(names))).encode(
        now, [1e-3] * n, [0.0] * n, [50.0] * n)
    yield 'wrong names', JointStateCodec(['q%d' % j for j in range(n)]).encode(
        now, ok_pos, [0.0] * n, [0.0] * n)
    yield 'future', enc(now + 50 * dt_ns, ok_pos, [0.0] * n, [1.0] * n)
    yield 'next step', enc(now + dt_ns, [1e-4] * n, [0.0] * n, [90.0] * n)
    if k >= 10:                            # older than the receivers remember
        yield 'past', enc(now - 9 * dt_ns, ok_pos, [0.0] * n, [1.0] * n)
    yield 'off grid', enc(now + 7, ok_pos, [0.0] * n, [1.0] * n)
    yield 'absurd', enc(now, [1e200] * n, [1e200] * n, [1e200] * n)
    yield 'truncated', enc(now, ok_pos, [0.0] * n, [0.0] * n)[:17]
    yield 'garbage', bytes(range(256)) * 3


def run_with_forger(cfg, bag, topics, per_tick=3, steps=3000, plausible=False):
    """The stack runs ``steps``; a foreign node publishes every forgery on ``topics``
    ``per_tick`` times each 2 ms of wall time (a flood at the loop's own rate)."""
    st = InProcessStack(cfg, bag, monitor=True)
    try:
        forger = Node('forger', context=st.ctx)
        pubs = {t: forger.create_publisher(JointState, t, QOS) for t in topics}
        st.ex.add_node(forger)
        dt_ns = st.plant.dt_ns
        sent = [0]

        def flood():
            # from the first step on: before it a receiver has no step to judge a stamp
            # by (a well-formed forgery then is a conflict fault, as plausible ones are)
            if not st.plant.started:
                return
            k = st.plant.k
            for t, pub in pubs.items():
                for _ in range(per_tick):
                    for _, raw in forgeries(TOPICS[t], k, dt_ns, plausible):
                        pub.publish(raw)
                        sent[0] += 1
        forger.create_timer(0.002, flood)
        st.plant.n_end = steps
        assert st.spin_until(lambda: st.plant.finished or st.fault(), 240), 'no end'
        st.drain()
        inputs = {n: getattr(node, 'health', None) for n, node in st.nodes.items()}
        return st.fault(), {n: h.invalid for n, h in inputs.items() if h}, sent[0], \
            st.plant.final()
    finally:
        st.close()


def config(duration=0.3):
    cfg = load_stack(DEFAULT)
    cfg['plant']['duration'] = duration
    return cfg


def test_a_flood_of_forgeries_on_every_topic_leaves_the_rotor_levitating(tmp_path):
    cfg = config()
    # 300 steps under the flood (a few hundred forgeries a step on each topic): over a
    # thousand forgeries reach every receiver
    steps = 300
    fault, invalid, sent, final = run_with_forger(cfg, tmp_path / 'bag', list(TOPICS),
                                                  steps=steps)
    assert fault is None
    assert sent > 1000
    # every receiver refused and counted what it got
    for node in ('plant', 'sensors', 'axial_controller', 'radial_controller', 'monitor'):
        assert invalid[node] > 0, node
    # the physics never saw a NaN and the rotor still levitates at its setpoint
    assert all(math.isfinite(x) for x in final['positions'])
    c = cfg['plant']['touchdown.radial_clearance']
    assert math.hypot(*final['positions'][1:3]) < 0.9 * c
    # the bag holds every forged message (as received, marked as foreign by the
    # recorder) and every real step, once each: the stack's stream alone is read
    foreign = Foreign()
    data = read_bag(str(tmp_path / 'bag'), foreign=foreign)
    from rosbags.rosbag2 import Reader
    with Reader(tmp_path / 'bag') as r:
        everything = {c.topic.lstrip('/'): c.msgcount for c in r.connections}
    assert foreign.marked == set(TOPICS)
    for topic, names in TOPICS.items():
        field = 'effort' if 'voltage' in topic or 'current' in topic else 'position'
        t, _, X, integ = step_series(data[topic], field, cfg['plant']['dt'], len(names))
        assert integ['missing_steps'] == 0, (topic, integ)
        assert integ['steps'] >= steps + 1, (topic, integ)   # steps 0..steps
        # (a step the stack sent twice, re-published on a loaded machine, is the same one)
        assert integ['invalid'] + integ['conflicting'] + sum(
            integ[k] for k in ('off_grid', 'future', 'out_of_sequence')) == 0, (topic, integ)
        assert len(foreign.messages[topic]) > 1000, topic
        assert everything[topic] == len(data[topic]) + len(foreign.messages[topic])


# (amb/sensor/current is read by the controllers when their trip action is the ramp)
@pytest.mark.parametrize("topic", sorted(TOPICS))
def test_a_plausible_forgery_is_a_named_conflict_fault_not_a_steered_rotor(tmp_path, topic):
    """Well-formed messages stamped where the real ones go cannot be told from the real
    ones by content: the receiver sees two different messages for one step and stops
    the stack with a fault naming the topic, before the rotor is moved."""
    cfg = config(duration=1.0)
    if topic == 'amb/sensor/current':
        for c in ('axial_controller', 'radial_controller'):
            cfg[c]['protection.action'] = 'ramp'
    fault, _, sent, final = run_with_forger(cfg, None, [topic], per_tick=1, steps=10000,
                                            plausible=True)
    assert sent > 0
    assert fault is not None and 'conflicting messages on /%s' % topic in fault, fault
    assert all(math.isfinite(x) for x in final['positions'])


def test_the_forged_values_did_not_move_the_rotor(tmp_path):
    """Valid-looking forgeries stamped ahead are refused: the trajectory is the same as
    an undisturbed run's to the last bit."""
    cfg = config(duration=0.2)
    run_with_forger(cfg, tmp_path / 'a', ['amb/sensor/position', 'amb/radial/voltage'],
                    per_tick=1, steps=2000)
    st = InProcessStack(cfg, tmp_path / 'b', monitor=False)
    try:
        assert st.spin_until(lambda: st.plant.finished, 120)
        st.drain()
    finally:
        st.close()

    def traj(bag):
        d = read_bag(str(bag), ['amb/rotor/state'])['amb/rotor/state']
        return step_series(d, 'position', cfg['plant']['dt'], 6)[2]
    np.testing.assert_array_equal(traj(tmp_path / 'a'), traj(tmp_path / 'b'))


def test_a_stream_of_invalid_commands_alone_ends_in_a_fault_naming_the_topic():
    """No radial controller: only NaN commands arrive on its topic. The fault names
    that topic and the reason (not a missing controller)."""
    cfg = config(duration=1.0)
    st = InProcessStack(cfg, None, monitor=False, only=['sensors', 'axial_controller', 'plant'],
                        extra={'plant': {'startup_timeout': 5.0, 'lockstep_timeout': 0.5}})
    try:
        forger = Node('radial_impostor', context=st.ctx)
        pub = forger.create_publisher(JointState, 'amb/radial/voltage', QOS)
        st.ex.add_node(forger)
        enc = JointStateCodec(RADIAL_COILS).encode
        forger.create_timer(0.001, lambda: pub.publish(
            enc(st.plant.k * st.plant.dt_ns, (), (), [NAN] * 8)))
        assert st.spin_until(lambda: st.plant.finished, 20)
        f = st.plant.fault
        assert f.startswith('lockstep fault: no valid /amb/radial/voltage'), f
        assert 'refused' in f and 'not finite' in f and 'axial' not in f.split('refused')[0]
    finally:
        st.close()


@pytest.mark.parametrize('name, value', [
    ('cascade.Kp', NAN), ('cascade.Kd', math.inf), ('pid.Ki', NAN), ('three_loop.k_p', NAN),
    ('voronkov.beta0', math.inf), ('voronkov.u_max', NAN),
    ('cascade.Kp', 1.0e20), ('cascade.Kdd', -1.0),
    ('lti.num', [1.0, NAN]), ('lti.notch.frequencies', [math.inf]), ('lti.prewarp', NAN),
    ('lti.den', [1.0] * 65), ('unbalance.time_constant', NAN),
    ('unbalance.max_voltage', -1.0), ('margin.peak_limit', math.inf)])
def test_nan_inf_and_out_of_range_live_sets_are_refused_with_the_old_value_in_force(name,
                                                                                    value):
    from rclpy.parameter import Parameter
    cfg = config(duration=0.0)
    st = InProcessStack(cfg, None, monitor=False)
    try:
        ctl = st.nodes['radial_controller']
        before = ctl.get_parameter(name).value
        gains = ctl.law.axes[0].gains
        r = ctl.set_parameters([Parameter(name, value=value)])[0]
        assert not r.successful
        assert r.reason.startswith('/radial_controller: %s = ' % name), r.reason
        assert ('not a finite number' in r.reason) != ('out of range' in r.reason)
        assert '\n' not in r.reason
        after = ctl.get_parameter(name).value
        assert list(after) == list(before) if isinstance(before, (list, tuple)) or \
            hasattr(before, 'tolist') else after == before
        assert ctl.law.axes[0].gains == gains
    finally:
        st.close()


@pytest.mark.parametrize('name, value', [('unbalance.mode', 3), ('lti.num', 'abc'),
                                         ('unbalance.time_constant', 'fast')])
def test_a_wrong_type_for_a_new_parameter_is_one_line(name, value):
    from rclpy.parameter import Parameter
    st = InProcessStack(config(duration=0.0), None, monitor=False)
    try:
        ctl = st.nodes['radial_controller']
        before = ctl.get_parameter(name).value
        r = ctl.set_parameters([Parameter(name, value=value)])[0]
        assert not r.successful and 'wrong type' in r.reason and '\n' not in r.reason
        assert r.reason.startswith('/radial_controller: %s = ' % name), r.reason
        after = ctl.get_parameter(name).value
        assert (list(after) == list(before)) if isinstance(before, (list, tuple)) else \
            after == before
    finally:
        st.close()


def test_an_int_for_a_double_is_converted_and_the_type_stays():
    from rclpy.parameter import Parameter
    cfg = config(duration=0.0)
    st = InProcessStack(cfg, None, monitor=False)
    try:
        ctl = st.nodes['radial_controller']
        r = ctl.set_parameters([Parameter('cascade.Kp', value=1100000)])[0]
        assert r.successful, r.reason
        p = ctl.get_parameter('cascade.Kp')
        assert p.type_ == Parameter.Type.DOUBLE and p.value == 1.1e6
        assert ctl.law.axes[0].gains.Kp == 1.1e6
        bad = ctl.set_parameters([Parameter('cascade.Kp', value='fast')])[0]
        assert not bad.successful
        assert bad.reason.startswith("/radial_controller: cascade.Kp = 'fast' has the wrong "
                                     "type: expected float"), bad.reason
        assert ctl.get_parameter('cascade.Kp').value == 1.1e6
        plant = st.plant
        bad = plant.set_parameters([Parameter('lockstep_timeout', value=NAN)])[0]
        assert not bad.successful and 'not a finite number' in bad.reason
        assert plant.params['lockstep_timeout'] == cfg['plant']['lockstep_timeout']
    finally:
        st.close()


def test_bounds_are_per_field_and_plausible_motion_passes():
    """A transient at 5 cm/s is real motion (it was refused when one bound served
    positions and velocities), 1e5 m/s is not."""
    from amb_ros.cdr import JointStateDecoder
    from amb_ros.nodes.inbox import POSITION, VELOCITY, Inbox
    ib = Inbox('t', JointStateDecoder(AXES), ((POSITION, 0.05), (VELOCITY, 1e4)), 100000)
    enc = JointStateCodec(AXES).encode
    assert ib.take(enc(100000, [1e-4] * 5, [0.05, -0.3, 2.0, 0.0, 0.0])) is not None
    assert ib.take(enc(100000, [1e-4] * 5, [1e5, 0.0, 0.0, 0.0, 0.0])) is None
    assert ib.take(enc(100000, [0.06, 0.0, 0.0, 0.0, 0.0], [0.0] * 5)) is None
    assert ib.reasons == {'out of range': 2}


@pytest.mark.parametrize('forged_first', [True, False])
def test_two_messages_for_one_step_conflict_whichever_comes_first(forged_first):
    """The receiver has moved on to the next step when the second message for a step
    comes (the network decides the order): a different one is a conflict either way;
    the same one again is a late copy, counted as stale."""
    from amb_ros.cdr import JointStateDecoder
    from amb_ros.nodes.inbox import CONFLICT, NEXT, POSITION, Inbox, StepGate
    dt = 100000
    ib = Inbox('t', JointStateDecoder(AXES), ((POSITION, 0.05),), dt)
    gate = StepGate(dt)
    enc = JointStateCodec(AXES).encode
    real = enc(dt, [1e-6] * 5, [0.0] * 5, [0.0] * 5)
    forged = enc(dt, [1e-4] * 5, [0.0] * 5, [0.0] * 5)
    first, late = (forged, real) if forged_first else (real, forged)
    gate.last = 0
    kind, _ = ib.admit(first, gate)
    assert kind == NEXT
    gate.last = dt
    kind, _ = ib.admit(enc(2 * dt, [1e-6] * 5, [0.0] * 5, [0.0] * 5), gate)
    assert kind == NEXT
    gate.last = 2 * dt
    assert ib.admit(first, gate) == (None, None)           # a late copy: stale, ignored
    assert ib.reasons == {'stale stamp': 1} and ib.conflict is None
    kind, _ = ib.admit(late, gate)
    assert kind == CONFLICT and 'for t = 0.000100 s' in ib.conflict


def test_at_speed_the_shaft_angle_stays_a_bounded_joint_angle(tmp_path):
    """The spin angle grows as Omega t inside the plant; on the wire it is in [0, 2 pi),
    so no receiver ever refuses the state of a long run at speed."""
    cfg = config(duration=0.25)
    for p in cfg.values():
        p.update({'spin.speed': 1570.8, 'spin.rate': 1e6, 'spin.start': 0.0})
    st = InProcessStack(cfg, tmp_path / 'bag', monitor=True)
    try:
        assert st.spin_until(lambda: st.plant.finished, 120) and st.plant.fault is None
        st.drain()
        assert st.plant.s[20] > 300.0                     # the internal angle, unwrapped
        assert all(n.health.invalid == 0 for n in st.nodes.values() if hasattr(n, 'health'))
    finally:
        st.close()
    d = read_bag(str(tmp_path / 'bag'), ['amb/rotor/state'])['amb/rotor/state']
    th = np.array([m.position[5] for _, m in d])
    assert th.min() >= 0.0 and th.max() < 2 * math.pi and th.max() > 6.0


def test_forged_margin_reports_on_diagnostics_are_counted_not_used(tmp_path):
    """The monitor gathers the controllers' computed zones from diagnostics: a forged
    report (an unknown zone, a NaN or absurd peak), garbage bytes and an oversized
    message are counted and dropped; the controllers' own reports stay in force."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import serialize_message
    cfg = config(duration=0.0)
    st = InProcessStack(cfg, None, monitor=True)
    try:
        forger = Node('forger', context=st.ctx)
        pub = forger.create_publisher(DiagnosticArray, 'diagnostics', QOS)
        st.ex.add_node(forger)
        bad = []
        for zone, peak in (('Z', '1.0'), ('A', 'nan'), ('A', '1e300'), ('A', 'x')):
            arr = DiagnosticArray()
            arr.status = [DiagnosticStatus(name='amb_ros/radial_controller/margin', values=[
                KeyValue(key='xa.zone', value=zone), KeyValue(key='xa.peak', value=peak)])]
            bad.append(serialize_message(arr))
        bad += [bytes(range(256)) * 3, b'\x00' * 70000]
        st.plant.n_end = 3000
        sent = [0]

        def flood():
            if st.plant.started and sent[0] < 60:
                for raw in bad:
                    pub.publish(raw)
                sent[0] += 1
        forger.create_timer(0.005, flood)
        assert st.spin_until(lambda: st.plant.finished or st.fault(), 240)
        st.drain()
        mon = st.nodes['monitor']
        assert st.fault() is None and mon.fault is None
        assert mon.bad_margin_msgs >= 6
        assert mon.margins['xa'][0] == 'A' and 1.4 < mon.margins['xa'][1] < 1.6
    finally:
        st.close()
