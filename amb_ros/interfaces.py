"""The topic contract in one table (no rclpy, no physics).

Every topic of the stack, with its key, its relative name (a namespace moves it),
message type, publisher, channel names and what it carries. Everything that names
a topic reads it here: the nodes (``nodes.common.TOPICS``), the recorder's default
topics and their types (``params``, ``bag``), the graph's owners
(``nodes.graph``), the summary's bag check (``report``), and
docs/interfaces.md (``python -m amb_ros.interfaces``, kept in step by a test).
One QoS for every topic (``nodes.common.QOS``): RELIABLE, VOLATILE, KEEP_LAST 1000.
"""
from dataclasses import dataclass

from amb_ros.model.channels import AXES, AXIAL_COILS, COILS, RADIAL_COILS

JOINT_STATE = 'sensor_msgs/msg/JointState'
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'
CLOCK = 'rosgraph_msgs/msg/Clock'
QOS_TEXT = 'RELIABLE, VOLATILE, KEEP_LAST 1000'


@dataclass(frozen=True)
class Topic:
    """One topic of the contract.

    ``owner`` is the one node that publishes it, or '' where another may (``many``:
    several at once, so no sequence-number gap check); ``field`` is the JointState
    field of a topic with one message per step ('' otherwise), ``names`` its channel
    names.
    """
    key: str
    name: str
    type: str
    owner: str
    carries: str
    field: str = ''
    names: tuple = ()
    recorded: bool = True
    many: bool = False
    who: str = ''                       # who publishes, where no one node does

    @property
    def stepped(self):
        return bool(self.field)


TOPICS = (
    Topic('clock', 'clock', CLOCK, 'plant', 'sim time, every `clock_every` steps'),
    Topic('state', 'amb/rotor/state', JOINT_STATE, 'plant',
          'position [m], velocity [m/s] (truth, bearing axes; with `rotor.model: flexible` '
          'also the probe planes `xa_probe ... yb_probe`); `spin`: angle [rad] in [0, 2 pi), '
          'speed [rad/s]', 'position', tuple(AXES) + ('spin',)),
    Topic('coil_current', 'amb/coil/current', JOINT_STATE, 'plant',
          'effort: coil current [A] (truth)', 'effort', tuple(COILS)),
    Topic('sensor_position', 'amb/sensor/position', JOINT_STATE, 'sensors',
          'position [m], velocity [m/s] (measured)', 'position', tuple(AXES)),
    Topic('sensor_current', 'amb/sensor/current', JOINT_STATE, 'sensors',
          'effort: coil current [A] (measured)', 'effort', tuple(COILS)),
    Topic('axial_voltage', 'amb/axial/voltage', JOINT_STATE, 'axial_controller',
          'effort: coil voltage [V]', 'effort', tuple(AXIAL_COILS)),
    Topic('radial_voltage', 'amb/radial/voltage', JOINT_STATE, 'radial_controller',
          'effort: coil voltage [V]', 'effort', tuple(RADIAL_COILS)),
    Topic('diagnostics', 'diagnostics', DIAGNOSTIC_ARRAY, '',
          'the monitor\'s `amb_ros/levitation`, `amb_ros/orbit` (zone A-D), `amb_ros/coils`, '
          '`amb_ros/saturation`, `amb_ros/lockstep`, `amb_ros/graph` (foreign publishers), '
          '`amb_ros/synchronous` (1x orbit and currents), `amb_ros/margin` (computed ISO '
          '14839-3 zone per axis), `amb_ros/protection` (trips and injected faults); each '
          'node\'s `amb_ros/<node>/fault` (a fault injected) and `amb_ros/<node>/inputs` '
          '(refused messages); the plant\'s `amb_ros/plant` (finished / fault, final '
          'state, the run\'s trips as JSON); each controller\'s '
          '`amb_ros/<controller>/margin`', many=True,
          who='every node'),
    Topic('injection', 'amb/injection', JOINT_STATE, '',
          'position: injected d [m], velocity: its frequency [Hz], effort: e = measured + d '
          '[m] (ISO 14839-3 sweep)', who='the controller with `injection.axis` set'),
    Topic('keyphasor', 'amb/sensor/keyphasor', JOINT_STATE, 'sensors',
          'position: phase since the once-per-revolution mark [rad], velocity: speed '
          '[rad/s] (0, 0 until two marks were seen)', 'position', ('shaft',)),
    Topic('trip', 'amb/protection/trip', DIAGNOSTIC_ARRAY, '',
          'one ERROR status `amb_ros/<who>/trip` with `rule, channel, value, limit, t`; '
          'every controller de-levitates from its next step (docs/faults.md)', many=True,
          who='a controller, the plant (silent controller), an operator'),
)
BY_KEY = {t.key: t for t in TOPICS}
BY_NAME = {t.name: t for t in TOPICS}
NAMES = {t.key: t.name for t in TOPICS}
RECORDED = tuple(t.name for t in TOPICS if t.recorded)
# the stepped topics whose every step the run's bag must hold (report.summarize)
JUDGED = tuple(BY_KEY[k] for k in ('state', 'coil_current', 'sensor_position',
                                   'axial_voltage', 'radial_voltage'))


def interfaces_markdown():
    """docs/interfaces.md: the topic table, generated from TOPICS."""
    out = ['# amb_ros: interfaces', '',
           'Generated from `amb_ros/interfaces.py` by `python -m amb_ros.interfaces`; a '
           'test keeps it in step.', '',
           'Names are relative: under `--ros-args -r __ns:=/rig2` (or `amb-run --namespace '
           'rig2`) every topic moves to `/rig2/...`. QoS of every topic: %s. Every message '
           'carries `header.stamp` = the step\'s sim time; channel order is given by '
           '`name`; SI units.' % QOS_TEXT, '',
           '| topic | type | publisher | `name` | carries |', '|---|---|---|---|---|']
    for t in TOPICS:
        out.append('| `%s` | %s | %s | %s | %s |' % (
            t.name, t.type.replace('/msg/', '/'), t.owner or t.who,
            ', '.join('`%s`' % n for n in t.names), t.carries))
    out += ['', 'One message per step (lockstep): %s.' % ', '.join(
        '`%s`' % t.name for t in TOPICS if t.stepped), '']
    return '\n'.join(out)


if __name__ == '__main__':
    print(interfaces_markdown(), end='')
