"""The registry of the stack: its nodes and its topics, in two tables (no rclpy, no
physics; standard library only, setup.py and the bootstrap read it too).

``NODES``: every node of the stack, with its name (the default node name, its
params-file section and its executable), the module and class that implement it,
the function its executable runs and the schema of its own parameters. Derived
from it: the params' node sections and their order (``params``), the executables
of ``setup.py`` and of the bootstrap (``executables``), the in-process and
per-process stacks and their options (``run``).

``TOPICS``: every topic, with its key, its relative name (a namespace moves it),
message type, publisher, channel names and what it carries. Everything that names
a topic reads it here: the nodes (``nodes.base.TOPICS``), the recorder's default
topics and their types (``params``, ``bag``), the graph's owners
(``nodes.graph``), the summary's bag check (``report``).

docs/interfaces.md is generated from both (``python -m amb_ros.interfaces``) and
kept in step by a test. One QoS for every topic (``nodes.base.QOS``): RELIABLE,
VOLATILE, KEEP_LAST 1000.
"""
from dataclasses import dataclass

from amb_ros.model.channels import AXES, AXIAL_COILS, COILS, RADIAL_COILS

JOINT_STATE = 'sensor_msgs/msg/JointState'
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'
CLOCK = 'rosgraph_msgs/msg/Clock'
QOS_TEXT = 'RELIABLE, VOLATILE, KEEP_LAST 1000'
# Magnitudes no real message reaches: a finite but absurd value is refused on receipt,
# and a plant state beyond them is a fault, never published
BOUND_VOLTAGE = 1e6          # [V]
BOUND_CURRENT = 1e4          # [A]
BOUND_VELOCITY = 1e4         # [m/s]
BOUND_SPEED = 1e6            # [rad/s]


def resolve(target: str) -> object:
    """The object a ``module:attr`` target names (``attr`` may be dotted, ``Class.method``):
    imported only when asked, so that reading the registry imports nothing."""
    import importlib
    module, _, attr = target.partition(':')
    out = importlib.import_module(module)
    for part in attr.split('.'):
        out = getattr(out, part)
    return out


@dataclass(frozen=True)
class NodeSpec:
    """One node of the stack.

    ``name``: default node name, params-file section (``/**/<name>``) and executable
    (``ros2 run amb_ros <name>``); ``module``/``cls``: the rclpy node class that the
    stacks build; ``main``: the function of ``module`` the executable runs;
    ``schema``: the attribute of ``amb_ros.params`` holding its own parameters (the
    shared ``/**`` ones are added to it); ``rank``: the in-process build order (the
    plant last, once every listener exists); ``child``: its own process under
    ``amb-run --processes`` (the recorder stays in amb-run, which closes the bag
    whatever a child does); ``listens``: subscribes to the plant's state (the
    plant's start gate waits for it); ``leave_out``: the amb-run option that drops it;
    ``join``: the amb-run option that adds it (a node the stacks build only when asked);
    ``holds``: a listener other than the recorder (whose drain ends a run) that holds
    what it takes for a while and hands it on in batches (``Tap`` with a hold): the end
    of a run in one process calls its ``flush()`` while the recorder drains, so that
    what it sends last is in the bag and reaches its clients;
    ``station``: ``module:callable`` of what the core engine (``engine.core``, no DDS)
    steps in the node's place, called as ``callable(params, name, say)`` (''': the core
    engine runs without the node, as it runs without the monitor and records itself).
    A station of a node that is not one of the loop's (plant, sensors, controllers) is a
    listener: the core engine hands it every message of the topics it names in its
    ``topics`` (keys of ``TOPICS``), as ``take(key, stamp_ns, raw)`` with the bytes a
    node would receive, and calls its ``close()`` at the end (``engine.core.ListenerStation``).
    """
    name: str
    module: str
    cls: str
    main: str
    schema: str
    does: str
    rank: int
    child: bool = True
    listens: bool = False
    leave_out: str = ''
    join: str = ''
    holds: bool = False
    station: str = ''

    @property
    def target(self):
        """What its executable runs: ``module:function``."""
        return '%s:%s' % (self.module, self.main)

    def load(self):
        """The rclpy node class the stacks build (imported here, not at the registry's
        import: setup.py and the bootstrap read the registry without ROS)."""
        return resolve('%s:%s' % (self.module, self.cls))

    def build_station(self, params, say=print):
        """The core engine's station of this node (``station``) for its ``params``."""
        return resolve(self.station)(params, self.name, say)


