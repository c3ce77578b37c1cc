"""The stack's parameters: one schema per node, ``/**`` shared (no ROS, no physics).

The nodes declare these with ROS descriptors, the entry script validates a whole
YAML with them (``stack.load_stack``), and the README's tables are generated from
them (``python -m amb_ros.params``). Dotted ROS names (``rotor.mass``), SI units
(Voronkov's dimensionless units for ``model: voronkov_linear``). Every number has a
finite range: NaN and inf are refused everywhere (``config.Schema``).
"""
from amb_ros.config import Schema
from amb_ros.interfaces import NODES as _REGISTRY, RECORDED, TOPICS as _TOPICS
from amb_ros.interfaces import follow as _follow_registry
from amb_ros.model.channels import AXES
from amb_ros.model import faults as _faults
from amb_ros.model.plant import G_STD

_CONTRACT = RECORDED
NODES = []                  # the params-file sections, in order (the registry's, _follow)
MODELS = ('nonlinear', 'voronkov_linear')
LAWS = ('three_loop', 'cascade', 'pid', 'voronkov', 'lti')

# ------------------------------------------------------------------ schemas

SHARED = Schema()
_S = SHARED.add
_S('dt', 1e-4, 'control period (one lockstep step) [s]', lo=1e-6, hi=0.1)
_S('model', 'nonlinear', 'plant model', choices=MODELS)
for _n, _d, _desc, _lo, _hi, _open in (
        ('mass', 36.0, 'rotor mass [kg]', 0.0, 1e5, True),
        ('Jt', 2.9, 'transverse inertia [kg m^2]', 0.0, 1e4, True),
        ('Jp', 0.3, 'polar inertia [kg m^2]', 0.0, 1e4, False),
        ('s_a', -0.3, 'bearing A from the centre of mass along the shaft [m]', -10.0, 10.0,
         False),
        ('s_b', 0.3, 'bearing B from the centre of mass [m]', -10.0, 10.0, False),
        ('unbalance', 0.0, 'eccentricity of the centre of mass [m]', 0.0, 0.01, False),
        ('unbalance_phase', 0.0, 'angle of the unbalance at theta = 0 [rad]', -100.0, 100.0,
         False)):
    _S('rotor.' + _n, _d, _desc, lo=_lo, hi=_hi, open_lo=_open)
_S('spin.speed', 0.0, 'final spin speed [rad/s]', lo=0.0, hi=1e5)
_S('spin.rate', 0.0, 'spin-up acceleration [rad/s^2]', lo=0.0, hi=1e6)
_S('spin.start', 0.0, 'time the spin-up starts [s]', lo=0.0, hi=1e6)
_S('gravity', [0.0, -G_STD, 0.0], 'gravity in the machine frame (X, Y across, Z along the '
   'shaft) [m/s^2]', check=lambda v: len(v) == 3 and all(
       isinstance(x, float) and abs(x) < 1e3 for x in v), allowed='three numbers, |g| < 1000',
   typ=list)
_S('axes_angle_deg', 45.0, 'bearing x axis from machine X [deg]', lo=-180.0, hi=180.0)
_S('axial_force', 0.0, 'constant external thrust along +z [N]', lo=-1e6, hi=1e6)
for _b, _k, _bias, _vmax in (('radial_bearing', 7.8e-6, 2.0, 100.0),
                             ('axial_bearing', 7.8e-6, 2.0, 100.0)):
    _S(_b + '.k', _k, 'force constant of F = k i^2/g^2 [N m^2/A^2]', lo=0.0, hi=1.0,
       open_lo=True)
    _S(_b + '.gap', 5e-4, 'air gap of each magnet at the centre [m]', lo=0.0, hi=0.1,
       open_lo=True)
    _S(_b + '.R', 1.0, 'resistance of one coil [Ohm]', lo=0.0, hi=1e4, open_lo=True)
    _S(_b + '.L_leak', 0.005, 'leakage inductance of one coil [H]', lo=0.0, hi=100.0)
    _S(_b + '.bias_current', _bias, 'bias current of both coils [A]', lo=0.0, hi=1e3)
    _S(_b + '.v_max', _vmax, 'amplifier upper limit per coil [V]', lo=0.0, hi=1e5,
       open_lo=True)
    _S(_b + '.v_min', -_vmax, 'amplifier lower limit per coil (0: unipolar PWM) [V]',
       lo=-1e5, hi=1e5)
_S('touchdown.radial_clearance', 2.5e-4, 'radius of the radial backup bearing [m]', lo=0.0,
   hi=0.1, open_lo=True)
_S('touchdown.axial_clearance', 2.5e-4, 'axial play of the backup bearing [m]', lo=0.0,
   hi=0.1, open_lo=True)
_S('touchdown.restitution', 0.0, 'coefficient of restitution', lo=0.0, hi=1.0)
_S('touchdown.model', 'projection', 'radial backup bearing: projection = put back on the '
   'clearance circle, no friction (lift-off studies); contact = stiffness, damping, Coulomb '
   'friction and a race with inertia (drops at speed, backward whirl: model.touchdown)',
   choices=('projection', 'contact'))
_S('touchdown.stiffness', 1e8, 'contact: radial stiffness of the backup bearing [N/m]',
   lo=1e3, hi=1e11)
_S('touchdown.damping', 2e4, 'contact: damping of the contact [N s/m]', lo=0.0, hi=1e9)
_S('touchdown.friction', 0.2, 'contact: Coulomb coefficient between shaft and race (0: none)',
   lo=0.0, hi=2.0)
_S('touchdown.shaft_radius', 0.05, 'contact: journal radius at the backup bearing [m]', lo=0.0,
   hi=10.0, open_lo=True)
_S('touchdown.race_inertia', 0.0, 'contact: polar inertia of the inner race, 0 = a fixed '
   'sleeve [kg m^2]', lo=0.0, hi=1e3)
_S('touchdown.race_drag', 0.0, 'contact: viscous drag torque of the race [N m s]', lo=0.0,
   hi=1e6)
