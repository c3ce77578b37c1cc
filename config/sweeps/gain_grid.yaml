# amb-run --sweep config/sweeps/gain_grid.yaml --jobs 2
# A grid of the radial cascade's proportional and derivative gains around
# config/default.yaml's (Kp 7.03e5 N/m... in the law's units, Kd 1899): where the
# margin (ISO 14839-3 peak |S| with the true plant) and the levitation are lost.
# The map is sweep.png; every point is a row of sweep.csv. 0.4 s each.
duration: 0.4
grid:
  radial_controller/cascade.Kp: [3.5e+5, 5.0e+5, 7.0258e+5, 1.0e+6, 1.4e+6]
  radial_controller/cascade.Kd: [600.0, 1000.0, 1898.6, 3000.0, 4500.0]
