"""The builders that turn the stack's parameters (``amb_ros.params``) into core
objects: the plant, the sensors, the laws, their setpoints, the unbalance
compensator, the ISO 14839-3 injection and Voronkov's machine. No ROS here: tests
and benchmarks build the same objects without any node. The kind strings
(``law``, ``model``, ``rotor.model``) are read here and nowhere else in the core.
"""
import math
from dataclasses import dataclass

from amb_ros.control.cascade_axis import CascadeGains, three_loop_gains
from amb_ros.control.laws import cascade_law
from amb_ros.control.lti import LtiLaw, LtiSpec
from amb_ros.control.schedule import (ScheduledCascade, ScheduledLti, gain_schedule,
                                     lti_schedule_specs)
from amb_ros.control.voronkov_law import VoronkovAxialLaw, VoronkovRadialLaw
from amb_ros.errors import ParameterError
from amb_ros.model.channels import PROBE_JOINTS, STATE_JOINTS
from amb_ros.model.magnet import MagnetPair
from amb_ros.model.plant import G_STD, LinearVoronkovPlant, PlantParams
from amb_ros.model.rotor import RotorParams, SpinProfile
from amb_ros.model.sensors import ProbeEffects, SensorModel
from amb_ros.model.touchdown import ContactModel, TouchdownBearing


@dataclass(frozen=True)
class Kind:
    """What a parameter set's kinds (``model``, ``law``, ``rotor.model``) mean to the code
    that runs it: the kind strings are read here, and everything else asks these flags.

    ``linear_model``: Voronkov's dimensionless 1991 model (no backup bearing, no
    amplifier limits, no protection); ``saturating_law``: Voronkov's modal law (judged
    by its own region of attraction, not by a linear loop; reads the coil currents);
    ``lti_law``: a general linear law from its transfer functions; ``flexible``: the
    FE rotor (its probe planes join the state).
    """
    linear_model: bool
    saturating_law: bool
    lti_law: bool
    flexible: bool

    @property
    def linear_loop(self):
        """A linear law on the nonlinear machine: a sampled loop to analyse and judge."""
        return not self.linear_model and not self.saturating_law


def kind_of(p):
    """The Kind of a node's (or a stack section's) parameters ``p``."""
    return Kind(linear_model=p.get('model') == 'voronkov_linear',
                saturating_law=p.get('law') == 'voronkov', lti_law=p.get('law') == 'lti',
                flexible=p.get('rotor.model') == 'flexible')


def state_joints(p):
    """The joint names of /amb/rotor/state for parameters ``p``: the bearing planes and
    the shaft angle, and a flexible rotor's probe planes (its probes do not sit on the
    rigid line through the bearings)."""
    return STATE_JOINTS + (PROBE_JOINTS if kind_of(p).flexible else ())


def plant_faults(p, axes_angle):
    """model.faults.PlantFaults of the plant's ``fault.*`` parameters: a hook for each
    fault with an onset (``at`` >= 0), in the order they act on a step."""
    from amb_ros.model import faults as f
    hooks = []
    if p['fault.shock.at'] >= 0:
        hooks.append(f.Shock(p['fault.shock.at'], p['fault.shock.duration'],
                             p['fault.shock.force'], p['fault.shock.shape'],
                             p['fault.shock.direction_deg'], p['fault.shock.plane'],
                             axes_angle))
    if p['fault.blade_loss.at'] >= 0:
        hooks.append(f.BladeLoss(p['fault.blade_loss.at'], p['fault.blade_loss.eccentricity'],
                                 p['fault.blade_loss.phase']))
    if p['fault.supply.at'] >= 0:
        hooks.append(f.SupplySag(p['fault.supply.at'], p['fault.supply.duration'],
                                 p['fault.supply.fraction']))
    if p['fault.amplifier.at'] >= 0:
        hooks.append(f.AmplifierFault(p['fault.amplifier.at'], p['fault.amplifier.kind'],
                                      p['fault.amplifier.coils'],
                                      p['fault.amplifier.voltage']))
    return f.PlantFaults(hooks)


