"""amb_ros: a rotor in active magnetic bearings on ROS 2 Jazzy.

Layers (see README): ``model``, ``control``, ``analysis`` are pure numpy/scipy and
never import rclpy; ``nodes`` are thin rclpy adapters; ``run`` is the entry script.
"""
__version__ = '0.1.0'
