# Fault matrix scenario (amb-run --faults config/faults): over config/default.yaml.
# Blade loss at 100 Hz: 500 um more eccentricity; the orbit rule trips and the coils ramp down.
# The rotor starts levitated at the rational offset (no lift-off), the fault fires at
# 0.15 s, after the protection armed (0.05 s within zone B).
/**/plant:
  ros__parameters:
    initial: levitated
    duration: 0.4
    fault:
      blade_loss: {at: 0.15, eccentricity: 5.0e-4, phase: 0.0}
/**:
  ros__parameters:
    spin: {speed: 628.3, rate: 1.0e+6, start: 0.0}
/**/axial_controller:
  ros__parameters:
    protection: {action: ramp}
/**/radial_controller:
  ros__parameters:
    protection: {action: ramp}
