"""Channel names and order of the topic contract (DESIGN.md section 3).

Positions: ``z`` axial, ``xa, ya`` bearing A, ``xb, yb`` bearing B (sensor axes).
Coils: one pair per axis, ``+`` pulls towards +axis, ``-`` towards -axis.
"""
AXES = ('z', 'xa', 'ya', 'xb', 'yb')
RADIAL_AXES = AXES[1:]
COILS = tuple(a + s for a in AXES for s in ('+', '-'))
# /amb/rotor/state: the bearing planes and the shaft angle; a flexible rotor adds its
# probe planes (the probes do not sit on the rigid line through the bearings)
STATE_JOINTS = AXES + ('spin',)
PROBE_JOINTS = ('xa_probe', 'ya_probe', 'xb_probe', 'yb_probe')

AXIAL_COILS = COILS[:2]
RADIAL_COILS = COILS[2:]