def sensor_faults(p):
    """model.faults.SensorFaults of the sensors' ``fault.*`` parameters."""
    from amb_ros.model import faults as f
    probe = f.ProbeFault(p['fault.position.at'], p['fault.position.duration'],
                         p['fault.position.axis'], p['fault.position.kind'],
                         p['fault.position.noise'], p['fault.position.period'],
                         p['position.full_scale']) if p['fault.position.at'] >= 0 else None
    cur = f.CurrentSensorFault(p['fault.current.at'], p['fault.current.duration'],
                               p['fault.current.coils'], p['fault.current.kind'],
                               p['fault.current.noise']) if p['fault.current.at'] >= 0 else None
    return f.SensorFaults(probe, cur, p['seed'])


def trip_rules(p):
    """control.protection.TripRules of a controller's ``protection.*`` parameters."""
    from amb_ros.control.protection import TripRules
    return TripRules(orbit_limit=p['protection.orbit_limit'],
                     orbit_time=p['protection.orbit_time'],
                     sensor_range=p['protection.sensor_range'],
                     sensor_jump=p['protection.sensor_jump'],
                     frozen_samples=p['protection.frozen_samples'],
                     arm_zone=p['protection.arm_zone'], c_a=p['touchdown.axial_clearance'],
                     c_r=p['touchdown.radial_clearance'])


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
                       spin=spin_of(p),
                       axial_force=p['axial_force'], contact=contact_model(p),
                       flexible=flexible_rotor(p) if p.get('rotor.model') == 'flexible'
                       else None)


def flexible_rotor(p):
    """The reduced finite-element rotor (model.flexible.FlexibleRotor) of ``shaft.*``,
    ``disks.*``: its rigid-body properties must be the rotor.* the rest of the stack
    uses (the rational offset, the laws' models)."""
    from amb_ros.model.flexible import FlexibleRotor
    from amb_ros.model.shaft import modal_reduction
    rotor, bn, sn = shaft_rotor(p)
    m, zc, Jt, Jp = rotor.rigid_properties()
    z = rotor.nodes_z
    for key, fe in (('rotor.mass', m), ('rotor.Jt', Jt), ('rotor.Jp', Jp),
                    ('rotor.s_a', z[bn[0]] - zc), ('rotor.s_b', z[bn[1]] - zc)):
        if not abs(p[key] - fe) <= 0.01 * abs(fe) + 1e-6:
            raise ParameterError(key, p[key], '%.6g, the finite-element rotor\'s (within 1 %%; '
                                 'rotor.model: flexible)' % fe)
    mm = modal_reduction(rotor, p['shaft.bending_modes'], p['shaft.modal_damping'])
    M, _, _ = rotor.plane_matrices()
    rows = lambda nodes: tuple(tuple(r) for r in mm.at_nodes(nodes))  # noqa: E731
    return FlexibleRotor(omega=tuple(mm.omega), damping=tuple(
        0.0 if j < mm.n_rigid else mm.damping for j in range(len(mm.omega))),
        G=tuple(tuple(r) for r in mm.G), Pb=rows(bn), Ps=rows(sn),
        gvec=tuple(mm.Phi.T @ M @ rotor.translation()), n_rigid=mm.n_rigid)


def shaft_rotor(p):
    """(ShaftRotor, bearing nodes, sensor nodes) of ``shaft.*`` and ``disks.*`` (model.shaft),
    every list checked against the others: one clear error per mistake."""
    from amb_ros.model.shaft import Disk, Element, Material, ShaftRotor
    L, od, idd = p['shaft.lengths'], p['shaft.outer_diameters'], p['shaft.inner_diameters']
    n = len(L)
    for key, v in (('shaft.outer_diameters', od), ('shaft.inner_diameters', idd)):
        if len(v) != n:
            raise ParameterError(key, v, '%d numbers, one per element of shaft.lengths' % n)
    dk = [p['disks.' + k] for k in ('nodes', 'masses', 'Ip', 'It')]
    if len({len(x) for x in dk}) != 1:
        raise ParameterError('disks.masses', dk[1], 'as many as disks.nodes (%d), and Ip, It '
                             'too' % len(dk[0]))
    for key in ('shaft.bearing_nodes', 'shaft.sensor_nodes', 'disks.nodes'):
        for x in p[key]:
            if not 0 <= x <= n:
                raise ParameterError(key, p[key], 'nodes of the shaft: 0 to %d (%d elements)'
                                     % (n, n))
    els = [Element(a, b, c) for a, b, c in zip(L, od, idd)]
    disks = [Disk(int(j), m, ip, it) for j, m, ip, it in zip(*dk)]
    theory = p.get('shaft.theory', 'timoshenko')
    rotor = ShaftRotor(els, Material(p['shaft.E'], p['shaft.nu'], p['shaft.density']), disks,
                       shear=theory == 'timoshenko', rotary=theory != 'euler_bernoulli')
    return rotor, [int(x) for x in p['shaft.bearing_nodes']], \
        [int(x) for x in p['shaft.sensor_nodes']]


