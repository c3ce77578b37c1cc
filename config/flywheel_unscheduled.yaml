# Over config/flywheel.yaml: the same gains without their schedule (the at-rest set at
# every speed). The acceptance refuses them for the spin-up's range; margin.enforce
# false runs them anyway, to watch the backward tilt mode lose its damping at speed
# and the protection trip.
#   amb-run --config config/default.yaml --config config/flywheel.yaml \
#       --config config/flywheel_unscheduled.yaml
/**/radial_controller:
  ros__parameters:
    schedule:
      speeds: []
      Kd: []
    margin: {enforce: false}
