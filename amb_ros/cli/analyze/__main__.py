"""python -m amb_ros.cli.analyze"""
import sys

from amb_ros.entry import freeze_for_exit
from amb_ros.cli.analyze.cli import main

code = main()
freeze_for_exit()
sys.exit(code)
