"""python -m amb_ros.cli.run: amb-run."""
import sys

from amb_ros.entry import freeze_for_exit
from amb_ros.cli.run.cli import main

code = main()
freeze_for_exit()
sys.exit(code)