_S('touchdown.slip_velocity', 0.1, 'contact: slip speed over which the Coulomb force builds up '
   '(regularisation) [m/s]', lo=0.0, hi=100.0, open_lo=True)
_S('touchdown.mount_stiffness', 0.0, 'contact: radial stiffness of the mount the backup '
   'bearing\'s housing sits on, 0 = rigid (model.touchdown) [N/m]', lo=0.0, hi=1e11)
_S('touchdown.mount_damping', 0.0, 'contact: damping of that mount, 0 without a '
   'mount_stiffness [N s/m]', lo=0.0, hi=1e9)
_S('touchdown.mount_mass', 0.0, 'contact: mass of the housing on the mount, > 0 with a '
   'mount_stiffness and 0 without [kg]', lo=0.0, hi=1e4)
# The finite-element rotor (model.shaft) of amb-analyze modes: by default a model of
# the default machine: a 0.8 m hollow steel shaft (110/80 mm) with a 3.95 kg disk at
# each end, 36.0 kg, Jt 2.91, Jp 0.300 about the centre, bearings at +-0.3 m; its first
# free-free bending mode is at 587 Hz, 2.3 times the 250 Hz running speed.
def _floats(n_max, ok, allowed, n_min=1):
    return dict(typ=list, check=lambda v: n_min <= len(v) <= n_max and all(ok(x) for x in v),
                allowed=allowed)


_S('rotor.model', 'rigid', 'rigid = the 5-DOF rigid rotor (rotor.*); flexible = the reduced '
   'finite-element rotor of shaft.* and disks.* (model.flexible): rotor.mass, Jt, Jp, s_a, '
   's_b must then be its rigid-body properties (within 1 %)', choices=('rigid', 'flexible'))
_S('shaft.lengths', [0.05] * 16, 'finite-element rotor: element lengths from one end [m]',
   **_floats(400, lambda x: 0 < x <= 10, '1 to 400 lengths in (0, 10] m'))
_S('shaft.outer_diameters', [0.11] * 16, 'element outer diameters [m] (one per element)',
   **_floats(400, lambda x: 0 < x <= 10, '1 to 400 diameters in (0, 10] m'))
_S('shaft.inner_diameters', [0.08] * 16, 'element inner diameters, 0 = solid [m]',
   **_floats(400, lambda x: 0 <= x <= 10, '1 to 400 diameters in [0, 10] m'))
_S('shaft.E', 2.1e11, "shaft Young's modulus [Pa]", lo=1e6, hi=1e13)
_S('shaft.nu', 0.3, "shaft Poisson's ratio", lo=0.0, hi=0.5)
_S('shaft.density', 7850.0, 'shaft density [kg/m^3]', lo=1.0, hi=1e5)
_S('shaft.bearing_nodes', [2.0, 14.0], 'nodes of the magnet planes A and B',
   **_floats(2, lambda x: x >= 0 and x == int(x), 'two node numbers'))
_S('shaft.sensor_nodes', [2.0, 14.0], 'nodes of the probe planes A and B',
   **_floats(2, lambda x: x >= 0 and x == int(x), 'two node numbers'))
_S('shaft.bending_modes', 2, 'bending modes kept per plane by the modal reduction', lo=0,
   hi=100)
_S('shaft.modal_damping', 0.01, 'damping ratio of each bending mode [-]', lo=0.0, hi=1.0)
_S('disks.nodes', [0.0, 16.0], 'nodes of the rigid disks',
   **_floats(100, lambda x: x >= 0 and x == int(x), 'none ([]) or up to 100 node numbers',
             n_min=0))
_S('disks.masses', [3.95, 3.95], 'disk masses [kg]', **_floats(100, lambda x: 0 <= x <= 1e5,
                                                             'masses in [0, 1e5] kg', n_min=0))
_S('disks.Ip', [0.1175, 0.1175], 'disk polar inertias [kg m^2]',
   **_floats(100, lambda x: 0 <= x <= 1e4, 'inertias in [0, 1e4] kg m^2', n_min=0))
_S('disks.It', [0.059, 0.059], 'disk transverse inertias about their centres [kg m^2]',
   **_floats(100, lambda x: 0 <= x <= 1e4, 'inertias in [0, 1e4] kg m^2', n_min=0))
_S('shaft.theory', 'timoshenko', 'finite-element beam theory: timoshenko (shear and rotary '
   'inertia), rayleigh (rotary inertia, no shear) or euler_bernoulli (neither)',
   choices=('timoshenko', 'rayleigh', 'euler_bernoulli'))
for _k, _what, _unit in (('kxx', 'stiffness x-x', 'N/m'), ('kyy', 'stiffness y-y', 'N/m'),
                         ('kxy', 'cross stiffness x-y', 'N/m'),
                         ('kyx', 'cross stiffness y-x', 'N/m'),
                         ('cxx', 'damping x-x', 'N s/m'), ('cyy', 'damping y-y', 'N s/m'),
                         ('cxy', 'cross damping x-y', 'N s/m'),
                         ('cyx', 'cross damping y-x', 'N s/m')):
    _S('bearings.' + _k, [], 'amb-analyze modes: bearing A and B %s [%s]; [] = %s' % (
        _what, _unit, '|ks| of the radial bearing (the spring a controller typically makes '
        'of the negative stiffness)' if _k in ('kxx', 'kyy') else '0'),
       typ=list, check=lambda v, _k=_k: len(v) in (0, 2) and all(
           abs(x) <= 1e12 and (_k[1] != _k[2] or x >= 0) for x in v),
       allowed='none ([]) or two numbers (bearing A, B), |value| <= 1e12, the direct '
       'terms >= 0')
_S('shaft.unbalance_nodes', [], 'amb-analyze modes: nodes of point unbalances ([] = a uniform '
   'eccentricity rotor.unbalance, or 1 um)', **_floats(
       20, lambda x: x >= 0 and x == int(x), 'none ([]) or up to 20 node numbers', n_min=0))
