"""What a ROS user watches a run with, on one real run of the graph (rclpy, Fast DDS):
the Foxglove WebSocket server of ``amb-run --foxglove`` followed by a WebSocket client
speaking the Foxglove protocol, the diagnostics aggregator's analyzers over every status
the run published, and the shipped layouts' diagnostics series."""
import json
import re
import struct
import threading
import time

import pytest
import yaml

from amb_ros.interfaces import BY_KEY, NODES
from amb_ros.cli.run import InProcessStack

from core_runs import CONFIG, messages, scenario
from test_layouts import _plotjuggler_series

SUBPROTOCOL = 'foxglove.sdk.v1'
DURATION = 0.25


class Client:
    """A Foxglove WebSocket client in a thread: the server's info, its channel
    advertisements, and every message of the channels it subscribed to."""

    def __init__(self, port):
        self.uri = 'ws://127.0.0.1:%d' % port
        self.info, self.channels, self.got = None, {}, {}
        self.subscribed = threading.Event()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        from websockets.exceptions import ConnectionClosed
        from websockets.sync.client import connect
        try:
            with connect(self.uri, subprotocols=[SUBPROTOCOL], open_timeout=60,
                         max_size=None) as self.ws:
                assert self.ws.subprotocol == SUBPROTOCOL
                self._frames()
        except ConnectionClosed:
            return

    def _frames(self):
        for frame in self.ws:
            if isinstance(frame, str):
                op = json.loads(frame)
                if op['op'] == 'serverInfo':
                    self.info = op
                elif op['op'] == 'advertise':
                    for ch in op['channels']:
                        self.channels[ch['id']] = ch
                    if not self.subscribed.is_set():
                        self._subscribe()
            else:
                opcode, sub, ts = struct.unpack_from('<BIQ', frame)
                assert opcode == 1
                self.got.setdefault(sub, []).append((ts, bytes(frame[13:])))

    def _subscribe(self):
        self.subs = {i + 1: cid for i, cid in enumerate(sorted(self.channels))}
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': sid, 'channelId': cid} for sid, cid in self.subs.items()]}))
        self.subscribed.set()

    def by_topic(self):
        return {self.channels[cid]['topic']: self.got.get(sid, [])
                for sid, cid in self.subs.items()}


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    """The default stack for 0.25 s with the bag, the monitor and the Foxglove server (any
    free port), the client subscribed to every channel before the first step."""
    cfg = scenario(['default.yaml'], DURATION)
    bag = tmp_path_factory.mktemp('viewers') / 'bag'
    st = InProcessStack(cfg, bag, monitor=True, join=['foxglove'],
                        extra={'foxglove': {'port': 0}})
    client = None
    try:
        fox = st.nodes['foxglove']
        client = Client(fox.port)
        assert client.subscribed.wait(60)
        # subscribed once the server has the client as a sink of every channel
        t_end = time.monotonic() + 60
        while not all(ch.has_sinks() for ch in fox.channels.values()):
            assert time.monotonic() < t_end, 'the subscriptions never reached the server'
            time.sleep(0.01)
        assert st.spin_until(lambda: st.plant.finished, 300)
        st.drain()
        assert st.fault() is None
        sent = dict(fox.sent)
    finally:
        st.close()                                   # the server stops: the client's end
    client.thread.join(timeout=60)
    assert not client.thread.is_alive()
    return client, messages(bag), sent, cfg, bag


def test_the_server_says_who_it_is_and_advertises_every_topic(run):
    client, bag, _, cfg, path = run
    assert client.info is not None and client.info['name'] == 'amb_ros'
    topics = {ch['topic']: ch for ch in client.channels.values()}
    want = set(cfg['foxglove']['topics'])
    assert {t.lstrip('/') for t in topics} == want
    from rosbags.rosbag2 import Reader
    with Reader(path) as r:
        schemas = {c.topic: (c.msgtype, c.msgdef.data) for c in r.connections}
    for topic, ch in topics.items():
        assert ch['encoding'] == 'cdr' and ch['schemaEncoding'] == 'ros2msg', ch
        if topic in schemas:                         # the schema rosbag2 wrote, to the byte
            assert (ch['schemaName'], ch['schema']) == schemas[topic], topic


def _stamp(raw):
    sec, nsec = struct.unpack_from('<iI', raw, 4)
    return sec * 1_000_000_000 + nsec


def test_each_stepped_topic_is_the_bags_at_every_10_ms_of_sim_time(run):
    """At the default 100 Hz one message in a hundred of a 10 kHz loop: the one at each
    multiple of 10 ms, byte for byte the bag's, with its stamp as its log time."""
    client, bag, sent, cfg, _ = run
    got = client.by_topic()
    period = int(round(1e9 / cfg['foxglove']['rate']))
    for key in ('state', 'coil_current', 'sensor_position', 'axial_voltage', 'radial_voltage',
                'keyphasor'):
        topic = '/' + BY_KEY[key].name
        mine = got[topic]
        ref = [raw for _, raw in bag[topic] if _stamp(raw) % period == 0]
        assert len(ref) == int(DURATION * cfg['foxglove']['rate']) + 1, (topic, len(ref))
        assert [raw for _, raw in mine] == ref, topic
        assert [ts for ts, _ in mine] == [_stamp(raw) for raw in ref], topic
        assert sent[BY_KEY[key].name] == len(ref)


def test_diagnostics_are_forwarded_whole(run):
    client, bag, _, _, _ = run
    topic = '/' + BY_KEY['diagnostics'].name
    mine = [raw for _, raw in client.by_topic()[topic]]
    assert mine and mine == [raw for _, raw in bag[topic]][:len(mine)]
    assert len(mine) >= len(bag[topic]) - 1      # the monitor's last, after the server stopped


