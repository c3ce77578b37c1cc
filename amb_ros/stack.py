"""The stack's parameters (one schema per node, ``/**`` shared) and the builders that
turn them into core objects. No ROS here: the nodes declare these parameters with
ROS descriptors, the entry script validates a whole YAML with them, and tests and
benchmarks build the same plant, sensors and laws without any node.

Parameter names are the dotted ROS names (``rotor.mass``); SI units throughout
(Voronkov's dimensionless units for ``model: voronkov_linear``).
"""
import math

from amb_ros.analysis.cascade import magnet_axis, sampled_spectral_radius
from amb_ros.config import ConfigError, Schema, config_error_from, load_params_file, params_for
from amb_ros.control.cascade import CascadeGains, three_loop_gains
from amb_ros.control.laws import cascade_law
from amb_ros.control.voronkov import VoronkovAxialLaw, VoronkovRadialLaw
from amb_ros.errors import ParameterError
from amb_ros.model.magnet import MagnetPair
from amb_ros.model.plant import G_STD, LinearVoronkovPlant, NonlinearPlant, PlantParams
from amb_ros.model.rotor import RotorParams, SpinProfile
from amb_ros.model.sensors import ProbeEffects, SensorModel
from amb_ros.model.touchdown import TouchdownBearing

NODES = ('plant', 'sensors', 'axial_controller', 'radial_controller', 'monitor', 'recorder')
MODELS = ('nonlinear', 'voronkov_linear')
LAWS = ('three_loop', 'cascade', 'pid', 'voronkov')

# ------------------------------------------------------------------ schemas

SHARED = Schema()
_S = SHARED.add
_S('dt', 1e-4, 'control period (one lockstep step) [s]', lo=1e-6, hi=0.1)
_S('model', 'nonlinear', 'plant model', choices=MODELS)
for _n, _d, _desc, _lo in (
        ('mass', 36.0, 'rotor mass [kg]', 0.0), ('Jt', 2.9, 'transverse inertia [kg m^2]', 0.0),
        ('Jp', 0.3, 'polar inertia [kg m^2]', None), ('s_a', -0.3, 'bearing A from the centre '
                                                     'of mass along the shaft [m]', None),
        ('s_b', 0.3, 'bearing B from the centre of mass [m]', None),
        ('unbalance', 0.0, 'eccentricity of the centre of mass [m]', None),
        ('unbalance_phase', 0.0, 'angle of the unbalance at theta = 0 [rad]', None)):
    _S('rotor.' + _n, _d, _desc, lo=0.0 if _n in ('Jp', 'unbalance') else _lo,
       open_lo=_lo == 0.0 and _n not in ('Jp', 'unbalance'))
_S('spin.speed', 0.0, 'final spin speed [rad/s]', lo=0.0, hi=1e5)
_S('spin.rate', 0.0, 'spin-up acceleration [rad/s^2]', lo=0.0)
_S('spin.start', 0.0, 'time the spin-up starts [s]', lo=0.0)
_S('gravity', [0.0, -G_STD, 0.0], 'gravity in the machine frame (X, Y across, Z along the '
   'shaft) [m/s^2]', check=lambda v: len(v) == 3 and all(
       isinstance(x, float) and abs(x) < 1e3 for x in v), allowed='three numbers, |g| < 1000',
   typ=list)
