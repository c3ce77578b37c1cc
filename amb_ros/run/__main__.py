"""python -m amb_ros.run: amb-run."""
import sys

from amb_ros.run.cli import main

sys.exit(main())
