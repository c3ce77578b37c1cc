"""Plant models (pure numpy/scipy, no ROS): rigid rotor, actuators, coils, touchdown."""
