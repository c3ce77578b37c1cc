# ISO 14839-3 commissioning sweep on the default machine (config/default.yaml, at rest:
# no spin-up, no unbalance): after lift-off, from 0.5 s, a stepped sine of at most 1 um is
# added to the measured position of bearing A's x axis at the radial controller's input,
# 0.1 s per frequency, each amplitude lowered to what the computed loop allows
# (injection.safe: 0.47 um at 1 kHz, 0.24 um at 2 kHz). Then estimate S from the bag,
# identify the bearing and write the report:
#   amb-run --config config/commissioning.yaml
#   amb-analyze sensitivity --measure runs/<stamp> --png runs/<stamp>/plots
#   amb-analyze identify runs/<stamp>
#   amb-analyze report runs/<stamp>
# A machine that is not its model: add to the plant's section, e.g.
#   truth: {radial_bearing: {k: 8.58e-6}}     # 10 % stronger magnets than the model's
/**:
  ros__parameters:
    dt: 1.0e-4                 # control period [s]: 10 kHz
    model: nonlinear
    rotor:
      mass: 36.0               # [kg]
      Jt: 2.9                  # transverse inertia about the centre of mass [kg m^2]
      Jp: 0.3                  # polar inertia [kg m^2]
      s_a: -0.3                # bearing A along the shaft from the centre of mass [m]
      s_b: 0.3                 # bearing B [m]
      unbalance: 0.0           # [m]
      unbalance_phase: 0.0     # [rad]
    spin:
      speed: 0.0               # at rest [rad/s]
      rate: 1570.8             # [rad/s^2]: 0 -> 250 Hz in 1 s
      start: 0.6               # [s], after lift-off
    gravity: [0.0, -9.80665, 0.0]   # machine frame: Y up, Z along the shaft [m/s^2]
    axes_angle_deg: 45.0
    axial_force: 0.0           # [N]
    radial_bearing:
      k: 7.8e-6                # F = k i^2/g^2 [N m^2/A^2]
      gap: 5.0e-4              # [m]
      R: 1.0                   # one coil [Ohm]
      L_leak: 0.005            # [H]; L(g0) = 0.005 + 2k/g0 = 36.2 mH
      bias_current: 2.0        # [A]
      v_max: 100.0             # two-quadrant amplifier [V]
      v_min: -100.0
    axial_bearing:
      k: 7.8e-6
      gap: 5.0e-4
      R: 1.0
      L_leak: 0.005
      bias_current: 2.0
      v_max: 100.0
      v_min: -100.0
    touchdown:
      radial_clearance: 2.5e-4  # [m], half the air gap
      axial_clearance: 2.5e-4
      restitution: 0.0

/**/plant:
  ros__parameters:
    substeps: 1                # RK4 sub-steps per control period (1 is converged: see test_stack)
    mode: lockstep
    duration: 2.0              # [s] simulated
    initial: resting           # on the backup bearing, coils off
    lockstep_timeout: 2.0      # [s] wall time before a missing command is a fault

/**/sensors:
  ros__parameters:
    position:
      noise: 2.0e-8            # [m] rms
      counts_per_metre: 1.0e+8 # 10 nm per count
    current:
      noise: 1.0e-3            # [A] rms
      counts_per_ampere: 1000.0  # 1 mA per count
    seed: 1

# Cascade gains placed on the implemented 10 kHz sampled loop (ZOH, derivative filters,
# the two unequal coils at the offset: amb_ros.analysis.cascade.place_sampled, as
# `amb-analyze loop --place=-350+606j,-350-606j,-700,-87.5` prints them): its poles are
# -350 +- 606j, -700, -87.5 1/s (radial: 18 kg at the rational offset; axial: 36 kg),
# besides the common-mode coil current (-28.8) and the filters (-4960, -16360).
/**/axial_controller:
  ros__parameters:
    law: cascade
    setpoint: 0.0
    ramp_time: 0.2
    cascade: {Kp: 1.4876e+6, Ki: 1.0326e+8, Kd: 4006.9, Kdd: 5.8661}

/**/radial_controller:
  ros__parameters:
    law: cascade
    centre_offset: rational    # equal currents carry the weight (Starikov & Kostyukov)
    ramp_time: 0.2             # [s] soft lift-off
    cascade: {Kp: 7.0258e+5, Ki: 4.8595e+7, Kd: 1898.6, Kdd: 2.7663}
    injection:                 # the sweep (ISO 14839-3)
      axis: xa
      amplitude: 1.0e-6        # [m]
      frequencies: [50.0, 100.0, 150.0, 200.0, 240.0, 260.0, 270.0, 280.0, 290.0, 300.0,
                    320.0, 360.0, 500.0, 1000.0, 2000.0]   # [Hz]
      dwell: 0.1               # [s] per frequency
      start: 0.5               # [s]

/**/monitor:
  ros__parameters:
    status_period: 0.1         # [s] sim time
