# Voronkov (1991), section 5: the dimensionless experiment (kappa = 3, h = 0.4, T = 2,
# u+ = u- = 1, beta0 = 10). ROS params-file format; read by amb-analyze and the stack.
/**:
  ros__parameters:
    voronkov:
      kappa: 3.0        # m l^2 / (4 J): a cylinder
      h: 0.4            # back-EMF damping b^2 / (a R t_m)
      T: 2.0            # coil time constant L / (R t_m)
      u_max: 1.0        # saturation u+ = u-
      beta0: 10.0       # amplifier gain (3.5), > 0.5
      grid: 201         # region-of-attraction grid, points per axis
      dt: 0.001         # transient integration step (dimensionless time)
