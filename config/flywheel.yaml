# A flywheel rotor (over config/default.yaml): the default machine with a polar inertia
# of 2.6 kg m^2 against its transverse 2.9 (a disc-like rotor, Jp/Jt = 0.9), spun up to
# 250 Hz as the default scenario does. Its gyroscopics split the tilt modes with speed:
# with the gains placed at rest (config/default.yaml's) the backward mode loses its
# damping: peak |S| 3.08 (ISO 14839-3 zone B) at 10,000 rpm, 4.30 (zone C) at 10,500,
# unstable from 12,000 rpm, so the acceptance refuses them for this range. The radial controller
# schedules its derivative gain over the speed instead (control.schedule): the at-rest
# design at rest, more damping as the gyroscopics grow; zone A over the whole range.
#   amb-analyze sensitivity --config config/default.yaml --config config/flywheel.yaml \
#       --speeds-rpm 0:15000:31
#   amb-run --config config/default.yaml --config config/flywheel.yaml
/**:
  ros__parameters:
    rotor:
      Jp: 2.6                  # polar inertia [kg m^2]

/**/radial_controller:
  ros__parameters:
    law: cascade
    schedule:
      speeds: [0.0, 785.4, 1570.8]        # [rad/s]: rest, 125 Hz, 250 Hz
      Kd: [1898.6, 2500.0, 3200.0]        # [V s/m]; Kp, Ki and Kdd as placed at rest
