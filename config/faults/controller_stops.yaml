# Fault matrix scenario (amb-run --faults config/faults): over config/default.yaml.
# The axial controller halts: the plant's amplifier watchdog switches its coils off and trips; the radial controller de-levitates.
# The rotor starts levitated at the rational offset (no lift-off), the fault fires at
# 0.15 s, after the protection armed (0.05 s within zone B).
/**/plant:
  ros__parameters:
    initial: levitated
    duration: 0.35
    silent_controller: trip
    lockstep_timeout: 0.3
/**/axial_controller:
  ros__parameters:
    fault: {stop_at: 0.15}
