"""Channel names and order of the topic contract (DESIGN.md section 3).

Positions: ``z`` axial, ``xa, ya`` bearing A, ``xb, yb`` bearing B (sensor axes).
Coils: one pair per axis, ``+`` pulls towards +axis, ``-`` towards -axis.
"""
AXES = ('z', 'xa', 'ya', 'xb', 'yb')
RADIAL_AXES = AXES[1:]
COILS = tuple(a + s for a in AXES for s in ('+', '-'))
AXIAL_COILS = COILS[:2]
RADIAL_COILS = COILS[2:]
