"""The acceptance of a law: the spectral radius of the sampled loop as implemented
(the floor) and its ISO 14839-3 peak sensitivity (``margin.peak_limit``), one path
for a configured and a live law, remembered per parameter set."""
import math


from amb_ros.errors import ParameterError
from amb_ros.stack.builders import axis_pair, kind_of, law_gains, sensitivity_loops


_LOOP_CACHE = {}


def params_key(p, skip=()):
    """A hashable key of a parameter set, without the keys starting with ``skip``
    (what a cached analysis of these parameters does not depend on)."""
    return tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in p.items()
                        if not k.startswith(tuple(skip))))


def _key(p, axial, speed=0.0):
    return (axial, speed) + params_key(p, ('injection.', 'margin.'))


def judged_speeds(p, axial):
    """The spin speeds [rad/s] at which this controller's margin is judged:
    ``margin.speed_points`` over ``margin.speed_range`` (hi < 0: up to spin.speed), and
    with a gain schedule its points and the midpoints between them inside that range;
    the axial loop at rest alone (it does not depend on the speed)."""
    from amb_ros.analysis.speedmap import speed_range
    if axial:
        return [0.0]
    lo, hi = p.get('margin.speed_range', [0.0, 0.0])
    even = [float(w) for w in speed_range(lo, hi, p.get('margin.speed_points', 1),
                                          p.get('spin.speed', 0.0))]
    sched = [float(w) for w in p.get('schedule.speeds', [])]
    points = sched + [0.5 * (a + b) for a, b in zip(sched, sched[1:])]
    return sorted(set(even) | {w for w in points if even[0] <= w <= even[-1]})


def loop_and_margins(p, axial, speed=0.0):
    """(Loop, analysis.margins.margins) of this controller's loop as implemented
    (ideal probes, at spin speed ``speed``, at rest by default), remembered per
    parameter set: a burst of live sets that repeats values costs nothing the second
    time (and the plant's linearisation at a speed is shared by every set,
    ``analysis.sensitivity.loops``)."""
    from amb_ros.analysis.margins import margins
    key = _key(p, axial, speed)
    if key not in _LOOP_CACHE:
        which = 'axial' if axial else 'radial'
        loop = sensitivity_loops(p if axial else None, None if axial else p, speed,
                                 only=which)[which]
        if len(_LOOP_CACHE) >= 64:
            _LOOP_CACHE.pop(next(iter(_LOOP_CACHE)))
        _LOOP_CACHE[key] = (loop, margins(loop))
    loop, ms = _LOOP_CACHE[key]
    return loop, [dict(m) for m in ms]


def loop_of(p, axial):
    """The Loop this controller's acceptance judged (ideal probes, at rest)."""
    return loop_and_margins(p, axial)[0]


def _refused(p, changed, allowed):
    """The refusal of a law: named by the changed parameters, or by the law's gains
    (or the lti controller's form) when a whole configuration is judged."""
    if changed:
        value = p[changed[0]] if len(changed) == 1 else tuple(p[n] for n in changed)
        return ParameterError(', '.join(changed), value, allowed)
    if kind_of(p).lti_law:
        return ParameterError('lti controller', p['lti.form'], allowed)
    return ParameterError(p['law'] + ' gains', law_gains(p), allowed)


def check_stability(p, axial, changed=None):
    """The hard floor, for every law but Voronkov's saturating one (judged by its own
    rule): the spectral radius of the sampled loop as implemented (the plant's step
    map at the operating point with the law's ``linear_form``) must be < 1;
    ParameterError naming the (``changed``) parameters otherwise. Returns it."""
    if not kind_of(p).linear_loop:
        return None
    loop, _ = loop_and_margins(p, axial)
    if not loop.stable:
        raise _refused(p, changed, 'values that keep the sampled closed loop stable: with '
                       'these its spectral radius is %.4f >= 1 at the operating point '
                       '(amb_ros.analysis.sensitivity)' % loop.spectral_radius)
    return loop.spectral_radius


def check_margin(p, axial, changed=None, limit=None, details=None):
    """The acceptance of a law by its margin (ISO 14839-3), one path for every linear
    law (cascade, pid, three_loop, lti): the computed peak |S| of every axis of this
    controller, with ideal probes, must stay below ``limit`` (``margin.peak_limit``) at
    every speed of ``judged_speeds``; ParameterError naming the (changed) parameters,
    the speed, the axis, the peak and its zone otherwise. Returns the worst peak over
    the speeds (None for Voronkov's saturating law); ``details`` ([] first) gets the
    per-axis margins at the range's lowest speed (at rest by default)."""
    if not kind_of(p).linear_loop:
        return None
    limit = p['margin.peak_limit'] if limit is None else limit
    worst = None
    speeds = judged_speeds(p, axial)
    for speed in speeds:
        _, ms = loop_and_margins(p, axial, speed)
        if details is not None and speed == speeds[0]:
            details[:] = ms
        _judge(p, changed, limit, ms, speed)
        peak = max(m['peak'] for m in ms)
        worst = peak if worst is None else max(worst, peak)
    return worst


