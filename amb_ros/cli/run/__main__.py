"""python -m amb_ros.cli.run: amb-run."""
import sys

from amb_ros.cli.run.cli import main

sys.exit(main())