_S('shaft.unbalance_amounts', [], 'their m e [kg m]', **_floats(
    20, lambda x: 0 <= x <= 10.0, 'one per unbalance node, in [0, 10] kg m', n_min=0))
_S('shaft.unbalance_phases', [], 'their angles from x towards y at t = 0 [deg]', **_floats(
    20, lambda x: abs(x) <= 360.0, 'one per unbalance node, in [-360, 360] deg', n_min=0))
_S('voronkov.kappa', 3.0, 'm l^2/(4J) of the dimensionless model (2.2)', lo=0.0, hi=1e3,
   open_lo=True)
_S('voronkov.h', 0.4, 'back-EMF damping b^2/(a R t_m)', lo=0.0, hi=1e3)
_S('voronkov.T', 2.0, 'coil time constant L/(R t_m)', lo=0.0, hi=1e3, open_lo=True)
_S('voronkov.u_max', 1.0, 'saturation u+ = u- of the modal law', lo=0.0, hi=1e3, open_lo=True,
   read_only=False)
_S('voronkov.beta0', 10.0, 'amplifier gain (3.5) of the modal law; > 0.5 radial, > 1 axial',
   lo=0.5, hi=1e6, open_lo=True, read_only=False)
_S('voronkov.grid', 201, 'region-of-attraction grid (amb-analyze)', lo=11, hi=2001)
_S('voronkov.dt', 0.001, 'transient integration step (amb-analyze)', lo=0.0, hi=0.05,
   open_lo=True)


def _kernel(schema, what, python_for):
    """The loop nodes' ``kernel``: their station's step compiled or in Python."""
    schema.add('kernel', 'compiled', "the step: compiled (numba, cached: the core engine's "
               'compiled %s; Python for %s) or python (the reference)' % (what, python_for),
               choices=('compiled', 'python'))

PLANT = Schema()
PLANT.add('substeps', 2, 'RK4 sub-steps per control period', lo=1, hi=1000)
_kernel(PLANT, 'plant step, the RK4 of either rotor bit for bit the Python one',
        'touchdown.model contact, a fault acting, a trip or without numba')
PLANT.add('mode', 'lockstep', 'lockstep: advance when both commands arrived; realtime: on a '
          'wall timer with the latest commands', choices=('lockstep', 'realtime'))
PLANT.add('realtime_factor', 0.1, 'realtime mode: simulated seconds per wall second (the '
          'wall timer period is dt / realtime_factor)', lo=0.0, hi=10.0, open_lo=True)
PLANT.add('duration', 0.0, 'simulated time to run, 0 = until stopped [s]', lo=0.0,
          hi=1e6)
PLANT.add('initial', 'resting', 'initial state: resting on the backup bearing, centred '
          '(at the centre, coils at bias), levitated (at the rational offset with every coil '
          'at its bias current: the equilibrium of equal currents, a commissioning sweep '
          'from the operating point), or near Voronkov node 1 / node 2', choices=(
              'resting', 'centred', 'levitated', 'voronkov_node1', 'voronkov_node2'))
PLANT.add('initial_factor', 0.95, 'Voronkov starts: fraction of the node distance',
          lo=0.0, hi=10.0)
PLANT.add('lockstep_timeout', 2.0, 'wall time a command may be missing before a fault [s]',
          lo=0.0, hi=3600.0, open_lo=True, read_only=False)
PLANT.add('startup_timeout', 20.0, 'wall time to wait for the first commands [s]', lo=0.0,
          hi=3600.0, open_lo=True)
PLANT.add('min_subscribers', 0, 'before the first step, wait until /amb/rotor/state has this '
          'many subscriptions matched (the entry script: sensors, monitor, recorder)',
          lo=0, hi=100)
PLANT.add('listener_nodes', [''], 'with names: before the first step, also wait until each '
          'of these nodes (in this namespace) subscribes to /amb/rotor/state and every '
          'subscription listed is matched, so that a foreign reader there first never stands '
          'in for one (amb-run --processes adds its own listeners to these); [\'\'] '
          '(none): any subscription counts',
          typ=list, check=lambda v: all(isinstance(x, str) and len(x) <= 255 for x in v),
          allowed='node names')
PLANT.add('start_settle', 0.0, 'then keep re-publishing step 0 this long (wall s) so that '
          'every listener matched every publisher', lo=0.0, hi=60.0)
PLANT.add('clock_every', 10, 'publish /clock every N steps', lo=1, hi=1000000)

PLANT.add('touchdown.drop_log', '', 'a drop log of this machine (JSON lines, one per run with '
          'touchdowns: each touchdown\'s severity and the running totals, for a condition '
          'indicator, ISO 14839-5 style; and one per flight-recorder event: cause, time, speed, '
          'bag); \'\' = none (amb-run appends to it)', max_len=1024)
PLANT.add('silent_controller', 'fault', 'a controller silent for lockstep_timeout: fault = '
          'end the run with a fault (a crashed node); trip = the amplifiers of its coils '
          'switch off (their watchdog), amb/protection/trip is published and the run goes '
          'on with the other controller (a controller that stops: fault matrix)',
          choices=('fault', 'trip'), read_only=False)
PLANT.add('amplifier.max_current', 0.0, 'the amplifiers\' over-current trip: a coil current '
          'above this rating for amplifier.current_time switches every amplifier off and '
          'publishes the trip [A], 0 = none', lo=0.0, hi=1e4, read_only=False)
PLANT.add('amplifier.current_time', 0.02, '... for this long [s]', lo=0.0, hi=1e3,
          read_only=False)
_F = 'faults (model.faults): '
PLANT.add('fault.shock.at', -1.0, _F + 'onset of an external shock force, < 0 = none [s]',
          lo=-1.0, hi=1e6, read_only=False)
PLANT.add('fault.shock.force', 1000.0, _F + 'peak shock force [N]', lo=0.0, hi=1e7,
          read_only=False)
PLANT.add('fault.shock.duration', 0.002, _F + 'shock duration [s]', lo=1e-6, hi=10.0,
          read_only=False)
