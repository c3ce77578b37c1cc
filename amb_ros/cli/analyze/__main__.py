"""python -m amb_ros.cli.analyze"""
import sys

from amb_ros.cli.analyze.cli import main

sys.exit(main())
