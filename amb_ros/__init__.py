"""amb_ros: a rotor in active magnetic bearings on ROS 2 Jazzy.

Layers (see README): ``model``, ``control``, ``analysis`` are pure numpy/scipy and
never import rclpy; ``nodes`` are thin rclpy adapters; ``run`` is the entry script.
"""
import os as _os

__version__ = '0.1.0'

# One BLAS thread unless the user asks for more: every matrix here is small (the FE
# rotor's eigenproblems are 264 x 264), where OpenBLAS's threads cost more than they
# give, most on a shared 2-core machine (amb-analyze modes: 25 s with two threads, 13 s
# with one, docs/benchmarks.md), and a study's Dask workers are processes already.
for _var in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    _os.environ.setdefault(_var, '1')