PLANT.add('fault.shock.shape', 'half_sine', _F + 'shock pulse shape',
          choices=_faults.SHOCK_SHAPES, read_only=False)
PLANT.add('fault.shock.direction_deg', -90.0, _F + 'shock direction in the machine frame, '
          'from X towards Y (-90 = downwards) [deg]', lo=-360.0, hi=360.0, read_only=False)
PLANT.add('fault.shock.plane', 'both', _F + 'where the shock acts: both bearing planes '
          'equally, or bearing a or b', choices=_faults.SHOCK_PLANES,
          read_only=False)
PLANT.add('fault.blade_loss.at', -1.0, _F + 'onset of a sudden unbalance (blade loss), < 0 = '
          'none [s]', lo=-1.0, hi=1e6, read_only=False)
PLANT.add('fault.blade_loss.eccentricity', 5e-5, _F + 'added eccentricity of the centre of '
          'mass [m]', lo=0.0, hi=0.01, read_only=False)
PLANT.add('fault.blade_loss.phase', 0.0, _F + 'its angle at theta = 0 [rad]', lo=-100.0,
          hi=100.0, read_only=False)
PLANT.add('fault.amplifier.at', -1.0, _F + 'onset of an amplifier failure, < 0 = none [s]',
          lo=-1.0, hi=1e6, read_only=False)
PLANT.add('fault.amplifier.kind', 'open', _F + 'open = coil circuit open (no current); stuck = '
          'the output stuck at fault.amplifier.voltage; supply_lost = no drive (0 V)',
          choices=_faults.AMPLIFIER_KINDS, read_only=False)
PLANT.add('fault.amplifier.coils', 'ya', _F + 'the failed amplifiers: a coil (ya+), both coils '
          'of an axis (ya) or all', choices=None,
          check=lambda v: v in _faults.coil_choices(),
          allowed='all, an axis or a coil: ' + ' | '.join(_faults.coil_choices()),
          read_only=False)
PLANT.add('fault.amplifier.voltage', 0.0, _F + 'stuck: the voltage it is stuck at [V]',
          lo=-1e5, hi=1e5, read_only=False)
PLANT.add('fault.supply.at', -1.0, _F + 'onset of a supply voltage sag, < 0 = none [s]',
          lo=-1.0, hi=1e6, read_only=False)
PLANT.add('fault.supply.duration', 0.05, _F + 'length of the sag [s]', lo=0.0, hi=1e6,
          open_lo=True, read_only=False)
PLANT.add('fault.supply.fraction', 0.3, _F + 'supply during the sag, as a fraction of '
          'nominal (all amplifiers)', lo=0.0, hi=1.0, read_only=False)

# The machine's truth where it differs from its model (commissioning): plant-only
# values of the physical parameters. The controllers and the analyses keep the shared
# value (the model they were designed on); 0 = the model's value.
TRUTH_KEYS = ('rotor.mass', 'rotor.Jt', 'rotor.Jp', 'radial_bearing.k', 'radial_bearing.gap',
              'radial_bearing.R', 'radial_bearing.L_leak', 'axial_bearing.k',
              'axial_bearing.gap', 'axial_bearing.R', 'axial_bearing.L_leak', 'shaft.E',
              'shaft.modal_damping')
for _k in TRUTH_KEYS:
    _what, _unit = SHARED.entries[_k][4].rsplit(' [', 1)     # every one has a unit
    PLANT.add('truth.' + _k, 0.0, "the machine's own %s where it is not the model's, 0 = the "
              "model's (only the plant sees it) [%s" % (_what, _unit), lo=0.0,
              hi=SHARED.meta[_k]['hi'])

SENSORS = Schema()
for _grp, _unit, _counts in (('position', 'm', 'counts_per_metre'),
                             ('current', 'A', 'counts_per_ampere')):
    SENSORS.add(_grp + '.noise', 0.0, 'white noise standard deviation [%s]' % _unit, lo=0.0,
                hi=1.0 if _unit == 'm' else 1e3, read_only=False)
    SENSORS.add(_grp + '.' + _counts, 0.0, 'quantisation of the converter, 0 = none '
                '[1/%s]' % _unit, lo=0.0, hi=1e15)
    SENSORS.add(_grp + '.offset', 0.0, 'constant error [%s]' % _unit,
                lo=-0.01 if _unit == 'm' else -1e3, hi=0.01 if _unit == 'm' else 1e3,
                read_only=False)
    SENSORS.add(_grp + '.gain', 1.0, 'sensitivity: the reading is gain x the truth (a '
                'calibration error the controller does not know)', lo=0.1, hi=10.0)
    SENSORS.add(_grp + '.delay', 0, 'delay [samples]', lo=0, hi=1000)
    SENSORS.add(_grp + '.bandwidth', 0.0, 'probe -3 dB frequency, 0 = infinite [Hz]', lo=0.0,
                hi=1e9)
SENSORS.add('truth.position.gain', 0.0, "the probes' own sensitivity where it is not the "
            "model's position.gain, 0 = the model's (only the sensors see it)", lo=0.0, hi=10.0)
SENSORS.add('truth.position.delay', -1, "the probes' own delay where it is not the model's "
            "position.delay, -1 = the model's [samples]", lo=-1, hi=1000)
SENSORS.add('position.runout', 0.0, 'once-per-revolution error amplitude [m]', lo=0.0,
            hi=0.01)
SENSORS.add('position.runout_phase', 0.0, 'runout phase [rad]', lo=-100.0, hi=100.0)
SENSORS.add('seed', 0, 'seed of the noise', lo=0, hi=2 ** 31 - 1)
_kernel(SENSORS, 'probes and keyphasor, the same arithmetic as the Python',
        'probes with bandwidth or delay')
SENSORS.add('sensor_offset_a', 0.0, 'axial distance from bearing A to its probe plane '
            '(non-collocation) [m]', lo=-10.0, hi=10.0)
SENSORS.add('position.full_scale', 1e-3, 'what a probe reads when open (its full scale) [m]',
            lo=0.0, hi=0.1, open_lo=True)