_S('axes_angle_deg', 45.0, 'bearing x axis from machine X [deg]', lo=-180.0, hi=180.0)
_S('axial_force', 0.0, 'constant external thrust along +z [N]')
for _b, _k, _bias, _vmax in (('radial_bearing', 7.8e-6, 2.0, 100.0),
                             ('axial_bearing', 7.8e-6, 2.0, 100.0)):
    _S(_b + '.k', _k, 'force constant of F = k i^2/g^2 [N m^2/A^2]', lo=0.0, open_lo=True)
    _S(_b + '.gap', 5e-4, 'air gap of each magnet at the centre [m]', lo=0.0, hi=0.1,
       open_lo=True)
    _S(_b + '.R', 1.0, 'resistance of one coil [Ohm]', lo=0.0, open_lo=True)
    _S(_b + '.L_leak', 0.005, 'leakage inductance of one coil [H]', lo=0.0)
    _S(_b + '.bias_current', _bias, 'bias current of both coils [A]', lo=0.0)
    _S(_b + '.v_max', _vmax, 'amplifier upper limit per coil [V]', lo=0.0, open_lo=True)
    _S(_b + '.v_min', -_vmax, 'amplifier lower limit per coil (0: unipolar PWM) [V]')
_S('touchdown.radial_clearance', 2.5e-4, 'radius of the radial backup bearing [m]', lo=0.0,
   open_lo=True)
_S('touchdown.axial_clearance', 2.5e-4, 'axial play of the backup bearing [m]', lo=0.0,
   open_lo=True)
_S('touchdown.restitution', 0.0, 'coefficient of restitution', lo=0.0, hi=1.0)
_S('voronkov.kappa', 3.0, 'm l^2/(4J) of the dimensionless model (2.2)', lo=0.0, open_lo=True)
_S('voronkov.h', 0.4, 'back-EMF damping b^2/(a R t_m)', lo=0.0)
_S('voronkov.T', 2.0, 'coil time constant L/(R t_m)', lo=0.0, open_lo=True)
_S('voronkov.u_max', 1.0, 'saturation u+ = u- of the modal law', lo=0.0, open_lo=True,
   read_only=False)
_S('voronkov.beta0', 10.0, 'amplifier gain (3.5) of the modal law; > 0.5 radial, > 1 axial',
   lo=0.5, open_lo=True, read_only=False)
_S('voronkov.grid', 201, 'region-of-attraction grid (amb-analyze)', lo=11, hi=2001)
_S('voronkov.dt', 0.001, 'transient integration step (amb-analyze)', lo=0.0, hi=0.05,
   open_lo=True)

PLANT = Schema()
PLANT.add('substeps', 2, 'RK4 sub-steps per control period', lo=1, hi=1000)
PLANT.add('mode', 'lockstep', 'lockstep: advance when both commands arrived; realtime: on a '
          'wall timer with the latest commands', choices=('lockstep', 'realtime'))
PLANT.add('realtime_factor', 0.1, 'realtime mode: simulated seconds per wall second (the '
          'wall timer period is dt / realtime_factor)', lo=0.0, hi=10.0, open_lo=True)
PLANT.add('duration', 0.0, 'simulated time to run, 0 = until stopped [s]', lo=0.0)
PLANT.add('initial', 'resting', 'initial state: resting on the backup bearing, centred '
          '(levitated at bias), or near Voronkov node 1 / node 2', choices=(
              'resting', 'centred', 'voronkov_node1', 'voronkov_node2'))
PLANT.add('initial_factor', 0.95, 'Voronkov starts: fraction of the node distance',
          lo=0.0, hi=10.0)
PLANT.add('lockstep_timeout', 2.0, 'wall time a command may be missing before a fault [s]',
          lo=0.0, open_lo=True, read_only=False)
PLANT.add('startup_timeout', 20.0, 'wall time to wait for the first commands [s]', lo=0.0,
          open_lo=True)
PLANT.add('min_subscribers', 0, 'before the first step, wait until /amb/rotor/state has this '
          'many subscriptions matched (the entry script: sensors, monitor, recorder)',
          lo=0, hi=100)
PLANT.add('start_settle', 0.0, 'then keep re-publishing step 0 this long (wall s) so that '
          'every listener matched every publisher', lo=0.0, hi=60.0)
PLANT.add('clock_every', 10, 'publish /clock every N steps', lo=1, hi=1000000)

