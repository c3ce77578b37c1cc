# Fault matrix scenario (amb-run --faults config/faults): over config/default.yaml.
# The xa probe noisy (20 um rms): the jump rule (model prediction) trips.
# The rotor starts levitated at the rational offset (no lift-off), the fault fires at
# 0.15 s, after the protection armed (0.05 s within zone B).
/**/plant:
  ros__parameters:
    initial: levitated
    duration: 0.3
/**/sensors:
  ros__parameters:
    fault:
      position: {at: 0.15, axis: xa, kind: noisy, noise: 2.0e-5}