SENSORS.add('fault.position.at', -1.0, _F + 'onset of a position probe failure, < 0 = none '
            '[s]', lo=-1.0, hi=1e6, read_only=False)
SENSORS.add('fault.position.axis', 'ya', _F + 'the failed probe', choices=AXES,
            read_only=False)
SENSORS.add('fault.position.kind', 'stuck', _F + 'stuck = holds its last reading; open = full '
            'scale; noisy = fault.position.noise added; intermittent = open every other half '
            'of fault.position.period', choices=_faults.POSITION_KINDS,
            read_only=False)
SENSORS.add('fault.position.duration', 0.0, _F + 'how long it lasts, 0 = for good [s]',
            lo=0.0, hi=1e6, read_only=False)
SENSORS.add('fault.position.noise', 2e-5, _F + 'noisy: standard deviation [m]', lo=0.0,
            hi=0.01, read_only=False)
SENSORS.add('fault.position.period', 0.01, _F + 'intermittent: period [s]', lo=1e-5, hi=100.0,
            read_only=False)
SENSORS.add('fault.current.at', -1.0, _F + 'onset of a current sensor failure, < 0 = none [s]',
            lo=-1.0, hi=1e6, read_only=False)
SENSORS.add('fault.current.coils', 'ya', _F + 'the failed current sensors: a coil, an axis or '
            'all', check=lambda v: v in _faults.coil_choices(),
            allowed=' | '.join(_faults.coil_choices()),
            read_only=False)
SENSORS.add('fault.current.kind', 'stuck', _F + 'stuck, open (reads 0) or noisy',
            choices=_faults.CURRENT_KINDS, read_only=False)
SENSORS.add('fault.current.duration', 0.0, _F + 'how long it lasts, 0 = for good [s]', lo=0.0,
            hi=1e6, read_only=False)
SENSORS.add('fault.current.noise', 1.0, _F + 'noisy: standard deviation [A]', lo=0.0, hi=1e3,
            read_only=False)
SENSORS.add('sensor_offset_b', 0.0, 'axial distance from bearing B to its probe plane [m]',
            lo=-10.0, hi=10.0)


def _pid_tf(Kp, Ki, Kd, Kdd, tau):
    """num, den in s of Kp + Ki/s + Kd s/(tau s + 1) + Kdd s^2/(tau s + 1)^2: the
    continuous cascade with its derivatives rolled off at 1/tau (the ``lti`` default)."""
    import numpy as np
    r = np.array([tau, 1.0])                      # tau s + 1
    r2 = np.polymul(r, r)
    num = (np.polyadd(np.polyadd(np.polymul([Kp, Ki], r2), np.polymul([Kd, 0.0, 0.0], r)),
                      [Kdd, 0.0, 0.0, 0.0]))
    den = np.polymul([1.0, 0.0], r2)
    return [float('%.6g' % x) for x in num], [float('%.6g' % x) for x in den]


def _array(n_max=64):
    return dict(typ=list, check=lambda v: len(v) <= n_max,
                allowed='at most %d finite numbers' % n_max)


def _lti_schema(c, prefix, num, den, what):
    """The ``lti`` law's keys under ``prefix`` (amb_ros.control.lti)."""
    from amb_ros.control.lti import FORMS, METHODS
    c.add(prefix + '.form', 'tf', 'lti law, %s: how the controller C (u = -C e) is given: '
          'tf (num/den in s), zpk (zeros/poles/gain in s), ss (A, B, C, D in s), z_tf '
          '(num/den in z at dt), z_zpk (zeros/poles/gain in z at dt)' % what, choices=FORMS)
    c.add(prefix + '.num', num, 'numerator, descending powers of s (or z) [V/m]',
          read_only=False, **_array())
    c.add(prefix + '.den', den, 'denominator, descending powers of s (or z)',
          read_only=False, **_array())
    c.add(prefix + '.zeros', [], 'zpk, z_zpk: zeros as (re, im) pairs [rad/s, or in z]; '
          'im != 0 adds the conjugate', read_only=False, **_array())
    c.add(prefix + '.poles', [], 'zpk, z_zpk: poles as (re, im) pairs', read_only=False,
          **_array())
    c.add(prefix + '.gain', 1.0, 'zpk, z_zpk: gain', lo=-1e15, hi=1e15, read_only=False)
    for m, desc in (('A', 'n x n, row-major'), ('B', 'n'), ('C', 'n'), ('D', '1')):
        c.add(prefix + '.' + m, [], 'ss: %s (%s)' % (m, desc), read_only=False,
              **_array(256 if m == 'A' else 16))
    c.add(prefix + '.discretisation', 'tustin', 'tustin (with prewarp) or zoh at dt',
          choices=METHODS)
    c.add(prefix + '.prewarp', 0.0, 'Tustin exact at this frequency, 0 = none [Hz]', lo=0.0,
          hi=1e6, read_only=False)
    for key, desc in (('notch.frequencies', 'notch centre frequencies [Hz]'),
                      ('notch.depths', 'notch depths at the centre [dB]'),
                      ('notch.widths', 'notch -3 dB widths [Hz]'),
                      ('lead_lag.zeros', 'lead-lag zero frequencies [Hz]'),
                      ('lead_lag.poles', 'lead-lag pole frequencies [Hz]'),
                      ('lowpass.frequencies', 'second-order low-pass corners [Hz]'),
                      ('lowpass.damping', 'low-pass damping ratios')):
        c.add(prefix + '.' + key, [], desc + ' (sections in series)', read_only=False,
              **_array(16))
    c.add(prefix + '.allow_unstable', False, 'accept a controller with poles outside the '
          'unit circle (an integrator on it is always accepted)')