SENSORS = Schema()
for _grp, _unit, _counts in (('position', 'm', 'counts_per_metre'),
                             ('current', 'A', 'counts_per_ampere')):
    SENSORS.add(_grp + '.noise', 0.0, 'white noise standard deviation [%s]' % _unit, lo=0.0,
                read_only=False)
    SENSORS.add(_grp + '.' + _counts, 0.0, 'quantisation of the converter, 0 = none '
                '[1/%s]' % _unit, lo=0.0)
    SENSORS.add(_grp + '.offset', 0.0, 'constant error [%s]' % _unit, read_only=False)
    SENSORS.add(_grp + '.delay', 0, 'delay [samples]', lo=0, hi=1000)
    SENSORS.add(_grp + '.bandwidth', 0.0, 'probe -3 dB frequency, 0 = infinite [Hz]', lo=0.0)
SENSORS.add('position.runout', 0.0, 'once-per-revolution error amplitude [m]', lo=0.0)
SENSORS.add('position.runout_phase', 0.0, 'runout phase [rad]')
SENSORS.add('seed', 0, 'seed of the noise', lo=0, hi=2 ** 31 - 1)
SENSORS.add('sensor_offset_a', 0.0, 'axial distance from bearing A to its probe plane '
            '(non-collocation) [m]')
SENSORS.add('sensor_offset_b', 0.0, 'axial distance from bearing B to its probe plane [m]')


def _controller_schema(axial):
    c = Schema()
    c.add('law', 'cascade', 'control law', choices=LAWS)
    if axial:
        c.add('setpoint', 0.0, 'axial position to hold [m]', read_only=False)
    else:
        c.add('centre_offset', 'rational', 'radial setpoints: rational = Starikov & '
              'Kostyukov offset that carries the weight with equal currents; none = the '
              'centre; manual = ``setpoints``', choices=('rational', 'none', 'manual'))
        c.add('setpoints', [0.0, 0.0, 0.0, 0.0], 'manual setpoints xa, ya, xb, yb [m]',
              check=lambda v: len(v) == 4, allowed='four numbers', typ=list)
    c.add('ramp_time', 0.2, 'lift-off: the setpoint moves from the first measurement to the '
          'target in this time [s]', lo=0.0)
    c.add('derivative_filter', 5e-5, 'time constant of the derivative filters [s]', lo=0.0)
    for g, d, desc in (('Kp', 1.0e6, 'V/m'), ('Ki', 7.6e7, 'V/(m s)'), ('Kd', 2.7e3, 'V s/m'),
                       ('Kdd', 3.6, 'V s^2/m')):
        c.add('cascade.' + g, d, 'cascade gain [%s]' % desc, lo=0.0, read_only=False)
    for g, d, desc in (('Kp', 6.2e3, 'V/m'), ('Ki', 2.5e5, 'V/(m s)'), ('Kd', 184.0, 'V s/m')):
        c.add('pid.' + g, d, 'PID gain [%s]' % desc, lo=0.0, read_only=False)
    for g, d, desc in (('k_pwm', 1.221e-4, 'PWM gain, 1/8190 for 12 bits'),
                       ('U', 60.0, 'PWM supply [V]'), ('k_os', 1e7, 'sensor gain [counts/m]'),
                       ('k_pd', 2.0, 'PD gain'), ('T_pd', 0.079, 'PD time constant [s]'),
                       ('k_p', 2.0, 'P gain'), ('k_v', 0.0008, 'derivative term [s]'),
                       ('T_i', 0.008, 'integral time constant [s]')):
        c.add('three_loop.' + g, d, 'three-loop controller: %s' % desc, lo=0.0,
              open_lo=g not in ('T_pd', 'k_v'), read_only=g in ('k_pwm', 'U', 'k_os'))
    return c


AXIAL = _controller_schema(True)
RADIAL = _controller_schema(False)

