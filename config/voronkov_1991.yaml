# Voronkov (1991), section 5: the dimensionless experiment (kappa = 3, h = 0.4, T = 2,
# u+ = u- = 1, beta0 = 10). ROS params-file format; read by amb-analyze and by the
# stack (amb-run --config config/voronkov_1991.yaml): the linear model (2.2) in both
# radial planes and its axial analogue, the modal law (3.6) in both controllers, the
# start just inside the region near node 1 (translation). Time, positions, currents
# and voltages are in Voronkov's units (t/t_m, eta/eta_m, I/I_m, u/u_m).
/**:
  ros__parameters:
    model: voronkov_linear
    dt: 0.001           # control period (dimensionless time)
    voronkov:
      kappa: 3.0        # m l^2 / (4 J): a cylinder
      h: 0.4            # back-EMF damping b^2 / (a R t_m)
      T: 2.0            # coil time constant L / (R t_m)
      u_max: 1.0        # saturation u+ = u-
      beta0: 10.0       # amplifier gain (3.5), > 0.5
      grid: 201         # region-of-attraction grid, points per axis (amb-analyze)
      dt: 0.001         # transient integration step (amb-analyze)

/**/plant:
  ros__parameters:
    duration: 21.5      # about 20 / lambda1
    initial: voronkov_node1   # 0.95 x node 1 in both planes (section 5)
    initial_factor: 0.95

/**/axial_controller:
  ros__parameters:
    law: voronkov

/**/radial_controller:
  ros__parameters:
    law: voronkov
