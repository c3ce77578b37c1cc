# Fault matrix scenario (amb-run --faults config/faults): over config/default.yaml.
# The ya probe open (reads full scale): the sensor range rule trips in one sample.
# The rotor starts levitated at the rational offset (no lift-off), the fault fires at
# 0.15 s, after the protection armed (0.05 s within zone B).
/**/plant:
  ros__parameters:
    initial: levitated
    duration: 0.3
/**/sensors:
  ros__parameters:
    fault:
      position: {at: 0.15, axis: ya, kind: open}