def _statuses(bag):
    from amb_ros.bag import typestore
    ts = typestore()
    out = {}
    for _, raw in bag['/' + BY_KEY['diagnostics'].name]:
        for s in ts.deserialize_cdr(raw, 'diagnostic_msgs/msg/DiagnosticArray').status:
            out.setdefault(s.name, set()).update(kv.key for kv in s.values)
    return out


def _analyzers():
    doc = yaml.safe_load(open(CONFIG + '/diagnostics_aggregator.yaml'))
    (params,) = doc.values()
    p = params['ros__parameters']
    return {k: v for k, v in p.items() if isinstance(v, dict)}


def _matches(an, name):
    """diagnostic_aggregator's GenericAnalyzer: an exact name (expected, name), a prefix
    (startswith), a substring (contains) or a regular expression (regex, searched)."""
    return (name in an.get('expected', ()) or name in an.get('name', ()) or
            any(name.startswith(s) for s in an.get('startswith', ())) or
            any(c in name for c in an.get('contains', ())) or
            any(re.search(r, name) for r in an.get('regex', ())))


def test_every_status_falls_under_exactly_one_analyzer(run):
    """Every status of the run, and each node's fault, inputs and trip statuses and each
    controller's margin (named after the registry's nodes)."""
    _, bag, _, _, _ = run
    analyzers = _analyzers()
    assert all(a['type'] == 'diagnostic_aggregator/GenericAnalyzer' and a['path']
               for a in analyzers.values())
    names = set(_statuses(bag))
    assert {'amb_ros/levitation', 'amb_ros/orbit', 'amb_ros/coils', 'amb_ros/lockstep'} <= names
    for n in NODES:
        names |= {'amb_ros/%s/%s' % (n.name, what) for what in ('fault', 'inputs', 'trip')}
        if n.name.endswith('_controller'):
            names.add('amb_ros/%s/margin' % n.name)
    names.add('amb_ros/plant')
    for name in sorted(names):
        hits = [k for k, a in analyzers.items() if _matches(a, name)]
        assert len(hits) == 1, (name, hits)


def test_the_layouts_diagnostics_series_are_the_runs(run, tmp_path):
    """The statuses the layouts draw exist in the run (the orbit's with its zone), and
    PlotJuggler's diagnostics curves are series its parser makes of the bag."""
    import xml.etree.ElementTree as ET

    from amb_ros import layouts
    _, bag, _, _, path = run
    st = _statuses(bag)
    for name, _, key in layouts.STATUSES:
        assert name in st, name
        assert not key or key in st[name], (name, key)
    series = _plotjuggler_series(path)
    root = ET.fromstring((layouts.LAYOUT_DIR / layouts.PLOTJUGGLER_FILE).read_text())
    diag = [c.get('name') for c in root.iter('curve')
            if c.get('name').startswith('/diagnostics/')]
    assert diag and all(d in series for d in diag), set(diag) - series


def _amb_run(tmp_path, *args):
    import subprocess
    import sys
    return subprocess.run([sys.executable, '-m', 'amb_ros.cli.run', '--out', str(tmp_path / 'o'),
                           '--quiet'] + list(args), capture_output=True, text=True,
                          timeout=600, stdin=subprocess.DEVNULL)


@pytest.mark.parametrize('args, words', [
    (['--foxglove', 'http://x'], "--foxglove = 'http://x': allowed [HOST:]PORT"),
    (['--foxglove', '70000'], 'PORT in 0..65535'),
    (['--foxglove', '8765', '--engine', 'core'], '--foxglove serves a run of the node graph'),
    (['--foxglove', '8765', '--faults', CONFIG + '/faults'], 'leave out --faults')])
def test_a_bad_foxglove_option_is_one_line_before_anything_starts(tmp_path, args, words):
    r = _amb_run(tmp_path, *args)
    assert r.returncode == 2, r.stderr
    err = r.stderr.strip()
    assert words in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / 'o').exists()


def test_amb_run_with_foxglove_on_a_port_in_use_is_one_line(tmp_path):
    """A port some other server holds: exit 2, one line naming the node and the port, no
    traceback."""
    import socket
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        port = s.getsockname()[1]
        r = _amb_run(tmp_path, '--foxglove', str(port), '--duration', '0.01')
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith('amb-run: ')]
    assert len(lines) == 1 and 'cannot serve Foxglove on 127.0.0.1:%d' % port in lines[0], \
        r.stderr[-2000:]
    assert 'Traceback' not in r.stderr


def test_amb_run_with_foxglove_ends_ok_and_the_bag_is_whole(tmp_path):
    r = _amb_run(tmp_path, '--foxglove', '127.0.0.1:0', '--duration', '0.05')
    assert r.returncode == 0, (r.stdout[-2000:], r.stderr[-2000:])
    assert re.search(r'result\s+OK', r.stdout) and 'none missing' in r.stdout
    assert re.search(r'Foxglove WebSocket server on ws://127\.0\.0\.1:\d+', r.stderr), \
        r.stderr[-2000:]


def test_the_foxglove_parameters_are_read_only_live(ros_context):
    """Every foxglove parameter is read at start (the server is bound then): a live set,
    NaN or not, is refused in one line and the value stays."""
    from rclpy.parameter import Parameter

    from amb_ros.nodes.foxglove import FoxgloveServer
    node = FoxgloveServer(context=ros_context, parameter_overrides=[Parameter('port', value=0)])
    try:
        for name, value in (('rate', 50.0), ('rate', float('nan')), ('port', 9000),
                            ('host', '0.0.0.0')):
            r = node.set_parameters([Parameter(name, value=value)])[0]
            assert not r.successful and 'read-only' in r.reason, (name, r.reason)
        assert node.get_parameter('rate').value == 100.0
    finally:
        node.destroy_node()
