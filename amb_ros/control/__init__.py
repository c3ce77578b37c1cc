"""Control laws (pure numpy, no ROS): each a class with step(measurement) -> voltages."""