def _judge(p, changed, limit, ms, speed):
    """ParameterError when an axis of ``ms`` (the margins at ``speed``) is unstable or its
    peak reaches ``limit``."""
    from amb_ros.analysis.margins import zone
    from amb_ros.analysis.speedmap import RPM
    bad = [m for m in ms if not m['stable'] or m['peak'] >= limit]
    at = '' if speed == 0.0 else 'at %.0f rpm (%.1f rad/s, margin.speed_range) ' % (
        speed * RPM, speed)
    if bad:
        m = max(bad, key=lambda m: m.get('peak', math.inf))
        if not m['stable']:
            lost = [x['axis'] for x in bad if not x['stable']]
            what = 'the sampled loop is unstable (spectral radius %.4f; %s %s)' % (
                m['spectral_radius'], 'axis' if len(lost) == 1 else 'axes', ', '.join(lost))
        else:
            # every axis at the worst peak (the four radial axes of a symmetric
            # machine are one: naming one of them would say less than the truth)
            same = [x['axis'] for x in bad if x['stable'] and
                    abs(x['peak'] - m['peak']) <= 0.005 * m['peak']]
            what = '%s %s a peak sensitivity |S| = %.2f (%.1f dB at %.0f Hz), ISO 14839-3 ' \
                'zone %s' % ('axis ' + same[0] if len(same) == 1 else 'axes ' + ', '.join(same),
                             'has' if len(same) == 1 else 'have', m['peak'], m['peak_db'],
                             m['f_peak_hz'], zone(m['peak']))
        raise _refused(p, changed, 'values that keep every axis\'s peak |S| below '
                       'margin.peak_limit = %g: with these, %s%s' % (limit, at, what))


def _not_scheduled(p, changed):
    """A live set of a gain that the schedule gives at every speed would not act:
    ParameterError naming it and its schedule."""
    for k in changed or ():
        law, _, gain = k.partition('.')
        given = 'notch_frequencies' if k == 'lti.notch.frequencies' else gain
        if law == p['law'] and p.get('schedule.' + given):
            raise ParameterError(k, p[k], 'no live change while schedule.%s gives it at '
                                 'every speed (schedule.* are read at start)' % given)


def accept(p, axial, changed=None, details=None, refusals=None):
    """The one acceptance path of a configured or live law: (spectral radius, worst
    peak |S|), or ParameterError (floor first, then the margin). With
    ``margin.enforce`` false (studies: watch an unstable loop fail, the protection
    trips) the verdict is appended to ``refusals`` instead and the law runs."""
    _not_scheduled(p, changed)
    try:
        return check_stability(p, axial, changed), check_margin(p, axial, changed,
                                                               details=details)
    except ParameterError as e:
        if p.get('margin.enforce', True) or kind_of(p).saturating_law:
            raise
        if refusals is not None:
            refusals.append(str(e))
        loop, ms = loop_and_margins(p, axial)
        if details is not None:
            details[:] = ms
        return loop.spectral_radius, max((m.get('peak', math.inf) for m in ms),
                                         default=None)


def acceptance(p, axial, changed=None):
    """``accept`` as one value, (spectral radius, worst peak, per-axis margins, refusals),
    for a worker process (amb_ros.nodes.live.compute); ParameterError to refuse."""
    details, refusals = [], []
    stability, peak = accept(p, axial, changed, details=details, refusals=refusals)
    return stability, peak, details, refusals


def safe_injection(p, axial, plan):
    """The sweep ``plan`` (stack.injection_plan) with each frequency's amplitude lowered
    to what the computed loop allows (``injection.safe``; analysis.sensitivity.
    safe_amplitudes): every coil's voltage swing within half its headroom from the
    bias voltage to the amplifier's limit, the motion within half of
    ``injection.max_orbit`` of the clearance. Unchanged without a linear loop."""
    from amb_ros.analysis.sensitivity import safe_amplitudes
    if plan is None or not p['injection.safe'] or not kind_of(p).linear_loop:
        return plan
    j, amps, freqs, dwell, start = plan
    mp = axis_pair(p, axial)
    headroom = min(mp.v_max - mp.bias_voltage, mp.bias_voltage - mp.v_min)
    c = p['touchdown.axial_clearance' if axial else 'touchdown.radial_clearance']
    safe = safe_amplitudes(loop_of(p, axial), j, freqs, max(amps), headroom,
                           p['injection.max_orbit'] * c)
    return (j, [min(a, s) for a, s in zip(amps, safe)], freqs, dwell, start)
