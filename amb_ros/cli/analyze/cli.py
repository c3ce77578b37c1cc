"""amb-analyze: the papers' analyses for any bearing described in YAML.

  amb-analyze roa --config config/voronkov_1991.yaml [--optimize] [--png roa.png]
  amb-analyze transient --config config/voronkov_1991.yaml [--png fig4.png]
  amb-analyze offset --config config/starikov_2023.yaml
  amb-analyze roots --config config/starikov_2023.yaml
  amb-analyze loop --config config/default.yaml [--place=-350+606j,-350-606j,-700,-87.5]
  amb-analyze modes --config config/default.yaml [--speeds 0:3200:81] [--png DIR]

Every command takes --json and then prints one JSON object with its numbers.
Exit codes: 0 done, 2 bad input (one line on stderr naming the key and range).
"""
import argparse
import json
import sys

from amb_ros.analysis.results import plain
from amb_ros.cli.analyze.inputs import default_config
from amb_ros.cli.analyze.design import cmd_design
from amb_ros.cli.analyze.identify import MAX_DELAY
from amb_ros.cli.analyze.loop import cmd_loop
from amb_ros.cli.analyze.modes import cmd_modes
from amb_ros.cli.analyze.papers import cmd_offset, cmd_roa, cmd_roots, cmd_transient
from amb_ros.cli.analyze.sensitivity import COHERENCE, cmd_sensitivity
from amb_ros.config import ConfigError, config_error_from
from amb_ros.errors import ParameterError

COMMANDS = {'roa': cmd_roa, 'transient': cmd_transient, 'offset': cmd_offset,
            'roots': cmd_roots, 'loop': cmd_loop, 'sensitivity': cmd_sensitivity,
            'design': cmd_design, 'modes': cmd_modes}

USAGE = __doc__         # the parser's description and epilog (the commands: a module each)


