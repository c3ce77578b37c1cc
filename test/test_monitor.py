"""Monitor statistics and zones, and what it reports from a real run."""
import math

import pytest

pytest.importorskip('rclpy')
from amb_ros.analysis.iso14839 import iso_zone  # noqa: E402
from amb_ros.report.loopstats import Window  # noqa: E402


def test_iso_zone_boundaries():
    lim = [0.3, 0.4, 0.5]
    assert [iso_zone(f, lim) for f in (0.0, 0.3, 0.31, 0.4, 0.45, 0.5, 0.51, 2.0)] == \
        list('AABBCCDD')


def test_window_mean_rms_and_peak_deviation():
    w = Window(2)
    for k in range(1000):
        w.add([1.0 + math.sin(2 * math.pi * k / 100), -2.0])
    assert w.mean(0) == pytest.approx(1.0, abs=1e-12)
    assert w.rms_dev(0) == pytest.approx(1 / math.sqrt(2), rel=1e-6)
    assert w.peak_dev(0) == pytest.approx(1.0, rel=1e-3)
    assert w.peak_dev(1) == 0.0 and w.mean(1) == -2.0


def test_monitor_reports_levitation_zone_and_healthy_lockstep(tmp_path):
    import os
    from amb_ros.bag import read_bag
    from amb_ros.cli.run import InProcessStack
    from amb_ros.stack import load_stack
    cfg = load_stack(os.path.join(os.path.dirname(__file__), '..', 'config', 'default.yaml'))
    cfg['plant']['duration'] = 0.4
    st = InProcessStack(cfg, tmp_path / 'bag', monitor=True)
    try:
        assert st.spin_until(lambda: st.plant.finished, 120)
        st.drain()
    finally:
        st.close()
    diag = [m for _, m in read_bag(str(tmp_path / 'bag'), ['diagnostics'])['diagnostics']]
    by = {}
    for m in diag:
        for s in m.status:
            by.setdefault(s.name, []).append(s)
    assert len(by['amb_ros/orbit']) == 4                 # t = 0.1, 0.2, 0.3, 0.4 s
    last = {name: v[-1] for name, v in by.items()}
    assert last['amb_ros/levitation'].message == 'levitating'
    kv = {k.key: k.value for k in last['amb_ros/levitation'].values}
    assert 0.0 < float(kv['lift_off_time']) < 0.05
    zone = {k.key: k.value for k in last['amb_ros/orbit'].values}['zone']
    assert zone == 'A'
    lock = {k.key: k.value for k in last['amb_ros/lockstep'].values}
    assert lock['missing'] == '0' and int(lock['steps']) == 1000    # 0.1 s status period
    assert last['amb_ros/plant'].message.startswith('finished at t = 0.4')


def test_the_monitor_statistics_equal_those_of_the_bag_at_full_speed(tmp_path):
    """A full-speed lockstep run (0.5 s: the lift-off and the unbalance-free levitation):
    the bag holds every step of every stepped topic once and in order, and every
    amb_ros/orbit and amb_ros/coils report of the monitor equals the statistics
    recomputed from the bag over the same window (the steps after the previous report
    up to its stamp; for the currents, which arrive after the state that triggers the
    report, one step earlier): mean, peak deviation and rms deviation of each axis, mean
    and maximum of each coil current."""
    import numpy as np

    from amb_ros.bag import read_bag, step_series
    from amb_ros.model.channels import AXES, COILS
    from test_stack import config, run_stack
    cfg = config(duration=0.5)
    assert run_stack(cfg, tmp_path / 'bag', timeout=180) == (5000, None)
    data = read_bag(str(tmp_path / 'bag'))
    dt = cfg['plant']['dt']
    series = {}
    for topic, field, n in (('amb/rotor/state', 'position', 6),
                            ('amb/coil/current', 'effort', 10),
                            ('amb/sensor/position', 'position', 5),
                            ('amb/sensor/current', 'effort', 10),
                            ('amb/axial/voltage', 'effort', 2),
                            ('amb/radial/voltage', 'effort', 8),
                            ('amb/sensor/keyphasor', 'position', 1)):
        stamps = [s for s, _ in data[topic]]
        assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps), topic
        t, _, X, integ = step_series(data[topic], field, dt, n)
        assert integ['missing_steps'] == 0 and integ['duplicates'] == 0, (topic, integ)
        assert integ['invalid'] == 0 and len(t) >= 5000, (topic, integ)
        series[topic] = (np.round(t / dt).astype(int), X)
    ks, X = series['amb/rotor/state']
    kc, I = series['amb/coil/current']
    reports = []
    for stamp, m in data['diagnostics']:
        for s in m.status:
            if s.name in ('amb_ros/orbit', 'amb_ros/coils'):
                reports.append((int(round(stamp * 1e-9 / dt)), s))
    orbit = [(k, s) for k, s in reports if s.name == 'amb_ros/orbit']
    assert len(orbit) == 5
    prev = -1
    for k, s in orbit:
        w = X[(ks > prev) & (ks <= k), :5]
        v = {kv.key: float(kv.value) for kv in s.values if kv.key != 'zone'}
        for j, a in enumerate(AXES):
            assert v[a + '.mean_m'] == pytest.approx(w[:, j].mean(), rel=1e-5, abs=1e-12)
            assert v[a + '.peak_m'] == pytest.approx(0.5 * np.ptp(w[:, j]), rel=1e-5,
                                                     abs=1e-12)
            assert v[a + '.rms_m'] == pytest.approx(w[:, j].std(), rel=1e-4, abs=1e-11)
        prev = k
    # the currents of step k arrive after its state, which triggers the report: the
    # coils' window ends one step earlier
    prev = -2
    for k, s in [(k, s) for k, s in reports if s.name == 'amb_ros/coils']:
        w = I[(kc > prev) & (kc <= k - 1)]
        v = {kv.key: float(kv.value) for kv in s.values}
        for j, c in enumerate(COILS):
            assert v[c + '.mean_A'] == pytest.approx(w[:, j].mean(), abs=6e-5)
            assert v[c + '.max_A'] == pytest.approx(w[:, j].max(), abs=6e-5)
        prev = k - 1


