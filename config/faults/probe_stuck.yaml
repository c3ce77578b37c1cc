# Fault matrix scenario (amb-run --faults config/faults): over config/default.yaml.
# The ya probe stuck at its last reading: the frozen rule trips after 100 samples.
# The rotor starts levitated at the rational offset (no lift-off), the fault fires at
# 0.15 s, after the protection armed (0.05 s within zone B).
/**/plant:
  ros__parameters:
    initial: levitated
    duration: 0.3
/**/sensors:
  ros__parameters:
    fault:
      position: {at: 0.15, axis: ya, kind: stuck}
/**/axial_controller:
  ros__parameters:
    protection: {frozen_samples: 100}
/**/radial_controller:
  ros__parameters:
    protection: {frozen_samples: 100}
