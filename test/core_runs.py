"""What the tests of the compiled steps share: a scenario's config, the bag of a run
read back, and the check that two runs of it are the same run."""
import os

CONFIG = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'config')
# the amplifiers trip on over-current during the default lift-off
OVERCURRENT_TRIP = {'amplifier.max_current': 3.0, 'amplifier.current_time': 0.001}


def scenario(files, duration, **nodes):
    """The validated stack of ``config/`` files, ``duration`` [s] simulated, each
    ``node=dict`` of values updated."""
    from amb_ros.stack import load_stack
    cfg = load_stack([os.path.join(CONFIG, f) for f in files])
    cfg['plant']['duration'] = duration
    for node, values in nodes.items():
        cfg[node].update(values or {})
    return cfg


def messages(bag):
    """{topic: [(log time, serialized bytes)]} of a bag, in its order."""
    from pathlib import Path

    from rosbags.rosbag2 import Reader
    out = {}
    with Reader(Path(bag)) as r:
        for c, t, raw in r.messages():
            out.setdefault(c.topic, []).append((t, bytes(raw)))
    return out


def assert_same_runs(fast, ref, fast_bag, ref_bag):
    """Two CoreStack runs of one scenario wrote the same bag byte for byte (log times
    included) and ended the same: final state, notes, saturated steps. Returns the
    first one's messages."""
    a, b = messages(fast_bag), messages(ref_bag)
    assert sorted(a) == sorted(b)
    for topic in b:
        assert a[topic] == b[topic], (topic, len(a[topic]), len(b[topic]))
    assert fast.final() == ref.final()
    assert fast.notes == ref.notes
    for x, y in ((fast.axial, ref.axial), (fast.radial, ref.radial)):
        assert x.saturated_steps == y.saturated_steps
    return a


def trip_step(ref, dt):
    """The step of the run's first trip, which must be the amplifiers' over-current."""
    assert ref.trips and ref.trips[0]['rule'] == 'coil current'
    return int(round(ref.trips[0]['t'] / dt))
