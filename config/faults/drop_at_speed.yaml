# Fault matrix scenario (amb-run --faults config/faults): over config/default.yaml.
# Drop at 250 Hz onto a backup bearing with friction (mu 0.3, a fixed sleeve in a housing on
# a damped mount): the supply is lost, the rotor lands, bounces and settles into a steady
# backward whip (-245 Hz, 15 kN) that the mount's damping bounds.
# The rotor starts levitated at the rational offset (no lift-off), the fault fires at
# 0.15 s, after the protection armed (0.05 s within zone B).
/**/plant:
  ros__parameters:
    initial: levitated
    duration: 0.6
    substeps: 8
    fault:
      amplifier: {at: 0.15, kind: supply_lost, coils: all}
/**:
  ros__parameters:
    spin: {speed: 1570.8, rate: 1.0e+6, start: 0.0}
    touchdown: {model: contact, friction: 0.3, stiffness: 1.0e+9, damping: 2.0e+4,
                mount_stiffness: 1.0e+8, mount_damping: 5.0e+4, mount_mass: 2.0}
