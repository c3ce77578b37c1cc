"""Hostile and careless params files: every one is one bounded line naming the file and
what is wrong, before anything is created (no ROS needed for most)."""
import math
import os
import threading

import pytest
import yaml

from amb_ros.config import MAX_MESSAGE, ConfigError, load_params_file, section_node
from amb_ros.params import NODE_SCHEMAS, NODES
from amb_ros.stack import load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, '..', 'config', 'default.yaml')


def refused(tmp_path, data, *words):
    path = tmp_path / 'c.yaml'
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    # never a hang: the loader runs in a thread that must end (a guard, not a budget)
    got = []

    def load():
        try:
            load_stack(str(path))
            got.append(None)
        except ConfigError as e:
            got.append(e)
    th = threading.Thread(target=load, daemon=True)
    th.start()
    th.join(120)
    assert not th.is_alive(), 'the loader hangs on %r' % data[:80]
    assert isinstance(got[0], ConfigError), 'accepted: %r' % data[:80]
    msg = str(got[0])
    assert '\n' not in msg and len(msg) <= MAX_MESSAGE, msg
    for w in words:
        assert w in msg, msg
    return msg


@pytest.mark.parametrize('value', ['.nan', '.inf', '-.inf', '.NaN'])
@pytest.mark.parametrize('name', ['rotor.mass', 'rotor.s_a', 'axial_force',
                                  'radial_bearing.v_min', 'spin.start'])
def test_nan_and_inf_are_refused_for_shared_numbers(tmp_path, name, value):
    group, key = name.split('.') if '.' in name else (None, name)
    body = ('%s: {%s: %s}' % (group, key, value)) if group else '%s: %s' % (key, value)
    refused(tmp_path, '/**:\n  ros__parameters:\n    %s\n' % body, name, 'not a finite number')


def _every_float_parameter():
    for node in NODES:
        for name, (default, typ, *_rest) in NODE_SCHEMAS[node].entries.items():
            if typ is float and name not in NODE_SCHEMAS['plant'].entries or \
                    (node == 'plant' and typ is float):
                yield node, name


@pytest.mark.parametrize('node, name', sorted(set(_every_float_parameter())))
def test_nan_is_refused_for_every_float_parameter_of_every_node(tmp_path, node, name):
    """Whether the law that owns it is in use or not."""
    from amb_ros.params import SHARED
    section = '/**' if name in SHARED.entries else '/**/' + node
    parts = name.split('.')
    body = ''.join('%s%s:\n' % ('  ' * (3 + i), p) for i, p in enumerate(parts[:-1]))
    body += '%s%s: .nan\n' % ('  ' * (3 + len(parts) - 1), parts[-1])
    refused(tmp_path, '%s:\n  ros__parameters:\n%s' % (section, body), name,
            'not a finite number')


def test_nan_in_a_list_and_huge_numbers(tmp_path):
    refused(tmp_path, '/**:\n  ros__parameters:\n    gravity: [0.0, .nan, 0.0]\n', 'gravity',
            'not a finite number')
    refused(tmp_path, '/**/plant:\n  ros__parameters:\n    duration: 1.0e+300\n',
            'duration = 1e+300', 'allowed [0, 1e+06]')
    refused(tmp_path, '/**:\n  ros__parameters:\n    rotor: {mass: %s}\n' % ('9' * 400),
            'rotor.mass', 'not a finite number')


def test_duplicate_keys_and_duplicate_node_sections(tmp_path):
    refused(tmp_path, '/**:\n  ros__parameters:\n    rotor:\n      mass: 3.0\n      mass: 4.0\n',
            "key 'mass' appears twice", 'lines 4 and 5')
    refused(tmp_path, 'plant:\n  ros__parameters: {duration: 1.0}\n'
            '/**/plant:\n  ros__parameters: {duration: 2.0}\n',
            "sections 'plant' and '/**/plant' both configure node plant")
    refused(tmp_path, 'plant:\n  ros__parameters: {duration: 1.0}\n'
            'plant:\n  ros__parameters: {duration: 2.0}\n', "key 'plant' appears twice")


def test_alias_bombs_and_deep_nesting_fail_fast(tmp_path):
    bomb = 'a: &a {x: 1, y: 1}\n' + ''.join(
        '%s: &%s {a: *%s, b: *%s, c: *%s, d: *%s}\n' % ((chr(98 + i),) * 2 + (chr(97 + i),) * 4)
        for i in range(20))
    refused(tmp_path, bomb, 'YAML aliases', 'not supported')
    refused(tmp_path, '/**:\n  ros__parameters: {x: ' + '[' * 5000 + ']' * 5000 + '}\n',
            'nested deeper than 32 levels')
    refused(tmp_path, '/**:\n  ros__parameters:\n    rotor: {mass: 3.0}\n' + '#' * (2 << 20),
            'too large for a params file')


