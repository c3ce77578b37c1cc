# Fault matrix scenario (amb-run --faults config/faults): over config/default.yaml.
# A small shock (200 N half-sine, 2 ms, downwards): the loop rides through it.
# The rotor starts levitated at the rational offset (no lift-off), the fault fires at
# 0.15 s, after the protection armed (0.05 s within zone B).
/**/plant:
  ros__parameters:
    initial: levitated
    duration: 0.35
    fault:
      shock: {at: 0.15, force: 200.0, duration: 0.002, shape: half_sine, direction_deg: -90.0}
