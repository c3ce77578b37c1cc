"""ISO 14839-2 evaluation zones of an AMB rotor's displacement.

Zones A-D by the peak displacement as a fraction of the minimum (backup-bearing)
clearance; the boundaries A/B, B/C, C/D are parameters (``monitor.iso_zone_limits``,
0.3/0.4/0.5 by default, as the standard is commonly quoted).
"""
ZONES = 'ABCD'


def iso_zone(peak_over_clearance, limits):
    """The zone of a displacement given as a fraction of the clearance."""
    for z, lim in zip(ZONES, limits):
        if peak_over_clearance <= lim:
            return z
    return 'D'