MONITOR = Schema()
MONITOR.add('status_period', 0.1, 'period of /diagnostics and the status line [s, sim time]',
            lo=0.0, open_lo=True)
MONITOR.add('iso_zone_limits', [0.3, 0.4, 0.5], 'ISO 14839-2 zone boundaries A/B, B/C, C/D '
            'as fractions of the backup-bearing clearance', typ=list,
            check=lambda v: len(v) == 3 and 0 < v[0] < v[1] < v[2] <= 1,
            allowed='three increasing fractions in (0, 1]')
MONITOR.add('levitation_margin', 0.9, 'levitating while every bearing stays within this '
            'fraction of its clearance', lo=0.0, hi=1.0, open_lo=True)
RECORDER = Schema()
RECORDER.add('path', 'amb_bag', 'bag directory to create (must not exist)')
RECORDER.add('topics', ['/clock', '/amb/rotor/state', '/amb/coil/current',
                        '/amb/sensor/position', '/amb/sensor/current', '/amb/axial/voltage',
                        '/amb/radial/voltage', '/diagnostics'], 'topics to record', typ=list,
             check=lambda v: all(isinstance(x, str) and x.startswith('/') for x in v),
             allowed='absolute topic names')

NODE_SCHEMAS = {'plant': SHARED.merged(PLANT), 'sensors': SHARED.merged(SENSORS),
                'axial_controller': SHARED.merged(AXIAL),
                'radial_controller': SHARED.merged(RADIAL),
                'monitor': SHARED.merged(MONITOR), 'recorder': SHARED.merged(RECORDER)}


def node_section(name, values):
    """Only the parameters of ``name``'s own schema (without the shared ones)."""
    own = {'plant': PLANT, 'sensors': SENSORS, 'axial_controller': AXIAL,
           'radial_controller': RADIAL, 'monitor': MONITOR, 'recorder': RECORDER}[name]
    return {k: v for k, v in values.items() if k in own.entries}


def load_stack(path, check_gains=True):
    """Validate a whole stack YAML: {node: {param: value}} with defaults filled in.

    Unknown sections or keys, wrong types and out-of-range values raise ConfigError
    naming the file, the key, the value and the allowed range; so do inconsistent
    physics (e.g. a clearance larger than the gap), found by building the objects.
    """
    sections = load_params_file(path)
    for sec in sections:
        if sec.lstrip('/') not in NODES and sec != '/**':
            raise ConfigError('%s: unknown section %r; known: /**, %s' % (path, sec,
                                                                         ', '.join(NODES)))
    for key in sections.get('/**', {}):
        owners = [n for n in NODES if key in NODE_SCHEMAS[n].entries]
        if key != 'use_sim_time' and key not in SHARED.entries and owners:
            raise ConfigError('%s: %r is a parameter of %s, not a shared one: put it under '
                              '"%s: ros__parameters:" instead of "/**"' % (
                                  path, key, ' and '.join(owners), owners[0]))
    out = {}
    for name in NODES:
        vals = params_for(sections, name)
        vals.pop('use_sim_time', None)
        out[name] = NODE_SCHEMAS[name].validate(vals, where=path)
    try:
        build_plant(out['plant'])
        build_sensors(out['sensors'])
        for axial, key in ((True, 'axial_controller'), (False, 'radial_controller')):
            build_law(out[key], axial)
            try:
                if check_gains:
                    check_stability(out[key], axial)
            except ParameterError as e:
                raise ParameterError('%s.%s' % (key, e.name), e.value, e.allowed)
    except ParameterError as e:
        raise config_error_from(e, path)
    return out


# ------------------------------------------------------------------ builders

def magnet_pair(p, prefix):
    return MagnetPair(k=p[prefix + '.k'], gap=p[prefix + '.gap'], R=p[prefix + '.R'],
                      L_leak=p[prefix + '.L_leak'], bias_current=p[prefix + '.bias_current'],
                      v_max=p[prefix + '.v_max'], v_min=p[prefix + '.v_min'])


