"""What a study's workers need, imported once by the fork server they are forked from
(``study.client_for``): the case functions' modules and the compiled kernels, loaded
from numba's disk cache by one short run of the default stack (``engine.core.warm``),
so that each worker starts with them in memory instead of importing and loading them
in its first case."""
from amb_ros.cli.run import matrix, sweep  # noqa: F401  (the modules of the case functions)
from amb_ros.engine.core import warm

warm()
