"""Monitor statistics and zones, and what it reports from a real run."""
import math

import pytest

pytest.importorskip('rclpy')
from amb_ros.analysis.iso14839 import iso_zone  # noqa: E402
from amb_ros.nodes.monitor import Window  # noqa: E402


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
    from amb_ros.run import InProcessStack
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