def axis_pair(p, axial):
    """The MagnetPair of the axial or of the radial bearing."""
    return magnet_pair(p, 'axial_bearing' if axial else 'radial_bearing')


def plant_params(p):
    rotor = RotorParams(m=p['rotor.mass'], Jt=p['rotor.Jt'], Jp=p['rotor.Jp'],
                        s_a=p['rotor.s_a'], s_b=p['rotor.s_b'], unbalance=p['rotor.unbalance'],
                        unbalance_phase=p['rotor.unbalance_phase'])
    return PlantParams(rotor=rotor, axial=magnet_pair(p, 'axial_bearing'),
                       radial=magnet_pair(p, 'radial_bearing'),
                       touchdown=TouchdownBearing(p['touchdown.radial_clearance'],
                                                  p['touchdown.axial_clearance'],
                                                  p['touchdown.restitution']),
                       gravity=tuple(p['gravity']), axes_angle=math.radians(p['axes_angle_deg']),
                       spin=SpinProfile(p['spin.speed'], p['spin.rate'], p['spin.start']),
                       axial_force=p['axial_force'])


def build_plant(p):
    """(plant object, initial state) for the plant's parameters."""
    if p['model'] == 'voronkov_linear':
        from amb_ros.analysis.voronkov import node_starts
        kappa, h, T = p['voronkov.kappa'], p['voronkov.h'], p['voronkov.T']
        pl = LinearVoronkovPlant(kappa, h, T)
        init = p.get('initial', 'centred')
        if init in ('voronkov_node1', 'voronkov_node2'):
            _, _, starts = node_starts(kappa, h, T, p['voronkov.u_max'], p['initial_factor'])
            x = starts[0 if init == 'voronkov_node1' else 1][1]
            return pl, pl.state_from_planes(x, x)
        return pl, pl.state()
    pl = NonlinearPlant(plant_params(p))
    init = p.get('initial', 'resting')
    if init == 'resting':
        return pl, pl.resting_state()
    if init == 'centred':
        return pl, pl.state()
    raise ParameterError('initial', init, 'resting | centred for model nonlinear')


def build_sensors(p):
    dt = p['dt']
    pos = ProbeEffects(noise=p['position.noise'], counts_per_unit=p['position.counts_per_metre'],
                       offset=p['position.offset'], runout=p['position.runout'],
                       runout_phase=p['position.runout_phase'], delay=p['position.delay'],
                       bandwidth=p['position.bandwidth'])
    cur = ProbeEffects(noise=p['current.noise'], counts_per_unit=p['current.counts_per_ampere'],
                       offset=p['current.offset'], delay=p['current.delay'],
                       bandwidth=p['current.bandwidth'])
    planes = None
    if p['sensor_offset_a'] or p['sensor_offset_b']:
        planes = (p['rotor.s_a'] + p['sensor_offset_a'], p['rotor.s_b'] + p['sensor_offset_b'])
    return SensorModel(dt, pos, cur, seed=p['seed'], bearing_planes=(p['rotor.s_a'], p['rotor.s_b']),
                       sensor_planes=planes)


def rational_setpoints(p):
    """Starikov & Kostyukov's offset per radial axis: equal bias currents carry the
    gravity share of that axis (solved by the bracketing root of their (2))."""
    from amb_ros.analysis.starikov import offset_physical_root
    pp = plant_params(p)
    mp = pp.radial
    gx, gy, _ = pp.gravity_bearing_axes
    r = pp.rotor
    share = (r.s_b / r.span, -r.s_a / r.span)       # static share of bearings A, B
    out = []
    for bearing in (0, 1):
        for g in (gx, gy):
            m = r.m * share[bearing] * abs(g) / G_STD
            if m == 0 or mp.bias_current == 0:
                out.append(0.0)
                continue
            y = offset_physical_root(mp.k, 2 * mp.R * mp.bias_current, mp.R, m, mp.gap, g=G_STD,
                                     max_offset=pp.touchdown.radial_clearance)
            out.append(-math.copysign(y, g))
    return [out[0], out[1], out[2], out[3]]


