# Fault matrix scenario (amb-run --faults config/faults): over config/default.yaml.
# A large shock (30 kN half-sine, 3 ms, sideways): the rotor touches the backup bearing
# and the loop catches it again before the orbit rule (10 ms beyond zone D) trips.
# The rotor starts levitated at the rational offset (no lift-off), the fault fires at
# 0.15 s, after the protection armed (0.05 s within zone B).
/**/plant:
  ros__parameters:
    initial: levitated
    duration: 0.35
    fault:
      shock: {at: 0.15, force: 30000.0, duration: 0.003, shape: half_sine, direction_deg: 0.0}