def contact_model(p):
    """The radial backup bearing's contact model, or None for the projection."""
    if p.get('touchdown.model', 'projection') != 'contact':
        return None
    return ContactModel(p['touchdown.radial_clearance'], p['touchdown.stiffness'],
                        p['touchdown.damping'], p['touchdown.friction'],
                        p['touchdown.shaft_radius'], p['touchdown.race_inertia'],
                        p['touchdown.race_drag'], p['touchdown.slip_velocity'],
                        p['touchdown.mount_stiffness'], p['touchdown.mount_damping'],
                        p['touchdown.mount_mass'])


def machine(p):
    """The parameters ``p`` of the machine itself: the plant's or the sensors' ``truth.*``
    values (0, or -1 for a delay: the model's) in place of the model's. What the
    controllers and the analyses see is ``p`` itself."""
    set_ = {k[6:]: v for k, v in p.items() if k.startswith('truth.') and
            (v >= 0 if k.endswith('.delay') else v > 0)}
    return dict(p, **set_) if set_ else p


def machine_differences(cfg):
    """[(node, parameter, model value, machine value)] where the run's machine is not
    its model (``truth.*`` of the plant and the sensors)."""
    out = []
    for node in ('plant', 'sensors'):
        p = cfg.get(node, {})
        m = machine(p)
        for k in sorted(m):
            if k in p and not k.startswith('truth.') and m[k] != p[k]:
                out.append((node, k, p[k], m[k]))
    return out


def build_plant(p, truth=False):
    """(plant object, initial state) for the plant's parameters (``truth``: of the
    machine itself, its ``truth.*`` values in force)."""
    if truth:
        p = machine(p)
    if p['model'] == 'voronkov_linear':
        from amb_ros.analysis.voronkov_nonlinear import node_starts
        kappa, h, T = p['voronkov.kappa'], p['voronkov.h'], p['voronkov.T']
        pl = LinearVoronkovPlant(kappa, h, T)
        init = p.get('initial', 'centred')
        if init in ('voronkov_node1', 'voronkov_node2'):
            _, _, starts = node_starts(kappa, h, T, p['voronkov.u_max'], p['initial_factor'])
            x = starts[0 if init == 'voronkov_node1' else 1][1]
            return pl, pl.state_from_planes(x, x)
        return pl, pl.state()
    from amb_ros.model.flexible import make_plant
    pl = make_plant(plant_params(p))
    if p.get('kernel', 'python') == 'compiled':
        pl.use_kernels()
    if pl.p.flexible is not None and 'substeps' in p:
        # RK4 is stable for w h < 2.8: the stiffest bending mode kept sets the sub-steps
        w, h = max(pl.p.flexible.omega), p['dt'] / p['substeps']
        if w * h > 2.5:
            raise ParameterError('substeps', p['substeps'], '>= %d for the stiffest mode kept '
                                 '(%.0f Hz with dt %g s: RK4 needs w dt / substeps <= 2.5), or '
                                 'fewer shaft.bending_modes' % (
                                     math.ceil(w * p['dt'] / 2.5), w / (2 * math.pi), p['dt']))
    if pl.p.contact is not None and 'substeps' in p:
        # the contact's own oscillation (ContactModel.contact_frequency) resolved by RK4
        # at h w <= 0.3 (the drop's peak force then converges: test_touchdown)
        w = pl.p.contact.contact_frequency(p['rotor.mass'])
        need = math.ceil(w * p['dt'] / 0.3)
        if p['substeps'] < need:
            raise ParameterError('substeps', p['substeps'], '>= %d with touchdown.model: contact '
                                 'and touchdown.stiffness %g N/m (its contact oscillation, %.0f '
                                 'Hz, needs w dt / substeps <= 0.3)' % (
                                     need, p['touchdown.stiffness'], w / (2 * math.pi)))
    init = p.get('initial', 'resting')
    if init == 'resting':
        return pl, pl.resting_state()
    if init == 'centred':
        return pl, pl.state()
    if init == 'levitated':
        mp = pl.rad
        cur = [pl.ax.bias_current] * 2 + [mp.bias_current] * 8
        return pl, pl.state([0.0] + rational_setpoints(p), (0.0,) * 5, cur)
    raise ParameterError('initial', init, 'resting | centred | levitated for model nonlinear')


