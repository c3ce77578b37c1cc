# Starikov & Kostyukov (2023): the BTK-E turbocharger radial bearing of the worked
# example. SI units. ROS params-file format; read by amb-analyze.
/**:
  ros__parameters:
    starikov:
      offset:
        m: 18.0            # rotor mass per bearing [kg]
        U: 60.0            # PWM supply voltage [V]
        R: 96.6            # coil resistance [Ohm]
        delta: 0.5e-3      # air gap at the magnetic centre [m]
        k_F: 1424000.0     # position stiffness of model (11) [N/m]
        k_em2: 4.121e-4    # force constant of law (1) [N m^2/A^2], as printed in (15)
        angle_deg: 45.0    # axes rotated from the vertical (0: one axis vertical)
        F: 127.2           # measured force for (14) [N] (0: skip)
        I20: 0.373         # currents of that measurement [A]
        I40: 0.248
      loop:                # three-loop system at the shifted centre (17)
        m: 12.728          # mass per axis of the 45-degree case [kg]
        U: 60.0
        R2: 96.6
        R4: 96.6
        L2: 2.92           # [H]
        L4: 2.25
        L24: 0.003
        L42: 0.003
        k_E2: 1623.0       # back-EMF coefficients [V s/m]
        k_E4: 1465.0
        k_em: 1144.0       # [N]
        k_F: 1407100.0     # [N/m]
        I20: 0.311         # operating currents [A]
        I40: 0.311
        k_pwm: 0.0001221   # 12-bit PWM gain
        k_os: 1.0e+7       # position sensor [counts/m]
        k_pd: 2.0          # PD regulator gain
        T_pd: 0.079        # PD time constant [s]
        k_p: 2.0           # P regulator gain
        k_v: 0.0008        # derivative term k_occ [s]
        T_i: 0.008         # integral time constant T_u [s]
      sweep_fractions: [0.0, 0.1, 0.18, 0.3, 0.5, 0.7, 0.8]   # offsets / delta
      leakage_inductance: 0.9   # [H]: 0.9 + 2 k_em2/gap gives L2 = 2.92 H at the offset