def build_parser():
    ap = argparse.ArgumentParser(prog='amb-analyze', description=USAGE.split('\n')[0],
                                 epilog=USAGE.split('\n', 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest='command', required=True)
    for name, helptext, default in (
            ('roa', 'region of attraction of the Voronkov law (Fig. 3)', 'voronkov_1991.yaml'),
            ('transient', 'the section-5 transients (Fig. 4)', 'voronkov_1991.yaml'),
            ('offset', 'rational magnetic-centre offset (Starikov 2023)', 'starikov_2023.yaml'),
            ('roots', 'characteristic polynomial (17) and its roots', 'starikov_2023.yaml'),
            ('loop', "the stack's controllers: roots, sampled stability, pole placement",
             'default.yaml'),
            ('sensitivity', 'ISO 14839-3 sensitivity of the implemented sampled loop per '
             'axis: peak |S|, margins, zone', 'default.yaml'),
            ('design', 'design lti controllers from the model (python-control LQG or pole '
             'placement), write a runnable stack YAML, compare with the config', 'default.yaml'),
            ('modes', 'the finite-element rotor (shaft.*, disks.*): natural frequencies, mode '
             'shapes, Campbell diagram and critical speeds', 'default.yaml')):
        sp = sub.add_parser(name, help=helptext, description=helptext)
        sp.add_argument('--config', action='append', metavar='FILE',
                        help='ROS params-file YAML (default: %s); repeated, later files '
                        'override earlier ones' % default_config(default))
        sp.set_defaults(default_config=default_config(default))
        sp.add_argument('--json', action='store_true', help='print one JSON object')
        if name in ('roa', 'transient'):
            sp.add_argument('--png', help='write the figure to this PNG file')
        if name == 'roa':
            sp.add_argument('--optimize', action='store_true',
                            help='search the admissible gains (3.2) for the largest region')
        if name == 'sensitivity':
            sp.add_argument('--speed', type=float, metavar='RAD_S',
                            help='spin speed of the linearisation [rad/s] (default: spin.speed '
                            'of the config)')
            sp.add_argument('--speeds-rpm', dest='speeds_rpm', metavar='LO:HI:N',
                            help='the margin over the speed range: peak |S| and its zone per '
                            'axis at N speeds from LO to HI rpm (a table, JSON, and with --png '
                            'sensitivity_speeds.png)')
            sp.add_argument('--speeds', metavar='LO:HI:N', help='the same in rad/s')
            sp.add_argument('--axis', help='only these axes, e.g. xa,yb (default: all)')
            sp.add_argument('--png', metavar='DIR', help='write Bode and Nyquist plots here')
            sp.add_argument('--measure', metavar='RUN', help='estimate S from a recorded run '
                            'folder (amb-run with injection.axis set) and compare')
            sp.add_argument('--bag', help='the bag of --measure (default: RUN/bag)')
            sp.add_argument('--coherence', type=float, default=COHERENCE, metavar='C',
                            help='--measure: flag the points below this coherence, in [0, 1] '
                            '(default: %(default)g)')
        if name == 'design':
            sp.add_argument('--method', choices=('lqg', 'place'), default='lqg',
                            help='discrete LQG with integral action, or pole placement '
                            '(default: %(default)s)')
            sp.add_argument('--out', metavar='YAML', help='write the designed stack here')
            sp.add_argument('--force', action='store_true', help='overwrite --out')
            for k, d, h in (('pos_scale', 1e-6, 'LQG: position error weighed as 1 at this [m]'),
                            ('volt_scale', 0.3, 'LQG: voltage weighed as 1 at this [V]'),
                            ('int_time', 0.01, 'LQG: integral weight time [s]'),
                            ('sensor_noise', 1e-9, 'LQG: Kalman filter position noise [m]'),
                            ('process_noise', 1.0, 'LQG: Kalman filter voltage noise [V]')):
                sp.add_argument('--' + k.replace('_', '-'), dest=k, type=float, default=d,
                                help=h + ' (default: %(default)g)')
            sp.add_argument('--poles', help='place: state-feedback poles [1/s], the integral '
                            'included (n + 1 for an n-state model), with =: '
                            '--poles=-300+300j,-300-300j,-600,-80')
            sp.add_argument('--observer', help='place: observer poles [1/s] (n)')
        if name == 'modes':
            sp.add_argument('--speeds', metavar='LO:HI:N', help='spin speeds of the Campbell '
                            'diagram [rad/s] (default: 0 to 2 spin.speed, 81)')
            sp.add_argument('--speeds-rpm', dest='speeds_rpm', metavar='LO:HI:N',
                            help='the same in rpm')
            sp.add_argument('--modes', type=int, metavar='N', help='modes to solve and track '
                            '(default: 8)')
            sp.add_argument('--theory', choices=('timoshenko', 'rayleigh', 'euler_bernoulli'),
                            help='beam theory (default: shaft.theory)')
            sp.add_argument('--bearing-stiffness', dest='bearing_stiffness', type=float,
                            metavar='N_M', help='both bearings kxx = kyy [N/m] (default: '
                            'bearings.*, else |k_s| of the radial bearing, the negative '
                            'stiffness a controller typically turns into a positive one of '
                            'the same size)')
            sp.add_argument('--bearing-damping', dest='bearing_damping', type=float,
                            metavar='NS_M', help='both bearings cxx = cyy [N s/m] (default: '
                            'bearings.*, else 0)')
            sp.add_argument('--unbalance', action='append', metavar='NODE:AMOUNT[:PHASE]',
                            help='a point unbalance m e [kg m] at a node, at PHASE deg from x '
                            '(repeatable; default: shaft.unbalance_*, else a uniform '
                            'eccentricity rotor.unbalance or 1 um)')
            sp.add_argument('--bearings', choices=('config', 'amb'), default='config',
                            help='the unbalance response on the configured bearings, or on '
                            'the AMBs: the radial law\'s equivalent stiffness and damping at '
                            'each speed (default: %(default)s)')
            sp.add_argument('--response-nodes', dest='response_nodes', metavar='LIST',
                            help='nodes of the unbalance response and its Bode plot, e.g. '
                            '0,8,16 (default: the bearings, disks and probes)')
            sp.add_argument('--unbalance-speeds-rpm', dest='unbalance_speeds_rpm',
                            metavar='LO:HI:N', help='speeds of the unbalance response [rpm] '
                            '(default: the Campbell speeds)')
            sp.add_argument('--png', metavar='DIR', help='write campbell.png and '
                            'mode_shapes.png here')
        if name == 'loop':
            sp.add_argument('--place', metavar='POLES',
                            help='four closed-loop poles [1/s], e.g. --place=-350+606j,-350-606j,'
                            '-700,-87.5 (with =): print the cascade gains that place them')
    sp = sub.add_parser('identify', help='fit the swept bearing\'s ks and ki and the '
                        'probes\' gain and delay to the sensitivity measured in a run; write '
                        'a params overlay of them',
                        description='fit the swept bearing\'s ks [N/m] and ki [N/A] at the '
                        'operating point, the probes\' gain and delay to the sensitivity '
                        'measured in RUN (amb-run with injection.axis set), with 95 %% '
                        'intervals and the fit quality; a parameter the sweep cannot see is '
                        'reported as not identifiable; writes RUN/identified.yaml (several '
                        'RUNs, a bearing each: one overlay of them all, in the first)')
    sp.add_argument('run', metavar='RUN', nargs='+',
                    help='an amb-run run folder (params.yaml, bag/); one per swept bearing')
    sp.add_argument('--bag', help='the bag (default: RUN/bag)')
    sp.add_argument('--coherence', type=float, default=COHERENCE, metavar='C',
                    help='use the points of at least this coherence (default: %(default)g)')
    sp.add_argument('--out', metavar='YAML', help='the overlay (default: RUN/identified.yaml)')
    sp.add_argument('--max-delay', type=int, default=MAX_DELAY, metavar='N',
                    help='probe delays tried, 0..N samples (default: %(default)s)')
    sp.add_argument('--json', action='store_true', help='print one JSON object')
    sp = sub.add_parser('report', help='a commissioning report of a run: one self-contained '
                        'HTML page', description='a commissioning report of RUN: per axis the '
                        'measured and computed sensitivity with the ISO 14839-3 zones, the '
                        'margins, the identified parameters against the model\'s, the ISO '
                        '14839-2 orbit zone, the unbalance response and the trips, in one '
                        'HTML page with its figures embedded')
    sp.add_argument('run', metavar='RUN', help='an amb-run run folder (params.yaml, bag/)')
    sp.add_argument('--out', metavar='DIR', help='write report.html here (default: RUN)')
    sp.add_argument('--coherence', type=float, default=COHERENCE, metavar='C',
                    help='trust the sweep points of at least this coherence (default: '
                    '%(default)g)')
    sp.add_argument('--json', action='store_true', help='print one JSON object')
    return ap


def main(argv=None):
    a = build_parser().parse_args(argv)
    if a.command in ('identify', 'report'):
        return _run_folder(a)
    paths = a.config or [a.default_config]
    if len(paths) > 1 and a.command in ('roa', 'transient', 'offset', 'roots'):
        print('amb-analyze: %s reads one --config (the paper\'s section of it)' % a.command,
              file=sys.stderr)
        return 2
    a.config = paths[0] if len(paths) == 1 else paths
    try:
        out, text = COMMANDS[a.command](a)
    except (ConfigError, ParameterError) as e:
        where = a.config if isinstance(a.config, str) else ' + '.join(a.config)
        print('amb-analyze: %s' % config_error_from(e, where), file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(plain(out)))
    else:
        print(text(plain(out)))
    return 0


def _run_folder(a):
    """The commands on a run folder (identify, report)."""
    from amb_ros.cli.analyze.identify import cmd_identify
    from amb_ros.cli.analyze.report import cmd_report
    a.bag = getattr(a, 'bag', None)
    where = a.run if isinstance(a.run, str) else ' + '.join(a.run)
    try:
        out, text = (cmd_identify if a.command == 'identify' else cmd_report)(a)
    except (ConfigError, ParameterError) as e:
        print('amb-analyze: %s' % config_error_from(e, where), file=sys.stderr)
        return 2
    except OSError as e:
        print('amb-analyze: %s: %s' % (where, e), file=sys.stderr)
        return 2
    print(json.dumps(plain(out)) if a.json else text(plain(out)))
    return 0
