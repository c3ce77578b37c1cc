"""The one judgement of a stepped message's content, shared by the nodes' inboxes
(``nodes.inbox.Inbox.take``) and the run summary's judgement of a recorded stream
(``series``): no rclpy; ``refusal`` of one message needs no numpy, ``refused`` of
many at once uses it.

A message of a stepped topic is refused when its stamp is off the step grid, a field
it must carry does not hold one value per channel, a value is NaN or inf, or a value
is beyond the field's bound: magnitudes no real message reaches (``CHECKS``, from the
contract's bounds in ``interfaces``; positions from the machine's air gap,
``stack.recording.position_bound``). What a node would refuse is never a candidate for
the stack's stream in a bag either.
"""
import math

import numpy as np

from amb_ros.interfaces import BOUND_CURRENT, BOUND_SPEED, BOUND_VELOCITY, BOUND_VOLTAGE

FIELDS = ('position', 'velocity', 'effort')
POSITION, VELOCITY, EFFORT = 0, 1, 2
HISTORY = 8                  # steps a receiver remembers to tell a repeat from a conflict
GAP = 'gap'                  # a position bound from the machine (``position_bound``)
GAP_SPIN = 'gap+spin'        # the same, or the shaft angle's 2 pi
# per stepped topic (interfaces.TOPICS' key): (field, bound) that must hold
CHECKS = {
    'state': ((POSITION, GAP_SPIN), (VELOCITY, BOUND_VELOCITY)),
    'coil_current': ((EFFORT, BOUND_CURRENT),),
    'sensor_position': ((POSITION, GAP), (VELOCITY, BOUND_VELOCITY)),
    'sensor_current': ((EFFORT, BOUND_CURRENT),),
    'axial_voltage': ((EFFORT, BOUND_VOLTAGE),),
    'radial_voltage': ((EFFORT, BOUND_VOLTAGE),),
    'keyphasor': ((POSITION, 7.0), (VELOCITY, BOUND_SPEED)),
}


def checks(key, gap_bound):
    """((field, bound), ...) of the stepped topic ``key``, its positions bounded by
    ``gap_bound`` [m] (the machine's: ``stack.recording.position_bound``), the state's
    by that or the shaft angle's 2 pi."""
    out = []
    for f, bound in CHECKS[key]:
        if bound == GAP:
            bound = gap_bound
        elif bound == GAP_SPIN:
            bound = max(gap_bound, 2.0 * math.pi)
        out.append((f, float(bound)))
    return tuple(out)


def refusal(stamp_ns, arrays, n, checked, dt_ns=None):
    """None when a message passes, else why it is refused (one line, its first words the
    reason's kind: 'stamp off the step grid', '<field> length', 'not finite', 'out of
    range'). ``arrays``: its (position, velocity, effort) in any sequence type;
    ``n``: channels; ``checked``: ``checks()``'s pairs; ``dt_ns``: the step."""
    if stamp_ns < 0 or (dt_ns and stamp_ns % dt_ns):
        return 'stamp off the step grid: %d ns' % stamp_ns
    for f, bound in checked:
        arr = arrays[f]
        if len(arr) != n:
            return '%s length: %d values for %d names' % (FIELDS[f], len(arr), n)
        if not n:
            continue
        # a few floats (a tuple or a list): their sum and extremes cost less than numpy's
        if outside(sum(arr), max(arr), min(arr), bound):
            j = next((j for j, x in enumerate(arr) if x - x != 0.0), None)
            if j is not None:
                return 'not finite: %s[%d] = %r' % (FIELDS[f], j, float(arr[j]))
            j = max(range(len(arr)), key=lambda i: abs(arr[i]))
            return 'out of range: |%s[%d]| = %g > %g' % (FIELDS[f], j, abs(arr[j]), bound)
    return None


def outside(s, hi, lo, bound):
    """The rule on one field's values by their sum ``s``, largest ``hi`` and smallest
    ``lo``: some value is NaN or inf (or the sum overflows to inf), or beyond ``bound``.
    Floats or numpy arrays of them alike (``refusal``, ``refused``)."""
    return (s - s != 0.0) | (hi > bound) | (-lo > bound)


def refused(arrays, n, checked):
    """``refusal``'s judgement of many messages at once, but for the stamp: a bool mask
    (m,) of those refused. ``arrays``: their (position, velocity, effort) as float
    arrays (m, count) (one layout: ``cdr.JointStateBatch``)."""
    m = len(arrays[0])
    out = np.zeros(m, dtype=bool)
    for f, bound in checked:
        arr = arrays[f]
        if arr.shape[1] != n:
            return np.ones(m, dtype=bool)
        if n:
            with np.errstate(invalid='ignore', over='ignore'):
                out |= outside(arr.sum(axis=1), arr.max(axis=1), arr.min(axis=1), bound)
    return out


def kind(reason):
    """The kind of a refusal, as counted: 'off grid', 'wrong shape', 'not finite',
    'out of range', 'malformed' (``refusal``'s words, or a decoder's)."""
    if reason.startswith('stamp off'):
        return 'off grid'
    if ' length' in reason.split(':', 1)[0] or reason.startswith('other names'):
        return 'wrong shape'
    for k in ('not finite', 'out of range'):
        if reason.startswith(k):
            return k
    return 'malformed'
