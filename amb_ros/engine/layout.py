"""The layout of the compiled loop's own arrays (``engine.loop_kernel``), each field
named once: the packing (``engine.packing``), the core engine and the stations' compiled
steps index them by these names. The rows that belong to the stations' objects are
named where those live: an axis's state and constants (``analysis.cascade``), the trip
rules (``control.protection``), an lti law's (``control.lti``), the probes'
effects and the keyphasor (``model.sensors``), the rigid rotor's (``model.rigid``).
Importing this module does not import numba.
"""
__all__ = ['O_POS', 'O_VEL', 'O_CUR', 'O_KEY', 'O_MCUR', 'O_VOLT', 'O_MPOS', 'O_MVEL',
           'O_INJ', 'O_INJ_ON', 'N_OUT',
           'PP_DT', 'PP_DT_NS', 'PP_SUBSTEPS', 'PP_C_A', 'PP_C_R', 'PP_E',
           'PP_CLAMP', 'PP_BOUND', 'PP_SPEED', 'PP_RATE', 'PP_SPIN_START', 'PP_OC_LIMIT',
           'PP_OC_SAMPLES', 'PP_INTERP', 'PP_FA', 'PP_FB', 'N_PP', 'CI_K', 'CI_CONTACTS',
           'CI_LAST_CONTACT', 'CI_NOISE_POS', 'CI_NOISE_CUR', 'CI_SATURATED', 'N_CI',
           'B_POS', 'B_VEL', 'B_CUR', 'VL_LO', 'VL_HI']

# The columns of an OUT row: where each block of values starts.
O_POS, O_VEL, O_CUR, O_KEY, O_MCUR, O_VOLT, O_MPOS, O_MVEL = 0, 10, 20, 30, 32, 42, 52, 57
# the injection of the step (ISO 14839-3 sweep): d [m], f [Hz], e [m], and whether there
# was one (1) or not (0)
O_INJ, O_INJ_ON = 62, 65
N_OUT = 66
# PP, the plant's and the probes' constants: the control period [s] and [ns], RK4
# sub-steps, the backup bearing's clearances and restitution, whether the amplifiers
# clamp, the velocity bound, the spin profile, the over-current trip (limit 0: none),
# the probe planes' interpolation (has, fa, fb)
(PP_DT, PP_DT_NS, PP_SUBSTEPS, PP_C_A, PP_C_R, PP_E, PP_CLAMP, PP_BOUND, PP_SPEED,
 PP_RATE, PP_SPIN_START, PP_OC_LIMIT, PP_OC_SAMPLES, PP_INTERP, PP_FA, PP_FB) = range(16)
N_PP = 16
# CI, the integer counters: the step, contacts, the last contact's step, the next noise
# row of the position probes and of the current sensors, saturated steps (axial, radial)
CI_K, CI_CONTACTS, CI_LAST_CONTACT, CI_NOISE_POS, CI_NOISE_CUR, CI_SATURATED = range(6)
N_CI = 7
# BP, the banks' effects: the rows of the position probes, the velocities, the current
# sensors; VL, the amplifiers' limits: the rows of the lowest and highest voltages
B_POS, B_VEL, B_CUR = 0, 1, 2
VL_LO, VL_HI = 0, 1
