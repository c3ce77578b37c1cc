"""python -m amb_ros.analyze"""
import sys

from amb_ros.analyze.cli import main

sys.exit(main())
