# Fault matrix scenario (amb-run --faults config/faults): over config/default.yaml.
# A brief supply sag (30 % of nominal for 20 ms): ridden through.
# The rotor starts levitated at the rational offset (no lift-off), the fault fires at
# 0.15 s, after the protection armed (0.05 s within zone B).
/**/plant:
  ros__parameters:
    initial: levitated
    duration: 0.35
    fault:
      supply: {at: 0.15, duration: 0.02, fraction: 0.3}
