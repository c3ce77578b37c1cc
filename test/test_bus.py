"""The in-process bus (amb_ros.nodes.bus): the listeners of one process fed by what the
loop's own subscribers take, on the real rclpy and Fast DDS."""
import os

from amb_ros.nodes.bus import LocalBus

DEFAULT = os.path.join(os.path.dirname(__file__), '..', 'config', 'default.yaml')


class _Entry:
    """What a listener's tap gives the bus: an entry it may feed."""

    def __init__(self, marks=False):
        self.queue = None
        self.marking = marks

    def feed(self, index, queue):
        self.queue = (index, queue)

    def marks(self, index):
        return self.marking


class _Pub:
    """An rclpy publisher as the bus sees it: a topic and ``publish``."""

    def __init__(self, topic):
        self.topic_name = topic
        self.sent = []

    def publish(self, raw):
        self.sent.append(raw)


class _Pumped:
    def __init__(self):
        self.takes = 0

    def take(self):
        self.takes += 1


def test_the_first_subscriber_feeds_every_listener_once():
    """One source per topic (the first), every offered entry of a topic with a source
    fed with every message in order, a topic without one left to DDS, settle safe
    twice, companions pumped."""
    bus = LocalBus()
    a, b, c = _Entry(), _Entry(), _Entry()
    bus.offer('/amb/rotor/state', a, 0)
    bus.offer('/amb/rotor/state', b, 3)
    bus.offer('/amb/sensor/current', c, 1)
    pump = _Pumped()
    fwd = bus.source('/amb/rotor/state', 'sensors', pump=pump)
    assert bus.source('/amb/rotor/state', 'monitor') is None      # one copy of each message
    assert bus.settle() == {'/amb/rotor/state': 2}
    assert bus.settle() == {}
    assert c.queue is None and bus.offers == {'/amb/sensor/current': [(c, 1)]}
    for k in range(3):
        fwd(b'm%d' % k, 100 + k, k + 1)
    for e, index in ((a, 0), (b, 3)):
        assert e.queue[0] == index
        assert e.queue[1] == ([b'm0', b'm1', b'm2'], [100, 101, 102], [1, 2, 3],
                              [False] * 3)         # no own publisher: nothing is the stack's
    bus.pump()
    assert pump.takes == 1
    # its node destroyed (a plant replaced mid-run), the next subscriber feeds the same
    # listeners
    bus.release('sensors')
    again = bus.source('/amb/rotor/state', 'sensors')
    again(b'm3', 103, 1)
    assert a.queue[1][0] == [b'm0', b'm1', b'm2', b'm3'] and b.queue[1][2][-1] == 1


def test_the_stack_s_own_messages_are_the_ones_its_publisher_sent():
    """A message the source takes is the stack's own when its publisher in the process
    sent those bytes next (or a little ahead: the ones before were not taken); every
    other message is foreign, a copy of one already taken included. A marking
    listener of a topic whose publisher is in another process is left to DDS."""
    bus = LocalBus(nodes=['plant', 'radial_controller', 'recorder'])   # no axial_controller
    lis, elsewhere = _Entry(marks=True), _Entry(marks=True)
    bus.offer('/amb/radial/voltage', lis, 0)
    bus.offer('/amb/axial/voltage', elsewhere, 0)
    fwd = bus.source('/amb/radial/voltage', 'plant')
    assert bus.source('/amb/axial/voltage', 'plant') is not None
    pub = bus.own('/amb/radial/voltage', _Pub('/amb/radial/voltage'))
    assert bus.settle() == {'/amb/radial/voltage': 1}
    assert elsewhere.queue is None and '/amb/axial/voltage' in bus.offers
    for raw in (b'v0', b'v1', b'v2', b'v3'):
        pub.publish(raw)
    assert pub.sent == [b'v0', b'v1', b'v2', b'v3']       # published as before
    for raw in (b'v0', b'forged', b'v0', b'v2', b'v1', b'v3', b'v4'):
        fwd(raw, 0, None)
    # v1 was not taken before v2 (dropped), so its later copy is foreign; v4 never sent
    assert lis.queue[1][0] == [b'v0', b'forged', b'v0', b'v2', b'v1', b'v3', b'v4']
    assert lis.queue[1][3] == [True, False, False, True, False, True, False]


def _raw_bag(path):
    """{relative topic: [serialized message, ...]} in the recorded order."""
    from rosbags.rosbag2 import Reader
    from amb_ros.bag import relative
    out = {}
    with Reader(path) as r:
        for c, _, raw in r.messages():
            out.setdefault(relative(c.topic), []).append(bytes(raw))
    return out


def _run(tmp_path, name, bus, duration=0.05):
    from amb_ros.cli.run import InProcessStack
    from amb_ros.stack import load_stack
    cfg = load_stack(DEFAULT)
    cfg['plant']['duration'] = duration
    st = InProcessStack(cfg, tmp_path / name, monitor=True, bus=bus)
    try:
        counts = {t: st.plant.count_subscribers(t) for t in
                  ('amb/rotor/state', 'amb/coil/current', 'amb/sensor/current')}
        assert st.spin_until(lambda: st.plant.finished, 120)
        st.drain()
        assert st.fault() is None, st.fault()
    finally:
        st.close()
    return counts, _raw_bag(str(tmp_path / name))


def test_a_stack_in_one_process_records_the_same_bag_through_its_bus(tmp_path):
    """The same run with the bus and through DDS readers: the monitor and the recorder
    read no stepped topic that a loop node takes (the state has the sensors alone as
    subscriber; the probes' currents, which no controller reads here, keep the
    recorder's and the monitor's flight recorder's readers), and the bags hold the same
    messages on every topic."""
    via_bus, bag_bus = _run(tmp_path, 'bus', True)
    via_dds, bag_dds = _run(tmp_path, 'dds', False)
    assert via_bus == {'amb/rotor/state': 1, 'amb/coil/current': 1, 'amb/sensor/current': 2}
    assert via_dds == {'amb/rotor/state': 3, 'amb/coil/current': 3, 'amb/sensor/current': 2}
    stepped = ('amb/rotor/state', 'amb/coil/current', 'amb/sensor/position',
               'amb/sensor/current', 'amb/sensor/keyphasor', 'amb/axial/voltage',
               'amb/radial/voltage')
    for t in stepped:
        assert len(bag_bus[t]) == 501, t                   # steps 0..500, each once
        assert bag_bus[t] == bag_dds[t], t
    assert bag_bus['clock'] == bag_dds['clock']