NODES = [
    NodeSpec('plant', 'amb_ros.nodes.plant', 'Plant', 'main', 'PLANT',
             'integrates the rotor, the magnets, the coils and the backup bearing; owns the '
             'clock and the step (lockstep)', rank=5,
             station='amb_ros.engine.plant_station:PlantStation.for_node'),
    NodeSpec('sensors', 'amb_ros.nodes.sensors', 'Sensors', 'main', 'SENSORS',
             'position probes and current sensors: noise, quantisation, bandwidth, the '
             'keyphasor', rank=2, listens=True,
             station='amb_ros.engine.sensor_station:SensorStation.for_node'),
    NodeSpec('axial_controller', 'amb_ros.nodes.controller', 'AxialController',
             'main_axial', 'AXIAL', 'the axial law (z): measured position and current in, '
             'coil voltages out; protection', rank=3,
             station='amb_ros.engine.controller_station:ControllerStation.for_node'),
    NodeSpec('radial_controller', 'amb_ros.nodes.controller', 'RadialController',
             'main_radial', 'RADIAL', 'the radial law (xa, ya, xb, yb), unbalance control, '
             'the ISO 14839-3 injection; protection', rank=4,
             station='amb_ros.engine.controller_station:ControllerStation.for_node'),
    NodeSpec('monitor', 'amb_ros.nodes.monitor', 'Monitor', 'main', 'MONITOR',
             'levitation, orbit zone, saturation, lockstep health, 1x, margins, trips on '
             '/diagnostics', rank=1, listens=True, leave_out='--no-monitor', holds=True),
    NodeSpec('recorder', 'amb_ros.nodes.recorder', 'Recorder', 'main', 'RECORDER',
             'the rosbag2 MCAP bag of the contract topics', rank=0, child=False,
             listens=True, leave_out='--no-record'),
    NodeSpec('foxglove', 'amb_ros.nodes.foxglove', 'FoxgloveServer', 'main', 'FOXGLOVE',
             'a Foxglove WebSocket server (Foxglove SDK) of the contract topics, the stepped '
             'ones decimated to `rate` per second of sim time', rank=0, child=False,
             join='--foxglove', holds=True),
]
# executables that are not nodes of the stack: name -> module:function
TOOLS = {'hello': 'amb_ros.nodes.hello:main', 'analyze': 'amb_ros.cli.analyze:main',
         'run': 'amb_ros.cli.run:main'}
# Derived from NODES, kept in step in place by ``register`` (a module that imported
# them sees a registered node too): names, by name, the in-process build order (the
# plant last), the nodes a stack has unless an option leaves them out (not those an
# option adds), and the nodes of --processes (one child each)
NODE_NAMES, NODE, BUILD_ORDER, STACK, PROCESS_NODES = [], {}, [], [], []
_FOLLOWERS = []              # functions of other tables to call after a change (params)


def _derive():
    NODE_NAMES[:] = [n.name for n in NODES]
    NODE.clear()
    NODE.update((n.name, n) for n in NODES)
    BUILD_ORDER[:] = sorted(NODE_NAMES, key=lambda n: NODE[n].rank)
    STACK[:] = [n for n in BUILD_ORDER if not NODE[n].join]
    PROCESS_NODES[:] = [n.name for n in NODES if n.child and not n.join]
    for f in _FOLLOWERS:
        f()


def follow(f):
    """Call ``f()`` now and after every change of the registry (a table derived from
    NODES elsewhere: ``params``' sections and schemas)."""
    _FOLLOWERS.append(f)
    f()


class register:
    """Add ``spec`` to the stack's registry: every table derived from it (the stacks
    and their options, --processes, the listener count, the params-file sections)
    follows. ``spec.schema`` names its own parameters: an attribute of
    ``amb_ros.params`` or ``module:ATTR``. Used as a context manager (a test's
    throwaway node), it is taken out again on leaving."""

    def __init__(self, spec):
        if spec.name in NODE or spec.name in TOOLS:
            raise ValueError('node %s: the name is taken (%s)' % (
                spec.name, ', '.join(list(NODE) + list(TOOLS))))
        self.spec = spec
        NODES.append(spec)
        _derive()

    def __enter__(self):
        return self.spec

    def __exit__(self, *exc):
        NODES.remove(self.spec)
        _derive()
        return False


def left_out(no_monitor=False, no_record=False):
    """The nodes that ``--no-monitor`` / ``--no-record`` leave out of a stack (the
    registry's ``leave_out``)."""
    on = {'--no-monitor': no_monitor, '--no-record': no_record}
    return {n.name for n in NODES if n.leave_out and on.get(n.leave_out)}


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
    Topic('claim', 'amb/stack/claim', DIAGNOSTIC_ARRAY, '',
          'one status `amb_ros/claim` with `t_ns, pid, host, nodes`: an amb-run stack holds '
          'its namespace from its first second (TRANSIENT_LOCAL, so a stack started later '
          'reads it); of two claims on the same nodes the earlier one runs', recorded=False,
          many=True, who='amb-run'),
)
BY_KEY = {t.key: t for t in TOPICS}
BY_NAME = {t.name: t for t in TOPICS}
NAMES = {t.key: t.name for t in TOPICS}
RECORDED = tuple(t.name for t in TOPICS if t.recorded)
# the stepped topics whose every step the run's bag must hold (report.summarize)
JUDGED = tuple(BY_KEY[k] for k in ('state', 'coil_current', 'sensor_position',
                                   'axial_voltage', 'radial_voltage'))