def _replay_reports(cfg, bag, slow):
    """The statuses ({name: [{key: value}]}) of a Monitor fed the recorded messages of
    ``bag`` as its tap and subscriptions hand them over (the stepped topics in batches
    of 20 ms of reception time, the trips and diagnostics one by one), at once where it
    can or, with ``slow``, always one message at a time; and its count of batches taken
    at once and one at a time. Two replays of one bag see the very same messages: a
    second run of the scenario would not (a silent controller is declared on wall
    time)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    from amb_ros.interfaces import NAMES
    from amb_ros.nodes.base import overrides
    from amb_ros.nodes.monitor import STEPPED, Monitor
    from core_runs import messages
    key = {'/' + NAMES[k]: k for k in STEPPED}
    events = sorted((t, topic, raw) for topic, msgs in messages(bag).items()
                    for t, raw in msgs)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    out = {}
    try:
        mon = Monitor(context=ctx, parameter_overrides=overrides(cfg['monitor']),
                      cli_args=['--ros-args', '-r', '__ns:=/replay'])
        published = []
        mon.pub.publish = published.append
        if slow:
            mon._decode_fast = lambda got: None
        window = None
        for t, topic, raw in events + [(math.inf, None, None)]:
            if window is not None and t >= window + 20_000_000:
                mon.process()
                window = None
            if topic in key:
                raws, times = mon.pending[key[topic]]
                raws.append(raw)
                times.append(t)
                window = t if window is None else window
            elif topic == '/' + NAMES['trip']:
                mon.on_trip(raw)
            elif topic == '/' + NAMES['diagnostics']:
                mon.on_diagnostics(raw)
        batches = (mon.fast_batches, mon.slow_batches)
        mon.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    for m in published:
        m = deserialize_message(m, DiagnosticArray) if isinstance(m, bytes) else m
        for s in m.status:
            if s.name.startswith('amb_ros/') and s.name.count('/') == 1 and \
                    s.name not in ('amb_ros/plant', 'amb_ros/margin'):
                out.setdefault(s.name, []).append(
                    dict({kv.key: kv.value for kv in s.values}, message=s.message))
    return out, batches


def _same(a, b):
    """Bit for bit (as printed): the batched sums are the one-at-a-time sums."""
    return a == b


@pytest.mark.parametrize('scenario', ['spinning', 'controller_stops'])
def test_the_batched_monitor_equals_the_monitor_one_message_at_a_time(tmp_path, scenario):
    """The monitor drains its topics in batches and computes on each batch at once; when
    a batch is not the normal stream it takes the messages one at a time through the
    handlers a callback would run. Both give the same statuses: a run at 150 Hz with
    unbalance (orbit, coils, 1x fit, saturation) and a run whose axial controller
    halts (the plant goes on without it: missing commands, saturated coils, the rotor
    on the backup bearing) report the same in every status window either way, fed the
    messages of one run's bag."""
    import os
    from amb_ros.stack import load_stack
    here = os.path.join(os.path.dirname(__file__), '..', 'config')
    if scenario == 'spinning':
        cfg = load_stack(os.path.join(here, 'unbalance_force_free.yaml'))
        cfg['plant']['duration'] = 0.3
        for vals in cfg.values():          # spun up to 150 Hz from lift-off
            if 'spin.start' in vals:
                vals.update({'spin.start': 0.05, 'spin.rate': 5000.0, 'spin.speed': 942.5})
    else:
        cfg = load_stack([os.path.join(here, 'default.yaml'),
                          os.path.join(here, 'faults', 'controller_stops.yaml')])
    from amb_ros.cli.run import InProcessStack
    st = InProcessStack(cfg, tmp_path / 'bag', monitor=True)
    try:
        assert st.spin_until(lambda: st.plant.finished, 180)
        st.drain()
    finally:
        st.close()
    fast, nb_fast = _replay_reports(cfg, tmp_path / 'bag', False)
    slow, nb_slow = _replay_reports(cfg, tmp_path / 'bag', True)
    assert nb_fast[0] > 5 and nb_slow[0] == 0 and nb_slow[1] > 5, (nb_fast, nb_slow)
    assert sorted(fast) == sorted(slow)
    assert len(fast['amb_ros/orbit']) >= 3
    for name in fast:
        assert len(fast[name]) == len(slow[name]), name
        for f, s in zip(fast[name], slow[name]):
            assert f.keys() == s.keys(), name
            bad = [k for k in f if not _same(f[k], s[k])]
            assert not bad, (name, [(k, f[k], s[k]) for k in bad])
    if scenario == 'spinning':
        sync = fast['amb_ros/synchronous'][-1]
        assert float(sync['speed_hz']) > 1.0 and float(sync['A.orbit_1x_m']) > 0.0
    else:
        lock = fast['amb_ros/lockstep'][-1]
        assert int(lock['missing']) > 0
        assert any(float(s['fraction']) > 0.1 for s in fast['amb_ros/saturation'])
