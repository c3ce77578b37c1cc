# amb_ros flexible-rotor scenario (issue #16): the default machine's mass, inertia and
# magnets on a slender shaft (a 0.8 m, 70 mm solid steel shaft, the magnet rotors as
# 5.9 kg disks at the bearings, +-0.3 m) whose first bending mode (351 Hz free-free,
# 343 Hz in the loop) lies inside the radial controller's bandwidth, read by probes
# 0.1 m inboard of the magnets (non-collocated: a node of the mode lies between them).
# The cascade of the default machine is unstable on it (computed spectral radius
# 1.0137: amb-run refuses it; config/flexible_no_notch.yaml runs it anyway to watch
# the mode grow and the protection trip); the same controller as an lti law with a
# notch at 365 Hz (30 dB, 150 Hz wide) is stable with ISO 14839-3 zone A margins
# (peak |S| 2.59).
#   amb-analyze modes --config config/flexible.yaml --png DIR      (Campbell diagram)
#   amb-analyze sensitivity --config config/flexible.yaml           (peak |S|, zone)
#   amb-run --config config/flexible.yaml
/**:
  ros__parameters:
    dt: 1.0e-4                 # control period [s]: 10 kHz
    model: nonlinear
    rotor:
      model: flexible          # the reduced finite-element rotor of shaft.* and disks.*
      mass: 36.0               # [kg]: its rigid-body properties (amb-analyze modes)
      Jt: 2.50383
      Jp: 0.3
      s_a: -0.3                # bearing A along the shaft from the centre of mass [m]
      s_b: 0.3                 # bearing B [m]
      unbalance: 5.0e-6        # eccentricity of the centre of mass [m] (G2.5 at 250 Hz ~ 1.6 um)
      unbalance_phase: 0.0     # [rad]
    spin:                      # at standstill: the notch is tuned for it. Spinning, the
      speed: 0.0               # disks' gyroscopics lift the forward mode to 407 Hz at
      rate: 0.0                # 125 Hz and 470 Hz at 250 Hz (amb-analyze modes), out of a
      start: 0.0               # fixed notch: that needs a notch scheduled with speed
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
    shaft:
      lengths: [0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025, 0.025]   # 32 x 25 mm [m]
      outer_diameters: [0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07, 0.07]   # [m]
      inner_diameters: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      E: 2.1e+11               # [Pa]
      nu: 0.3
      density: 7850.0          # [kg/m^3]
      bearing_nodes: [4.0, 28.0]   # z = 0.1 and 0.7 m: s_a, s_b = -+0.3 m
      sensor_nodes: [8.0, 24.0]    # the probes, 0.1 m inboard
      bending_modes: 2         # kept per plane by the modal reduction
      modal_damping: 0.005
    disks:                     # the magnet rotors (laminations) at the bearings
      nodes: [4.0, 28.0]
      masses: [5.915863857966858, 5.915863857966858]   # [kg]: 36 kg in all
      Ip: [0.14259846661300468, 0.14259846661300468]   # [kg m^2]: Jp 0.3 in all
      It: [0.07129923330650234, 0.07129923330650234]
    touchdown:
      radial_clearance: 2.5e-4  # [m], half the air gap
      axial_clearance: 2.5e-4
      restitution: 0.0

/**/plant:
  ros__parameters:
    substeps: 1                # RK4 sub-steps per control period (1 is converged: see test_stack)
    mode: lockstep
    duration: 1.0              # [s] simulated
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
    law: lti                   # the default cascade in continuous form (its lti default)
    centre_offset: rational
    ramp_time: 0.2
    lti:
      notch: {frequencies: [365.0], depths: [30.0], widths: [150.0]}   # [Hz, dB, Hz]

/**/monitor:
  ros__parameters:
    status_period: 0.1         # [s] sim time
