"""What the recording and the judgement of a run's messages need from its parameters:
the bound of a position on the wire, the checks a stepped topic's messages must pass
(``validity``), and the size of the bag a run writes."""
from amb_ros.cdr import JointStateCodec, clock_bytes
from amb_ros.interfaces import BY_KEY, NAMES, TOPICS
from amb_ros.stack.builders import kind_of, state_joints
from amb_ros.validity import CHECKS, checks


def position_bound(p):
    """The largest plausible |position| on a position topic [m]: 100 air gaps (probe
    offsets, runout and sensor planes included), any finite value of the dimensionless
    1991 model up to 1e6."""
    if kind_of(p).linear_model:
        return 1e6
    return 100.0 * max(p['radial_bearing.gap'], p['axial_bearing.gap'])


def inbox_checks(key, p):
    """The (field, bound) pairs a message of the stepped topic ``key`` must pass for a
    node with parameters ``p`` (``validity.refusal``)."""
    return checks(key, position_bound(p))


MCAP_PER_MESSAGE = 47        # a Message record's header (31 bytes) and its index entry (16)
DIAGNOSTICS_BYTES = 1200     # the monitor's DiagnosticArray, as measured (status_period)


def expected_bytes(cfg, steps):
    """The bag a run of ``steps`` steps writes [bytes], from its messages' CDR sizes (the
    contract's channels and the fields each stepped topic carries: ``validity.CHECKS``),
    MCAP's cost per message, the clock every ``clock_every`` steps, the monitor's
    diagnostics every ``status_period`` and the injection of a sweep, plus the reserve
    that is freed at the end (it holds the summary and metadata.yaml)."""
    from amb_ros.bag import RESERVE_BYTES
    p = cfg['plant']
    topics = set(cfg.get('recorder', {}).get('topics') or [t.name for t in TOPICS
                                                           if t.recorded])
    per_step = 0
    for key, checked in CHECKS.items():
        t = BY_KEY[key]
        if t.name not in topics:
            continue
        names = state_joints(p) if key == 'state' else t.names
        carried = {f for f, _ in checked}
        arrays = [[0.0] * len(names) if f in carried else () for f in range(3)]
        per_step += len(JointStateCodec(names).encode(0, *arrays)) + MCAP_PER_MESSAGE
    if NAMES['injection'] in topics and any(cfg.get(c, {}).get('injection.axis') for c in
                                         ('axial_controller', 'radial_controller')):
        per_step += len(JointStateCodec(['d']).encode(0, [0.0], [0.0], [0.0])) + \
            MCAP_PER_MESSAGE
    total = per_step * steps
    if 'clock' in topics:
        total += (steps // p['clock_every'] + 1) * (len(clock_bytes(0)) + MCAP_PER_MESSAGE)
    if 'diagnostics' in topics:
        period = cfg.get('monitor', {}).get('status_period', 0.1)
        total += int(steps * p['dt'] / period + 2) * (DIAGNOSTICS_BYTES + MCAP_PER_MESSAGE)
    return total + RESERVE_BYTES
