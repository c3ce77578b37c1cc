"""amb_ros.report without ROS: the summary of a run from the nodes' own reports (no
bag), its verdict and exit-code fields."""
import os

from amb_ros.report import summarize
from amb_ros.stack import load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')


def _final(positions, trips=(), last_contact=0):
    return {'step': 3000, 'positions': list(positions), 'contact_steps': 0,
            'last_contact_step': last_contact, 'invalid_commands': 0, 'trips': list(trips),
            'faults_injected': [[0.15, 'position probe ya open']]}


def test_without_a_bag_a_trip_is_named_and_the_run_is_tripped():
    cfg = load_stack(DEFAULT)
    trip = {'rule': 'sensor range', 'channel': 'ya', 'value': 1e-3, 'limit': 3.75e-4,
            't': 0.15, 'by': 'radial_controller'}
    later = dict(trip, t=0.16, by='axial_controller')
    out = summarize(cfg, None, None, 900.0, 3.3, final=_final([0, 0, -2.5e-4, 0, -2.5e-4],
                                                             [later, trip], 2000))
    assert out['tripped'] and not out['ok'] and not out['levitated']
    assert out['trip']['by'] == 'radial_controller' and out['trip']['t'] == 0.15
    assert 'result                    TRIPPED (exit 3): trip at t = 0.1500 s: sensor range ' \
        'on ya' in out['text']
    assert 'fault                     position probe ya open' in out['text']


def test_without_a_bag_a_levitating_run_without_trip_is_ok():
    out = summarize(load_stack(DEFAULT), None, None, 900.0, 3.3, final=_final([0.0] * 5))
    assert out['ok'] and out['levitated'] and not out['tripped']
    assert 'protection                no trip' in out['text']
    assert out['text'].rstrip().endswith('result                    OK')
    out = summarize(load_stack(DEFAULT), None, None, 900.0, 3.3, final=_final([0.0] * 5),
                    fault='lockstep fault: no valid amb/radial/voltage')
    assert not out['ok'] and 'FAILED: lockstep fault' in out['text']


def test_means_at_speed_are_over_whole_revolutions():
    """At 250 Hz and 10 kHz, a tail of 1,603 steps holds 40.075 revolutions: the mean of
    a 1x current over it is off by the leftover part of a turn; over the whole turns the
    window keeps (1,600 steps) it is the offset itself."""
    import numpy as np
    from amb_ros.report import whole_turns
    dt, f = 1e-4, 250.0
    t = dt * np.arange(16030)
    theta = (2 * np.pi * f * t) % (2 * np.pi)
    current = 2.0 + 0.5 * np.cos(2 * np.pi * f * t + 0.3)
    n = len(t) // 10
    m = whole_turns(theta, n)
    assert m == 1600
    assert abs(current[-m:].mean() - 2.0) < 1e-12
    assert abs(current[-n:].mean() - 2.0) > 1e-6          # 1.3e-5 A left of the 1x
    assert whole_turns(None, n) == n and whole_turns(np.zeros(n), n) == n  # at rest


def test_a_forged_final_report_gives_no_trip_it_cannot_describe():
    """The plant's final report travels on diagnostics, where any node may publish: its
    trips are kept only when each has the fields of a trip, with numbers for numbers."""
    import json

    from amb_ros.cli.run.processes import _trips
    trip = {'rule': 'sensor range', 'channel': 'ya', 'value': 1e-3, 'limit': 3.75e-4,
            't': 0.15, 'by': 'radial_controller'}
    assert _trips(json.dumps([trip])) == [trip]
    for forged in ('not json', '{}', '[1, "x"]', json.dumps([dict(trip, t='soon')]),
                   json.dumps([dict(trip, value=True)]), json.dumps([{'rule': 'x'}])):
        assert _trips(forged) == [], forged
    assert len(_trips(json.dumps([trip] * 100))) == 8
