# amb_ros default scenario: a 36 kg turbocharger-like rotor on two radial and one axial
# active magnetic bearing, horizontal shaft, magnet axes at 45 degrees to the vertical
# (the layout of Starikov & Kostyukov's BTK-E bearing). The rotor starts resting on
# the backup bearing, lifts off to the rational magnetic-centre offset (the weight is
# carried with equal currents), levitates, spins up to 250 Hz with a 5 um unbalance
# and holds. SI units. ROS params-file format: the same file works with
#   ros2 run amb_ros plant --ros-args --params-file config/default.yaml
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
      unbalance: 5.0e-6        # eccentricity of the centre of mass [m] (G2.5 at 250 Hz ~ 1.6 um)
      unbalance_phase: 0.0     # [rad]
    spin:
      speed: 1570.8            # 250 Hz [rad/s]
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
    duration: 2.5              # [s] simulated
    initial: resting           # on the backup bearing, coils off
    lockstep_timeout: 2.0      # [s] wall time before a missing command is a fault
    amplifier: {max_current: 10.0, current_time: 0.02}   # over-current trip [A, s]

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

/**/monitor:
  ros__parameters:
    status_period: 0.1         # [s] sim time
