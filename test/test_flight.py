"""The flight recorder (amb_ros.report.flight): the last seconds before an event kept in
bounded ring buffers and captured around it, written and drawn; and amb-run's run
folder holding the capture of a trip."""
import json

import numpy as np
import pytest

from amb_ros.errors import ParameterError
from amb_ros.report.flight import FlightRecorder, plot_capture, write_capture

DT = 1e-4
DT_NS = 100_000


def _feed(fr, k0, k1, block=250):
    """Steps k0..k1-1 in blocks: a state whose position is its step, currents 2x."""
    for a in range(k0, k1, block):
        k = np.arange(a, min(a + block, k1))
        ns = k * DT_NS
        fr.add(state=(ns, np.column_stack([k * 1.0] * 6), ns),
               current=(ns, np.column_stack([2.0 * k] * 10), ns))


def test_a_capture_holds_the_window_before_the_event_and_the_post_after():
    fr = FlightRecorder(DT, window=0.05, post=0.01, max_captures=2)
    _feed(fr, 0, 3000)
    assert fr.trigger(3000 * DT_NS, 'orbit trip')
    _feed(fr, 3000, 3050)
    assert not fr.captures                  # its post (100 steps) has not passed yet
    _feed(fr, 3050, 5000)
    (cap,) = fr.captures
    s, v = cap.series['state']
    # 500 steps before (the window) to 100 after (the post), every one, in order
    assert s[0] == (3000 - 500) * DT_NS and s[-1] == 3100 * DT_NS
    assert (np.diff(s) == DT_NS).all() and (v[:, 0] == s / DT_NS).all()
    sc, vc = cap.series['current']
    assert (sc == s).all() and (vc[:, 3] == 2 * vc[:, 0] / 2).all()
    assert cap.to_dict() == {'reason': 'orbit trip', 't_s': pytest.approx(0.3),
                             'steps': {'state': 601, 'current': 601, 'axial': 0,
                                       'radial': 0}}


def test_memory_is_bounded_and_the_first_events_are_kept():
    fr = FlightRecorder(DT, window=0.01, post=0.0, max_captures=1)
    n = {k: r.n for k, r in fr.rings.items()}
    _feed(fr, 0, 20000, block=5000)        # blocks larger than the ring
    # the rows held: the window and a slack, never the run (2 s here)
    assert all(r.values.shape[0] == n[k] for k, r in fr.rings.items() if r.values is not None)
    assert max(n.values()) * DT < 0.25
    assert fr.trigger(19999 * DT_NS, 'first') and not fr.trigger(19999 * DT_NS, 'second')
    (cap,) = fr.finish()
    assert cap.reason == 'first' and len(cap.series['state'][0]) == 101


def test_an_event_at_the_runs_end_is_captured_with_what_came_after_it():
    fr = FlightRecorder(DT, window=0.01, post=0.05)
    _feed(fr, 0, 1000)
    fr.trigger(990 * DT_NS, 'fault: probe open')
    assert not fr.captures
    (cap,) = fr.finish()
    assert cap.series['state'][0][-1] == 999 * DT_NS


@pytest.mark.parametrize('kw, name', [({'window': 0.0, 'post': 0.1}, 'flight.window'),
                                      ({'window': 0.1, 'post': -1.0}, 'flight.post')])
def test_a_bad_window_names_the_parameter(kw, name):
    with pytest.raises(ParameterError, match=name):
        FlightRecorder(DT, **kw)


def test_a_capture_is_written_and_drawn(tmp_path):
    fr = FlightRecorder(DT, window=0.02, post=0.01)
    _feed(fr, 0, 1000)
    fr.trigger(500 * DT_NS, 'sensor jump on xa')
    (cap,) = fr.finish()
    names = {'state': ['z', 'xa', 'ya', 'xb', 'yb', 'spin'], 'current': [str(j) for j in
                                                                        range(10)]}
    write_capture(cap, str(tmp_path / 'c.npz'), names)
    plot_capture(cap, str(tmp_path / 'c.png'), names)
    z = np.load(tmp_path / 'c.npz')
    assert str(z['reason']) == 'sensor jump on xa' and int(z['t_ns']) == 500 * DT_NS
    assert (z['state_stamp_ns'] == cap.series['state'][0]).all()
    assert json.loads(str(z['names']))['state'][1] == 'xa'
    assert (tmp_path / 'c.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_amb_run_keeps_the_capture_of_a_trip_in_its_run_folder(tmp_path):
    """The graph: both amplifiers of ya open at 0.15 s and the orbit rule trips; the
    monitor's flight recorder leaves the capture in the run folder's flight/, the
    summary names it, and the capture shows the orbit leaving before the trip."""
    import subprocess
    import sys

    from amb_ros.cli.run.common import default_config
    from amb_ros.cli.analyze.common import default_config as shipped
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', default_config(),
                        '--config', shipped('faults/amplifier_open.yaml'), '--out',
                        str(tmp_path), '--no-plots', '--quiet', '--json'],
                       capture_output=True, text=True, timeout=600)
    summary = json.loads(r.stdout.splitlines()[-1])
    assert summary['tripped'], r.stdout[-2000:] + r.stderr[-2000:]
    fault, cap = summary['flight_recorder']        # the fault, then the trip it led to
    assert fault['reason'].startswith('fault: ') and 'amplifier open on ya' in fault['reason']
    assert cap['reason'].startswith('trip at t = ') and 'orbit' in cap['reason']
    assert fault['t_s'] == pytest.approx(0.15) and cap['t_s'] > fault['t_s']
    (folder,) = [d for d in tmp_path.iterdir() if d.is_dir()]
    text = (folder / 'summary.txt').read_text()
    assert 'flight recorder           capture 2 at t = %.4f s' % cap['t_s'] in text, text
    z = np.load(cap['npz'])
    s, x = z['state_stamp_ns'], z['state']
    t_trip = int(z['t_ns'])
    before = s < t_trip
    assert before.sum() > 1000 and (s > t_trip).any()
    # the ya orbit (joint 2) grows towards the trip: its last 10 ms before it out-swing
    # the first 10 ms of the window
    ya = x[:, 2]
    assert np.ptp(ya[before][-100:]) > 3 * np.ptp(ya[before][:100])
    assert open(cap['png'], 'rb').read(4) == b'\x89PNG'