# the clock's owner runs on wall time; every other node of a lockstep stack on sim time
CLOCK_OWNER = BY_KEY['clock'].owner
# the nodes that answer each step with coil voltages: the controllers
CONTROLLERS = tuple(BY_KEY[k].owner for k in ('axial_voltage', 'radial_voltage'))
# the nodes of the stepped loop, in the order the lockstep graph runs them: the plant
# (the clock's owner), the sensors (the probes' owner), the controllers
LOOP = (CLOCK_OWNER, BY_KEY['sensor_position'].owner) + CONTROLLERS


def sweep_status(controller):
    """The diagnostics status name of a controller's sweep that stopped itself."""
    return 'amb_ros/%s/injection' % controller


def _check():
    """The two tables agree: every owner is a node, names and keys are unique."""
    for t in TOPICS:
        if t.owner and t.owner not in NODE:
            raise ValueError('topic %s: owner %s is not in NODES' % (t.name, t.owner))
    for what, names in (('node', NODE_NAMES), ('topic key', [t.key for t in TOPICS]),
                        ('topic', [t.name for t in TOPICS]),
                        ('executable', list(NODE_NAMES) + list(TOOLS))):
        if len(set(names)) != len(names):
            raise ValueError('a %s appears twice in the registry' % what)


_derive()
_check()


def graph_mermaid():
    """The loop of the node graph as a Mermaid flowchart: each node, and each stepped
    topic from its publisher to the nodes that subscribe to it (``SUBSCRIBERS``; the
    recorder, which takes every recorded topic, and the clock are left out)."""
    out = ['```mermaid', 'flowchart LR']
    for n in NODES:
        if n.name != 'recorder' and not n.join:      # the loop's nodes and the monitor
            out.append('  %s([%s])' % (n.name, n.name))
    for t in TOPICS:
        subs = [s for s in SUBSCRIBERS.get(t.key, ()) if s != 'recorder']
        if t.owner and t.key != 'clock' and subs:
            out.append('  %s -- %s --> %s' % (t.owner, t.name, ' & '.join(subs)))
        some = [n for (k, n) in SOMETIMES if k == t.key]
        if some:                    # dashed: only in some configurations
            out.append('  %s -. %s .-> %s' % (t.owner, t.name, ' & '.join(some)))
    out.append('```')
    return '\n'.join(out)


# who subscribes to which topic (the recorder to every recorded one): the graph's edges
SUBSCRIBERS = {
    'clock': ('sensors', 'axial_controller', 'radial_controller', 'monitor', 'recorder'),
    'state': ('sensors', 'monitor', 'recorder'),
    'coil_current': ('sensors', 'monitor', 'recorder'),
    'sensor_position': ('axial_controller', 'radial_controller', 'monitor', 'recorder'),
    'sensor_current': ('monitor', 'recorder'),
    'axial_voltage': ('plant', 'monitor', 'recorder'),
    'radial_voltage': ('plant', 'monitor', 'recorder'),
    'keyphasor': ('radial_controller', 'recorder'),
}
# subscribers that a node has only in some configurations: (key, node) -> when
SOMETIMES = {('sensor_current', 'axial_controller'): 'law voronkov or protection.action ramp',
             ('sensor_current', 'radial_controller'): 'law voronkov or protection.action '
                                                      'ramp'}


def interfaces_markdown():
    """docs/interfaces.md: the node and topic tables and the graph, from NODES and
    TOPICS."""
    out = ['# amb_ros: interfaces', '',
           'Generated from `amb_ros/interfaces.py` by `python -m amb_ros.interfaces`; a '
           'test keeps it in step.', '',
           '## Nodes', '',
           '| node (= executable, params section) | class | own parameters | does |',
           '|---|---|---|---|']
    for n in NODES:
        out.append('| `%s` | `%s.%s` | `params.%s` | %s |' % (
            n.name, n.module, n.cls, n.schema, n.does))
    out += ['', 'Other executables: %s.' % ', '.join(
        '`%s` (`%s`)' % kv for kv in TOOLS.items()), '', '## Graph', '',
        'The stepped loop (lockstep: the plant publishes one state per step and waits for '
        'both voltages of that step). Not drawn: the recorder takes every recorded topic, '
        'every node but the plant runs on `clock`, every node publishes on `diagnostics` '
        'and every controller and the plant on `amb/protection/trip`. Dashed: only in '
        'some configurations (%s).' % '; '.join(
            '%s: %s' % (n, when) for (_, n), when in SOMETIMES.items()), '',
        graph_mermaid(), '', '## Topics', '',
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