def _controller_schema(axial):
    c = Schema()
    c.add('law', 'cascade', 'control law', choices=LAWS)
    _kernel(c, 'trip rules and law, the same arithmetic as the Python',
            'other laws, a trip, the step a sweep stops at, or unbalance control')
    if axial:
        c.add('setpoint', 0.0, 'axial position to hold, inside the axial clearance [m]',
              lo=-0.1, hi=0.1, read_only=False)
    else:
        c.add('centre_offset', 'rational', 'radial setpoints: rational = Starikov & '
              'Kostyukov offset that carries the weight with equal currents; none = the '
              'centre; manual = ``setpoints``', choices=('rational', 'none', 'manual'))
        c.add('setpoints', [0.0, 0.0, 0.0, 0.0], 'manual setpoints xa, ya, xb, yb [m]',
              check=lambda v: len(v) == 4 and all(abs(x) <= 0.1 for x in v),
              allowed='four numbers in [-0.1, 0.1]', typ=list)
    c.add('ramp_time', 0.2, 'lift-off: the setpoint moves from the first measurement to the '
          'target in this time [s]', lo=0.0, hi=1e3)
    c.add('derivative_filter', 5e-5, 'time constant of the derivative filters [s]', lo=0.0,
          hi=1.0)
    # the gains config/default.yaml places on the implemented sampled loop (its comment)
    placed = (1.4876e6, 1.0326e8, 4006.9, 5.8661) if axial else (7.0258e5, 4.8595e7, 1898.6,
                                                                 2.7663)
    for g, d, desc in zip(('Kp', 'Ki', 'Kd', 'Kdd'), placed,
                          ('V/m', 'V/(m s)', 'V s/m', 'V s^2/m')):
        c.add('cascade.' + g, d, 'cascade gain [%s]' % desc, lo=0.0, hi=1e15, read_only=False,
              open_lo=g == 'Kp')                  # CascadeGains: Kp > 0, the others >= 0
    for g, d, desc in (('Kp', 6.2e3, 'V/m'), ('Ki', 2.5e5, 'V/(m s)'), ('Kd', 184.0, 'V s/m')):
        c.add('pid.' + g, d, 'PID gain [%s]' % desc, lo=0.0, hi=1e15, read_only=False)
    for g, d, desc in (('k_pwm', 1.221e-4, 'PWM gain, 1/8190 for 12 bits'),
                       ('U', 60.0, 'PWM supply [V]'), ('k_os', 1e7, 'sensor gain [counts/m]'),
                       ('k_pd', 2.0, 'PD gain'), ('T_pd', 0.079, 'PD time constant [s]'),
                       ('k_p', 2.0, 'P gain'), ('k_v', 0.0008, 'derivative term [s]'),
                       ('T_i', 0.008, 'integral time constant [s]')):
        c.add('three_loop.' + g, d, 'three-loop controller: %s' % desc, lo=0.0, hi=1e9,
              open_lo=g not in ('T_pd', 'k_v'), read_only=g in ('k_pwm', 'U', 'k_os'))
    # the lti default: the placed cascade in continuous form, derivatives rolled off at
    # 1/tau = 10^4 1/s (1.6 kHz); the tilt default the same (the modal pair is then the
    # per-bearing law: control.lti)
    tau = 1e-4
    num, den = _pid_tf(*placed, tau)
    _lti_schema(c, 'lti', num, den, 'the axial axis' if axial else 'each bearing axis, or '
                'the translation mode')
    if not axial:
        c.add('lti.coordinates', 'bearings', 'lti law: bearings = one controller per axis '
              'xa, ya, xb, yb; modes = translation of the centre of mass (lti) and tilt '
              '(lti_tilt) per plane', choices=('bearings', 'modes'))
        _lti_schema(c, 'lti_tilt', num, den, 'the tilt mode [V/rad per m of lever]')
        c.add('schedule.speeds', [], 'gains scheduled over the spin speed (cascade, pid; an '
              'lti law\'s notches; control.schedule): the speeds [rad/s] at which schedule.* '
              'give them, strictly '
              'increasing; each gain linear in the speed between two points, the end value '
              'beyond them; empty = one set of gains at every speed', **_array(16))
        for g, desc in zip(('Kp', 'Ki', 'Kd', 'Kdd'), ('V/m', 'V/(m s)', 'V s/m', 'V s^2/m')):
            c.add('schedule.' + g, [], 'the law\'s %s at each of schedule.speeds [%s]; empty '
                  '= its own value at every speed' % (g, desc), **_array(16))
        c.add('schedule.notch_frequencies', [], 'lti law: the centres of lti.notch.* at each '
              'of schedule.speeds, a row per speed [Hz]; its sections are designed at each '
              'speed and their coefficients interpolated linearly between', **_array(64))
        c.add('unbalance.mode', 'off', 'unbalance control at speed (control.unbalance): '
              'force_free = no synchronous bearing force (the rotor turns about its axis of '
              'inertia), displacement_free = no synchronous orbit (about its geometric '
              'axis); needs the keyphasor (amb/sensor/keyphasor)',
              choices=('off', 'force_free', 'displacement_free'), read_only=False)
        c.add('unbalance.time_constant', 0.02, 'convergence time constant of the '
              'synchronous coefficients [s] (gain mu = dt / this; stable for mu < 2 Re '
              'lambda / |lambda|^2, logged at start)', lo=1e-4, hi=100.0, read_only=False)
        c.add('unbalance.min_speed', 188.5, 'below this keyphasor speed the compensation is '
              'frozen or off [rad/s] (188.5 = 30 Hz)', lo=0.0, hi=1e5, open_lo=True)
        c.add('unbalance.below', 'freeze', 'below min_speed: freeze = hold the coefficients, '
              'off = forget them', choices=('freeze', 'off'), read_only=False)
        c.add('unbalance.max_voltage', 80.0, 'displacement_free: largest synchronous '
              'feed-forward per axis [V]', lo=0.0, hi=1e5, open_lo=True, read_only=False)
        c.add('unbalance.table_points', 24, 'speeds between min_speed and spin.speed at '
              'which the loop maps S and G are computed for the gain schedule', lo=2,
              hi=400)
    c.add('injection.axis', '', 'ISO 14839-3 sweep: the axis whose measured position gets the '
          'stepped sine at the controller input (z for the axial controller; xa, ya, xb, yb '
          'for the radial one; empty = off)', choices=('',) + (('z',) if axial else
                                                                ('xa', 'ya', 'xb', 'yb')))
    c.add('injection.amplitude', 1e-6, 'amplitude of the injected sine, the largest (with '
          'injection.safe: per frequency at most this) [m]', lo=0.0, hi=1e-3, open_lo=True)
    c.add('injection.safe', True, 'per frequency the amplitude the computed loop allows: '
          'every coil voltage within half its headroom to saturation, the orbit within half '
          'of injection.max_orbit (ISO 14839-2 zone A)')
    c.add('injection.max_saturation', 0.01, 'the sweep stops itself (the run is not OK) when '
          'more than this share of a frequency\'s steps saturate an amplifier ...', lo=0.0,
          hi=1.0)
    c.add('injection.max_orbit', 0.3, '... or a bearing moves further than this fraction of '
          'its clearance from its setpoint (0.3: the ISO 14839-2 zone A/B boundary)', lo=0.0,
          hi=1.0, open_lo=True)
    c.add('injection.frequencies', [50.0, 100.0, 200.0, 300.0, 350.0, 380.0, 400.0, 410.0,
                                    420.0, 430.0, 450.0, 500.0, 700.0, 1000.0, 2000.0],
          'stepped-sine frequencies, in this order [Hz]', typ=list,
          check=lambda v: 0 < len(v) <= 200 and all(0 < x for x in v),
          allowed='1 to 200 positive frequencies below Nyquist')
    c.add('injection.dwell', 0.1, 'time at each frequency [s] (the first third settles)',
          lo=0.005, hi=100.0)
    c.add('injection.start', 0.5, 'sim time the sweep starts, after lift-off [s]', lo=0.0,
          hi=1e6)
    c.add('fault.stop_at', -1.0, _F + 'this controller stops answering at this sim time (its '
          'processor halted), < 0 = never [s]', lo=-1.0, hi=1e6, read_only=False)
    c.add('protection.enabled', True, 'trip rules (control.protection), armed once every axis '
          'stayed within protection.arm_zone of its setpoint for 0.05 s; a trip here or on '
          'amb/protection/trip de-levitates', read_only=False)
    c.add('protection.orbit_limit', 0.5, 'trip: a bearing further than this fraction of its '
          'clearance from its setpoint (ISO 14839-2 zone C/D) ...', lo=0.0, hi=10.0,
          open_lo=True, read_only=False)
    c.add('protection.orbit_time', 0.01, '... for this long [s]', lo=0.0, hi=1e3,
          read_only=False)
    c.add('protection.sensor_range', 1.5, 'trip: a position reading beyond this many '
          'clearances from the centre (the rotor cannot be there: a failed probe)', lo=0.0,
          hi=1e3, open_lo=True, read_only=False)
    c.add('protection.sensor_jump', 1e-4, 'trip: a reading further than this from the '
          'prediction 2 x[k-1] - x[k-2], an acceleration of sensor_jump / dt^2 (1e4 m/s^2 '
          'at 10 kHz: more than the magnets at their rating and the unbalance give; a '
          'failed probe) [m], 0 = off', lo=0.0, hi=1.0, read_only=False)
    c.add('protection.frozen_samples', 0, 'trip: a reading unchanged for this many samples '
          '(a stuck probe: needs probe noise), 0 = off', lo=0, hi=10 ** 7, read_only=False)
    c.add('protection.arm_zone', 0.4, 'the rules arm once every axis is this fraction of its '
          'clearance from its setpoint (ISO 14839-2 zone B/C)', lo=0.0, hi=10.0, open_lo=True,
          read_only=False)
    c.add('protection.action', 'coils_off', 'on a trip: coils_off = every coil driven at the '
          'amplifier\'s lowest voltage (fastest de-excitation); ramp = every coil current '
          'ramped to zero in protection.ramp_time by a current loop (it reads '
          'amb/sensor/current: subscribed when ramp is configured at start, else the trip '
          'falls back to coils_off)', choices=('coils_off', 'ramp'), read_only=False)
    c.add('protection.ramp_time', 0.05, 'ramp: time for the coil currents to reach zero [s]',
          lo=0.0, hi=100.0, open_lo=True, read_only=False)
    c.add('margin.enforce', True, 'refuse a law whose computed loop is unstable or reaches '
          'margin.peak_limit (false: run it anyway and warn, to watch it fail on the '
          'simulated machine with the protection on)', read_only=False)
    c.add('margin.peak_limit', 4.0, 'a live or configured gain set is refused when the '
          'computed peak sensitivity |S| of any of its axes reaches this (ISO 14839-3: 3, 4, '
          '5 are the zone A/B, B/C, C/D boundaries)', lo=1.0, hi=100.0, open_lo=True,
          read_only=False)
    c.add('margin.speed_range', [0.0, -1.0], 'the spin speeds [rad/s] over which a gain set\'s '
          'margin is judged, [lo, hi]; hi < 0: up to spin.speed (the config\'s top speed). '
          'Gyroscopics and bending modes move the peak |S| with speed (ISO 14839-3 judges '
          'the operating range); the axial loop does not depend on it', typ=list,
          check=lambda v: len(v) == 2 and 0.0 <= v[0] <= 1e5 and (v[1] < 0 or
                                                                v[0] <= v[1] <= 1e5),
          allowed='[lo, hi] with 0 <= lo <= hi <= 1e5 rad/s, or hi < 0 for spin.speed',
          read_only=False)
    c.add('margin.speed_points', 5, 'speeds at which the margin is judged, evenly over '
          'margin.speed_range (its ends included; one where the range is a point)',
          lo=1, hi=101, read_only=False)
    return c


