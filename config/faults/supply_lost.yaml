# Fault matrix scenario (amb-run --faults config/faults): over config/default.yaml.
# The whole supply lost: no amplifier can drive; the rotor falls, the orbit rule trips.
# The rotor starts levitated at the rational offset (no lift-off), the fault fires at
# 0.15 s, after the protection armed (0.05 s within zone B).
/**/plant:
  ros__parameters:
    initial: levitated
    duration: 0.35
    fault:
      amplifier: {at: 0.15, kind: supply_lost, coils: all}
