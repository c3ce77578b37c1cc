# Over config/flexible.yaml: the radial controller as the default machine's cascade, no
# notch. The analysis finds the loop unstable (the 343 Hz bending mode, spectral
# radius 1.0137); margin.enforce false runs it anyway, to watch the mode grow through
# the node graph until the protection's orbit rule trips and the rotor lands.
#   amb-run --config config/flexible.yaml --config config/flexible_no_notch.yaml
/**/radial_controller:
  ros__parameters:
    law: cascade
    margin: {enforce: false}