AXIAL = _controller_schema(True)
RADIAL = _controller_schema(False)

MONITOR = Schema()
MONITOR.add('status_period', 0.1, 'period of diagnostics and the status line [s, sim time]',
            lo=0.0, hi=1e3, open_lo=True)
MONITOR.add('iso_zone_limits', [0.3, 0.4, 0.5], 'ISO 14839-2 zone boundaries A/B, B/C, C/D '
            'as fractions of the backup-bearing clearance', typ=list,
            check=lambda v: len(v) == 3 and 0 < v[0] < v[1] < v[2] <= 1,
            allowed='three increasing fractions in (0, 1]')
MONITOR.add('sensitivity_zone_limits', [3.0, 4.0, 5.0], 'ISO 14839-3 zone boundaries A/B, '
            'B/C, C/D of the peak sensitivity |S| (3, 4, 5 = 9.5, 12, 14 dB)', typ=list,
            check=lambda v: len(v) == 3 and 1 < v[0] < v[1] < v[2] <= 100,
            allowed='three increasing ratios in (1, 100]')
MONITOR.add('levitation_margin', 0.9, 'levitating while every bearing stays within this '
            'fraction of its clearance', lo=0.0, hi=1.0, open_lo=True)
MONITOR.add('flight.window', 0.5, 'flight recorder: the sim time kept before a trip or an '
            'injected fault [s]', lo=0.0, hi=10.0, open_lo=True)