def radial_setpoints(p):
    mode = p['centre_offset']
    if mode == 'rational':
        return rational_setpoints(p)
    if mode == 'manual':
        return [float(v) for v in p['setpoints']]
    return [0.0] * 4


def law_gains(p):
    """CascadeGains of a cascade, PID or three-loop law."""
    law = p['law']
    if law == 'cascade':
        return CascadeGains(Kp=p['cascade.Kp'], Ki=p['cascade.Ki'], Kd=p['cascade.Kd'],
                            Kdd=p['cascade.Kdd'])
    if law == 'pid':
        return CascadeGains(Kp=p['pid.Kp'], Ki=p['pid.Ki'], Kd=p['pid.Kd'])
    if law == 'three_loop':
        g = {k: p['three_loop.' + k] for k in ('k_pwm', 'U', 'k_os', 'k_pd', 'T_pd', 'k_p',
                                               'k_v', 'T_i')}
        return three_loop_gains(**g)
    raise ParameterError('law', law, 'cascade | pid | three_loop for gains')


def build_law(p, axial):
    """The control-law object of the axial (``axial=True``) or radial controller."""
    law = p['law']
    dt = p['dt']
    if law == 'voronkov':
        if p['model'] == 'voronkov_linear':
            kappa, h, T = p['voronkov.kappa'], p['voronkov.h'], p['voronkov.T']
            scales, bias = None, 0.0
        else:
            kappa, h, T, scales = voronkov_machine(p, axial)
            bias = axis_pair(p, axial).bias_voltage
        beta0, u_max = p['voronkov.beta0'], p['voronkov.u_max']
        if axial:
            return voronkov_param(VoronkovAxialLaw, h, T, beta0, u_max, bias, scales)
        return voronkov_param(VoronkovRadialLaw, kappa, h, T, beta0, u_max, bias, scales)
    if p['model'] == 'voronkov_linear':
        raise ParameterError('law', law, "'voronkov' with model voronkov_linear")
    mp = axis_pair(p, axial)
    gains = law_gains(p)
    setpoints = [p['setpoint']] if axial else radial_setpoints(p)
    if law == 'three_loop':
        U, k_pwm = p['three_loop.U'], p['three_loop.k_pwm']
        # the paper's PWM holds U/2 on both coils: that must be the bearing's bias
        if abs(0.5 * U - mp.bias_voltage) > 0.01 * mp.bias_voltage + 1e-12:
            raise ParameterError('three_loop.U', U, '2 R I0 = %g V for this bearing (the PWM '
                                 'holds U/2 on both coils at the bias current %g A)'
                                 % (2 * mp.bias_voltage, mp.bias_current))
        if U > mp.v_max + 1e-12:
            raise ParameterError('three_loop.U', U, '<= the amplifier limit v_max = %g V'
                                 % mp.v_max)
        return cascade_law(1 if axial else 4, gains, dt, 0.5 * U, 0.0, U, setpoints,
                           p['derivative_filter'], pwm_step=k_pwm * U, ramp_time=p['ramp_time'])
    return cascade_law(1 if axial else 4, gains, dt, mp.bias_voltage, mp.v_min, mp.v_max,
                       setpoints, p['derivative_filter'], ramp_time=p['ramp_time'])


