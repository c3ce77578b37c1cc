"""The flight recorder (amb_ros.report.flight): the last seconds before an event kept in
bounded ring buffers and captured around it, written and drawn; and amb-run's run
folder holding the capture of a trip."""
import json
import os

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
    assert fr.trigger(3000 * DT_NS, 'orbit trip', 'orbit')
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
    assert cap.to_dict() == {'reason': 'orbit trip', 'rule': 'orbit', 't_s': pytest.approx(0.3),
                             'steps': {'state': 601, 'current': 601, 'axial': 0,
                                       'radial': 0, 'measured': 0, 'measured_current': 0}}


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


def test_a_capture_is_written_as_a_bag_and_drawn(tmp_path):
    """The capture's bag holds one JointState per step and topic, stamped as captured,
    and rosbags reads it as any bag of the stack."""
    from amb_ros.bag import read_bag
    fr = FlightRecorder(DT, window=0.02, post=0.01)
    _feed(fr, 0, 1000)
    fr.trigger(500 * DT_NS, 'sensor jump on xa', 'sensor jump')
    (cap,) = fr.finish()
    joints = ['z', 'xa', 'ya', 'xb', 'yb', 'spin']
    coils = [str(j) for j in range(10)]
    topics = {'state': ('/amb/rotor/state', joints, 'position'),
              'current': ('/amb/coil/current', coils, 'effort')}
    write_capture(cap, str(tmp_path / 'c'), topics)
    plot_capture(cap, str(tmp_path / 'c.png'), {'state': joints, 'current': coils})
    got = read_bag(str(tmp_path / 'c'))
    st = got['amb/rotor/state']
    assert [ns for ns, _ in st] == list(cap.series['state'][0])
    assert list(st[10][1].name) == joints and st[10][1].position[1] == cap.series['state'][1][
        10, 1]
    cu = got['amb/coil/current']
    assert len(cu) == len(st) and cu[-1][1].effort[9] == cap.series['current'][1][-1, 9]
    assert (tmp_path / 'c.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('record', [True, False])
def test_a_tripped_run_leaves_the_window_in_its_trips_folder(tmp_path, record):
    """The graph, config/faults/probe_open.yaml: the ya probe opens at 0.15 s and the
    sensor range rule trips; with the whole bag or without it (--no-record), the run
    folder's trips/ holds a bag of the fault's window and one of each trip's, every
    step of the window in it, and the summary names them."""
    import subprocess
    import sys

    from amb_ros.bag import read_bag
    from amb_ros.cli.analyze.inputs import default_config as shipped
    from amb_ros.cli.run.outputs import default_config
    drops = tmp_path / 'machine' / 'drops.jsonl'
    (tmp_path / 'log.yaml').write_text('plant:\n  ros__parameters:\n    touchdown:\n'
                                       '      drop_log: %s\n' % drops)
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', default_config(),
                        '--config', shipped('faults/probe_open.yaml'), '--config',
                        str(tmp_path / 'log.yaml'), '--out', str(tmp_path / 'runs'),
                        '--no-plots', '--quiet', '--json'] +
                       ([] if record else ['--no-record']),
                       capture_output=True, text=True, timeout=600)
    summary = json.loads(r.stdout.splitlines()[-1])
    assert summary['tripped'], r.stdout[-2000:] + r.stderr[-2000:]
    # the fault, then the trip it set off (each controller judges every probe: both trip)
    fault, trip, *more = summary['flight_recorder']
    assert all(c['rule'] == 'sensor range' and c['t_s'] == trip['t_s'] for c in more), more
    assert fault['rule'] == 'fault' and 'position probe ya open' in fault['reason'], fault
    assert trip['rule'] == 'sensor range' and trip['reason'].startswith('trip at t = ')
    assert fault['t_s'] == pytest.approx(0.15) and trip['t_s'] >= fault['t_s']
    (folder,) = [d for d in (tmp_path / 'runs').iterdir() if d.is_dir()]
    assert (folder / 'bag').exists() == record
    # the machine's drop log: one line per captured event (cause, time, speed, bag)
    from amb_ros.model.rotor import spin_at
    from amb_ros.stack import load_stack
    p = load_stack([default_config(), shipped('faults/probe_open.yaml')])['plant']
    events = [json.loads(ln) for ln in drops.read_text().splitlines()
              if 'event' in json.loads(ln)]
    assert [e['event'] for e in events] == [c['rule'] for c in summary['flight_recorder']]
    assert events[1]['cause'] == trip['reason'] and events[1]['bag'] == trip['bag']
    assert events[1]['spin_rad_s'] == spin_at(trip['t_s'], p['spin.speed'], p['spin.rate'],
                                              p['spin.start'])[0]
    assert trip['bag'].startswith(str(folder / 'trips'))
    text = (folder / 'summary.txt').read_text()
    assert 'flight recorder           capture 2 at t = %.4f s' % trip['t_s'] in text, text
    got = read_bag(trip['bag'])
    k = [ns // DT_NS for ns, _ in got['amb/rotor/state']]
    t_trip = round(trip['t_s'] / DT)
    # the window's every step: 0.5 s before (the run's start, here) to 0.1 s after
    assert k == list(range(k[0], k[-1] + 1)) and k[0] == 0 and k[-1] == t_trip + 1000
    assert trip['steps']['state'] == len(k)
    for key in ('amb/coil/current', 'amb/axial/voltage', 'amb/radial/voltage',
                'amb/sensor/position', 'amb/sensor/current'):
        assert len(got[key]) == len(k), key
    # what the controllers read: the open ya probe at its full scale from the fault on
    fs = load_stack([default_config(), shipped('faults/probe_open.yaml')])['sensors'][
        'position.full_scale']
    ya = {ns // DT_NS: m.position[2] for ns, m in got['amb/sensor/position']}
    k_fault = round(fault['t_s'] / DT)
    assert abs(ya[k_fault + 1]) == pytest.approx(fs) and abs(ya[k_fault - 10]) < 0.5 * fs
    assert open(trip['png'], 'rb').read(4) == b'\x89PNG'
    if record:                 # the commissioning report shows every capture
        from amb_ros.cli import analyze
        assert analyze.main(['report', str(folder)]) == 0
        page = (folder / 'report.html').read_text()
        assert page.count('<img alt="flight recorder: ') == len(summary['flight_recorder'])
        assert 'the bag <code>trips/%s</code>' % os.path.basename(trip['bag']) in page


def test_a_flight_folder_that_cannot_be_written_is_named_and_the_verdict_stands(tmp_path):
    """flight.path on a file: the monitor says it cannot write there, the run's verdict
    and exit code are the trip's as without the recorder."""
    import subprocess
    import sys

    from amb_ros.cli.analyze.inputs import default_config as shipped
    from amb_ros.cli.run.outputs import default_config
    blocker = tmp_path / 'not_a_folder'
    blocker.write_text('x')
    (tmp_path / 'flight.yaml').write_text('monitor:\n  ros__parameters:\n    flight:\n'
                                          '      path: %s\n' % (blocker / 'trips'))
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config', default_config(),
                        '--config', shipped('faults/probe_open.yaml'), '--config',
                        str(tmp_path / 'flight.yaml'), '--out', str(tmp_path / 'runs'),
                        '--no-plots', '--no-record', '--json'],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 3, r.stdout[-2000:] + r.stderr[-2000:]
    summary = json.loads(r.stdout.splitlines()[-1])
    assert summary['tripped'] and 'flight_recorder' not in summary
    assert 'flight recorder: cannot write %s' % (blocker / 'trips') in r.stdout + r.stderr


def test_a_sweep_that_stops_itself_leaves_its_window_without_a_bag(tmp_path):
    """The graph, the commissioning sweep without its computed amplitudes: it saturates
    at 1 kHz and stops itself; with --no-record the run is FAILED as with a bag, and the
    run folder's trips/ holds the window around the stop, as a bag rosbags reads, every
    step of it, and the summary names it."""
    import subprocess
    import sys

    from amb_ros.bag import read_bag
    from amb_ros.cli.analyze.inputs import default_config as shipped
    (tmp_path / 'unsafe.yaml').write_text('/**/radial_controller:\n  ros__parameters:\n'
                                          '    injection: {safe: false}\n')
    r = subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--config',
                        shipped('commissioning.yaml'), '--config', str(tmp_path / 'unsafe.yaml'),
                        '--out', str(tmp_path / 'runs'), '--no-plots', '--quiet', '--json',
                        '--no-record'], capture_output=True, text=True, timeout=600)
    summary = json.loads(r.stdout.splitlines()[-1])
    # the verdict without a bag is the one with it (test_commissioning: FAILED, the stop)
    assert summary.get('injection_stopped'), r.stdout[-2000:] + r.stderr[-2000:]
    (folder,) = [d for d in (tmp_path / 'runs').iterdir() if d.is_dir()]
    text = (folder / 'summary.txt').read_text()
    assert not summary['ok'] and r.returncode != 0, r.returncode
    assert 'result                    FAILED: radial_controller: the sweep stopped' in text, text
    (cap,) = [c for c in summary['flight_recorder'] if c['rule'] == 'sweep']
    assert cap['reason'].startswith('sweep stopped: ') and 'saturated' in cap['reason'], cap
    got = read_bag(cap['bag'])
    k = [ns // DT_NS for ns, _ in got['amb/rotor/state']]
    t = round(cap['t_s'] / DT)
    assert k == list(range(k[0], k[-1] + 1)) and k[0] == t - 5000 and k[-1] >= t
    assert not (folder / 'bag').exists()
    assert 'flight recorder           capture 1 at t = %.4f s (sweep stopped: ' % cap['t_s'] \
        in text, text


def test_a_sweep_stop_counts_only_where_a_controller_was_given_a_sweep():
    """Without a bag the summary takes a stopped sweep from the controllers; a status of
    that name in a run without a sweep (diagnostics is everyone's topic) flips nothing."""
    from amb_ros.cli.analyze.inputs import default_config as shipped
    from amb_ros.report import summarize
    from amb_ros.stack import load_stack
    stop = {'t': 1.8, 'text': 'radial_controller: the sweep stopped itself at t = 1.8 s'}
    final = {'step': 100, 'positions': [0.0] * 5, 'contact_steps': 0,
             'last_contact_step': 0, 'trips': [], 'injection_stopped': stop}
    for files, stopped in (([shipped('default.yaml')], False),
                           ([shipped('commissioning.yaml')], True)):
        out = summarize(load_stack(files), None, None, 1.0, 1.0, None, None, 100, dict(final))
        assert bool(out.get('injection_stopped')) == stopped and out['ok'] != stopped, files
        assert ('sweep stopped itself' in out['text']) == stopped, out['text']
