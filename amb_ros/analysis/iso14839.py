"""ISO 14839-2 evaluation zones of an AMB rotor's displacement.

Zones A-D by the peak displacement as a fraction of the minimum (backup-bearing)
clearance; the boundaries A/B, B/C, C/D are parameters (``monitor.iso_zone_limits``,
0.3/0.4/0.5 by default, as the standard is commonly quoted).
"""
from __future__ import annotations


from collections.abc import Sequence
ZONES = 'ABCD'


def iso_zone(peak_over_clearance: float, limits: Sequence[float]) -> str:
    """The ISO 14839-2 zone of a displacement given as a fraction of the clearance.

    Parameters
    ----------
    peak_over_clearance : float
        The displacement over the clearance.
    limits : sequence of float
        The A/B, B/C and C/D limits (fractions of the clearance).

    Returns
    -------
    str
        'A', 'B', 'C' or 'D'.
    """
    for z, lim in zip(ZONES, limits):
        if peak_over_clearance <= lim:
            return z
    return 'D'