MONITOR.add('flight.post', 0.1, 'flight recorder: the sim time captured after it [s]',
            lo=0.0, hi=10.0)
MONITOR.add('flight.max_captures', 4, 'flight recorder: events captured in a run at most (the '
            'first ones; 0: off)', lo=0, hi=64)
MONITOR.add('flight.path', '', 'flight recorder: the folder its captures (an MCAP bag and a '
            'PNG each) are written into when the monitor ends (amb-run: the run folder\'s '
            'trips/); empty: kept in memory only', max_len=1024)
RECORDER = Schema()
RECORDER.add('path', 'amb_bag', 'bag directory to create (must not exist)')
RECORDER.add('topics', list(RECORDED),
             'topics to record (relative: in the node namespace)',
             typ=list, check=lambda v: len(set(v)) == len(v) and all(x in _CONTRACT for x in v),
             allowed='distinct contract topics: ' + ', '.join(_CONTRACT))

# what a viewer shows: the contract but the clock and the measured currents (the layouts
# draw the coils' true currents; another DDS reader per step costs the loop)
_VIEWABLE = tuple(t.name for t in _TOPICS if t.recorded and t.key != 'clock')
_VIEWED = tuple(t.name for t in _TOPICS if t.recorded and t.key not in ('clock',
                                                                        'sensor_current'))
FOXGLOVE = Schema()
FOXGLOVE.add('host', '127.0.0.1', 'address the Foxglove WebSocket server binds to (loopback '
             'by default; 0.0.0.0 serves every interface)', max_len=255,
             check=lambda v: bool(v) and all(c.isalnum() or c in '.-:' for c in v),
             allowed='a host name or address: letters, digits, ".", "-" and ":"')
FOXGLOVE.add('port', 8765, 'its TCP port (0: any free port, logged)', lo=0, hi=65535)
FOXGLOVE.add('rate', 100.0, 'messages per second of sim time forwarded on each stepped topic '
             '(one message at each multiple of 1/rate; diagnostics and trips are all '
             'forwarded) [Hz]', lo=0.0, hi=1e6, open_lo=True)
FOXGLOVE.add('topics', list(_VIEWED), 'topics served (relative: in the node namespace)',
             typ=list, check=lambda v: len(set(v)) == len(v) and all(x in _VIEWABLE for x in v),
             allowed='distinct contract topics: ' + ', '.join(_VIEWABLE))

# each node's own parameters (the registry names the schema), and with the shared ones
OWN_SCHEMAS, NODE_SCHEMAS = {}, {}


def own_schema(spec):
    """The Schema a registry entry names: an attribute of this module, or
    ``module:ATTR`` (a node registered from elsewhere)."""
    if ':' in spec.schema:
        from amb_ros.interfaces import resolve
        return resolve(spec.schema)
    return globals()[spec.schema]


def _follow():
    """The sections and schemas of the registry's nodes (interfaces.follow: again after
    interfaces.register)."""
    NODES[:] = [n.name for n in _REGISTRY]
    for n in _REGISTRY:
        if n.name not in OWN_SCHEMAS:
            OWN_SCHEMAS[n.name] = own_schema(n)
            NODE_SCHEMAS[n.name] = SHARED.merged(OWN_SCHEMAS[n.name])
    for name in set(OWN_SCHEMAS) - set(NODES):
        del OWN_SCHEMAS[name], NODE_SCHEMAS[name]


_follow_registry(_follow)


def node_section(name, values):
    """Only the parameters of ``name``'s own schema (without the shared ones)."""
    own = OWN_SCHEMAS[name]
    return {k: v for k, v in values.items() if k in own.entries}


# ------------------------------------------------------------------ docs

def markdown_tables():
    """The parameter tables of the README (``python -m amb_ros.params``; a test keeps
    the README in step with the schemas)."""
    out = []
    for title, sch in [('shared (`/**`)', SHARED)] + list(OWN_SCHEMAS.items()):
        out += ['#### %s' % title, '', '| parameter | default | allowed | live | meaning |',
                '|---|---|---|---|---|']
        for name, (default, _, _, allowed, desc) in sch.entries.items():
            live = '' if sch.meta[name]['read_only'] else 'yes'
            out.append('| `%s` | `%s` | %s | %s | %s |' % (
                name, default, allowed.replace('|', '\\|'), live, desc.replace('|', '\\|')))
        out.append('')
    return '\n'.join(out)


def write_tables(path):
    """Replace the tables between the markers of ``path`` (docs/parameters.md)."""
    begin, end = '<!-- parameters:begin -->\n', '<!-- parameters:end -->'
    text = open(path).read()
    head, rest = text.split(begin, 1)
    tail = rest.split(end, 1)[1]
    with open(path, 'w') as f:
        f.write(head + begin + markdown_tables() + '\n' + end + tail)


if __name__ == '__main__':
    import sys
    if sys.argv[1:2] == ['--write']:
        write_tables(sys.argv[2])
    else:
        print(markdown_tables())