def build_sensors(p, truth=False):
    """The sensor model of the sensors' parameters (``truth``: the probes themselves,
    their ``truth.*`` values in force)."""
    if truth:
        p = machine(p)
    dt = p['dt']
    if p.get('rotor.model') == 'flexible':
        for key in ('sensor_offset_a', 'sensor_offset_b'):
            if p[key]:
                raise ParameterError(key, p[key], '0 with rotor.model: flexible (the probes '
                                     'sit at shaft.sensor_nodes)')
    pos = ProbeEffects(noise=p['position.noise'], counts_per_unit=p['position.counts_per_metre'],
                       offset=p['position.offset'], runout=p['position.runout'],
                       runout_phase=p['position.runout_phase'], delay=p['position.delay'],
                       bandwidth=p['position.bandwidth'], gain=p['position.gain'])
    cur = ProbeEffects(noise=p['current.noise'], counts_per_unit=p['current.counts_per_ampere'],
                       offset=p['current.offset'], delay=p['current.delay'],
                       bandwidth=p['current.bandwidth'], gain=p['current.gain'])
    planes = None
    if p['sensor_offset_a'] or p['sensor_offset_b']:
        planes = (p['rotor.s_a'] + p['sensor_offset_a'], p['rotor.s_b'] + p['sensor_offset_b'])
    return SensorModel(dt, pos, cur, seed=p['seed'],
                       bearing_planes=(p['rotor.s_a'], p['rotor.s_b']), sensor_planes=planes)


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
    sched = gain_schedule(p)            # refused for a law whose gains are not scheduled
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
    setpoints = [p['setpoint']] if axial else radial_setpoints(p)
    check_setpoints(p, axial, setpoints)
    injection_plan(p, axial)
    if law == 'lti':
        modes = None
        if not axial and p['lti.coordinates'] == 'modes':
            modes = (p['rotor.s_a'], p['rotor.s_b'])
        args = (dt, mp.bias_voltage, mp.v_min, mp.v_max, setpoints, p['ramp_time'], modes)
        if p.get('schedule.speeds'):
            return ScheduledLti(lti_schedule_specs(p, lti_specs(p, axial)),
                                p['schedule.speeds'], spin_of(p), *args)
        return LtiLaw(lti_specs(p, axial), *args)
    gains = law_gains(p)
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
    law = cascade_law(1 if axial else 4, gains, dt, mp.bias_voltage, mp.v_min, mp.v_max,
                      setpoints, p['derivative_filter'], ramp_time=p['ramp_time'])
    return law if sched is None else ScheduledCascade(law.axes, sched, spin_of(p))


def spin_of(p):
    """The spin profile of the shared ``spin.*`` parameters."""
    return SpinProfile(p['spin.speed'], p['spin.rate'], p['spin.start'])


def lti_spec(p, prefix):
    """control.lti.LtiSpec of the keys under ``prefix`` (lti or lti_tilt)."""
    g = {k: p[prefix + '.' + k] for k in ('form', 'gain', 'discretisation', 'prewarp',
                                          'allow_unstable')}
    lists = {k.replace('.', '_'): tuple(p[prefix + '.' + k]) for k in (
        'num', 'den', 'zeros', 'poles', 'A', 'B', 'C', 'D', 'notch.frequencies',
        'notch.depths', 'notch.widths', 'lead_lag.zeros', 'lead_lag.poles',
        'lowpass.frequencies', 'lowpass.damping')}
    return LtiSpec(prefix=prefix, **g, **lists)


def lti_specs(p, axial):
    """One LtiSpec per coordinate the law runs: z; or xa, ya, xb, yb; or the modes
    (translation x, y, tilt x, y)."""
    if axial:
        return [lti_spec(p, 'lti')]
    if p['lti.coordinates'] == 'modes':
        t, r = lti_spec(p, 'lti'), lti_spec(p, 'lti_tilt')
        return [t, t, r, r]
    return [lti_spec(p, 'lti')] * 4


