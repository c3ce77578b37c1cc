# ISO 14839-3 commissioning sweep on the flexible rotor (over config/flexible.yaml, at
# rest): after lift-off, from 0.5 s, a stepped sine of at most 1 um at bearing A's x axis
# of the radial controller's input, 0.1 s per frequency, dense around the first bending
# mode (351 Hz free, 343 Hz in the loop) so that identification sees its frequency and
# damping as well as the magnets and the probes:
#   amb-run --config config/flexible.yaml --config config/commissioning_flexible.yaml
#   amb-analyze identify runs/<stamp>
#   amb-analyze report runs/<stamp>
# A machine whose first bending mode is 5 % lower and damped more than the model's: add
#   /**/plant: ros__parameters: truth: {shaft: {E: 1.89525e+11, modal_damping: 0.008}}
/**/plant:
  ros__parameters:
    duration: 2.6              # [s] simulated: lift-off, then 18 frequencies of 0.1 s
/**/radial_controller:
  ros__parameters:
    injection:
      axis: xa
      amplitude: 1.0e-6        # [m], lowered per frequency to what the loop allows
      frequencies: [50.0, 100.0, 200.0, 280.0, 300.0, 320.0, 330.0, 335.0, 340.0, 345.0,
                    350.0, 355.0, 360.0, 370.0, 400.0, 500.0, 1000.0, 2000.0]   # [Hz]
      dwell: 0.1               # [s] per frequency
      start: 0.5               # [s]
