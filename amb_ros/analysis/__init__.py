"""Analyses (pure numpy/scipy, no ROS): Voronkov's modal law, Starikov's offset and roots."""