def voronkov_machine(p, axial):
    """(kappa, h, T, scales) of Voronkov's (2.2) for the physical machine: the radial
    planes from ``PlantParams.radial_plane`` (bearings at +-l/2), the axial analogue
    with t_m^2 = m/a; u_m is the largest voltage difference of a pair around its bias."""
    pp = plant_params(p)
    mp = pp.axial if axial else pp.radial
    u_m = mp.max_voltage_difference
    if u_m <= 0:
        raise ParameterError('bias_current', mp.bias_current, 'with R * bias_current strictly '
                             'inside [v_min, v_max] for the modal law')
    if not axial:
        rp = pp.radial_plane()
        kappa, h, T = rp.dimensionless
        sc = rp.scales
        return kappa, h, T, {'eta_m': sc['eta_m'], 't_m': sc['t_m'], 'I_m': sc['I_m'],
                             'u_m': u_m}
    L, R = mp.differential_circuit
    a, b = mp.ks, mp.ki
    t_m = math.sqrt(pp.rotor.m / a)
    I_m = u_m / R
    return 1.0, b * b / (a * R * t_m), L / (R * t_m), {'eta_m': b * I_m / a, 't_m': t_m,
                                                         'I_m': I_m, 'u_m': u_m}


def modal_masses(p, axial):
    """Masses one bearing axis sees: translation m s_b/l (bearing A) and tilt Jt/(s l)."""
    r = plant_params(p).rotor
    if axial:
        return [r.m]
    return [r.m * r.s_b / r.span, r.m * -r.s_a / r.span, r.Jt / (r.s_b * r.span),
            r.Jt / (-r.s_a * r.span)]


def voronkov_param(f, *args):
    """Call a Voronkov law constructor or setter; its ParameterError (the core's own
    stability rule, e.g. beta0 > 1 for the axial law) names the ROS parameter."""
    try:
        return f(*args)
    except ParameterError as e:
        raise ParameterError('voronkov.' + e.name, e.value, e.allowed) from None


def operating_points(p, axial):
    """The (setpoint [m], modal mass [kg]) pairs a controller's axes work at, once each."""
    setpoints = [p['setpoint']] if axial else radial_setpoints(p)
    return sorted({(round(y, 12), round(m, 9)) for y in setpoints
                   for m in modal_masses(p, axial)})


def check_stability(p, axial, gains=None, changed=None):
    """Spectral radius of the sampled loop (analysis.cascade) at every operating point;
    ParameterError naming the (``changed``) gains if any is >= 1."""
    if p['law'] == 'voronkov':
        return None
    mp = axis_pair(p, axial)
    gains = gains or law_gains(p)
    worst = max(sampled_spectral_radius(m, magnet_axis(mp, y), gains, p['dt'],
                                        p['derivative_filter'])
                for y, m in operating_points(p, axial))
    if worst >= 1.0:
        names = changed or [p['law'] + ' gains']
        value = (p[names[0]] if len(names) == 1 else tuple(p[n] for n in names)) \
            if changed else gains
        raise ParameterError(', '.join(names), value,
                             'values that keep the sampled closed loop stable: with these '
                             'its spectral radius is %.4f >= 1 at the operating point '
                             '(amb_ros.analysis.cascade)' % worst)
    return worst


# ------------------------------------------------------------------ docs

def markdown_tables():
    """The parameter tables of the README (``python -m amb_ros.stack``; a test keeps
    the README in step with the schemas)."""
    out = []
    for title, sch in (('shared (`/**`)', SHARED), ('plant', PLANT), ('sensors', SENSORS),
                       ('axial_controller', AXIAL), ('radial_controller', RADIAL),
                       ('monitor', MONITOR), ('recorder', RECORDER)):
        out += ['#### %s' % title, '', '| parameter | default | allowed | live | meaning |',
                '|---|---|---|---|---|']
        for name, (default, _, _, allowed, desc) in sch.entries.items():
            live = '' if sch.meta[name]['read_only'] else 'yes'
            out.append('| `%s` | `%s` | %s | %s | %s |' % (
                name, default, allowed.replace('|', '\\|'), live, desc.replace('|', '\\|')))
        out.append('')
    return '\n'.join(out)


if __name__ == '__main__':
    print(markdown_tables())
