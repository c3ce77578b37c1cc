# amb_ros: lqg controllers designed by amb-analyze design from the model of default.yaml
# (analysis.design; settings {'pos_scale': 1e-06, 'volt_scale': 0.3, 'int_time': 0.01, 'sensor_noise': 1e-09, 'process_noise': 1.0}). Worst peak |S|: axial 1.41, radial 1.43.
# Run it as it is: amb-run --config /tmp/lqg3.yaml
/**:
  ros__parameters:
    dt: 0.0001
    model: nonlinear
    rotor:
      mass: 36.0
      Jt: 2.9
      Jp: 0.3
      s_a: -0.3
      s_b: 0.3
      unbalance: 5.0e-06
      unbalance_phase: 0.0
      model: rigid
    spin:
      speed: 1570.8
      rate: 1570.8
      start: 0.6
    gravity:
    - 0.0
    - -9.80665
    - 0.0
    axes_angle_deg: 45.0
    axial_force: 0.0
    radial_bearing:
      k: 7.8e-06
      gap: 0.0005
      R: 1.0
      L_leak: 0.005
      bias_current: 2.0
      v_max: 100.0
      v_min: -100.0
    axial_bearing:
      k: 7.8e-06
      gap: 0.0005
      R: 1.0
      L_leak: 0.005
      bias_current: 2.0
      v_max: 100.0
      v_min: -100.0
    touchdown:
      radial_clearance: 0.00025
      axial_clearance: 0.00025
      restitution: 0.0
      model: projection
      stiffness: 100000000.0
      damping: 20000.0
      friction: 0.2
      shaft_radius: 0.05
      race_inertia: 0.0
      race_drag: 0.0
      slip_velocity: 0.1
    shaft:
      lengths:
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      - 0.05
      outer_diameters:
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      - 0.11
      inner_diameters:
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      - 0.08
      E: 210000000000.0
      nu: 0.3
      density: 7850.0
      bearing_nodes:
      - 2.0
      - 14.0
      sensor_nodes:
      - 2.0
      - 14.0
      bending_modes: 2
      modal_damping: 0.01
    disks:
      nodes:
      - 0.0
      - 16.0
      masses:
      - 3.95
      - 3.95
      Ip:
      - 0.1175
      - 0.1175
      It:
      - 0.059
      - 0.059
    voronkov:
      kappa: 3.0
      h: 0.4
      T: 2.0
      u_max: 1.0
      beta0: 10.0
      grid: 201
      dt: 0.001
/**/plant:
  ros__parameters:
    substeps: 1
    mode: lockstep
    realtime_factor: 0.1
    duration: 2.5
    initial: resting
    initial_factor: 0.95
    lockstep_timeout: 2.0
    startup_timeout: 20.0
    min_subscribers: 0
    start_settle: 0.0
    clock_every: 10
    silent_controller: fault
    amplifier:
      max_current: 10.0
      current_time: 0.02
    fault:
      shock:
        at: -1.0
        force: 1000.0
        duration: 0.002
        shape: half_sine
        direction_deg: -90.0
        plane: both
      blade_loss:
        at: -1.0
        eccentricity: 5.0e-05
        phase: 0.0
      amplifier:
        at: -1.0
        kind: open
        coils: ya
        voltage: 0.0
      supply:
        at: -1.0
        duration: 0.05
        fraction: 0.3
/**/sensors:
  ros__parameters:
    position:
      noise: 2.0e-08
      counts_per_metre: 100000000.0
      offset: 0.0
      delay: 0
      bandwidth: 0.0
      runout: 0.0
      runout_phase: 0.0
      full_scale: 0.001
    current:
      noise: 0.001
      counts_per_ampere: 1000.0
      offset: 0.0
      delay: 0
      bandwidth: 0.0
    seed: 1
    sensor_offset_a: 0.0
    fault:
      position:
        at: -1.0
        axis: ya
        kind: stuck
        duration: 0.0
        noise: 2.0e-05
        period: 0.01
      current:
        at: -1.0
        coils: ya
        kind: stuck
        duration: 0.0
        noise: 1.0
    sensor_offset_b: 0.0