def test_bytes_that_are_not_utf8_text(tmp_path):
    refused(tmp_path, b'/**:\n  ros__parameters: {dt: 1.0e-4}\n\xff\xfe', 'not UTF-8 text',
            'offset')
    refused(tmp_path, '/**:\n  ros__parameters: {dt: 1.0e-4}\n'.encode('utf-16'), 'UTF-16')
    refused(tmp_path, b'/**:\n  ros__parameters: {model: "a\x00b"}\n', 'NUL')
    # a UTF-8 byte-order mark is fine
    path = tmp_path / 'bom.yaml'
    path.write_bytes(b'\xef\xbb\xbf/**/plant:\n  ros__parameters: {duration: 1.0}\n')
    assert load_stack(str(path))['plant']['duration'] == 1.0


def test_unreadable_paths(tmp_path):
    with pytest.raises(ConfigError, match='is a directory'):
        load_stack(str(tmp_path))
    with pytest.raises(ConfigError, match='no such config file'):
        load_stack(str(tmp_path / 'missing.yaml'))
    link = tmp_path / 'dangling.yaml'
    link.symlink_to(tmp_path / 'nowhere.yaml')
    with pytest.raises(ConfigError, match='no such config file'):
        load_stack(str(link))


def test_error_lines_stay_bounded_whatever_the_file_holds(tmp_path):
    msg = refused(tmp_path, '/**:\n  ros__parameters:\n    rotor: {mass: "%s"}\n' % ('x' * 100000),
                  'rotor.mass', 'wrong type')
    assert len(msg) < 400
    msg = refused(tmp_path, '/**:\n  ros__parameters:\n    %s: 1.0\n' % ('q' * 1000),
                  'unknown parameter')
    assert len(msg) < MAX_MESSAGE


def test_a_shared_parameter_has_one_value_for_every_node(tmp_path):
    refused(tmp_path, '/**:\n  ros__parameters: {dt: 1.0e-4}\n'
            '/**/sensors:\n  ros__parameters: {dt: 2.0e-4}\n', 'dt = 0.0001 for plant but '
            '0.0002 for sensors')
    # given once, in one node's section (as ros2 param dump writes it), it holds for all
    path = tmp_path / 'one.yaml'
    path.write_text('/plant:\n  ros__parameters: {dt: 2.0e-4, duration: 0.5, '
                    'use_sim_time: false, start_type_description_service: true}\n')
    cfg = load_stack(str(path))
    assert {cfg[n]['dt'] for n in NODES} == {2e-4}


def test_ros_own_parameters_are_accepted_and_type_checked(tmp_path):
    path = tmp_path / 'ros.yaml'
    path.write_text('/**:\n  ros__parameters: {use_sim_time: true}\n'
                    '/**/plant:\n  ros__parameters: {start_type_description_service: true}\n')
    load_stack(str(path))
    refused(tmp_path, '/**:\n  ros__parameters: {use_sim_time: 3}\n', 'use_sim_time = 3',
            'expected bool')


@pytest.mark.parametrize('key, node', [('/**', '/**'), ('plant', 'plant'), ('/plant', 'plant'),
                                       ('/**/plant', 'plant'), ('/rig2/plant', 'plant'),
                                       ('/a/b_2/radial_controller', 'radial_controller'),
                                       ('rig2/plant', None), ('/*/plant', None), ('', None),
                                       ('/rig 2/plant', None), (3, None)])
def test_section_keys_as_ros_matches_them(key, node):
    assert section_node(key) == node


def test_the_shipped_configs_use_keys_that_apply_under_any_namespace():
    cfgdir = os.path.join(HERE, '..', 'config')
    for f in sorted(os.listdir(cfgdir)):
        if not f.endswith('.yaml') or f.startswith('bag_qos'):
            continue
        doc = yaml.safe_load(open(os.path.join(cfgdir, f)))
        for key in doc:
            assert key == '/**' or key.startswith('/**/'), (f, key)
        load_params_file(os.path.join(cfgdir, f))


def test_a_zero_cascade_kp_is_refused_in_the_one_form(tmp_path):
    """The law needs Kp > 0: the schema says so itself, naming the full parameter."""
    refused(tmp_path, '/**/radial_controller:\n  ros__parameters: {cascade: {Kp: 0.0}}\n',
            'cascade.Kp = 0.0 is out of range: allowed (0, 1e+15]')