def unbalance_schedule(p):
    """The radial controller's synchronous compensation planned (``unbalance.*``):
    {'table': control.unbalance.SpeedTable of Phi = S^-1 (force_free) or -G^-1
    (displacement_free) at the 1x frequency over min_speed .. 1.05 spin.speed,
    'checks': per table speed and midpoint the exact compensated spectral radius at
    the configured gain and the largest stable gain (analysis.synchronous)}."""
    import numpy as np

    from amb_ros.analysis.synchronous import compensated_radius, mu_bound
    from amb_ros.control.unbalance import SpeedTable
    mode = p['unbalance.mode']
    w0 = p['unbalance.min_speed']
    w1 = max(p['spin.speed'], w0) * 1.05
    n = p['unbalance.table_points']
    speeds = np.linspace(w0, w1, n)
    grid = np.sort(np.concatenate([speeds, 0.5 * (speeds[1:] + speeds[:-1])]))
    loops = {w: sensitivity_loops(None, p, speed=w, only='radial')['radial'] for w in grid}

    def local(w):
        f = w / (2 * math.pi)
        return loops[w].S(f)[0] if mode == 'force_free' else -loops[w].G(f)[0]
    table = SpeedTable(speeds, [np.linalg.inv(local(w)) for w in speeds])
    mu = p['dt'] / p['unbalance.time_constant']
    checks = []
    for w in grid:
        phi = table(w)
        checks.append({'speed': float(w), 'mu_max': mu_bound(loops[w], phi, mode, w),
                       'lambda_min_re': float(np.min(np.linalg.eigvals(phi @ local(w)).real))})
    # the gain used at each table speed: the configured one, or half the exact bound
    # of its neighbourhood (the speed and the midpoints on either side)
    bound = [c['mu_max'] for c in checks]
    used = [min(mu, 0.5 * min(bound[max(2 * i - 1, 0):2 * i + 2])) for i in range(n)]
    mu_limit = SpeedTable(speeds, [[u] for u in used])
    for c in checks:
        m = min(mu, float(mu_limit(c['speed'])[0].real))
        c['mu'] = m
        c['radius'] = compensated_radius(loops[c['speed']], table(c['speed']), m, mode,
                                         c['speed'])
    return {'table': table, 'checks': checks, 'mu': mu,
            'mu_limit': lambda w: float(mu_limit(w)[0].real)}


def build_compensator(p):
    """(control.unbalance.SynchronousCompensator, its schedule) of the radial controller
    (mode off: (None, None)); refused, naming the parameter, when the compensated loop
    is unstable at some speed of the range (analysis.synchronous)."""
    from amb_ros.control.unbalance import SynchronousCompensator
    if p['unbalance.mode'] == 'off':
        return None, None
    if p['law'] == 'voronkov':
        raise ParameterError('unbalance.mode', p['unbalance.mode'], "off for law voronkov "
                             "(the synchronous compensation needs a linear law)")
    sched = unbalance_schedule(p)
    bad = [c for c in sched['checks'] if not c['radius'] < 1.0]
    if bad:
        c = max(bad, key=lambda c: c['speed'])
        raise ParameterError('unbalance.min_speed', p['unbalance.min_speed'], 'a speed above '
                             '%.0f rad/s (%.1f Hz): there no gain keeps the compensated loop '
                             'stable (largest stable gain %.3g, spectral radius %.4f)' % (
                                 c['speed'], c['speed'] / (2 * math.pi), c['mu_max'],
                                 c['radius']))
    comp = SynchronousCompensator(p['unbalance.mode'], p['dt'], p['unbalance.time_constant'],
                                  p['unbalance.min_speed'], sched['table'],
                                  p['unbalance.below'], p['unbalance.max_voltage'],
                                  sched['mu_limit'])
    return comp, sched


