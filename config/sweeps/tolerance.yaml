# amb-run --sweep config/sweeps/tolerance.yaml --jobs 2
# Monte Carlo over the machine's tolerances that the controllers do not know: the
# plant's magnet force constant and bias current, the probes' gain and the rotor's
# mass, each a factor on config/default.yaml's value. 32 seeded draws of 0.6 s each
# (lift-off, settling, at rest); one row per draw in sweep.csv, histograms in sweep.png.
seed: 2026
draws: 32
duration: 0.6
random:
  plant/radial_bearing.k: {normal: 0.05}             # 5 % (1 sigma) magnet constant
  plant/radial_bearing.bias_current: {normal: 0.03}  # 3 % amplifier bias
  sensors/position.gain: {uniform: [0.9, 1.1]}       # +-10 % probe calibration
  plant/rotor.mass: {normal: 0.03}                   # 3 % rotor mass