def test_setpoints_must_be_inside_the_clearance(tmp_path):
    refused(tmp_path, '/**/axial_controller:\n  ros__parameters: {setpoint: 3.0e-4}\n',
            'axial_controller.setpoint = 0.0003', 'inside the axial clearance')
    refused(tmp_path, '/**/radial_controller:\n  ros__parameters: {centre_offset: manual, '
            'setpoints: [2.0e-4, 2.0e-4, 0.0, 0.0]}\n', 'setpoints', 'bearing A')


def test_the_default_config_still_loads():
    cfg = load_stack(DEFAULT)
    assert math.isfinite(cfg['plant']['dt'])


def test_amb_run_keeps_dds_on_this_machine_unless_told_otherwise():
    from pathlib import Path
    from xml.etree import ElementTree

    from amb_ros.cli.run import localhost_only
    env = {}
    localhost_only(env)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    profile = Path(env['FASTRTPS_DEFAULT_PROFILES_FILE'])
    text = profile.read_text()
    assert '<address>127.0.0.1</address>' in text and \
        '<useBuiltinTransports>false</useBuiltinTransports>' in text

    def writers(path):
        ns = {'d': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
        (w,) = ElementTree.parse(path).getroot().findall('d:profiles/d:data_writer', ns)
        hb = w.find('d:times/d:heartbeatPeriod', ns)
        return w.get('is_default_profile'), int(hb.find('d:sec', ns).text) + 1e-9 * int(
            hb.find('d:nanosec', ns).text)
    for chose in ({'ROS_STATIC_PEERS': '10.0.0.2'}, {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'},
                  {'ROS_LOCALHOST_ONLY': '0'}):
        env = dict(chose)
        localhost_only(env)
        # the user's choice of discovery stands; the writers' heartbeat is the same
        assert {k: v for k, v in env.items() if k in chose} == chose
        assert 'ROS_AUTOMATIC_DISCOVERY_RANGE' not in env or chose.get(
            'ROS_AUTOMATIC_DISCOVERY_RANGE') == env['ROS_AUTOMATIC_DISCOVERY_RANGE']
        other = Path(env['FASTRTPS_DEFAULT_PROFILES_FILE'])
        assert '127.0.0.1' not in other.read_text()
        assert writers(other) == writers(profile) == ('true', 0.1)
    for name in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE'):
        env = {name: '/my/profile.xml'}
        localhost_only(env)
        assert env == {name: '/my/profile.xml', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def test_yaml_booleans_read_as_the_string_choice_they_spell(tmp_path):
    """`unbalance.mode: off` (YAML 1.1: the boolean false) is the choice 'off', in a file
    and live; a boolean with no such choice, and every other wrong type, is refused
    with what is allowed."""
    schema = NODE_SCHEMAS['radial_controller']
    assert schema.check_one('unbalance.mode', False) == 'off'
    assert schema.check_one('unbalance.mode', 'off') == 'off'
    with pytest.raises(ConfigError) as e:
        schema.check_one('unbalance.mode', True)        # no 'on' among the choices
    assert 'unbalance.mode = True has the wrong type' in str(e.value)
    assert ': allowed off | ' in str(e.value)
    with pytest.raises(ConfigError) as e:
        schema.check_one('cascade.Kp', '1e16')          # YAML 1.1 reads it as a string
    assert 'write it with a dot' in str(e.value) and ': allowed ' in str(e.value)
    cfg = tmp_path / 'c.yaml'
    head = '/**/radial_controller:\n  ros__parameters:\n'
    text = open(DEFAULT).read()
    assert head in text and 'unbalance.mode' not in text
    cfg.write_text(text.replace(head, head + '    unbalance.mode: off\n'))
    assert load_stack(str(cfg))['radial_controller']['unbalance.mode'] == 'off'


def test_an_unknown_name_says_which_are_allowed():
    with pytest.raises(ConfigError) as e:
        NODE_SCHEMAS['radial_controller'].check_one('cascade.kp', 1.0, where='/rc')
    assert str(e.value).startswith("/rc: unknown parameter 'cascade.kp' (did you mean "
                                   "cascade.Kp?): allowed the names in cascade.*: ")


@pytest.mark.parametrize('section, body, words', [
    ('/**/plant', 'truth: {radial_bearing: {k: -1.0e-6}}', ('truth.radial_bearing.k', 'allowed')),
    ('/**/plant', 'truth: {rotor: {mass: .inf}}', ('truth.rotor.mass', 'not a finite number')),
    ('/**/plant', 'truth: {rotor: {mass: heavy}}', ('truth.rotor.mass', 'wrong type')),
    ('/**/sensors', 'truth: {position: {delay: -2}}', ('truth.position.delay', 'allowed')),
    ('/**/plant', 'truth: {shaft: {E: -2.0e+11}}', ('truth.shaft.E', 'allowed')),
    ('/**/plant', 'truth: {shaft: {E: .nan}}', ('truth.shaft.E', 'not a finite number')),
    ('/**/plant', 'truth: {shaft: {modal_damping: 2.0}}', ('truth.shaft.modal_damping',
                                                           'allowed')),
    ('/**/plant', 'truth: {shaft: {modal_damping: soft}}', ('truth.shaft.modal_damping',
                                                            'wrong type')),
    ('/**/radial_controller', 'injection: {max_orbit: 0.0}', ('injection.max_orbit',
                                                              'allowed')),
    ('/**/radial_controller', 'injection: {max_saturation: .nan}',
     ('injection.max_saturation', 'not a finite number')),
    ('/**/radial_controller', 'injection: {safe: maybe}', ('injection.safe', 'allowed')),
    ('/**', 'bearings: {kxx: [1.0e+6]}', ('bearings.kxx', 'allowed')),
    ('/**', 'bearings: {cxx: [-1.0, 2.0]}', ('bearings.cxx', 'allowed')),
    ('/**', 'bearings: {kxy: [.nan, 0.0]}', ('bearings.kxy', 'not a finite number')),
    ('/**', 'shaft: {theory: bernoulli}', ('shaft.theory', 'allowed')),
    ('/**', 'shaft: {unbalance_nodes: [2.5]}', ('shaft.unbalance_nodes', 'allowed')),
    ('/**', 'shaft: {unbalance_amounts: [.inf]}', ('shaft.unbalance_amounts',
                                                   'not a finite number')),
    ('/**/plant', 'touchdown: {drop_log: 7}', ('touchdown.drop_log', 'wrong type')),
    ('/**', 'touchdown: {mount_stiffness: -1.0e+8}', ('touchdown.mount_stiffness', 'allowed')),
    ('/**', 'touchdown: {mount_damping: .inf}', ('touchdown.mount_damping',
                                                 'not a finite number')),
    ('/**', 'touchdown: {mount_mass: heavy}', ('touchdown.mount_mass', 'wrong type')),
    ('/**', 'touchdown: {mount_mass: 2.0e+4}', ('touchdown.mount_mass', 'allowed')),
    ('/**/monitor', 'flight: {window: 0.0}', ('flight.window', 'allowed')),
    ('/**/monitor', 'flight: {window: 60.0}', ('flight.window', 'allowed')),
    ('/**/monitor', 'flight: {post: -0.1}', ('flight.post', 'allowed')),
    ('/**/monitor', 'flight: {max_captures: 65}', ('flight.max_captures', 'allowed')),
    ('/**/monitor', 'flight: {max_captures: 2.5}', ('flight.max_captures', 'wrong type')),
    ('/**/monitor', 'flight: {path: 7}', ('flight.path', 'wrong type'))])
def test_the_commissioning_and_rotordynamics_parameters_refuse_bad_values(tmp_path, section,
                                                                         body, words):
    refused(tmp_path, '%s:\n  ros__parameters:\n    %s\n' % (section, body), *words)


@pytest.mark.parametrize('node', ['plant', 'sensors', 'axial_controller', 'radial_controller'])
@pytest.mark.parametrize('value', ['fast', '.nan', '.inf', '3'])
def test_the_loop_nodes_kernel_takes_only_its_two_choices(tmp_path, node, value):
    """``kernel`` (compiled | python) of each loop node: another word, NaN, inf or a
    number is one line naming the key and the allowed choices."""
    refused(tmp_path, '/**/%s:\n  ros__parameters:\n    kernel: %s\n' % (node, value),
            'kernel', 'compiled', 'python')


@pytest.mark.parametrize('body, words', [
    ('{port: 70000}', ('port = 70000 is out of range: allowed [0, 65535]',)),
    ('{port: 8765.5}', ('port = 8765.5 has the wrong type',)),
    ('{rate: .nan}', ('rate = nan is not a finite number: allowed (0, 1e+06]',)),
    ('{rate: .inf}', ('rate = inf is not a finite number',)),
    ('{rate: 0.0}', ('rate = 0.0 is out of range: allowed (0, 1e+06]',)),
    ('{host: "a b"}', ('host = ', 'out of range: allowed a host name or address')),
    ('{topics: [amb/nope]}', ('topics = ', 'allowed distinct contract topics')),
])
def test_the_foxglove_parameters_are_refused_in_one_line(tmp_path, body, words):
    refused(tmp_path, '/**/foxglove:\n  ros__parameters: %s\n' % body, *words)