def injection_plan(p, axial):
    """(channel, amplitude per frequency, frequencies, dwell, start) of the controller's
    ISO 14839-3 sweep, or None; frequencies must be below Nyquist. The amplitudes are
    ``injection.amplitude`` each (``stack.safe_injection`` lowers them)."""
    axis = p['injection.axis']
    if not axis:
        return None
    nyq = 0.5 / p['dt']
    bad = [f for f in p['injection.frequencies'] if f >= nyq]
    if bad:
        raise ParameterError('injection.frequencies', bad[0], 'below the Nyquist frequency '
                             '%g Hz of dt = %g s' % (nyq, p['dt']))
    j = 0 if axial else ('xa', 'ya', 'xb', 'yb').index(axis)
    amp = p['injection.amplitude']
    sp = [p['setpoint']] if axial else radial_setpoints(p)
    c = p['touchdown.axial_clearance' if axial else 'touchdown.radial_clearance']
    room = c - (abs(sp[0]) if axial else max(math.hypot(*sp[:2]), math.hypot(*sp[2:])))
    if 2.0 * amp >= room:
        raise ParameterError('injection.amplitude', amp, '< %.3g m: twice the amplitude (the '
                             'response near the peak) would touch the backup bearing, %.3g m '
                             'from the setpoint' % (0.5 * room, room))
    freqs = list(p['injection.frequencies'])
    return (j, [amp] * len(freqs), freqs, p['injection.dwell'], p['injection.start'])


def check_setpoints(p, axial, setpoints):
    """A setpoint is a place the rotor can be: inside the backup bearing's clearance."""
    if axial:
        c = p['touchdown.axial_clearance']
        if abs(setpoints[0]) >= c:
            raise ParameterError('setpoint', setpoints[0], '(-%g, %g) m: inside the axial '
                                 'clearance touchdown.axial_clearance' % (c, c))
        return
    c = p['touchdown.radial_clearance']
    for b, (x, y) in zip('AB', (setpoints[:2], setpoints[2:])):
        if math.hypot(x, y) >= c:
            name = 'setpoints' if p['centre_offset'] == 'manual' else 'centre_offset'
            raise ParameterError(name, p[name], 'setpoints inside the radial clearance %g m '
                                 '(bearing %s is at %.3g m)' % (c, b, math.hypot(x, y)))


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


def setpoints_of(cfg_axial, cfg_radial):
    """The five setpoints (z, xa, ya, xb, yb) the stack's laws hold."""
    return [cfg_axial['setpoint']] + radial_setpoints(cfg_radial)


def sensitivity_loops(p_axial, p_radial, speed=0.0, sensors=None, only=None, substeps=2):
    """{'axial'|'radial': analysis.sensitivity.Loop} of the implemented sampled loop at
    spin speed ``speed`` [rad/s]; ``p_*`` the controllers' parameters (each holds the
    shared ones), ``sensors`` the sensors' parameters (None: ideal probes), ``only``
    one of 'axial'/'radial'. The nonlinear model only."""
    from amb_ros.analysis.sensitivity import loops
    p = p_radial if p_radial is not None else p_axial
    if p['model'] != 'nonlinear':
        raise ParameterError('model', p['model'], 'nonlinear for the sensitivity analysis '
                             '(the 1991 model is dimensionless)')
    ax = build_law(p_axial, True) if only in (None, 'axial') else None
    rd = build_law(p_radial, False) if only in (None, 'radial') else None
    for law in (ax, rd):
        if law is not None:
            law.schedule_to(speed)
    sp = [p_axial['setpoint'] if p_axial is not None else 0.0] + (
        radial_setpoints(p_radial) if p_radial is not None else [0.0] * 4)
    bias = [axis_pair(p, True).bias_voltage] + [axis_pair(p, False).bias_voltage] * 4
    sm = build_sensors(sensors) if sensors is not None else None
    return loops(plant_params(p), sm, ax, rd, sp, bias, p['dt'], substeps, speed,
                 sm.interp if sm is not None else None)


def loops_as_run(p_axial, p_radial, speed, sensors=None, substeps=2):
    """sensitivity_loops with the radial loop's unbalance compensator in it when
    ``unbalance.mode`` is on and ``speed`` is at or above its min_speed (the loop the
    graph runs at that speed: analysis.synchronous.compensated_loop)."""
    from amb_ros.analysis.synchronous import compensated_loop
    out = sensitivity_loops(p_axial, p_radial, speed, sensors, substeps=substeps)
    r = p_radial
    if r is not None and r['unbalance.mode'] != 'off' and speed >= r['unbalance.min_speed']:
        _, sched = build_compensator(r)
        mu = min(sched['mu'], sched['mu_limit'](speed))
        out['radial'] = compensated_loop(out['radial'], sched['table'](speed), mu,
                                         r['unbalance.mode'], speed)
    return out
