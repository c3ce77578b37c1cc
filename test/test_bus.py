"""The in-process bus (amb_ros.nodes.bus): the listeners of one process fed by what the
loop's own subscribers take, on the real rclpy and Fast DDS."""
import os

from amb_ros.nodes.bus import LocalBus

DEFAULT = os.path.join(os.path.dirname(__file__), '..', 'config', 'default.yaml')


class _Entry:
    """What a listener's tap gives the bus: an entry it may feed."""

    def __init__(self):
        self.queue = None

    def feed(self, index, queue):
        self.queue = (index, queue)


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
        assert e.queue[1] == ([b'm0', b'm1', b'm2'], [100, 101, 102], [1, 2, 3])
    bus.pump()
    assert pump.takes == 1
    # its node destroyed (a plant replaced mid-run), the next subscriber feeds the same
    # listeners
    bus.release('sensors')
    again = bus.source('/amb/rotor/state', 'sensors')
    again(b'm3', 103, 1)
    assert a.queue[1][0] == [b'm0', b'm1', b'm2', b'm3'] and b.queue[1][2][-1] == 1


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
    from amb_ros.run import InProcessStack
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
    recorder's reader), and the bags hold the same messages on every topic."""
    via_bus, bag_bus = _run(tmp_path, 'bus', True)
    via_dds, bag_dds = _run(tmp_path, 'dds', False)
    assert via_bus == {'amb/rotor/state': 1, 'amb/coil/current': 1, 'amb/sensor/current': 1}
    assert via_dds == {'amb/rotor/state': 3, 'amb/coil/current': 3, 'amb/sensor/current': 1}
    stepped = ('amb/rotor/state', 'amb/coil/current', 'amb/sensor/position',
               'amb/sensor/current', 'amb/sensor/keyphasor', 'amb/axial/voltage',
               'amb/radial/voltage')
    for t in stepped:
        assert len(bag_bus[t]) == 501, t                   # steps 0..500, each once
        assert bag_bus[t] == bag_dds[t], t
    assert bag_bus['clock'] == bag_dds['clock']
