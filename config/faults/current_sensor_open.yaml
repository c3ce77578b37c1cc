# Fault matrix scenario (amb-run --faults config/faults): over config/default.yaml.
# A current sensor open (ya reads 0 A): the voltage-mode cascade does not use it: ridden through.
# The rotor starts levitated at the rational offset (no lift-off), the fault fires at
# 0.15 s, after the protection armed (0.05 s within zone B).
/**/plant:
  ros__parameters:
    initial: levitated
    duration: 0.3
/**/sensors:
  ros__parameters:
    fault:
      current: {at: 0.15, coils: ya, kind: open}