/**/axial_controller:
  ros__parameters:
    law: lti
    setpoint: 0.0
    ramp_time: 0.2
    derivative_filter: 5.0e-05
    cascade:
      Kp: 1487600.0
      Ki: 103260000.0
      Kd: 4006.9
      Kdd: 5.8661
    pid:
      Kp: 6200.0
      Ki: 250000.0
      Kd: 184.0
    three_loop:
      k_pwm: 0.0001221
      U: 60.0
      k_os: 10000000.0
      k_pd: 2.0
      T_pd: 0.079
      k_p: 2.0
      k_v: 0.0008
      T_i: 0.008
    lti:
      form: z_zpk
      num:
      - 6.28167
      - 4305.45
      - 1508250.0
      - 103260000.0
      den:
      - 1.0e-08
      - 0.0002
      - 1.0
      - 0.0
      zeros:
      - 0.9839766750673129
      - 0.018056683733437544
      - 0.9904467834877118
      - 0.0
      poles:
      - 1.0000000000000007
      - 0.0
      - 0.7022761051845242
      - 0.3729506870775214
      - 0.428377455172689
      - 0.0
      gain: 49480344.755963124
      A: []
      B: []
      C: []
      D: []
      discretisation: tustin
      prewarp: 0.0
      notch:
        frequencies: []
        depths: []
        widths: []
      lead_lag:
        zeros: []
        poles: []
      lowpass:
        frequencies: []
        damping: []
      allow_unstable: false
    injection:
      axis: ''
      amplitude: 1.0e-06
      frequencies:
      - 50.0
      - 100.0
      - 200.0
      - 300.0
      - 350.0
      - 380.0
      - 400.0
      - 410.0
      - 420.0
      - 430.0
      - 450.0
      - 500.0
      - 700.0
      - 1000.0
      - 2000.0
      dwell: 0.1
      start: 0.5
    fault:
      stop_at: -1.0
    protection:
      enabled: true
      orbit_limit: 0.5
      orbit_time: 0.01
      sensor_range: 1.5
      sensor_jump: 0.0001
      frozen_samples: 0
      arm_zone: 0.4
      action: coils_off
      ramp_time: 0.05
    margin:
      enforce: true
      peak_limit: 4.0
/**/radial_controller:
  ros__parameters:
    law: lti
    centre_offset: rational
    setpoints:
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    ramp_time: 0.2
    derivative_filter: 5.0e-05
    cascade:
      Kp: 702580.0
      Ki: 48595000.0
      Kd: 1898.6
      Kdd: 2.7663
    pid:
      Kp: 6200.0
      Ki: 250000.0
      Kd: 184.0
    three_loop:
      k_pwm: 0.0001221
      U: 60.0
      k_os: 10000000.0
      k_pd: 2.0
      T_pd: 0.079
      k_p: 2.0
      k_v: 0.0008
      T_i: 0.008
    lti:
      form: z_zpk
      num:
      - 2.96319
      - 2039.6
      - 712299.0
      - 48595000.0
      den:
      - 1.0e-08
      - 0.0002
      - 1.0
      - 0.0
      zeros:
      - 0.9789226873737905
      - 0.02245002066923117
      - 0.990318254648725
      - 0.0
      - 0.9971226873983927
      - 0.0
      poles:
      - 0.9999999999996285
      - 0.0
      - 0.9971217093631302
      - 0.0
      - 0.5944059337398457
      - 0.4776384523668165
      - 0.366460174477687
      - 0.0
      gain: 56558562.23247244
      A: []
      B: []
      C: []
      D: []
      discretisation: tustin
      prewarp: 0.0
      notch:
        frequencies: []
        depths: []
        widths: []
      lead_lag:
        zeros: []
        poles: []
      lowpass:
        frequencies: []
        damping: []
      allow_unstable: false
      coordinates: modes
    lti_tilt:
      form: z_zpk
      num:
      - 2.96319
      - 2039.6
      - 712299.0
      - 48595000.0
      den:
      - 1.0e-08
      - 0.0002
      - 1.0
      - 0.0
      zeros:
      - 0.9781263436677429
      - 0.02311798308886054
      - 0.9903070263706335
      - 0.0
      - 0.9971226306326567
      - 0.0
      poles:
      - 0.9999999999983193
      - 0.0
      - 0.997121709422957
      - 0.0
      - 0.5324198017481192
      - 0.48789531817026666
      - 0.36250134047876453
      - 0.0
      gain: 61094580.05387295
      A: []
      B: []
      C: []
      D: []
      discretisation: tustin
      prewarp: 0.0
      notch:
        frequencies: []
        depths: []
        widths: []
      lead_lag:
        zeros: []
        poles: []
      lowpass:
        frequencies: []
        damping: []
      allow_unstable: false
    unbalance:
      mode: 'off'
      time_constant: 0.02
      min_speed: 188.5
      below: freeze
      max_voltage: 80.0
      table_points: 24
    injection:
      axis: ''
      amplitude: 1.0e-06
      frequencies:
      - 50.0
      - 100.0
      - 200.0
      - 300.0
      - 350.0
      - 380.0
      - 400.0
      - 410.0
      - 420.0
      - 430.0
      - 450.0
      - 500.0
      - 700.0
      - 1000.0
      - 2000.0
      dwell: 0.1
      start: 0.5
    fault:
      stop_at: -1.0
    protection:
      enabled: true
      orbit_limit: 0.5
      orbit_time: 0.01
      sensor_range: 1.5
      sensor_jump: 0.0001
      frozen_samples: 0
      arm_zone: 0.4
      action: coils_off
      ramp_time: 0.05
    margin:
      enforce: true
      peak_limit: 4.0
/**/monitor:
  ros__parameters:
    status_period: 0.1
    iso_zone_limits:
    - 0.3
    - 0.4
    - 0.5
    sensitivity_zone_limits:
    - 3.0
    - 4.0
    - 5.0
    levitation_margin: 0.9
/**/recorder:
  ros__parameters:
    path: amb_bag
    topics:
    - clock
    - amb/rotor/state
    - amb/coil/current
    - amb/sensor/position
    - amb/sensor/current
    - amb/axial/voltage
    - amb/radial/voltage
    - diagnostics
    - amb/injection
    - amb/sensor/keyphasor
    - amb/protection/trip
